"""Interactive-object trajectories on synthetic RGB-D interaction, and the clip selection."""

import numpy as np
import pytest

from wbtm.features.clips import make_clips
from wbtm.features.objects import (
    DESCRIPTOR_DIM,
    Candidate,
    ObjectTracker,
    ObjectTracks,
    _seg_dist,
    box_descriptor,
    box_iou,
    clip_object_features,
    orientation_bins,
    track_objects,
)
from wbtm.features.spec import FeaturesSpec, ObjectSpec

from .features_synth import SMALL_CAMERA, interaction_scene, rect_color_box, render_rgbd


def test_box_iou_hand_worked():
    a = np.array([0, 0, 10, 10.0])
    b = np.array([5, 5, 15, 15.0])
    assert box_iou(a, b) == pytest.approx(25 / 175)
    assert box_iou(a, a) == 1.0
    assert box_iou(a, np.array([20, 20, 30, 30.0])) == 0.0
    assert box_iou(a, np.full(4, np.nan)) == 0.0


def test_point_to_bone_distance_against_a_dense_walk_along_each_bone():
    """min over bones of (distance - radius), against 2001 points along each bone; a bone of
    zero length is its end point; the closest point may be either end or inside."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    b[2] = a[2]                                                  # zero-length bone
    radius = rng.uniform(0.0, 0.2, size=5)
    p = rng.normal(size=(300, 3)) * 2.0
    s = np.linspace(0.0, 1.0, 2001)
    walk = a[:, None] + s[None, :, None] * (b - a)[:, None]    # (5, 2001, 3)
    dense = np.linalg.norm(p[:, None, None] - walk[None], axis=-1).min(-1) - radius
    got = _seg_dist(p, a, b, radius)
    np.testing.assert_allclose(got, dense.min(-1), atol=2e-3)   # the walk's step is 1/2000
    assert np.all(got <= dense.min(-1) + 1e-12)                 # the exact minimum is lower
    np.testing.assert_allclose(_seg_dist(p[:3], a[2:3], b[2:3]),
                               np.linalg.norm(p[:3] - a[2], axis=-1))


@pytest.fixture(scope="module")
def interaction():
    frames, joints, gt, held = interaction_scene(60, seed=0)
    tracks = track_objects(frames, joints, SMALL_CAMERA, ObjectSpec())
    return tracks, gt, held


def test_tracked_box_overlaps_the_held_object(interaction):
    """Clip-level trajectories while the box is carried: IoU > 0.4 with the true box.

    Measured on this scene (seeds 0, 1, 2): 100% of the 21 clips lying wholly in the carrying
    phase (90-95% before candidate regions grew over their depth); every such clip has an
    object. The test asks for 80%. The simulator's rendered recordings are measured in
    ``test_truth.py`` and ``scripts/tracking_rate.py`` (rates in docs/results.md,
    *Interactive-object tracking*).
    """
    tracks, gt, held = interaction
    clips = make_clips(60, 20, 1)
    feats, has, boxes = clip_object_features(tracks, clips)
    last = clips.frame_ranges[:, 1] - 1
    inside = held[clips.frame_ranges[:, 0]] & held[last]
    iou = box_iou(boxes, gt[last])
    rate = float((iou[inside] > 0.4).mean())
    print(f"clips in the carrying phase: {inside.sum()}, IoU > 0.4 in {rate:.0%}")
    assert has[inside].all()
    assert rate >= 0.8
    assert np.isfinite(feats).all() and feats.shape == (len(clips), 20 * DESCRIPTOR_DIM)
    assert (feats[has] != 0).any(axis=1).all() and (feats[~has] == 0).all()


def test_distractors_far_from_the_hands_are_never_tracked(interaction):
    tracks, _, _ = interaction
    static = rect_color_box(SMALL_CAMERA, (2, 0.9, -0.4, 2.6, 0.12, 0.1))
    assert tracks.num_tracks >= 1
    for i in range(tracks.num_tracks):
        b = tracks.track_boxes(i)
        assert box_iou(b, static[None]).max() == 0.0
    assert (tracks.hand_distance < ObjectSpec().hand_distance_m + 0.2).all()


def test_a_hand_sized_blob_at_the_hand_is_not_an_object():
    """A 12 cm patch moving with the hand lies within the hand joints' error of the hand
    bones: it is the hand itself (Kinect hand joints are centimetres off), not a candidate;
    without the margin it would be one in most frames."""
    _, joints, _, _ = interaction_scene(30, seed=0)
    rng = np.random.default_rng(0)
    counts = {}
    for margin in (0.0, ObjectSpec().hand_margin_m):
        tracker = ObjectTracker(SMALL_CAMERA, ObjectSpec(hand_margin_m=margin))
        n = 0
        for i in range(30):
            h = joints[i, 11]
            rgb, depth = render_rgbd(SMALL_CAMERA, [(1, h[0], h[1], h[2] + 0.01, 0.06, 0.06)],
                                     rng=rng)
            n += len(tracker.update(rgb, depth, joints[i]))
        counts[margin] = n
    assert counts[0.0] >= 10 and counts[ObjectSpec().hand_margin_m] == 0


def test_no_object_without_foreground():
    """A static scene (no motion) yields no candidates once the background is learnt."""
    frames, joints, _, _ = interaction_scene(20, seed=1, start=100, stop=200)
    tracks = track_objects(frames[5:], joints[5:], SMALL_CAMERA, ObjectSpec())
    clips = make_clips(15, 10, 1)
    _, has, boxes = clip_object_features(tracks, clips)
    assert not has[3:].any() and np.isnan(boxes[3:]).all()


def _tracks(spans, dists, t=30):
    starts = np.array([s for s, _ in spans], np.int64)
    lengths = np.array([e - s for s, e in spans], np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    m = int(offsets[-1])
    desc = np.zeros((m, DESCRIPTOR_DIM), np.float32)
    boxes = np.zeros((m, 4), np.float32)
    hd = np.zeros(m, np.float32)
    for i, (s, e) in enumerate(spans):
        rows = slice(offsets[i], offsets[i + 1])
        desc[rows, 0] = i + 1
        desc[rows, 1] = np.arange(s, e)
        boxes[rows] = [i, i, i + 1, i + 1]
        hd[rows] = dists[i]
    return ObjectTracks(t, starts, offsets, boxes, boxes.copy(), hd, desc, np.ones(m, bool))


def test_clip_takes_the_covering_track_closest_to_the_hands():
    tr = _tracks([(0, 30), (5, 20)], [0.2, 0.05])
    clips = make_clips(30, 10, 1)
    f, has, boxes = clip_object_features(tr, clips, ObjectSpec(min_clip_coverage=0.5,
                                                               clip_prefer_end=False))
    f = f.reshape(len(clips), 10, DESCRIPTOR_DIM)
    assert has.all()
    # clip [s, s+10) overlaps track 1 ([5, 20)) on >= 5 frames for s in 0..15
    chosen = f[:, 0, 0]
    expect = np.where((np.arange(21) >= 0) & (np.arange(21) <= 15), 2, 1)
    np.testing.assert_array_equal(chosen, expect)
    # frames outside the chosen track repeat its nearest frame
    np.testing.assert_array_equal(f[0, :, 1], np.maximum(np.arange(10), 5))
    np.testing.assert_array_equal(boxes[0], [1, 1, 2, 2])
    sub = clip_object_features(tr, clips, ObjectSpec(descriptor_frames=3,
                                                     clip_prefer_end=False))[0]
    assert sub.shape == (21, 3 * DESCRIPTOR_DIM)
    none = clip_object_features(ObjectTracks.empty(30), clips)
    assert not none[1].any() and np.isnan(none[2]).all()


def test_descriptor_is_finite_and_discriminative():
    rng = np.random.default_rng(0)
    z = np.full((20, 24), 1.5)
    valid = np.ones_like(z, bool)
    checker = ((np.indices((20, 24)).sum(0) // 3) % 2 * 200).astype(np.uint8)
    a = box_descriptor(np.dstack([checker] * 3), z, valid, 180.0, 180.0)
    red = np.zeros((20, 24, 3), np.uint8)
    red[..., 0] = 200
    b = box_descriptor(red, z + rng.normal(0, 0.01, z.shape), valid, 180.0, 180.0)
    assert a.shape == (DESCRIPTOR_DIM,) and np.isfinite(a).all() and np.isfinite(b).all()
    assert np.abs(a - b).sum() > 1.0
    empty = box_descriptor(red, z, np.zeros_like(valid), 180.0, 180.0)
    assert np.isfinite(empty).all()
    # metric size: 24 px at 1.5 m with f = 180 px is 0.2 m
    assert a[-3] == pytest.approx(0.2, rel=1e-3)


def test_orientation_bins_hand_worked_on_the_edges():
    # the eight axis and diagonal directions lie on bin edges: each belongs to the bin above
    g = np.float32(3.0)
    d = np.array([[g, 0], [g, g], [0, g], [-g, g], [-g, 0], [-g, -g], [0, -g], [g, -g]])
    gx, gy = d[:, 0].astype(np.float32), d[:, 1].astype(np.float32)
    assert orientation_bins(gx, gy, 8, signed=True).tolist() == [0, 1, 2, 3, 4, 5, 6, 7]
    assert orientation_bins(gx, gy, 4, signed=False).tolist() == [0, 1, 2, 3, 0, 1, 2, 3]
    # 9 bins of 20 degrees: 45 -> 2, 90 -> 4, 135 -> 6
    assert orientation_bins(gx, gy, 9, signed=False).tolist() == [0, 2, 4, 6, 0, 2, 4, 6]
    assert orientation_bins(np.zeros(2), np.zeros(2), 8, signed=True).tolist() == [0, 0]
    with pytest.raises(ValueError, match="even number"):
        orientation_bins(gx, gy, 9, signed=True)


def test_orientation_bins_equal_arctan2_off_the_edges():
    rng = np.random.default_rng(1)
    gx, gy = rng.normal(size=(2, 20000)).astype(np.float32)
    for bins, signed in ((8, True), (9, False)):
        period = 2 * np.pi if signed else np.pi
        ang = np.mod(np.arctan2(gy.astype(np.float64), gx.astype(np.float64)), period)
        ref = np.minimum((ang / period * bins).astype(np.int64), bins - 1)
        assert np.array_equal(orientation_bins(gx, gy, bins, signed), ref)


def test_descriptor_does_not_depend_on_the_cpu_extensions_numpy_uses(tmp_path):
    """Quantised depth has gradients on the bin edges (a plane rising 1 mm per pixel in both
    directions): the descriptor must be the same with numpy's AVX-512 kernels switched off.
    With arctan2 binning it was not, on AVX-512 hosts (the check cannot fail on others)."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np, sys\n"
        "from wbtm.features.objects import box_descriptor\n"
        "i, j = np.indices((24, 24))\n"
        "z = 1.2 + 0.001 * (i + j)\n"
        "rgb = np.dstack([(i * 10 % 256).astype(np.uint8), (j * 10 % 256).astype(np.uint8),"
        " np.full((24, 24), 90, np.uint8)])\n"
        "np.save(sys.argv[1], box_descriptor(rgb, z, np.ones_like(z, bool), 180.0, 180.0))\n")
    env = dict(os.environ)
    runs = []
    for name, disabled in (("native", ""), ("avx2", "X86_V4 AVX512_ICL AVX512_SPR")):
        env["NPY_DISABLE_CPU_FEATURES"] = disabled
        out = tmp_path / f"{name}.npy"
        subprocess.run([sys.executable, "-c", code, str(out)], env=env, check=True,
                       capture_output=True)
        runs.append(np.load(out))
    assert np.array_equal(runs[0], runs[1])
    assert runs[0][62:70].sum() == pytest.approx(1.0)   # the depth-gradient block is in use


