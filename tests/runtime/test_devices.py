"""Drivers against the simulator (ptsim://, socket://) and against faulty fake transports."""

import threading
import time

import pytest
import serial

from wbtm.runtime import codec_ascii as ca
from wbtm.runtime import codec_maestro as cm
from wbtm.runtime.devices import (
    AsciiPanTilt,
    DeviceSpec,
    MaestroPanTilt,
    PanTilt,
    open_pantilt,
    register_ptsim,
)
from wbtm.runtime.errors import DeviceError, DeviceTimeout
from wbtm.runtime.sim import SimDevice, SimServer


def _settle(dev, target, timeout=1.0, tol=0.02):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        p = dev.position()
        if abs(p[0] - target[0]) < tol and abs(p[1] - target[1]) < tol:
            return p
        time.sleep(0.005)
    return dev.position()


@pytest.mark.parametrize("protocol", ["ascii", "maestro"])
def test_driver_against_ptsim(rig, protocol):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}", protocol=protocol))
    assert isinstance(dev, PanTilt)
    dev.move_to(12.5, -4.25)
    p = _settle(dev, (12.5, -4.25))
    assert p == pytest.approx((12.5, -4.25), abs=0.06)  # maestro: 0.025 deg resolution
    assert rig.reported_position()[:2] == pytest.approx((12.5, -4.25), abs=0.06)
    assert not rig.laser_on
    dev.laser(True)
    assert rig.laser_on
    dev.laser(False)
    assert not rig.laser_on
    dev.laser(True)
    dev.close()
    assert not rig.laser_on
    assert rig.events[-1][1:] == ("laser", False)
    with pytest.raises(DeviceError, match="closed"):
        dev.position()


def test_ptsim_url_options_and_errors(rig):
    with pytest.raises(DeviceError, match="serial_url"):
        open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}?bogus=1"))
    register_ptsim()
    port = serial.serial_for_url(f"ptsim://{rig.name}?protocol=maestro", timeout=0.01)
    port.write(cm.encode_get_errors())
    assert port.read(2) == b"\x00\x00"
    port.write(cm.encode_get_position(2))
    assert port.read(2) == cm.encode_u16(cm.OUTPUT_LOW)
    assert port.read(1) == b""  # nothing more: a read waits out its timeout
    port.close()


def test_ascii_out_of_range_is_a_clear_error(rig):
    dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{rig.name}"))
    dev.laser(True)
    with pytest.raises(DeviceError, match="ERR 3 range"):
        dev.move_to(170.0, 0.0)
    assert not rig.laser_on  # a refused command switches the laser off
    dev.close()


def test_keepalive_holds_laser_against_watchdog(scene0):
    from wbtm.runtime.sim import RigSim, register_rig, unregister_rig

    rig = register_rig("wd", RigSim(scene0, watchdog_s=0.6))
    try:
        dev = open_pantilt(DeviceSpec(serial_url="ptsim://wd", keepalive_s=0.05))
        dev.laser(True)
        time.sleep(0.9)
        assert rig.laser_on  # pings kept the watchdog fed
        dev._stop_keepalive()  # host goes silent (e.g. frozen): the firmware watchdog acts
        time.sleep(0.8)
        assert not rig.laser_on
        assert any(e[1] == "watchdog" for e in rig.events)
        dev.close()
    finally:
        unregister_rig("wd")


def test_socket_server_mode(rig):
    with SimServer(rig, "ascii") as server:
        dev = open_pantilt(DeviceSpec(serial_url=server.url))
        dev.move_to(3.0, 2.0)
        assert _settle(dev, (3.0, 2.0)) == pytest.approx((3.0, 2.0))
        dev.laser(True)
        assert rig.laser_on
        dev.close()
        assert not rig.laser_on


# ---- fake transports ------------------------------------------------------------------------


