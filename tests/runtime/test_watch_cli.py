"""``wbtm-watch`` end to end through a subprocess: reminders as JSON lines, exit statuses, and
(slow) the whole pipeline on a rendered simulated dataset with the laser ending on the object."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ._bundle import write_bundle

_MAIN = ("import sys; sys.argv[0] = 'wbtm-watch'; from wbtm.cli.watch import main; main()")


def _default_sigint() -> None:
    # a runner started in the background inherits SIGINT ignored, and Python then installs no
    # KeyboardInterrupt handler in the child: give the child the terminal's default
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", _MAIN, *args], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_default_sigint)


def _run(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _MAIN, *args], cwd=cwd, text=True,
                          capture_output=True, timeout=timeout)


def _events(stdout: str) -> list[dict]:
    return [json.loads(line) for line in stdout.splitlines() if line.startswith("{")]


@pytest.fixture(scope="module")
def disk_bundle(tmp_path_factory):
    return write_bundle(tmp_path_factory.mktemp("bundle"))


def _args(b, video: str, run: Path, *extra: str) -> list[str]:
    return [f"source.path={b[video]}", "runtime=sim", "runtime.serial_url=ptsim://",
            f"checkpoint={b['checkpoint']}", f"corpus={b['corpus']}", f"data_root={b['data']}",
            f"hydra.run.dir={run}", *extra]


def test_missing_bundle_paths_fail_fast_with_a_message(tmp_path):
    res = _run("runtime=sim", f"hydra.run.dir={tmp_path}/r", cwd=tmp_path)
    assert res.returncode == 2
    assert "checkpoint: expected a path" in res.stderr and "Traceback" not in res.stderr


def test_reminder_event_and_summary_on_a_replay(disk_bundle, tmp_path):
    # skeleton-only replay: the class reminder is printed; there is no colour frame to point from
    res = _run(*_args(disk_bundle, "data_00-00-02", tmp_path / "run", "threshold=-inf",
                      "remind_without_box=true", "runtime.watch.min_activity_s=0.5"),
               cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    ev = _events(res.stdout)
    kinds = [e["event"] for e in ev]
    assert kinds == ["reminder", "pointing", "summary"], res.stdout
    rem = ev[0]
    assert rem["class_name"] in ("a", "b", "c") or rem["class_name"].startswith("action-topic")
    assert len(rem["box"]) == 4 and all(math.isnan(v) for v in rem["box"])  # no object
    assert ev[1]["status"] == "no_reference" and ev[1]["success"] is False
    assert ev[2]["frames"] == 60 and ev[2]["reminders"] == 1
    logged = [json.loads(x) for x in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in logged] == kinds


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signals_give_their_exit_status(disk_bundle, tmp_path, sig, status):
    run = tmp_path / "run"
    proc = _start(*_args(disk_bundle, "data_00-00-01", run, "source.realtime=true",
                         "source.speed=0.2"), cwd=tmp_path)
    try:
        t_end = time.monotonic() + 60
        while not (run / "events.jsonl").exists() and time.monotonic() < t_end:
            if proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.3)  # inside the watch loop
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    assert "laser off" in err and "Traceback" not in err


# ---------------------------------------------------------------------------- slow, rendered


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A tiny rendered dataset, its features, and an HMM with more states than actions."""
    from wbtm.features.pipeline import run_features
    from wbtm.features.spec import FeaturesSpec
    from wbtm.features.store import load_corpus
    from wbtm.models.hmm import HMM, HMMSpec
    from wbtm.sim.generate import simulate
    from wbtm.sim.spec import SceneSplit, SimSpec

    root = tmp_path_factory.mktemp("rendered")
    sim = SimSpec(preset="test", seed=3, splits=[SceneSplit("office", 3, 2, 0, 1)],
                  duration_scale=0.15, max_actions=4, color_size=(320, 180),
                  depth_size=(128, 106), n_jobs=1, progress=False)
    simulate(sim, root / "data")
    fs = FeaturesSpec(n_human_words=16, n_object_words=8, kmeans_iters=10, human_pca_dims=16,
                      object_pca_dims=8)
    folder = run_features(root / "data", fs, root / "corpus", progress=False)["office"]
    corpus = load_corpus(folder)[0]
    hmm = HMM(HMMSpec(n_action_topics=10, n_object_topics=4, n_iter=20))
    ckpt = hmm.fit(corpus.training_part()).save(root / "model.pt")
    return {"data": root / "data", "corpus": folder, "checkpoint": ckpt, "features": fs,
            "test": corpus.meta["test"][0]}


