"""Clips and skeleton features: shapes, invariances, missing joints."""

import numpy as np
import pytest

from wbtm.features.clips import clip_frame_index, make_clips
from wbtm.features.skeleton import (
    ANGLE_TRIPLES,
    clip_feature_dim,
    clip_features,
    fill_joints,
    frame_features,
    normalize_skeleton,
)
from wbtm.features.spec import SkeletonSpec

from .features_synth import rotation_y, standing_skeleton


def test_clips_ranges_and_timestamps():
    c = make_clips(25, 20, 1)
    assert len(c) == 6
    np.testing.assert_array_equal(c.frame_ranges[:, 0], np.arange(6))
    np.testing.assert_array_equal(c.frame_ranges[:, 1], np.arange(6) + 20)
    np.testing.assert_allclose(c.timestamps, (np.arange(6) + 10) / 25)
    assert (c.timestamps > 0).all() and (c.timestamps < 1).all()
    c3 = make_clips(100, 20, 7)
    np.testing.assert_array_equal(c3.frame_ranges[:, 0], np.arange(0, 81, 7))


def test_short_video_gives_one_padded_clip():
    c = make_clips(7, 20, 1)
    np.testing.assert_array_equal(c.frame_ranges, [[0, 7]])
    assert c.timestamps.tolist() == [0.5]
    idx = clip_frame_index(c)
    assert idx.shape == (1, 20) and idx[0, -1] == 6 and idx[0, 6] == 6
    with pytest.raises(ValueError, match="at least one frame"):
        make_clips(0)


def _features(x, states=None, spec=None):
    sk = normalize_skeleton(x, states, spec)
    clips = make_clips(x.shape[0], 20, 1)
    return clip_features(sk, clips), frame_features(sk)


def test_feature_shapes_and_finite():
    x = standing_skeleton(40, np.random.default_rng(0))
    cf, ff = _features(x)
    assert ANGLE_TRIPLES.shape == (29, 3)
    assert cf.shape == (21, clip_feature_dim(20)) and ff.shape == (40, 75 + 29)
    assert np.isfinite(cf).all() and np.isfinite(ff).all()
    assert cf.std(axis=0).max() > 0.01  # the waving arm moves


@pytest.mark.parametrize("angle", [0.3, 1.2, np.pi * 0.9])
def test_invariant_to_translation_scale_and_view(angle):
    rng = np.random.default_rng(1)
    x = standing_skeleton(40, rng, walk=0.5)
    ref_c, ref_f = _features(x)
    moved = (x * 1.37) @ rotation_y(angle).T + np.array([1.5, -0.3, 0.8])
    c, f = _features(moved)
    np.testing.assert_allclose(c, ref_c, atol=2e-4)
    np.testing.assert_allclose(f, ref_f, atol=2e-4)
    # a tilted camera (rotation about another axis) is also absorbed by the body frame
    tilt = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    c2, _ = _features(moved @ tilt.T)
    np.testing.assert_allclose(c2, ref_c, atol=2e-4)


def test_without_rotation_the_view_leaks_into_features():
    """The invariance test can fail: camera-axes features change with the view."""
    x = standing_skeleton(40, np.random.default_rng(2))
    spec = SkeletonSpec(rotate=False)
    ref, _ = _features(x, spec=spec)
    c, _ = _features(x @ rotation_y(1.0).T, spec=spec)
    assert np.abs(c - ref).max() > 0.1


def test_body_frame_axes():
    """Lateral axis = hips/shoulders left-to-right, up = spine: SpineShoulder on +y."""
    x = standing_skeleton(30, np.random.default_rng(3))
    sk = normalize_skeleton(x @ rotation_y(0.7).T)
    j = sk.joints
    assert np.allclose(j[:, 0], 0, atol=1e-6)
    assert (j[:, 20, 1] > 0.95).all() and np.abs(j[:, 20, [0, 2]]).max() < 0.2
    assert (j[:, 16, 0] > j[:, 12, 0]).all()  # HipRight lateral of HipLeft
    assert abs(sk.scale - 0.45) < 0.02


def test_interpolates_untracked_and_inferred_joints():
    rng = np.random.default_rng(4)
    x = standing_skeleton(30, rng)
    states = np.full((30, 25), 2, np.int8)
    holes = x.copy()
    holes[10:15, 11] = np.nan  # right hand untracked for 5 frames
    states[10:15, 11] = 0
    states[20:22, 7] = 1  # left hand inferred
    holes[20:22, 7] += 0.5  # ... and badly placed
    filled, observed, valid = fill_joints(holes, states, use_inferred=False)
    assert valid and not observed[12, 11] and not observed[21, 7]
    w = (12 - 9) / (15 - 9)
    np.testing.assert_allclose(filled[12, 11], (1 - w) * x[9, 11] + w * x[15, 11], atol=1e-9)
    np.testing.assert_allclose(filled[21, 7], x[19, 7] + (x[22, 7] - x[19, 7]) * 2 / 3,
                               atol=1e-9)
    kept, _, _ = fill_joints(holes, states, use_inferred=True)
    np.testing.assert_allclose(kept[21, 7], holes[21, 7])
    cf, ff = _features(holes, states)
    assert np.isfinite(cf).all() and np.isfinite(ff).all()


def test_joint_never_seen_and_video_never_tracked():
    x = standing_skeleton(25, np.random.default_rng(5))
    x[:, 21] = np.nan  # HandTipLeft never tracked: takes its parent's place
    x[:3] = np.nan  # whole body missing in the first frames
    filled, _, _ = fill_joints(x)
    np.testing.assert_allclose(filled[:, 21], filled[:, 7])
    np.testing.assert_allclose(filled[0], filled[3])
    cf, ff = _features(x)
    assert np.isfinite(cf).all() and np.isfinite(ff).all()
    empty = np.full((25, 25, 3), np.nan)
    sk = normalize_skeleton(empty)
    assert not sk.valid and (sk.joints == 0).all()
    assert np.isfinite(clip_features(sk, make_clips(25))).all()


def test_short_video_features():
    x = standing_skeleton(5, np.random.default_rng(6))
    cf, _ = _features(x)
    assert cf.shape == (1, clip_feature_dim(20)) and np.isfinite(cf).all()