def test_clips_after_a_track_ends_do_not_index_past_it():
    tr = _tracks([(0, 8), (2, 6)], [0.1, 0.2], t=40)
    clips = make_clips(40, 10, 1)
    _, has, _ = clip_object_features(tr, clips, ObjectSpec(min_clip_coverage=0.5))
    assert has[:4].all() and not has[4:].any()


def test_clip_prefers_a_track_that_reaches_its_last_frame():
    """The clip's box is read in its last frame: a nearer track that ended earlier in the clip
    would give a stale box, so the track still there wins; with no such track the nearest
    covering one is kept (edge-filled)."""
    tr = _tracks([(0, 30), (5, 20)], [0.2, 0.05])
    clips = make_clips(30, 10, 1)
    for prefer, expect_late in ((True, 1), (False, 2)):
        f, has, boxes = clip_object_features(tr, clips, ObjectSpec(min_clip_coverage=0.5,
                                                                   clip_prefer_end=prefer))
        chosen = f.reshape(len(clips), 10, DESCRIPTOR_DIM)[:, 0, 0]
        # clips [s, s + 10) with 11 <= s <= 15 end after track 1 ([5, 20)) but overlap it >= 5
        np.testing.assert_array_equal(chosen[:11], 2)
        np.testing.assert_array_equal(chosen[11:16], expect_late)
        np.testing.assert_array_equal(chosen[16:], 1)
    # nothing reaches the end of clips [0, 10) .. [3, 13): the covering track is still taken
    tr = _tracks([(0, 8), (2, 6)], [0.1, 0.2], t=40)
    _, has, _ = clip_object_features(tr, make_clips(40, 10, 1), ObjectSpec(min_clip_coverage=0.5))
    assert has[:4].all()


