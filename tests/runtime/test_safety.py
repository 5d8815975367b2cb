"""Every safety rule: limits, speed, on-time, eye-safety interlock, laser off on every exit."""

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from wbtm.runtime.devices import DeviceSpec, open_pantilt
from wbtm.runtime.errors import InterlockError, SafetyError, Terminated
from wbtm.runtime.geometry import RigGeometry
from wbtm.runtime.safety import (
    SafePanTilt,
    SafetySpec,
    beam_clearance_deg,
    heads_from_bodies,
    laser_guard,
)
from wbtm.runtime.sim import RigSim, SimServer

REPO = Path(__file__).resolve().parents[2]


class FakePanTilt:
    def __init__(self):
        self.calls = []
        self.pos = (0.0, 0.0)
        self.on = False
        self.fail_move = None

    def move_to(self, pan, tilt):
        if self.fail_move is not None:
            raise self.fail_move
        self.calls.append(("move", round(pan, 6), round(tilt, 6)))
        self.pos = (pan, tilt)

    def position(self):
        return self.pos

    def laser(self, on):
        self.calls.append(("laser", on))
        self.on = on

    def close(self):
        self.calls.append(("close",))


class FakeClock:
    def __init__(self):
        self.t = 0.0
        self.sleeps = []

    def __call__(self):
        return self.t

    def sleep(self, s):
        self.sleeps.append(s)
        self.t += s


def _safe(spec=None):
    spec = spec or SafetySpec()
    dev = FakePanTilt()
    clk = FakeClock()
    return SafePanTilt(dev, spec, clock=clk, sleep=clk.sleep), dev, clk


# ---- limits ---------------------------------------------------------------------------------


def test_limits_clamp():
    safe, dev, _ = _safe(SafetySpec(pan_limits=(-30.0, 30.0), tilt_limits=(-10.0, 10.0),
                                    max_speed_deg_s=1e6))
    safe.move_to(50.0, -20.0)
    assert dev.pos == (30.0, -10.0)
    assert any(e[1] == "clamp" for e in safe.events)


def test_limits_refuse_without_clamp():
    safe, dev, _ = _safe(SafetySpec(pan_limits=(-30.0, 30.0), clamp=False))
    with pytest.raises(SafetyError, match="outside the limits"):
        safe.move_to(31.0, 0.0)
    assert not any(c[0] == "move" for c in dev.calls)
    with pytest.raises(SafetyError, match="finite"):
        safe.move_to(math.nan, 0.0)


def test_speed_limit_splits_moves():
    safe, dev, clk = _safe(SafetySpec(max_speed_deg_s=100.0, speed_segment_s=0.02))
    safe.move_to(10.0, -5.0)
    moves = [c for c in dev.calls if c[0] == "move"]
    assert len(moves) == 5  # 10 deg at 100 deg/s in 0.02 s segments: 2 deg each
    pans = [0.0] + [m[1] for m in moves]
    assert max(np.diff(pans)) <= 2.0 + 1e-9
    assert moves[-1] == ("move", 10.0, -5.0)
    assert clk.sleeps == [0.02] * 4  # commanded rate: 10 deg in 0.08 s + the last segment


def test_spec_validation():
    with pytest.raises(ValueError, match="pan_limits"):
        SafetySpec(pan_limits=(10.0, -10.0)).validate()
    with pytest.raises(ValueError, match="max_laser_on_s"):
        SafetySpec(max_laser_on_s=0).validate()


# ---- laser on-time --------------------------------------------------------------------------


def test_max_on_time_timer_switches_laser_off():
    dev = FakePanTilt()
    safe = SafePanTilt(dev, SafetySpec(max_laser_on_s=0.1))
    safe.laser(True)
    assert dev.on
    for _ in range(300):  # the timer fires after 0.1 s (bounded wait, loaded machines)
        if not dev.on:
            break
        time.sleep(0.01)
    assert not dev.on
    assert not safe.laser_is_on
    assert any("max_laser_on_s" in e[2] for e in safe.events)


