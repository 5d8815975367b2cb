"""Frame sources (replay, Hydra plugin point) and the watch loop, end to end with the rig."""

import io
import json
import math

import numpy as np
import pytest

from wbtm.data import Video, load_video, write_video
from wbtm.runtime.devices import DeviceSpec, open_pantilt
from wbtm.runtime.safety import SafePanTilt, SafetySpec
from wbtm.runtime.sim import SimCamera
from wbtm.runtime.sources import Frame, FrameSource, ReplaySource, make_source
from wbtm.runtime.watch import INF_THRESHOLD_HINT, LaserPointer, Reminder, WatchSpec, watch


def _bodies(t, present, moving, seed=0):
    """(T, 6, 25, 3) bodies: slot 1 tracked where ``present``; joints drift where ``moving``."""
    rng = np.random.default_rng(seed)
    base = np.array([0.0, 0.0, 2.0]) + rng.normal(0, 0.3, (25, 3))
    bodies = np.zeros((t, 6, 25, 3), np.float32)
    pos = base.copy()
    for i in range(t):
        if moving[i]:
            pos = pos + np.array([0.01, 0.0, 0.0])  # 0.3 m/s at 30 fps
        bodies[i, 1] = pos
    tracked = np.zeros((t, 6), bool)
    tracked[:, 1] = present
    return bodies, tracked


class RecordingDetector:
    def __init__(self, reminder=None):
        self.fed, self.resets, self.calls = [], 0, 0
        self.reminder = reminder

    def feed(self, frame):
        self.fed.append(frame.index)

    def detect(self):
        self.calls += 1
        return self.reminder

    def reset(self):
        self.resets += 1


@pytest.fixture(scope="module")
def recording(tmp_path_factory, scene0):
    tmp_path = tmp_path_factory.mktemp("rec")
    t = 90
    present = np.arange(t) < 60
    bodies, tracked = _bodies(t, present, present)
    video = Video.from_arrays("data_10-00-00", "office", bodies, tracked)
    frames = ((scene0.image, np.full((424, 512), 2000, np.uint16)) for _ in range(t))
    return write_video(tmp_path, video, frames, scene_folder="office1")


def test_replay_reads_the_recording(recording):
    src = ReplaySource(recording)
    assert isinstance(src, FrameSource)
    frames = list(src)
    assert len(frames) == 90
    f = frames[10]
    assert f.index == 10 and f.time == pytest.approx(10 / 30)
    assert f.color.shape == (270, 480, 3) and f.color.dtype == np.uint8
    assert f.depth.shape == (424, 512) and f.depth.dtype == np.uint16
    assert f.bodies.shape == (6, 25, 3) and f.person_present
    assert not frames[70].person_present
    assert [g.index for g in ReplaySource(recording, images=False, start=5, stop=8)] == [5, 6, 7]


def test_replay_real_time_paces_and_drops(recording):
    video = load_video(recording)
    t = [0.0]
    sleeps = []

    def sleep(s):
        sleeps.append(s)
        t[0] += s

    src = ReplaySource(video=video, realtime=True, images=False, clock=lambda: t[0], sleep=sleep)
    n = sum(1 for _ in src)
    assert n == 90 and t[0] == pytest.approx(89 / 30)
    # a consumer that takes 0.1 s per frame: the source drops what it cannot deliver in time
    t[0] = 0.0
    src = ReplaySource(video=video, realtime=True, images=False, clock=lambda: t[0],
                       sleep=sleep)
    got = []
    for f in src:
        got.append(f.index)
        t[0] += 0.1
    assert src.dropped > 50 and len(got) + src.dropped == 90
    assert got == sorted(got)


def test_make_source_plugin_point(recording):
    src = make_source({"_target_": "wbtm.runtime.sources.ReplaySource", "path": str(recording),
                       "images": False})
    assert isinstance(src, ReplaySource) and sum(1 for _ in src) == 90
    with pytest.raises(ValueError, match="_target_"):
        make_source({"path": "x"})
    with pytest.raises(TypeError, match="FrameSource"):
        make_source({"_target_": "builtins.dict"})
    with pytest.raises(ValueError, match="no.such.module"):
        make_source({"_target_": "no.such.module.Source"})


