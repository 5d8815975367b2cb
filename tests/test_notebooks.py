"""The notebooks run, as scripts, on a tiny simulated scene and produce their key outputs.

Each notebook (jupytext percent format) is executed with ``runpy`` under
``WBTM_NOTEBOOK_TINY=1``; both share one cache (simulated data and features) in ``tmp_path``,
so the second reuses what the first simulated. The globals it leaves behind are checked.
"""

from __future__ import annotations

import json
import math
import runpy
from pathlib import Path

import numpy as np
import pytest

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("notebook_cache")


def _run(name: str, tmp_path: Path, cache_dir: Path, monkeypatch) -> tuple[dict, Path]:
    out = tmp_path / "out"
    monkeypatch.setenv("WBTM_NOTEBOOK_TINY", "1")
    monkeypatch.setenv("WBTM_CACHE_DIR", str(cache_dir))
    monkeypatch.setenv("WBTM_NOTEBOOK_OUT", str(out))
    for var in ("WBTM_DATA_ROOT", "WBTM_SCENE", "WBTM_VIDEO"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.chdir(tmp_path)
    printing = np.get_printoptions()  # a notebook sets its own; keep other tests' untouched
    try:
        g = runpy.run_path(str(NOTEBOOKS / name), run_name="__main__")
    finally:
        np.set_printoptions(**printing)
    return g, out


def test_notebooks_are_jupytext_percent_files():
    jupytext = pytest.importorskip("jupytext")
    for name in ("explore_model.py", "reminder_walkthrough.py"):
        nb = jupytext.read(NOTEBOOKS / name)
        kinds = [c.cell_type for c in nb.cells]
        assert kinds[0] == "markdown" and nb.cells[0].source.startswith("# ")
        assert kinds.count("code") >= 6 and kinds.count("markdown") >= 6, (name, kinds)


def test_explore_model(tmp_path, cache_dir, monkeypatch):
    g, out = _run("explore_model.py", tmp_path, cache_dir, monkeypatch)
    model, k = g["model"], g["K"]
    assert model.sweeps_done_ == g["TRAIN"].n_sweeps and k == g["MODEL"].n_action_topics
    docs = {d.name: d for d in g["scene"].train.documents}
    assert g["topic_classes"].shape == (k,)
    assert set(g["examples"]) == set(range(k))
    shown = 0
    for topic, rows in g["examples"].items():
        for r in rows:  # each example is a real clip of a training video, best for its topic
            doc = docs[r["video"]]
            assert list(doc.frame_ranges[r["clip"]]) == r["frames"]
            assert math.isclose(r["prob"], doc_probs(g, r["video"])[r["clip"], topic])
            shown += 1
    assert shown >= k
    corr = g["sigma_corr"]
    d = (k - 1) + (g["P"] - 1)
    assert corr.shape == (d, d) and np.allclose(corr, corr.T) and np.allclose(np.diag(corr), 1)
    assert np.all(np.abs(corr) <= 1 + 1e-9)
    assert g["cooccurrence"].shape == (k, k) and g["action_object"].shape == (k, g["P"])
    p_after = g["p_after"]
    assert p_after.shape == (k, k) and np.allclose(p_after + p_after.T, 1.0)  # a after b or not
    saved = json.loads((out / "explore_model.json").read_text())
    assert len(saved["topics"]) == k and saved["tiny"] is True
    assert (out / "topic_examples.png").is_file()  # the simulated scene has colour frames


def doc_probs(g: dict, video: str) -> np.ndarray:
    return g["train_a"][video].action_probs


def test_reminder_walkthrough(tmp_path, cache_dir, monkeypatch):
    g, out = _run("reminder_walkthrough.py", tmp_path, cache_dir, monkeypatch)
    assert g["matches"], (g["stepwise"], g["detection"])  # step by step == detection.detect
    det, step = g["detection"], g["stepwise"]
    assert det.forgotten == step["forgotten"] and det.score == step["score"]
    assert g["truth"].forgotten_class  # the default query is a forgotten video
    missing = set(g["missing"])
    assert missing == set(range(g["K"])) - {int(z) for z in g["assignment"].action_topics}
    assert len(g["top"]) <= 3 and all(c.action_topic in missing for c in g["top"])
    if g["best_tuple"] is not None:
        assert g["best_segment"].action_topic == g["best_tuple"].action_topic
        assert g["best_score"] == max(score for score, _, _ in g["table"])
        assert (out / "reminder.png").is_file()
        if g["qbox"] is not None:
            x0, y0, x1, y1 = g["located_box"]
            assert x1 > x0 and y1 > y0
    assert isinstance(g["threshold"], float)
    saved = json.loads((out / "reminder_walkthrough.json").read_text())
    assert saved["matches_detect"] is True and saved["query"] == g["query"].name
