"""Tracking against true object boxes: the counts on a hand-worked example, and the measured
rates on the simulator's own recordings."""

from types import SimpleNamespace

import numpy as np
import pytest

from wbtm.data import Annotations, ObjectTrack, Video, open_dataset
from wbtm.features.clips import make_clips
from wbtm.features.objects import DESCRIPTOR_DIM, ObjectTracks, clip_object_features
from wbtm.features.truth import TrackingCounts, tracking_counts


def _video(t: int, objects: tuple[ObjectTrack, ...]) -> Video:
    bodies = np.zeros((t, 6, 25, 3), np.float32)
    bodies[..., 2] = 2.0
    tracked = np.zeros((t, 6), bool)
    tracked[:, 0] = True
    return Video.from_arrays("data_00-00-01", "kitchen", bodies, tracked,
                             annotations=Annotations(objects=objects))


def test_counts_hand_worked(monkeypatch):
    """30 frames, clips of 10 frames (step 1: clip i is frames i..i+9). The cup is held in
    frames 5..24 and hidden (20% visible) in 20..24; one track is on it in frames 0..17 and
    elsewhere afterwards.

    Carrying clips: held in frames i and i+9, i = 5..15 (11). Seen: also seen in i+9 <= 19,
    i = 5..10 (6). On the object (box read in the last frame, i+9 <= 17): i = 5..8 (4, all
    seen). Held frames 5..24 (20), on the object 5..17 (13); seen frames 5..19 (15)."""
    t = 30
    box = np.array([10, 10, 20, 20], np.float32)
    held = (np.arange(t) >= 5) & (np.arange(t) <= 24)
    visible = np.where(np.arange(t) >= 20, 0.2, 1.0).astype(np.float32)
    cup = ObjectTrack("cup", np.tile(box, (t, 1)), np.tile(box / 4, (t, 1)), held, visible)
    tboxes = np.tile(box, (t, 1))
    tboxes[18:] += 50
    tracks = ObjectTracks(t, np.array([0]), np.array([0, t]), tboxes, tboxes,
                          np.zeros(t, np.float32), np.ones((t, DESCRIPTOR_DIM), np.float32),
                          np.ones(t, bool))
    clips = make_clips(t, 10, 1)
    vf = SimpleNamespace(clips=clips, objects=tracks,
                         object_features=lambda spec: clip_object_features(tracks, clips))
    monkeypatch.setattr("wbtm.features.pipeline.extract_video", lambda video, spec: vf)
    got = tracking_counts(_video(t, (cup,)))
    assert got == TrackingCounts(clips=11, clips_with_object=11, clips_on_object=4, frames=20,
                                 frames_on_object=13, seen_clips=6, seen_clips_on_object=4,
                                 seen_frames=15, seen_frames_on_object=13)
    # without visibility nothing is "seen"; the other counts stay
    blind = ObjectTrack("cup", cup.color_boxes, cup.depth_boxes, held)
    got = tracking_counts(_video(t, (blind,)))
    assert (got.clips, got.clips_on_object, got.frames_on_object) == (11, 4, 13)
    assert got.seen_clips == got.seen_frames == 0
    assert np.isnan(TrackingCounts.rate(got.seen_clips_on_object, got.seen_clips))
    assert got + got == TrackingCounts(22, 22, 8, 40, 26, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="no object annotations"):
        tracking_counts(_video(t, ()))


@pytest.fixture(scope="module")
def small_preset_videos(tmp_path_factory):
    """The first three training videos per scene of the ``small`` preset (the demo's data)."""
    from wbtm.sim.generate import simulate
    from wbtm.sim.spec import SceneSplit, preset

    spec = preset("small", splits=[SceneSplit("office", 3, 0, 0, 0),
                                   SceneSplit("kitchen", 3, 0, 0, 0)], n_jobs=1, progress=False)
    return open_dataset(simulate(spec, tmp_path_factory.mktemp("small") / "ds"))


@pytest.mark.parametrize("scene", ["office", "kitchen"])
def test_tracked_box_is_on_the_held_object_where_the_camera_sees_it(small_preset_videos,
                                                                    scene):
    """The simulator's rendered recordings through the feature extraction's own tracker.

    Measured here (3 videos per scene): held frames in which a track is on the held object,
    where at least half of it is visible: office 74.3% (127 of 171), kitchen 61.7% (140 of
    227); over all held frames 41.0% and 36.3%, because the hand or the body hides the object
    in the rest (in a fifth of the held frames none of it is seen). Seen carrying clips with the
    box on the object: 54.8% and 60.9% (kitchen 51.1% with ``min_clip_coverage`` 0.3). On the
    first 15 videos per scene (``scripts/tracking_rate.py``): seen frames 81.1% / 64.3%, seen
    clips 74.7% / 59.8%.
    """
    ds = small_preset_videos
    c = sum((tracking_counts(ds.load(scene, n)) for n in sorted(ds.scenes[scene].videos)),
            TrackingCounts())
    print(scene, c)
    assert c.seen_frames > 100 and c.seen_frames < c.frames
    assert c.rate(c.seen_frames_on_object, c.seen_frames) > 0.55
    assert c.rate(c.seen_clips_on_object, c.seen_clips) > 0.5
    assert c.clips_with_object > 0.9 * c.clips
    # a hidden object is rarely boxed: the seen rates are not the raw ones relabelled
    assert c.rate(c.frames_on_object, c.frames) < c.rate(c.seen_frames_on_object, c.seen_frames)
