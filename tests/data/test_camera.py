"""Kinect v2 geometry: mirrored projection, inverse, resizing, point clouds."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from wbtm.data import KinectCamera


def test_projection_matches_notes_formula_by_hand():
    cam = KinectCamera()
    # a point 0.5 m to the camera's x and 0.25 m up, 2 m away
    u, v = cam.to_depth_pixels(np.array([0.5, 0.25, 2.0]))
    assert np.isclose(u, 266.845 - 365.196 * 0.25) and np.isclose(v, 199.142 - 365.618 * 0.125)
    # colour: translate by the depth-to-colour offset first
    uc, vc = cam.to_color_pixels(np.array([0.5, 0.25, 2.0]))
    z = 2.0 - 0.00388
    assert np.isclose(uc, 983.721 - 1050.607 * (0.5 - 0.0567) / z)
    assert np.isclose(vc, 530.460 - 1052.771 * (0.25 - 0.00073) / z)


def test_point_behind_camera_is_nan():
    assert np.isnan(KinectCamera().to_depth_pixels(np.array([0.1, 0.1, -1.0]))).all()


@given(st.floats(-1.5, 1.5), st.floats(-1.0, 1.0), st.floats(0.5, 4.5))
def test_unproject_inverts_project(x, y, z):
    cam = KinectCamera()
    u, v = cam.to_depth_pixels(np.array([x, y, z]))
    np.testing.assert_allclose(cam.depth.unproject(u, v, z), [x, y, z], atol=1e-9)


def test_resized_camera_keeps_geometry():
    cam = KinectCamera()
    small = cam.resized(depth_size=(256, 212), color_size=(480, 270))
    p = np.array([0.3, -0.2, 2.5])
    full, half = cam.to_depth_pixels(p), small.to_depth_pixels(p)
    np.testing.assert_allclose((full + 0.5) * [256 / 512, 212 / 424] - 0.5, half, atol=1e-9)
    fc, qc = cam.to_color_pixels(p), small.to_color_pixels(p)
    np.testing.assert_allclose((fc + 0.5) / 4 - 0.5, qc, atol=1e-9)
    assert KinectCamera.from_dict(small.to_dict()) == small


def test_point_cloud_round_trip_and_zero_depth():
    cam = KinectCamera().resized(depth_size=(64, 53))
    d = np.full((53, 64), 2000, np.uint16)
    d[0, 0] = 0
    pts = cam.point_cloud(d)
    assert np.isnan(pts[0, 0]).all()
    px = cam.to_depth_pixels(pts[10, 20])
    np.testing.assert_allclose(px, [20, 10], atol=1e-9)