def test_max_on_time_checked_during_moves():
    safe, dev, clk = _safe(SafetySpec(max_laser_on_s=0.05, max_speed_deg_s=100.0))
    safe.laser(True)
    safe.move_to(20.0, 0.0)  # 0.2 s of segments: the on-time runs out on the way
    assert not dev.on
    assert ("laser", False) in dev.calls


# ---- eye-safety interlock -------------------------------------------------------------------


def test_beam_clearance_hand_worked():
    o = np.zeros(3)
    d = np.array([0.0, 0.0, 1.0])
    head = np.array([[2.0 * math.tan(math.radians(20)), 0.0, 2.0]])
    dist = 2.0 / math.cos(math.radians(20))
    expected = 20.0 - math.degrees(math.asin(0.15 / dist))
    assert beam_clearance_deg(o, d, head, 0.15) == pytest.approx(expected)
    assert beam_clearance_deg(o, d, head, 0.0) == pytest.approx(20.0)
    assert beam_clearance_deg(o, d, np.zeros((0, 3))) == math.inf
    assert beam_clearance_deg(o, d, np.array([[0.0, 0.0, 0.1]]), 0.15) == 0.0  # inside head


def _head_on_beam(geom, pan, tilt, dist=2.0):
    o, d = geom.beam(pan, tilt)
    return (o + dist * d)[None, :]


def test_interlock_refuses_laser_with_head_in_cone():
    spec = SafetySpec(head_cone_deg=10.0)
    safe, dev, _ = _safe(spec)
    safe.update_heads(_head_on_beam(spec.geometry, 0.0, 0.0))
    with pytest.raises(InterlockError, match="head"):
        safe.laser(True)
    assert ("laser", True) not in dev.calls
    assert not safe.laser_is_on


def test_interlock_allows_head_outside_cone():
    spec = SafetySpec(head_cone_deg=10.0)
    safe, dev, _ = _safe(spec)
    head = _head_on_beam(spec.geometry, 25.0, 0.0)  # 25 deg to the side
    safe.update_heads(head)
    safe.laser(True)
    assert dev.on


def test_interlock_refuses_sweep_through_head_while_on():
    spec = SafetySpec(head_cone_deg=5.0, max_speed_deg_s=1e6)
    safe, dev, _ = _safe(spec)
    safe.update_heads(_head_on_beam(spec.geometry, 10.0, 0.0))  # between start and target
    safe.laser(True)
    with pytest.raises(InterlockError):
        safe.move_to(20.0, 0.0)
    assert not dev.on
    assert not any(c[0] == "move" for c in dev.calls)  # refused, not moved
    safe.move_to(20.0, 0.0)  # with the laser off the same move is fine
    assert dev.pos == (20.0, 0.0)


def test_interlock_head_walks_into_beam():
    spec = SafetySpec(head_cone_deg=10.0)
    safe, dev, _ = _safe(spec)
    safe.laser(True)
    safe.update_heads(_head_on_beam(spec.geometry, 2.0, 1.0))
    assert not dev.on
    assert any("interlock" in e[2] for e in safe.events)


def test_interlock_from_bodies_and_staleness():
    geom = RigGeometry()
    head_w = _head_on_beam(geom, 0.0, 0.0)[0]
    bodies = np.full((6, 25, 3), np.nan, np.float32)
    # colour frame = camera frame moved by the Kinect's translation; invert it
    from wbtm.data.camera import KinectCamera

    cam = KinectCamera()
    bodies[2, 3] = head_w - np.asarray(cam.translation)
    heads = heads_from_bodies(bodies)
    assert heads.shape == (1, 3)
    np.testing.assert_allclose(heads[0], head_w, atol=1e-6)
    spec = SafetySpec(require_fresh_bodies=True, heads_stale_s=0.5)
    safe, dev, clk = _safe(spec)
    with pytest.raises(InterlockError, match="fresh"):
        safe.laser(True)  # nobody reported yet: refused
    safe.update_bodies(np.full((6, 25, 3), np.nan))
    safe.laser(True)
    assert dev.on
    safe.laser(False)
    clk.t += 1.0
    with pytest.raises(InterlockError, match="fresh"):
        safe.laser(True)
    safe.update_bodies(bodies)
    with pytest.raises(InterlockError, match="head"):
        safe.laser(True)


