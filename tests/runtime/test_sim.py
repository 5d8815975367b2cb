"""The rig simulator: geometry conventions, rendering, servo model, scenes from real frames."""

import numpy as np
import pytest

from wbtm.data.camera import KinectCamera
from wbtm.runtime.geometry import RigGeometry
from wbtm.runtime.sim import RigSim, ServoModel, scene_from_frame, synthetic_scene


def test_pan_moves_the_spot_right_and_tilt_up(scene0):
    rig = RigSim(scene0, servo=ServoModel(error_sigma_deg=0.0, speed_deg_s=1e9))
    intr = scene0.intrinsics

    def spot_in_kinect(pan, tilt):
        rig.command_move(pan, tilt)
        p, _ = rig.laser_hit()
        return intr.project(p)

    u0, v0 = spot_in_kinect(0.0, 0.0)
    u1, v1 = spot_in_kinect(5.0, 0.0)
    u2, v2 = spot_in_kinect(0.0, 5.0)
    assert u1 > u0 + 5 and abs(v1 - v0) < 5
    assert v2 < v0 - 5 and abs(u2 - u0) < 5


def test_geometry_aims_where_asked():
    g = RigGeometry(laser_yaw_deg=0.0, laser_pitch_deg=0.0, lens_offset=(0, 0, 0),
                    laser_offset=(0, 0, 0))
    target = np.array([-0.5, 0.3, 2.0])
    o, d = g.beam(*g.angles_towards(target))
    v = (target - o) / np.linalg.norm(target - o)
    assert float(v @ d) == pytest.approx(1.0, abs=1e-9)


def test_render_shows_spot_where_ground_truth_says(scene0):
    rig = RigSim(scene0, seed=3, servo=ServoModel(speed_deg_s=1e9))
    rig.command_move(3.0, -2.0)
    off = rig.render(laser=False)
    on = rig.render(laser=True)
    assert off.shape == (240, 320, 3) and off.dtype == np.uint8
    u, v = rig.spot_pixel()
    diff = on.astype(int).sum(-1) - off.astype(int).sum(-1)
    iv, iu = np.unravel_index(np.argmax(diff), diff.shape)
    assert abs(iu - u) <= 1.5 and abs(iv - v) <= 1.5


def test_servo_slews_and_reports_commanded_position(scene0):
    t = [0.0]
    rig = RigSim(scene0, servo=ServoModel(speed_deg_s=100.0), clock=lambda: t[0])
    rig.command_move(10.0, 0.0)
    t[0] = 0.05
    assert rig.reported_position() == pytest.approx((5.0, 0.0, True))
    t[0] = 0.2
    assert rig.reported_position() == pytest.approx((10.0, 0.0, False))
    true = rig.true_angles()
    assert true != pytest.approx((10.0, 0.0), abs=1e-6)  # gears are not perfect
    assert true == pytest.approx((10.0, 0.0), abs=1.5)


def test_watchdog_turns_laser_off(scene0):
    t = [0.0]
    rig = RigSim(scene0, watchdog_s=0.5, clock=lambda: t[0])
    rig.touch()
    rig.set_laser(True)
    t[0] = 0.4
    assert rig.laser_on
    t[0] = 0.9
    assert not rig.laser_on
    assert rig.events[-1][1] == "watchdog"


def test_scene_from_real_style_frame():
    cam = KinectCamera()
    depth = np.full((424, 512), 2000, np.uint16)
    depth[150:250, 200:300] = 1500
    depth[0:10] = 0  # missing depth
    rgb = np.random.default_rng(0).integers(0, 255, (1080, 1920, 3)).astype(np.uint8)
    s = scene_from_frame(rgb, depth, {"box": (900.0, 400.0, 1100.0, 600.0)}, cam, width=480)
    assert s.image.shape == (270, 480, 3)
    assert s.box("box") == pytest.approx((225.0, 100.0, 275.0, 150.0))
    known = s.depth[s.depth > 0]
    assert np.median(known) == pytest.approx(2.0, abs=0.01)
    assert known.min() == pytest.approx(1.5, abs=0.02)
    assert (s.labels == 1).sum() == 50 * 50
    with pytest.raises(KeyError, match="has no object"):
        s.box("mug")


def test_synthetic_scene_is_seeded():
    a, b = synthetic_scene(7), synthetic_scene(7)
    assert np.array_equal(a.image, b.image) and a.names == b.names
    assert not np.array_equal(a.image, synthetic_scene(8).image)
    for k, name in enumerate(a.names):
        x0, y0, x1, y1 = (int(c) for c in a.box(name))
        assert (a.labels[y0:y1, x0:x1] == k + 1).all()


@pytest.mark.parametrize("line, reply", [
    (b"X 1\n", b"ERR 1 unknown\n"),
    (b"M 1\n", b"ERR 2 argument\n"),
    (b"L 5\n", b"ERR 2 argument\n"),
    (b"M 18001 0\n", b"ERR 3 range\n"),
    (b"M 9500 0\n", b"ERR 3 range\n"),  # beyond the servo's mechanical range
    (b"A" * 45 + b"\n", b"ERR 4 overlong\n"),
])
def test_sim_firmware_error_replies(scene0, line, reply):
    from wbtm.runtime.sim import SimDevice

    dev = SimDevice(RigSim(scene0))
    assert dev.banner() == b"READY WBPT 1\n"
    assert dev.feed(line) + dev.feed(b"H\n") == reply + b"OK\n"


def test_bench_quick_rows():
    from wbtm.runtime.bench import benchmark

    rows = benchmark(quick=True)
    names = {r["name"] for r in rows}
    assert {"runtime.pointing_latency_median", "runtime.codec_ascii_roundtrips",
            "runtime.watch_loop_fps", "runtime.pointing_success_rate"} <= names
    for r in rows:
        assert set(r) == {"name", "value", "unit", "note"} and np.isfinite(r["value"])