@pytest.mark.slow
def test_online_object_words_match_offline_extraction(rendered, tmp_path):
    """With the person tracked in every frame, causal gap filling is the offline filling: the
    streamed query is the offline document, object words and boxes included."""
    from wbtm.data import Video, open_dataset, write_video
    from wbtm.features.pipeline import extract_video, iter_frames
    from wbtm.features.skeleton import fill_joints
    from wbtm.runtime.detector import ModelDetector
    from wbtm.runtime.sources import ReplaySource

    ds = open_dataset(rendered["data"])
    v = ds.load("office", rendered["test"])
    filled, _, _ = fill_joints(v.joints)
    bodies = np.full_like(v.bodies, np.nan)
    bodies[:, 0] = filled
    tracked = np.zeros(v.body_tracked.shape, bool)
    tracked[:, 0] = True
    v2 = Video.from_arrays(v.name, "office", bodies, tracked, camera=v.camera)
    path = write_video(tmp_path, v2, frames=iter_frames(v))
    from wbtm.data import load_video

    v2 = load_video(path, camera=v.camera)
    fs = rendered["features"]
    det = ModelDetector.from_paths(rendered["checkpoint"], rendered["corpus"], threshold=0.0,
                                   camera=v.camera)
    for f in ReplaySource(video=v2):
        det.feed(f)
    q = det.document()
    off = extract_video(v2, fs)
    of, has, boxes = off.object_features(fs)
    assert has.any()
    np.testing.assert_array_equal(q.object_words >= 0, has)
    np.testing.assert_array_equal(q.object_boxes, boxes)
    ow = det.dictionaries["object"].assign(of[has])
    np.testing.assert_array_equal(q.object_words[has], ow)
    np.testing.assert_array_equal(q.human_words, det.dictionaries["human"].assign(
        off.human_features()))


@pytest.mark.slow
def test_watch_points_the_laser_at_the_reminded_object(rendered, tmp_path):
    """The issue's "done when": the reminder is printed and the run ends with the simulated
    laser on the reminded object. Not every detected box is reachable in a rig simulated from
    one 320 x 180 frame (boxes at the border leave the pan/tilt camera without keypoints), so
    the recordings are tried in order until one ends on target; every run must be well formed."""
    from wbtm.data import open_dataset

    on_target = []
    for i, (name, video) in enumerate(sorted(
            open_dataset(rendered["data"]).scenes["office"].videos.items())):
        b = {"video": video, **rendered}
        res = _run(*_args(b, "video", tmp_path / f"run{i}", "threshold=-inf",
                          "runtime.watch.hold_s=0.2"), cwd=tmp_path, timeout=300)
        assert res.returncode == 0, res.stderr
        ev = {e["event"]: e for e in _events(res.stdout)}
        assert set(ev) == {"reminder", "pointing", "summary"}, res.stdout
        x0, y0, x1, y1 = ev["reminder"]["box"]
        assert 0 <= x0 < x1 <= 320 and 0 <= y0 < y1 <= 180
        assert ev["summary"]["laser_on_target"] == ev["pointing"]["success"]
        if ev["summary"]["laser_on_target"]:
            assert ev["summary"]["sim_hit"] == ev["reminder"]["object_name"]
            on_target.append(name)
            break
    assert on_target