def test_watch_ends_activity_when_person_leaves(recording):
    rem = Reminder(19, "put-back-book", "book", (1.0, 2.0, 3.0, 4.0), 0.7)
    det = RecordingDetector(rem)
    out = io.StringIO()
    rep = watch(ReplaySource(recording, images=False), det, WatchSpec(leave_s=1.0), out=out)
    assert det.fed == list(range(90))
    assert [a.reason for a in rep.activities] == ["left"]
    assert rep.activities[0].frame_index == 59 + 30  # gone for 1.0 s
    assert det.calls == 1 and det.resets == 1
    line = json.loads(out.getvalue().splitlines()[0])
    assert line == {"event": "reminder", "class_id": 19, "class_name": "put-back-book",
                    "object_name": "book", "box": [1.0, 2.0, 3.0, 4.0], "score": 0.7,
                    "frame_index": 89, "time": pytest.approx(89 / 30)}
    assert rep.fps > 30


def test_watch_idle_end_and_no_retrigger_while_still():
    t = 300
    moving = np.arange(t) < 90  # moves 3 s, then stands still for 7 s
    bodies, tracked = _bodies(t, np.ones(t, bool), moving)
    video = Video.from_arrays("v", "office", bodies, tracked)
    det = RecordingDetector(None)
    rep = watch(ReplaySource(video=video, images=False), det,
                WatchSpec(idle_s=2.0, min_activity_s=1.0), out=io.StringIO())
    assert [a.reason for a in rep.activities] == ["idle"]
    assert rep.activities[0].end_time == pytest.approx(89 / 30 + 2.0, abs=0.05)
    assert det.calls == 1 and rep.reminders == []


def test_watch_says_why_there_is_no_reminder():
    """An activity that ends without a reminder writes a no_reminder line: the detection's
    reason, class, score and threshold (an infinite threshold, "claim none", as "inf" with a
    hint saying how to force one)."""
    from wbtm.detection.detect import Detection

    t = 300
    moving = np.arange(t) < 90
    bodies, tracked = _bodies(t, np.ones(t, bool), moving)
    video = Video.from_arrays("v", "office", bodies, tracked)
    det = RecordingDetector(None)
    det.last_detection = Detection("q", False, "below_threshold", action_class=19, score=0.25,
                                   threshold=math.inf)
    out = io.StringIO()
    watch(ReplaySource(video=video, images=False), det, WatchSpec(idle_s=2.0), out=out)
    line = json.loads(out.getvalue().splitlines()[0])
    assert line == {"event": "no_reminder", "reason": "below_threshold", "class_id": 19,
                    "score": 0.25, "threshold": "inf", "hint": INF_THRESHOLD_HINT,
                    "frame_index": line["frame_index"], "time": line["time"]}
    assert "threshold=<value>" in INF_THRESHOLD_HINT
    # no missing topic: the threshold did not decide, so no hint about it
    det.last_detection = Detection("q", False, "all_topics_present", threshold=math.inf)
    out = io.StringIO()
    watch(ReplaySource(video=video, images=False), det, WatchSpec(idle_s=2.0), out=out)
    line = json.loads(out.getvalue().splitlines()[0])
    assert line["threshold"] == "inf" and "hint" not in line
    # a claim without a box to point at, and a detector that keeps no detection
    det.last_detection = Detection("q", True, "detected", action_class=19, score=0.5,
                                   threshold=0.1)
    out = io.StringIO()
    watch(ReplaySource(video=video, images=False), det, WatchSpec(idle_s=2.0), out=out)
    line = json.loads(out.getvalue().splitlines()[0])
    assert (line["reason"], line["threshold"]) == ("no_object_box", 0.1)
    out = io.StringIO()
    watch(ReplaySource(video=video, images=False), RecordingDetector(None),
          WatchSpec(idle_s=2.0), out=out)
    assert json.loads(out.getvalue().splitlines()[0])["reason"] == "unknown"