class FakeTransport:
    """Answers through ``respond(written) -> bytes | Exception``; silent reads wait out the
    timeout like a real port."""

    def __init__(self, respond, banner=b""):
        self.respond = respond
        self.rx = bytearray(banner)
        self.writes = []
        self.timeout = 0.01
        self.closed = False

    @property
    def in_waiting(self):
        return len(self.rx)

    def write(self, data):
        self.writes.append(bytes(data))
        r = self.respond(bytes(data))
        if isinstance(r, Exception):
            raise r
        self.rx += r or b""
        return len(data)

    def read(self, size=1):
        if not self.rx:
            time.sleep(self.timeout or 0)
            if isinstance(getattr(self, "read_error", None), Exception):
                raise self.read_error
            return b""
        out = bytes(self.rx[:size])
        del self.rx[:size]
        return out

    def reset_input_buffer(self):
        self.rx.clear()

    def close(self):
        self.closed = True


class Firmware:
    """A well-behaved ASCII device on a fake transport, with faults switched on later."""

    def __init__(self, rig):
        self.dev = SimDevice(rig, "ascii")
        self.fault = None

    def __call__(self, data):
        out = self.dev.feed(data)
        if self.fault == "silent":
            return b""
        if self.fault == "garbage":
            return b"\x00\xffzz#@!\n"
        if self.fault == "half_then_unplug":
            return serial.SerialException("device reports readiness to read but returned "
                                          "no data (device disconnected?)")
        return out


def _ascii(rig, **kw):
    fw = Firmware(rig)
    t = FakeTransport(fw, banner=b"\x00\xf0boot noise\n" + fw.dev.banner())
    dev = AsciiPanTilt(t, reply_timeout_s=kw.pop("reply_timeout_s", 0.05), retries=2, **kw)
    dev.connect()
    return dev, fw, t


@pytest.mark.parametrize("fault, error", [("silent", DeviceTimeout), ("garbage", DeviceError),
                                          ("half_then_unplug", DeviceError)])
def test_ascii_faults_give_clear_error_and_laser_off(rig, fault, error):
    dev, fw, t = _ascii(rig)
    dev.laser(True)
    assert rig.laser_on
    fw.fault = fault
    t0 = time.monotonic()
    with pytest.raises(error) as e:
        dev.move_to(1.0, 1.0)
    assert time.monotonic() - t0 < 3.0  # bounded: never a hang (generous for loaded CI)
    assert t.writes[-1] == b"L 0\n"  # last thing sent: laser off
    assert not dev.laser_is_on
    if fault != "half_then_unplug":
        n_moves = sum(w == b"M 100 100\n" for w in t.writes)
        assert n_moves == 3  # 1 try + 2 retries
        assert "3 attempts" in str(e.value)
    else:
        assert "unplugged" in str(e.value)
    fw.fault = None
    # the firmware got the laser-off bytes (device side state)
    assert not rig.laser_on


@pytest.mark.parametrize("partial", [b"", b"P 12", b"P 1200 -3"])
def test_ascii_serial_exception_mid_reply(rig, partial):
    dev, fw, t = _ascii(rig)
    dev.laser(True)
    fw.fault = "silent"
    t.respond = lambda data: partial  # part of the reply arrives, then the port dies
    t.read_error = serial.SerialException("read failed: [Errno 5] Input/output error")
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match="unplugged"):
        dev.position()
    assert time.monotonic() - t0 < 2.0  # no retries on a dead port
    assert t.writes[-1] == b"L 0\n"
    assert sum(w == b"P\n" for w in t.writes) == 1


def test_ascii_no_banner_times_out():
    t = FakeTransport(lambda d: b"", banner=b"garbage without banner\n")
    dev = AsciiPanTilt(t, ready_timeout_s=0.1)
    t0 = time.monotonic()
    with pytest.raises(DeviceTimeout, match="banner"):
        dev.connect()
    assert time.monotonic() - t0 < 3.0  # bounded, not a hang


def test_ascii_wrong_version():
    t = FakeTransport(lambda d: b"", banner=ca.encode_reply(ca.Ready(7)))
    with pytest.raises(DeviceError, match="version 7"):
        AsciiPanTilt(t).connect()


def test_ascii_recovers_from_one_garbage_reply(rig):
    dev, fw, t = _ascii(rig)
    orig = fw.__call__
    state = {"n": 0}

    def flaky(data):
        state["n"] += 1
        return b"#%!\n" if state["n"] == 1 else orig(data)

    t.respond = flaky
    dev.move_to(2.0, 0.0)  # first reply garbage, retry succeeds
    assert sum(w == b"M 200 0\n" for w in t.writes) == 2


