"""``wbtm-eval`` end to end on a skeleton-only dataset whose training split has no forgotten
action (nothing to calibrate on but the pseudo-forgotten queries): no colour or depth frames, so
no object words; CaTM, LDA and HMM run, calibrate without labels and report FA-Acc, with
``fo_acc`` null; WBTM (which needs objects) is skipped with a log line instead of failing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest


def test_skeleton_only_dataset(tmp_path):
    exe = Path(sys.executable).parent / "wbtm-eval"
    if not exe.is_file():
        pytest.skip(f"{exe} not installed (pip install -e .)")
    run = tmp_path / "run"
    cmd = [str(exe),
           "sim.splits=[{scene:office,train_full:4,train_forgotten:0,test_full:1,"
           "test_forgotten:1}]", "sim.duration_scale=0.12", "sim.max_actions=3",
           "sim.render=false", "sim.n_jobs=1", "sim.progress=false",
           "features.n_human_words=16", "features.kmeans_iters=10",
           "features.human_pca_dims=16", "train=quick", "eval.seeds=[0,1]", "eval.n_pictures=0",
           f"cache_dir={tmp_path / 'cache'}", f"hydra.run.dir={run}"]
    env = dict(os.environ, OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="1")
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "office wbtm: not applicable to this scene, skipped" in out
    results = json.loads((run / "results.json").read_text())
    assert sorted(results) == ["catm", "hmm", "lda"]
    for method, scenes in results.items():
        r = scenes["office"]
        assert r["fo_acc"] is None and r["std"]["fo_acc"] is None, method
        assert 0.0 <= r["frame_acc"] <= 1.0 and 0.0 <= r["fa_acc"] <= 1.0, method
        assert r["seeds"] == 2
    runs = [json.loads(line) for line in (run / "runs.jsonl").read_text().splitlines()]
    assert {r["method"] for r in runs} == {"catm", "hmm", "lda"}
    # each seed read the words of its own dictionaries (eval.redraw_dictionaries, the default)
    assert sorted((r["seed"], r["dictionary_seed"]) for r in runs) == [(0, 0)] * 3 + [(1, 1)] * 3
    for r in runs:  # no labelled forgotten training video: pseudo calibration, nothing to check
        assert r["calibration"]["rule"] == "pseudo" and r["labelled_check"] is None, r
        assert r["calibration"]["n_negative"] == 4, r
    detections = [json.loads(line) for line in (run / "detections.jsonl").read_text().splitlines()]
    assert {d["method"] for d in detections} == {"catm", "hmm", "lda"}
    assert all(d["object_box"] is None and d["fo_correct"] is None for d in detections)
    assert "office wbtm: not applicable" in (run / "eval.log").read_text()  # the log is kept
    summary = json.loads((run / "summary.json").read_text())
    assert summary["app"] == "wbtm-eval" and summary["status"] == "ok" and summary["simulated"]
    assert summary["results"]["hmm"]["office"]["frame_acc"] == results["hmm"]["office"][
        "frame_acc"]
    assert summary["outputs"]["table.md"] == str(run / "table.md")