def test_watch_ignores_short_activities_and_end_of_stream():
    t = 40
    bodies, tracked = _bodies(t, np.ones(t, bool), np.ones(t, bool))
    video = Video.from_arrays("v", "office", bodies, tracked)
    det = RecordingDetector(Reminder(1, "a", "b", (0, 0, 1, 1), 1.0))
    rep = watch(ReplaySource(video=video, images=False), det, WatchSpec(min_activity_s=2.0),
                out=io.StringIO())
    assert [a.reason for a in rep.activities] == ["end_of_stream"]
    assert det.calls == 0  # 1.3 s < min_activity_s


def test_watch_reminds_and_points_in_the_simulator(recording, rig):
    """The issue's done-criterion in miniature: replay -> reminder JSON -> laser on object."""
    name = rig.scene.names[1]
    det = RecordingDetector(Reminder(19, "put-back-book", name, rig.scene.box(name), 0.9))
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    safe = SafePanTilt(dev, SafetySpec())
    pointer = LaserPointer(safe, SimCamera(rig), hold_s=0.0)
    out = io.StringIO()
    rep = watch(ReplaySource(recording), det, out=out, pointer=pointer,
                on_frame=[lambda f: safe.update_bodies(f.bodies)])
    lines = [json.loads(x) for x in out.getvalue().splitlines()]
    assert [x["event"] for x in lines] == ["reminder", "pointing"]
    assert lines[1]["status"] == "on_target"
    assert rig.laser_on and rig.scene.names[rig.laser_hit()[1] - 1] == name
    assert rep.pointing_latency_s[0] >= rep.detect_latency_s[0]
    safe.close()
    assert not rig.laser_on


def test_frame_is_plain_data():
    f = Frame(0, 0.0, None, None, np.full((6, 25, 3), np.nan), np.zeros(6, bool))
    assert not f.person_present


def test_run_watch_with_sim_runtime(recording):
    """wbtm-watch's path: RuntimeSpec with ptsim:// -> JSON lines -> laser on the object."""
    from dataclasses import replace

    from wbtm.runtime.sim import get_rig, unregister_rig
    from wbtm.runtime.spec import RuntimeSpec
    from wbtm.runtime.trial import run_watch

    base = RuntimeSpec()
    spec = replace(base, serial_url="ptsim://runwatch", watch=replace(base.watch, hold_s=0.2))
    box = (200.0, 90.0, 260.0, 150.0)  # in the recording's 480 x 270 colour frames
    det = RecordingDetector(Reminder(19, "put-back-book", "book", box, 0.9))
    out = io.StringIO()
    try:
        rep = run_watch(spec, ReplaySource(recording), det, out=out)
        rig = get_rig("runwatch")
        lines = [json.loads(x) for x in out.getvalue().splitlines()]
        assert [x["event"] for x in lines] == ["reminder", "pointing", "summary"]
        assert lines[1]["status"] == "on_target", lines[1]
        assert lines[2]["laser_on_target"] and lines[2]["sim_hit"] == "book"
        assert rep.n_frames == 90
        assert not rig.laser_on  # closed at the end
        assert rig.scene.names == ("book",)
    finally:
        unregister_rig("runwatch")


@pytest.mark.parametrize("on_object", [True, False])
def test_run_watch_says_whether_the_beam_is_on_the_true_object(tmp_path, scene0, on_object):
    """A replayed recording annotated with its forgotten object: the summary says whether the
    beam ends on that object, not only on the box the detector gave (a wrong box on another
    object is "on target" for the pointing loop but not on the true object)."""
    from dataclasses import replace

    from wbtm.data import Annotations, Forgotten
    from wbtm.runtime.sim import unregister_rig
    from wbtm.runtime.spec import RuntimeSpec
    from wbtm.runtime.trial import run_watch

    t = 90
    present = np.arange(t) < 60
    bodies, tracked = _bodies(t, present, present)
    true, other = scene0.names[1], scene0.names[0]
    ann = Annotations(forgotten=Forgotten(19, 1, true, scene0.box(true)))
    video = Video.from_arrays("data_10-01-00", "office", bodies, tracked, annotations=ann)
    frames = ((scene0.image, np.full((424, 512), 2000, np.uint16)) for _ in range(t))
    path = write_video(tmp_path, video, frames, scene_folder="office1")
    box = scene0.box(true if on_object else other)
    base = RuntimeSpec()
    spec = replace(base, serial_url="ptsim://truewatch", watch=replace(base.watch, hold_s=0.0))
    out = io.StringIO()
    try:
        run_watch(spec, ReplaySource(path), RecordingDetector(
            Reminder(19, "put-back-book", "object-topic-3", box, 0.9)), out=out)
    finally:
        unregister_rig("truewatch")
    summary = [json.loads(x) for x in out.getvalue().splitlines()][-1]
    assert summary["laser_on_target"], summary
    assert summary["true_object"] == true
    assert summary["laser_on_true_object"] is on_object
    assert summary["sim_hit"] == (true if on_object else "object-topic-3")


