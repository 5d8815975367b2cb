"""Simulated skeletons are anatomically sane and as noisy as a real Kinect v2 recording
(docs/data-format.md, *A real recording, measured*), and the noise can be switched off."""

from __future__ import annotations

import numpy as np
import pytest

from wbtm.data import BONES
from wbtm.sim.body import bone_lengths
from wbtm.sim.generate import generate_video, plan_dataset
from wbtm.sim.noise import MAIN_BONES, skeleton_statistics


@pytest.fixture(scope="module")
def videos(make_spec):
    spec = make_spec(render=False, duration_scale=0.3, max_actions=0)
    plans = plan_dataset(spec)
    return [generate_video(spec, p) for p in plans[::2]]


def _walking(g):
    root = g.performance.joints[:, 0, [0, 2]]
    w = np.zeros(len(root), bool)
    w[1:] = np.linalg.norm(np.diff(root, axis=0), axis=-1) > 0.01
    return w


def test_clean_bone_lengths_are_constant_per_subject(videos):
    for g in videos:
        lens = bone_lengths(g.performance.joints, BONES)
        np.testing.assert_allclose(lens, np.broadcast_to(lens[:1], lens.shape), atol=1e-6)
    # and subjects differ in size
    heights = {round(g.performance.subject.height, 3) for g in videos}
    assert len(heights) == len(videos)


def test_noisy_bones_vary_around_the_subject_lengths(videos):
    for g in videos:
        clean = bone_lengths(g.performance.joints, MAIN_BONES)[0]
        noisy = bone_lengths(g.video.joints.astype(np.float64), MAIN_BONES)
        med = np.nanmedian(noisy, axis=0)
        # median length stays within 15 % (+4.5 cm: noise lengthens short bones such as
        # wrist-hand on average) of the true length for every main bone
        assert (np.abs(med - clean) < 0.15 * clean + 0.045).all(), (med, clean)
        # bodies stay upright: head above spine base in camera y for most tracked frames
        j = g.video.joints
        ok = np.isfinite(j[:, 0, 1])
        up = g.pose.rotation @ np.array([0.0, 1.0, 0.0])
        assert ((j[ok, 3] - j[ok, 0]) @ up > 0.3).mean() > 0.95


def test_noise_statistics_at_real_recording_levels(videos):
    rows = []
    for g in videos:
        clean = g.pose.to_camera(g.performance.joints)
        rows.append(skeleton_statistics(g.video.joints.astype(np.float64), g.video.joint_state,
                                        walking=_walking(g), clean=clean))
    med = {k: float(np.nanmedian([r.get(k, np.nan) for r in rows])) for k in rows[0]}
    print({k: round(v, 4) for k, v in med.items()})
    # docs/data-format.md, *A real recording, measured*: 0.76 tracked, CV 0.16, hand 0.05 / 0.28 m
    # per frame, spine base 0.013 working / up to 0.1 walking, still-joint jitter about 2 mm
    assert 0.66 <= med["tracked_share"] <= 0.86
    assert abs(med["tracked_share"] + med["inferred_share"] - 1) < 1e-9
    assert 0.11 <= med["bone_cv_median"] <= 0.22
    assert 0.03 <= med["hand_right_speed_median"] <= 0.08
    assert 0.18 <= med["hand_right_speed_p90"] <= 0.40
    assert 0.008 <= med["spine_base_speed_working"] <= 0.02
    assert 0.035 <= med["spine_base_speed_walking_p90"] <= 0.12
    assert 0.001 <= med["still_jitter"] <= 0.0035


def test_zero_noise_gives_the_clean_skeleton(make_spec):
    spec = make_spec(render=False, noise_scale=0.0)
    g = generate_video(spec, plan_dataset(spec)[0])
    j = g.video.joints.astype(np.float64)
    ok = np.isfinite(j).all(axis=(1, 2))
    assert ok.mean() > 0.5
    clean = g.pose.to_camera(g.performance.joints)
    np.testing.assert_allclose(j[ok], clean[ok], atol=1e-5)
    assert (g.video.joint_state[ok] == 2).all()


def test_bodies_in_one_slot_untracked_when_outside(videos):
    for g in videos:
        v = g.video
        assert v.body_tracked.sum(axis=1).max() <= 1
        out = g.performance.outside
        assert not v.body_tracked[out].any()
        assert (v.joint_state[~v.body_tracked.any(1)] == 0).all()
