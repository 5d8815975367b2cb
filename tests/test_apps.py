"""The apps never surprise: a misspelt group option fails before any work and lists the valid
names; wbtm-simulate replaces data only when told; every error a user can cause is one line
naming the file or key and the fix; ``--help`` says what the app does and lists only the groups
it accepts; the log file holds the log; every run directory gets a ``summary.json``."""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tests.runtime._bundle import write_bundle

APPS = {"simulate": "simulate", "features": "features", "train": "train", "eval": "evaluate",
        "watch": "watch", "bench": "bench"}
# the config groups each app accepts (its primary config's defaults list)
GROUPS = {
    "simulate": {"sim", "preset"},
    "features": {"data", "features"},
    "train": {"data", "features", "model", "train", "detect"},
    "eval": {"data", "sim", "features", "model@models.hmm", "model@models.lda",
             "model@models.catm", "model@models.wbtm", "train", "eval", "detect", "experiment"},
    "bench": set(),
    "watch": {"runtime", "source", "detect"},
}
ALL_GROUPS = {"data", "detect", "eval", "experiment", "features", "model", "preset", "runtime",
              "sim", "source", "train"}
TINY_SIM = ["sim.splits=[{scene:office,train_full:1,train_forgotten:0,test_full:0,"
            "test_forgotten:0}]", "sim.render=false", "sim.duration_scale=0.12",
            "sim.max_actions=3", "sim.n_jobs=1", "sim.progress=false"]