# ---- laser off on every exit path -----------------------------------------------------------


def test_laser_off_after_exception_in_guard():
    dev = FakePanTilt()
    with pytest.raises(RuntimeError):
        with laser_guard(SafePanTilt(dev)) as d:
            d.laser(True)
            raise RuntimeError("boom")
    assert not dev.on


def test_laser_off_after_keyboard_interrupt_in_guard():
    dev = FakePanTilt()
    with pytest.raises(KeyboardInterrupt):
        with laser_guard(SafePanTilt(dev)) as d:
            d.laser(True)
            raise KeyboardInterrupt
    assert not dev.on


def test_laser_off_when_move_raises():
    safe, dev, _ = _safe()
    safe.laser(True)
    dev.fail_move = OSError("unplugged")
    with pytest.raises(OSError):
        safe.move_to(5.0, 0.0)
    assert not dev.on


def test_sigterm_in_process_raises_terminated():
    dev = FakePanTilt()
    with pytest.raises(Terminated):
        with laser_guard(SafePanTilt(dev)) as d:
            d.laser(True)
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
    assert not dev.on
    assert signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None) or callable(
        signal.getsignal(signal.SIGTERM))


_CHILD = textwrap.dedent("""
    import signal, sys, time
    # Ctrl-C raises KeyboardInterrupt even when the test runner was started in the background,
    # where the shell leaves SIGINT ignored and Python would not install its handler
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from wbtm.runtime.devices import DeviceSpec, open_pantilt
    from wbtm.runtime.safety import SafePanTilt, laser_guard
    dev = SafePanTilt(open_pantilt(DeviceSpec(serial_url=sys.argv[1])))
    with laser_guard(dev):
        dev.laser(True)
        print("ON", flush=True)
        time.sleep(30)
""")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_laser_off_when_the_process_is_signalled(scene0, sig):
    rig = RigSim(scene0, watchdog_s=60.0)  # the watchdog must not be what turns it off
    with SimServer(rig, "ascii", boot_s=0.1) as server:
        env = dict(os.environ, PYTHONPATH=str(REPO))
        p = subprocess.Popen([sys.executable, "-c", _CHILD, server.url], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, env=env, text=True)
        try:
            line = p.stdout.readline()
            assert line.strip() == "ON", p.stderr.read()
            assert rig.laser_on
            p.send_signal(sig)
            p.wait(timeout=10)
        finally:
            if p.poll() is None:
                p.kill()
        assert not rig.laser_on
        assert rig.events[-1][1:] == ("laser", False)
        assert not any(e[1] == "watchdog" for e in rig.events)


def test_laser_off_after_serial_fault_through_safety_layer(rig):
    from wbtm.runtime.errors import DeviceError

    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}", reply_timeout_s=0.05))
    safe = SafePanTilt(dev, SafetySpec(max_speed_deg_s=1e6))
    safe.laser(True)
    assert rig.laser_on
    orig = dev._t.device.feed
    # the firmware still obeys but its replies turn to garbage (noise on the line)
    dev._t.device.feed = lambda data: (orig(data), b"\xfe\xfe garbage\n")[1]
    with pytest.raises(DeviceError):
        safe.move_to(3.0, 0.0)
    assert not safe.laser_is_on
    del dev._t.device.feed
    assert not rig.laser_on  # the emergency laser-off reached the device


def test_guard_locks_out_other_threads():
    dev = FakePanTilt()
    safe = SafePanTilt(dev)
    with laser_guard(safe):
        safe.laser(True)
    assert not dev.on
    with pytest.raises(SafetyError, match="locked out"):
        safe.laser(True)  # e.g. a pointing thread that did not notice the shutdown
    assert not dev.on