class _ScriptedTracker(ObjectTracker):
    """The tracker with its candidate regions given per frame (the association under test)."""

    def __init__(self, script, spec):
        super().__init__(SMALL_CAMERA, spec)
        self._script = script

    def _candidates(self, *args):
        return [Candidate(np.array(b, np.float32), 100, 0.05) for b in self._script[self._t]]


def _run_scripted(script, spec):
    _, joints, _, _ = interaction_scene(len(script), seed=0)
    rgb, depth = render_rgbd(SMALL_CAMERA, [], rng=np.random.default_rng(0))
    tracker = _ScriptedTracker(script, spec)
    for i in range(len(script)):
        tracker.update(rgb, depth, joints[i])
    return tracker.finish()


def _moving_box(t, lost=(), size=10.0, step=3.0):
    """A box moving ``step`` px per frame to the right, missing (no candidate) in ``lost``."""
    return [[] if i in lost else [(60 + step * i, 80, 60 + step * i + size, 80 + size)]
            for i in range(t)]


def test_linking_joins_a_track_broken_by_missed_frames():
    """The object is missed for 3 frames while it moves on: its candidate reappears 12 px
    from the track's stale box (no overlap), within one box diagonal of it. Linked, it
    continues the track (one track over all 20 frames); unlinked, a second track starts."""
    script = _moving_box(20, lost=(8, 9, 10))
    linked = _run_scripted(script, ObjectSpec())
    assert linked.num_tracks == 1 and linked.lengths()[0] == 20
    assert not linked.supported[8:11].any() and linked.supported[11:].all()
    np.testing.assert_allclose(linked.boxes[-1], script[-1][0])
    unlinked = _run_scripted(script, ObjectSpec(link_distance=0.0))
    assert unlinked.num_tracks == 2
    np.testing.assert_array_equal(unlinked.starts, [0, 11])


def test_linking_needs_a_near_candidate_of_similar_size():
    """Too far (4 box diagonals from the stale box) or 4 times the area: a new track."""
    far = _moving_box(14, lost=(8, 9, 10), step=14.0)
    assert _run_scripted(far, ObjectSpec()).num_tracks == 2
    big = _moving_box(20, lost=(8, 9, 10))
    big[11:] = [[(b[0], b[1], b[0] + 20, b[1] + 20)] for (b,) in big[11:]]
    assert _run_scripted(big, ObjectSpec()).num_tracks == 2


def test_link_distance_is_validated():
    with pytest.raises(ValueError, match="link_distance"):
        FeaturesSpec(objects=ObjectSpec(link_distance=-1.0))