def _run(app: str, *args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    code = (f"import sys; sys.argv[0] = 'wbtm-{app}'; from wbtm.cli.{APPS[app]} import main; "
            "main()")
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


def _one_line_error(res: subprocess.CompletedProcess, app: str) -> str:
    """The run failed with exit status 2 and exactly one error line, no traceback."""
    assert res.returncode == 2, res.stderr[-2000:]
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = [x for x in res.stderr.splitlines() if x.startswith(f"wbtm-{app}: error: ")]
    assert len(lines) == 1, res.stderr
    return lines[0]


def _summary(run: Path) -> dict:
    return json.loads((run / "summary.json").read_text())


# ------------------------------------------------------------------ group options

def test_misspelt_preset_fails_before_any_work_and_lists_the_presets(tmp_path):
    # sim.n_jobs=1: an app that ignored the typo would start no worker processes
    res = _run("simulate", "preset=tiny", "sim.n_jobs=1", f"out={tmp_path / 'ds'}",
               f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    line = _one_line_error(res, "simulate")
    assert "preset=tiny" in line and "valid: bench, demo, paper, small" in line
    assert not (tmp_path / "ds").exists()
    summary = _summary(tmp_path / "run")
    assert summary["app"] == "wbtm-simulate" and summary["status"] == "error"
    assert "preset=tiny" in summary["overrides"] and "preset=tiny" in summary["error"]


def test_misspelt_experiment_fails_instead_of_running_the_bench_preset(tmp_path):
    res = _run("eval", "experiment=demoo", "sim.n_jobs=1", f"cache_dir={tmp_path / 'cache'}",
               f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path, timeout=60)
    line = _one_line_error(res, "eval")
    assert "experiment=demoo" in line and "valid: demo, sweep_k" in line
    assert not (tmp_path / "cache").exists()


# ------------------------------------------------------------------ overwrite

def test_simulate_replaces_a_dataset_only_when_told(tmp_path):
    out = tmp_path / "ds"
    first = _run("simulate", *TINY_SIM, f"out={out}", f"hydra.run.dir={tmp_path / 'r1'}",
                 cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    body = next(out.glob("office/*/body.mat"))
    before = body.read_bytes()
    summary = _summary(tmp_path / "r1")
    assert summary["status"] == "ok" and summary["videos"] == {"office": 1}
    assert summary["outputs"]["dataset"] == str(out)
    # the releases the simulated frames came from, as installed
    from importlib.metadata import version
    assert summary["versions"]["numpy"] == version("numpy")
    assert summary["versions"]["opencv-python-headless"] == version("opencv-python-headless")
    assert set(summary["versions"]) == {"python", "torch", "numpy", "scipy", "scikit-image",
                                        "opencv-python-headless"}
    again = _run("simulate", *TINY_SIM, "sim.seed=5", f"out={out}",
                 f"hydra.run.dir={tmp_path / 'r2'}", cwd=tmp_path)
    line = _one_line_error(again, "simulate")
    assert str(out) in line and "1 videos: office 1" in line and "overwrite=true" in line
    assert body.read_bytes() == before
    forced = _run("simulate", *TINY_SIM, "sim.seed=5", f"out={out}", "overwrite=true",
                  f"hydra.run.dir={tmp_path / 'r3'}", cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert f"{out}: replacing the simulated dataset there (1 videos: office 1)" in forced.stderr
    assert next(out.glob("office/*/body.mat")).read_bytes() != before


def test_simulate_never_touches_a_folder_of_other_files(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    res = _run("simulate", *TINY_SIM, f"out={tmp_path / 'mine'}", "overwrite=true",
               f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert "holds no earlier wbtm.sim dataset" in _one_line_error(res, "simulate")
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep"


# ------------------------------------------------------------------ one-line errors

def test_unknown_scene_is_one_line_naming_the_key(tmp_path):
    res = _run("simulate", "sim.splits=[{scene:garage,train_full:1,train_forgotten:0,"
               "test_full:0,test_forgotten:0}]", f"hydra.run.dir={tmp_path / 'run'}",
               cwd=tmp_path)
    line = _one_line_error(res, "simulate")
    assert "sim.splits[0].scene" in line and "'garage'" in line and "office, kitchen" in line


@pytest.mark.parametrize("args, key", [
    (["train.n_sweeps=0"], "train.n_sweeps: expected >= 1"),
    (["train.n_chains=0"], "train.n_chains: expected >= 1"),
    (["model.n_action_topics=1"], "model.n_action_topics: expected >= 2"),
    (["model=hmm", "model.n_iter=-1"], "model.n_iter: expected >= 0"),
])
def test_out_of_range_model_and_train_values_are_one_line(tmp_path, args, key):
    res = _run("train", *args, f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert key in _one_line_error(res, "train")


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
def test_cuda_without_cuda_is_one_line_with_the_fix(tmp_path):
    res = _run("train", "train.device=cuda", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    line = _one_line_error(res, "train")
    assert "train.device: 'cuda' requested" in line and "train.device=cpu" in line


@pytest.fixture(scope="module")
def bundle(tmp_path_factory):
    return write_bundle(tmp_path_factory.mktemp("bundle"))


def _watch(bundle, run: Path, *extra: str, checkpoint=None) -> subprocess.CompletedProcess:
    return _run("watch", f"source.path={bundle['data_00-00-02']}", "runtime=sim",
                f"checkpoint={checkpoint or bundle['checkpoint']}",
                f"corpus={bundle['corpus']}", f"hydra.run.dir={run}", *extra, cwd=run.parent)


def test_model_and_corpus_from_different_runs_is_one_line(bundle, tmp_path):
    from wbtm import HMM, corpus_from_words

    rng = np.random.default_rng(0)
    other = corpus_from_words([rng.integers(0, 50, 40) for _ in range(4)], n_human_words=50)
    ckpt = HMM(n_action_topics=3, n_object_topics=2, n_iter=3).fit(other).save(
        tmp_path / "other.pt")
    line = _one_line_error(_watch(bundle, tmp_path / "run", checkpoint=ckpt), "watch")
    assert f"checkpoint={ckpt} and corpus={bundle['corpus']} do not belong together" in line
    assert "n_human_words 6, the model was fitted on 50" in line and "<run>/corpus/" in line


def test_corrupt_checkpoint_never_quotes_torchs_weights_only_advice(bundle, tmp_path):
    junk = tmp_path / "model.pt"
    junk.write_bytes(b"not a checkpoint")
    res = _watch(bundle, tmp_path / "run", checkpoint=junk)
    line = _one_line_error(res, "watch")
    assert f"{junk}: not a readable wbtm checkpoint" in line and "wbtm-train" in line
    assert "weights_only" not in res.stderr


def test_training_checkpoint_given_to_watch_says_pass_model_pt(bundle, tmp_path):
    from wbtm import TopicModel, TrainSpec, corpus_from_words

    rng = np.random.default_rng(0)
    corpus = corpus_from_words([rng.integers(0, 6, 30) for _ in range(3)])
    TopicModel.catm(TrainSpec(n_sweeps=4, burn_in=2, checkpoint_every=2, n_chains=1),
                    n_action_topics=3).fit(corpus, checkpoint_dir=tmp_path / "checkpoints")
    last = tmp_path / "checkpoints" / "last.pt"
    line = _one_line_error(_watch(bundle, tmp_path / "run", checkpoint=last), "watch")
    assert f"{last}: this is a training checkpoint" in line
    assert "pass <run>/<scene>/model.pt" in line


def test_missing_corpus_folder_is_one_line_saying_what_to_pass(bundle, tmp_path):
    res = _run("train", f"corpus={tmp_path / 'nowhere'}", f"hydra.run.dir={tmp_path / 'run'}",
               cwd=tmp_path)
    line = _one_line_error(res, "train")
    assert f"{tmp_path / 'nowhere' / 'corpus.json'}: no saved corpus here" in line
    assert "<run>/corpus/<scene>" in line


def test_a_source_that_cannot_be_built_is_one_line_naming_it(bundle, tmp_path):
    res = _run("watch", "source=kinect_bridge", "source._target_=no_such_module.KinectSource",
               "runtime=sim", f"checkpoint={bundle['checkpoint']}", f"corpus={bundle['corpus']}",
               f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    line = _one_line_error(res, "watch")
    assert "source._target_=no_such_module.KinectSource: cannot build it" in line
    assert "HYDRA_FULL_ERROR" not in line


# ------------------------------------------------------------------ help, log, summary

@pytest.mark.parametrize("app", sorted(APPS))
def test_help_says_what_the_app_does_and_lists_only_its_groups(app, tmp_path):
    res = _run(app, "--help", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    text = res.stdout
    assert text.startswith(f"wbtm-{app}: ") and "Options that matter:" in text
    assert f"\n  wbtm-{app}" in text.split("Example", 1)[1]  # an example command line
    assert "powered by Hydra" not in text and "== Config ==" not in text
    rows = text.split("Config groups (group=option, * = default):\n", 1)[1].split("\n\n")[0]
    listed = {r.split()[0] for r in rows.splitlines() if r.strip()}
    assert listed == GROUPS[app]
    for other in ALL_GROUPS - {g.split("@")[0] for g in GROUPS[app]}:
        assert f"\n  {other} " not in text, other
    assert f"{app}.log" in text
    assert len(text.splitlines()) < 60


def test_train_logs_to_its_own_log_file_and_summarises_the_run(tmp_path):
    run = tmp_path / "run"
    res = _run("train", "model=lda", "train=quick", "generate.n_docs=6", "generate.n_clips=20",
               f"hydra.run.dir={run}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert not (run / "_app.log").exists()
    log = (run / "train.log").read_text()
    assert "generated: 6 videos, log-likelihood per word" in log
    assert "TopicModel lda" in res.stdout  # the model summary the user asked for, on stdout
    summary = _summary(run)
    assert summary["app"] == "wbtm-train" and summary["status"] == "ok"
    assert summary["model"] == "lda" and summary["data_root"] is None
    scene = summary["scenes"]["generated"]
    assert scene["model"] == str(run / "generated" / "model.pt") and scene["videos"] == 6
    assert scene["loglik_per_word"] < 0


def test_watch_prints_an_infinite_threshold_with_what_to_do(bundle, tmp_path):
    run = tmp_path / "run"
    res = _watch(bundle, run, "threshold=inf", "runtime.watch.min_activity_s=0.5")
    assert res.returncode == 0, res.stderr
    events = [json.loads(x) for x in res.stdout.splitlines() if x.startswith("{")]
    none = next(e for e in events if e["event"] == "no_reminder")
    assert none["threshold"] == "inf" and "pass threshold=<value>" in none["hint"]
    assert "the claim threshold is inf, so no forgotten action is ever claimed" in res.stderr
    assert "threshold is inf" in (run / "watch.log").read_text()
    summary = _summary(run)
    assert summary["app"] == "wbtm-watch" and summary["threshold"] == "inf"
    assert summary["frames"] == 60 and summary["reminders"] == []
    assert summary["outputs"]["events"] == str(run / "events.jsonl")


def test_train_says_when_its_calibration_never_claims(tmp_path, caplog):
    """A model under which no training video misses a topic (the test double puts every clip
    in topic 0) gives no claim to calibrate on: threshold +inf, and wbtm-train says so."""
    from tests.eval.test_protocol import OneTopic, make_scene
    from wbtm.cli.train import _calibrate
    from wbtm.detection.spec import DetectSpec

    with caplog.at_level(logging.INFO, logger="wbtm.cli.train"):
        out = _calibrate(OneTopic(), make_scene().train, DetectSpec(), tmp_path / "cal.json")
    assert out["threshold"] == "inf" and (tmp_path / "cal.json").is_file()
    assert "claimed rightly on 0% of the first, wrongly on 0% of the second" in caplog.text
    assert 'no claim threshold beats answering "none"' in caplog.text
    assert "threshold=<value> forces one" in caplog.text
