"""Pointing: spot differencing, homography, box mapping, and the loop in the rig simulator."""

import cv2
import numpy as np
import pytest

from wbtm.runtime.devices import DeviceSpec, open_pantilt
from wbtm.runtime.pointing import (
    PointingSpec,
    estimate_homography,
    find_spot,
    map_box,
    point_at,
)
from wbtm.runtime.safety import SafePanTilt, SafetySpec
from wbtm.runtime.sim import SimCamera
from wbtm.runtime.trial import run_pointing_trial


def _texture(seed, h=240, w=320):
    rng = np.random.default_rng(seed)
    img = (rng.integers(0, 255, (h // 8, w // 8, 3))).astype(np.uint8)
    img = cv2.resize(img, (w, h), interpolation=cv2.INTER_NEAREST)
    for _ in range(40):
        x, y = (int(v) for v in rng.integers(0, [w, h]))
        cv2.putText(img, "AB", (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                    tuple(int(c) for c in rng.integers(0, 255, 3)), 1)
    return img


def test_find_spot_by_differencing_ignores_red_objects():
    off = _texture(1)
    off[100:140, 40:80] = (250, 10, 10)  # a red object: present in both frames
    on = off.astype(np.float32)
    yy, xx = np.mgrid[0:240, 0:320]
    g = np.exp(-((xx - 200.3) ** 2 + (yy - 60.7) ** 2) / (2 * 1.6 ** 2))
    on = np.clip(on * 0.75 + g[..., None] * [230, 110, 100], 0, 255)
    off = np.clip(off.astype(np.float32) * 0.75, 0, 255)
    spot = find_spot(on.astype(np.uint8), off.astype(np.uint8))
    assert spot == pytest.approx((200.3, 60.7), abs=0.5)
    assert find_spot(off.astype(np.uint8), off.astype(np.uint8)) is None
    with pytest.raises(ValueError, match="laser-off"):
        find_spot(on.astype(np.uint8), off[:10].astype(np.uint8))


def test_map_box_hand_worked():
    h = np.array([[2.0, 0.0, 10.0], [0.0, 0.5, -4.0], [0.0, 0.0, 1.0]])
    assert map_box(h, (1.0, 10.0, 3.0, 20.0)) == pytest.approx((12.0, 1.0, 16.0, 6.0))
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg
    assert map_box(rot, (1.0, 2.0, 3.0, 5.0)) == pytest.approx((-5.0, 1.0, -2.0, 3.0))


@pytest.mark.parametrize("detector", ["orb", "sift"])
def test_estimate_homography_recovers_known_warp(detector):
    ref = _texture(2, 300, 400)
    h_true = np.array([[0.9, 0.05, -20.0], [-0.04, 0.95, 10.0], [1e-4, -5e-5, 1.0]])
    view = cv2.warpPerspective(ref, h_true, (320, 240))
    hom = estimate_homography(ref, view, PointingSpec(detector=detector))
    assert hom is not None and hom.n_inliers >= 20
    box = (150.0, 100.0, 220.0, 160.0)
    assert map_box(hom.matrix, box) == pytest.approx(map_box(h_true, box), abs=1.5)
    blank = np.full_like(view, 128)
    assert estimate_homography(ref, blank, PointingSpec(detector=detector)) is None


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_pointing_converges_from_random_starts(seed):
    spec = PointingSpec(max_steps=15)
    r = run_pointing_trial(seed=seed, start_range_deg=10.0, pointing=spec)
    print("seed", seed, "start", r.start_pose, r.status, r.steps, "steps")
    assert r.status == "on_target", r.pointing.message
    assert r.steps <= 15
    assert r.success, f"laser on {r.hit!r}, wanted {r.target!r}"


def test_pointing_converges_with_maestro():
    r = run_pointing_trial(seed=5, protocol="maestro")
    assert r.success, (r.status, r.hit, r.target)


def test_gives_up_cleanly_after_max_steps(rig):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    box = rig.scene.box(rig.scene.names[0])
    safe = SafePanTilt(dev, SafetySpec())
    safe.move_to(-25.0, 12.0)
    res = point_at(safe, SimCamera(rig), rig.scene.image, box,
                   PointingSpec(max_steps=2, max_step_deg=1.0))
    assert res.status == "max_steps" and not res.success
    assert len(res.steps) == 2
    assert not rig.laser_on
    res = point_at(safe, SimCamera(rig), rig.scene.image, box, PointingSpec(max_seconds=1e-9))
    assert res.status == "timeout" and not rig.laser_on
    safe.close()


def test_gives_up_when_nothing_matches(rig):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))

    class BlankCamera:
        def grab(self):
            return np.full((240, 320, 3), 100, np.uint8)

    res = point_at(dev, BlankCamera(), rig.scene.image, rig.scene.box(rig.scene.names[0]))
    assert res.status == "no_homography" and not rig.laser_on
    dev.close()


def test_interlock_stops_pointing(rig):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    spec = SafetySpec(head_cone_deg=30.0)
    safe = SafePanTilt(dev, spec)
    o, d = spec.geometry.beam(0.0, 0.0)
    safe.update_heads((o + 1.5 * d)[None])
    res = point_at(safe, SimCamera(rig), rig.scene.image, rig.scene.box(rig.scene.names[0]))
    assert res.status == "interlock" and "head" in res.message
    assert not any(e[1:] == ("laser", True) for e in rig.events)
    safe.close()


def test_camera_failure_mid_loop_leaves_laser_off(rig):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    cam = SimCamera(rig)
    calls = {"n": 0}

    class Dying:
        def grab(self):
            calls["n"] += 1
            if calls["n"] == 2:  # the laser-on frame
                assert rig.laser_on
                raise OSError("camera unplugged")
            return cam.grab()

    with pytest.raises(OSError, match="camera"):
        point_at(dev, Dying(), rig.scene.image, rig.scene.box(rig.scene.names[0]))
    assert not rig.laser_on
    dev.close()