def test_trial_from_recording_with_annotations(tmp_path, scene0):
    """The robot-experiment trial on a written recording (objects annotated in the last frame)."""
    from wbtm.data import Annotations, Forgotten, ObjectTrack
    from wbtm.runtime.trial import summarise_trials, trial_from_video

    t = 3
    bodies, tracked = _bodies(t, np.arange(t) < 2, np.ones(t, bool))  # gone in the last frame
    # the recording's colour frame is scene0.image; its depth: the wall at 2.5 m, objects nearer
    depth = np.full((424, 512), 2500, np.uint16)
    objects = []
    for name in scene0.names:
        b = np.tile(np.array(scene0.box(name), np.float32), (t, 1))
        objects.append(ObjectTrack(name, b, b * 0 + np.nan, np.zeros(t, bool)))
    target = scene0.names[1]
    ann = Annotations(forgotten=Forgotten(19, 1, target, scene0.box(target)),
                      objects=tuple(objects))
    video = Video.from_arrays("data_11-00-00", "office", bodies, tracked, annotations=ann)
    path = write_video(tmp_path, video, ((scene0.image, depth) for _ in range(t)),
                       scene_folder="office1")
    video = load_video(path)
    results = [trial_from_video(video, seed=s) for s in range(2)]
    assert all(r.target == target for r in results)
    summary = summarise_trials(results)
    assert summary["trials"] == 2 and summary["succ_rate"] == 1.0, [r.status for r in results]
    far = (0.0, 0.0, 20.0, 20.0)  # a wrong detection: the laser lands elsewhere
    from wbtm.runtime.pointing import PointingSpec

    assert not trial_from_video(video, box=far, seed=0, pointing=PointingSpec(max_steps=3)).success
    with pytest.raises(ValueError, match="not visible"):
        trial_from_video(video, target="unicorn")
    # someone standing in front of the rig: the interlock refuses, the trial fails cleanly
    from wbtm.runtime.geometry import RigGeometry
    from wbtm.runtime.safety import SafetySpec

    o, d = RigGeometry().beam(0.0, 0.0)
    r = trial_from_video(video, seed=0, heads=(o + 1.0 * d)[None],
                         safety=SafetySpec(head_cone_deg=30.0))
    assert r.status == "interlock" and not r.success


def test_watch_aborts_pointing_when_the_loop_dies(recording, rig):
    """Ctrl-C (or any error) in the frame loop: the pointing thread stops, the laser stays off."""
    import time as _time

    name = rig.scene.names[0]
    det = RecordingDetector(Reminder(1, "a", name, rig.scene.box(name), 1.0))
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    safe = SafePanTilt(dev, SafetySpec())

    class SlowPointer(LaserPointer):
        def __call__(self, rem, frame):
            _time.sleep(0.2)  # still pointing when the loop dies
            return super().__call__(rem, frame)

    def frames():
        yield from ReplaySource(recording)  # the person leaves: reminder at the last frame
        raise KeyboardInterrupt  # while the pointing thread is starting

    with pytest.raises(KeyboardInterrupt):
        watch(frames(), det, pointer=SlowPointer(safe, SimCamera(rig), hold_s=0.0),
              out=io.StringIO())
    assert det.calls == 1  # the reminder was issued and pointing had begun
    assert any("lockout" in e[2] for e in safe.events)
    _time.sleep(0.3)
    assert not rig.laser_on
    assert not any(e[1:] == ("laser", True) for e in rig.events)
    safe.close()