def test_requests_are_serialised_by_the_lock(rig):
    dev, fw, t = _ascii(rig, reply_timeout_s=0.2)
    errors = []

    def worker():
        try:
            for _ in range(30):
                dev.position()
        except Exception as e:  # noqa: BLE001
            errors.append(e)

    threads = [threading.Thread(target=worker) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert errors == []


def test_open_pantilt_unknown_port():
    with pytest.raises(DeviceError, match="cannot open"):
        open_pantilt(DeviceSpec(serial_url="/dev/does-not-exist-wbtm"))


def test_device_spec_validation():
    with pytest.raises(ValueError, match="protocol"):
        DeviceSpec(protocol="dynamixel").validate()


# ---- Maestro faults -------------------------------------------------------------------------


def _maestro(rig):
    sim = SimDevice(rig, "maestro")
    state = {"fault": None}

    def respond(data):
        out = sim.feed(data)
        f = state["fault"]
        if f == "silent":
            return b""
        if f == "garbage":
            return b"\xff\xff\xff"
        if f == "unplug":
            return serial.SerialException("write failed: device disconnected")
        return out

    t = FakeTransport(respond)
    dev = MaestroPanTilt(t, reply_timeout_s=0.05, retries=2).connect()
    return dev, state, t


@pytest.mark.parametrize("fault, error", [("silent", DeviceTimeout), ("garbage", DeviceError),
                                          ("unplug", DeviceError)])
def test_maestro_faults(rig, fault, error):
    dev, state, t = _maestro(rig)
    dev.laser(True)
    assert rig.laser_on
    assert t.writes[-2] == bytes([0x84, 0x02, 0x40, 0x3E])  # laser channel 2 -> 2000 us
    state["fault"] = fault
    t0 = time.monotonic()
    with pytest.raises(error):
        dev.position()
    assert time.monotonic() - t0 < 3.0  # bounded, not a hang
    assert t.writes[-1] == bytes([0x84, 0x02, 0x20, 0x1F])  # laser channel -> 1000 us (low)
    assert not rig.laser_on


def test_maestro_error_register(rig):
    dev, state, t = _maestro(rig)
    dev.laser(True)
    t.respond(bytes([0x05]))  # a stray data byte: the Maestro flags a protocol error
    with pytest.raises(DeviceError, match="0x0010"):
        dev.move_to(1.0, 1.0)
    assert not rig.laser_on


def test_simulator_as_a_separate_process():
    """``python -m wbtm.runtime.sim`` serves the rig on a loopback port (socket:// mode)."""
    import os
    import signal
    import subprocess
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(repo))
    p = subprocess.Popen([sys.executable, "-m", "wbtm.runtime.sim", "--port", "0", "--seed", "1"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = p.stdout.readline().split()
        assert line[0] == "LISTENING", p.stderr.read()
        dev = open_pantilt(DeviceSpec(serial_url=f"socket://127.0.0.1:{line[1]}"))
        dev.move_to(-7.5, 3.0)
        # another process slews in real time: give it time on a loaded machine (returns as
        # soon as it is there)
        assert _settle(dev, (-7.5, 3.0), timeout=10.0, tol=1e-6) == pytest.approx((-7.5, 3.0))
        dev.laser(True)
        dev.close()
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=10) == 0
    finally:
        if p.poll() is None:
            p.kill()


def test_keepalive_survives_quick_off_on(scene0):
    from wbtm.runtime.sim import RigSim, register_rig, unregister_rig

    rig = register_rig("wd2", RigSim(scene0, watchdog_s=0.6))
    try:
        dev = open_pantilt(DeviceSpec(serial_url="ptsim://wd2", keepalive_s=0.05))
        for _ in range(5):  # what the pointing loop does: on, off, on again at once
            dev.laser(True)
            dev.laser(False)
        dev.laser(True)
        time.sleep(0.9)
        assert rig.laser_on
        assert not any(e[1] == "watchdog" for e in rig.events)
        dev.close()
    finally:
        unregister_rig("wd2")
