"""Pan/tilt + laser drivers behind one small :class:`PanTilt` protocol.

Each driver receives its transport (anything with pyserial's ``read``/``write``/``timeout``);
:func:`open_pantilt` opens it with ``serial.serial_for_url`` at the edge, so ``socket://``,
``ptsim://`` (the rig simulator) and real ports are interchangeable. Every read has a deadline,
one lock covers each request and its reply, faults get bounded retries then a
:class:`DeviceError`, and every failure path first tries to switch the laser off.

This module must not decide what is safe (``safety.py``) or where to point (``pointing.py``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from wbtm.runtime import codec_ascii as ca
from wbtm.runtime import codec_maestro as cm
from wbtm.runtime.errors import DeviceError, DeviceTimeout, ProtocolError

__all__ = ["PanTilt", "Transport", "DeviceSpec", "AsciiPanTilt", "MaestroPanTilt",
           "open_pantilt", "register_ptsim"]


@runtime_checkable
class PanTilt(Protocol):
    """A pan/tilt head with a laser. Angles in degrees; pan + turns the view to the image's
    right, tilt + turns it up (``docs/protocol.md``)."""

    def move_to(self, pan_deg: float, tilt_deg: float) -> None: ...

    def position(self) -> tuple[float, float]: ...

    def laser(self, on: bool) -> None: ...

    def close(self) -> None: ...


class Transport(Protocol):
    """The part of ``serial.Serial`` the drivers use."""

    timeout: float | None

    def write(self, data: bytes) -> int | None: ...

    def read(self, size: int = 1) -> bytes: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class DeviceSpec:
    """How to reach the pan/tilt device (config group ``runtime.device``).

    ``protocol`` is ``"ascii"`` (wbtm firmware, ``docs/protocol.md``) or ``"maestro"``.
    Maestro fields map servo angles to pulse widths: ``us = center_us + deg * us_per_deg``.
    """

    serial_url: str = "ptsim://"
    protocol: str = "ascii"
    baudrate: int = 115200
    reply_timeout_s: float = 0.2
    ready_timeout_s: float = 3.0
    retries: int = 2
    keepalive_s: float = 0.25
    settle_tolerance_deg: float = 0.05
    settle_timeout_s: float = 2.0
    pan_channel: int = 0
    tilt_channel: int = 1
    laser_channel: int = 2
    pan_center_us: float = 1500.0
    pan_us_per_deg: float = 10.0
    tilt_center_us: float = 1500.0
    tilt_us_per_deg: float = 10.0

    def validate(self) -> DeviceSpec:
        if self.protocol not in ("ascii", "maestro"):
            raise ValueError(f"runtime.device.protocol: expected 'ascii' or 'maestro', found "
                             f"{self.protocol!r}")
        for name in ("reply_timeout_s", "ready_timeout_s", "keepalive_s", "settle_timeout_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"runtime.device.{name}: expected > 0, found "
                                 f"{getattr(self, name)!r}")
        if not 0 <= self.retries <= 10:
            raise ValueError(f"runtime.device.retries: expected 0..10, found {self.retries!r}")
        if not (self.pan_us_per_deg and self.tilt_us_per_deg):
            raise ValueError("runtime.device.*_us_per_deg: expected non-zero")
        return self


class _Garbage(Exception):
    """A reply that is not what the request expects (retried)."""


class _Driver:
    """Request/reply plumbing shared by both protocols."""

    def __init__(self, transport: Transport, *, name: str = "transport",
                 reply_timeout_s: float = 0.2, retries: int = 2, keepalive_s: float = 0.25,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._t = transport
        self.name = name
        self.reply_timeout_s = float(reply_timeout_s)
        self.retries = int(retries)
        self.keepalive_s = float(keepalive_s)
        self._clock = clock
        self._lock = threading.RLock()
        self._buf = bytearray()
        self._laser_on = False
        self._closed = False
        self._keepalive_stop = threading.Event()
        self._keepalive_thread: threading.Thread | None = None

    # -- plumbing ---------------------------------------------------------------------------
    def _read_until(self, decode, deadline: float, what: str):
        while True:
            try:
                msg, n = decode(bytes(self._buf))
            except ProtocolError as e:
                del self._buf[:max(e.consumed, 1)]
                raise _Garbage(f"{what}: {e}") from e
            if msg is not None:
                del self._buf[:n]
                return msg
            remaining = deadline - self._clock()
            if remaining <= 0:
                raise DeviceTimeout(f"{self.name}: no reply to {what} within "
                                    f"{self.reply_timeout_s:.3f} s (got {bytes(self._buf)!r})")
            self._t.timeout = min(remaining, 0.05)
            waiting = getattr(self._t, "in_waiting", 0) or 0
            chunk = self._t.read(max(1, int(waiting)))
            if chunk:
                self._buf += chunk

    def _transact(self, what: str, once: Callable[[float], object]):
        """Run ``once(deadline)`` under the lock with bounded retries on timeout/garbage."""
        if self._closed:
            raise DeviceError(f"{self.name}: device is closed ({what})")
        last: Exception | None = None
        with self._lock:
            for attempt in range(self.retries + 1):
                if attempt:
                    self._drain()
                try:
                    return once(self._clock() + self.reply_timeout_s)
                except (DeviceTimeout, _Garbage) as e:
                    last = e
                except DeviceError:
                    self._emergency_off()
                    raise
                except OSError as e:  # serial.SerialException is an OSError: port vanished
                    self._emergency_off()
                    raise DeviceError(f"{self.name}: port failed during {what}: {e} "
                                      "(device unplugged?)") from e
            self._emergency_off()
            if isinstance(last, DeviceTimeout):
                raise DeviceTimeout(f"{last} after {self.retries + 1} attempts") from last
            raise DeviceError(f"{self.name}: garbage reply after {self.retries + 1} attempts: "
                              f"{last}") from last

    def _drain(self) -> None:
        self._buf.clear()
        try:
            self._t.reset_input_buffer()
        except (OSError, AttributeError):
            pass

    def _emergency_off(self) -> None:
        """Best effort, never raises, never waits for a reply: the firmware watchdog backs it."""
        self._laser_on = False
        self._keepalive_stop.set()
        try:
            self._t.write(self._laser_off_bytes())
        except Exception:  # noqa: BLE001 - the port may be gone; nothing else to do
            pass

    def _laser_off_bytes(self) -> bytes:
        raise NotImplementedError

    def _ping(self) -> None:
        raise NotImplementedError

    def _start_keepalive(self) -> None:
        """A fresh heartbeat thread with its own stop event (an old one may still be winding
        down after a quick off/on: it must not take the new one's place)."""
        old = self._keepalive_stop
        if self._keepalive_thread is not None and self._keepalive_thread.is_alive() \
                and not old.is_set():
            return
        old.set()
        stop = self._keepalive_stop = threading.Event()

        def run() -> None:
            while not stop.wait(self.keepalive_s):
                if not self._laser_on or self._closed:
                    return
                try:
                    self._ping()
                except Exception:  # noqa: BLE001 - _transact already switched the laser off
                    return

        self._keepalive_thread = threading.Thread(target=run, name=f"{self.name}-keepalive",
                                                  daemon=True)
        self._keepalive_thread.start()

    def _stop_keepalive(self) -> None:
        self._keepalive_stop.set()
        th = self._keepalive_thread
        if th is not None and th is not threading.current_thread():
            th.join(timeout=2 * self.keepalive_s + self.reply_timeout_s * (self.retries + 1))
        self._keepalive_thread = None

    # -- public -----------------------------------------------------------------------------
    @property
    def laser_is_on(self) -> bool:
        return self._laser_on

    def close(self) -> None:
        """Laser off (best effort), stop the keepalive, close the port. Idempotent."""
        if self._closed:
            return
        self._stop_keepalive()
        try:
            try:
                self.laser(False)
            except Exception:  # noqa: BLE001 - still closing; the watchdog backs it up
                self._emergency_off()
        finally:
            self._closed = True
            try:
                self._t.close()
            except Exception:  # noqa: BLE001
                pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class AsciiPanTilt(_Driver):
    """Driver for the wbtm ASCII protocol (``docs/protocol.md``; Arduino sketch in
    ``docs/firmware``). Call :meth:`connect` once (waits for the ready banner)."""

    def __init__(self, transport: Transport, *, ready_timeout_s: float = 3.0, **kw) -> None:
        super().__init__(transport, **kw)
        self.ready_timeout_s = float(ready_timeout_s)

    def connect(self) -> AsciiPanTilt:
        """Wait for ``READY WBPT 1`` (the board resets when the port opens); boot noise before
        the banner is skipped. If no banner comes within ``ready_timeout_s`` (a board that does
        not reset on open, or a banner lost to the port's input flush), one ``H`` probe is
        sent; an ``OK`` counts as ready. Otherwise :class:`DeviceTimeout`."""
        deadline = self._clock() + self.ready_timeout_s
        with self._lock:
            while True:
                try:
                    reply = self._read_until(ca.decode_reply, deadline, "ready banner")
                except _Garbage:
                    continue
                except DeviceTimeout as e:
                    try:
                        self._drain()
                        self._t.write(ca.encode_command(ca.Ping()))
                        probe = self._read_until(ca.decode_reply,
                                                 self._clock() + self.reply_timeout_s, "probe")
                    except (DeviceTimeout, _Garbage, OSError):
                        probe = None
                    if isinstance(probe, ca.Ok):
                        return self
                    raise DeviceTimeout(f"{self.name}: no ready banner within "
                                        f"{self.ready_timeout_s} s and no reply to a probe "
                                        "(wrong port, baud rate or firmware?)") from e
                except OSError as e:
                    raise DeviceError(f"{self.name}: port failed while waiting for the banner: "
                                      f"{e}") from e
                if isinstance(reply, ca.Ready):
                    if reply.version != ca.VERSION:
                        raise DeviceError(f"{self.name}: firmware speaks protocol version "
                                          f"{reply.version}, expected {ca.VERSION}")
                    return self

    def _request(self, cmd: ca.Command, expect: type) -> ca.Reply:
        what = ca.encode_command(cmd).decode().strip()

        def once(deadline: float):
            self._t.write(ca.encode_command(cmd))
            reply = self._read_until(ca.decode_reply, deadline, repr(what))
            if isinstance(reply, ca.Error):
                raise DeviceError(f"{self.name}: device refused {what!r}: ERR {reply.code} "
                                  f"{reply.text}")
            if not isinstance(reply, expect):
                raise _Garbage(f"{what!r}: expected {expect.__name__}, found {reply!r}")
            return reply

        return self._transact(repr(what), once)

    def _laser_off_bytes(self) -> bytes:
        return ca.encode_command(ca.SetLaser(False))

    def _ping(self) -> None:
        self._request(ca.Ping(), ca.Ok)

    def move_to(self, pan_deg: float, tilt_deg: float) -> None:
        self._request(ca.Move(ca.deg_to_cdeg(pan_deg), ca.deg_to_cdeg(tilt_deg)), ca.Ok)

    def status(self) -> ca.Position:
        return self._request(ca.QueryPosition(), ca.Position)

    def position(self) -> tuple[float, float]:
        p = self.status()
        return ca.cdeg_to_deg(p.pan_cdeg), ca.cdeg_to_deg(p.tilt_cdeg)

    def laser(self, on: bool) -> None:
        if on:
            self._request(ca.SetLaser(True), ca.Ok)
            self._laser_on = True
            self._start_keepalive()
        else:
            self._laser_on = False
            self._keepalive_stop.set()
            self._request(ca.SetLaser(False), ca.Ok)


class MaestroPanTilt(_Driver):
    """Driver for a Pololu Maestro: pan/tilt servos on two channels, the laser on a third one
    configured as a digital output. Moves and laser switches are confirmed with Get Errors /
    Get Position, so every request has a reply and a dead device is noticed."""

    def __init__(self, transport: Transport, *, pan_channel: int = 0, tilt_channel: int = 1,
                 laser_channel: int = 2, pan_center_us: float = 1500.0,
                 pan_us_per_deg: float = 10.0, tilt_center_us: float = 1500.0,
                 tilt_us_per_deg: float = 10.0, **kw) -> None:
        super().__init__(transport, **kw)
        self.channels = (pan_channel, tilt_channel, laser_channel)
        self.pan_map = (pan_center_us, pan_us_per_deg)
        self.tilt_map = (tilt_center_us, tilt_us_per_deg)

    def connect(self) -> MaestroPanTilt:
        """Read (and so clear) the error register; raises if the Maestro does not answer."""
        self._errors()
        return self

    def _u16(self, request: bytes, what: str, check: Callable[[int], bool]) -> int:
        def once(deadline: float) -> int:
            self._t.write(request)
            v = self._read_until(cm.decode_u16, deadline, what)
            if self._buf or (getattr(self._t, "in_waiting", 0) or 0):
                raise _Garbage(f"{what}: extra bytes after the reply")
            if not check(v):
                raise _Garbage(f"{what}: implausible value {v}")
            return v

        return self._transact(what, once)

    def _errors(self) -> int:
        v = self._u16(cm.encode_get_errors(), "Get Errors", lambda v: v < 0x0200)
        # bits 0-2: serial signal/overrun/RX-full; 3 CRC; 4 protocol; 5 serial timeout;
        # 6-8: script errors. A serial timeout means the laser channel went to its home (low).
        if v & 0x0020:
            self._laser_on = False
        if v & ~0x0020:
            self._emergency_off()
            raise DeviceError(f"{self.name}: Maestro reports error bits 0x{v:04X}")
        return v

    def _laser_off_bytes(self) -> bytes:
        return cm.encode_set_target(self.channels[2], cm.OUTPUT_LOW)

    def _ping(self) -> None:
        self._errors()

    def move_to(self, pan_deg: float, tilt_deg: float) -> None:
        pan = cm.angle_to_target(pan_deg, *self.pan_map)
        tilt = cm.angle_to_target(tilt_deg, *self.tilt_map)
        with self._lock:
            try:
                self._t.write(cm.encode_set_target(self.channels[0], pan)
                              + cm.encode_set_target(self.channels[1], tilt))
            except OSError as e:
                self._emergency_off()
                raise DeviceError(f"{self.name}: port failed during Set Target: {e}") from e
            self._errors()

    def _get_position(self, channel: int) -> int:
        return self._u16(cm.encode_get_position(channel), f"Get Position {channel}",
                         lambda v: v <= cm.MAX_TARGET)

    def position(self) -> tuple[float, float]:
        with self._lock:
            pan = self._get_position(self.channels[0])
            tilt = self._get_position(self.channels[1])
        return cm.target_to_angle(pan, *self.pan_map), cm.target_to_angle(tilt, *self.tilt_map)

    def laser(self, on: bool) -> None:
        target = cm.OUTPUT_HIGH if on else cm.OUTPUT_LOW
        with self._lock:
            if not on:
                self._laser_on = False
                self._keepalive_stop.set()
            try:
                self._t.write(cm.encode_set_target(self.channels[2], target))
            except OSError as e:
                self._emergency_off()
                raise DeviceError(f"{self.name}: port failed during laser switch: {e}") from e
            found = self._get_position(self.channels[2])
            if (found >= 6000) != on:
                self._emergency_off()
                raise DeviceError(f"{self.name}: laser channel {self.channels[2]} reads {found}, "
                                  f"expected {'high' if on else 'low'}")
            if on:
                self._laser_on = True
                self._start_keepalive()


def register_ptsim() -> None:
    """Make ``serial.serial_for_url`` know the ``ptsim://`` scheme (idempotent)."""
    import serial

    if "wbtm.runtime" not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append("wbtm.runtime")


def open_pantilt(spec: DeviceSpec, transport: Transport | None = None,
                 clock: Callable[[], float] = time.monotonic) -> AsciiPanTilt | MaestroPanTilt:
    """Open the device named by ``spec.serial_url`` (or use ``transport``) and connect.

    Raises :class:`DeviceError` / :class:`DeviceTimeout` naming the URL on failure; the port is
    closed again in that case.
    """
    spec.validate()
    if transport is None:
        import serial

        register_ptsim()
        url = spec.serial_url
        if url.startswith("ptsim://") and "protocol=" not in url:
            url += ("&" if "?" in url else "?") + f"protocol={spec.protocol}"
        try:
            transport = serial.serial_for_url(url, baudrate=spec.baudrate,
                                              timeout=spec.reply_timeout_s)
        except (OSError, ValueError) as e:
            raise DeviceError(f"runtime.device.serial_url={spec.serial_url!r}: cannot open: "
                              f"{e}") from e
    common = dict(name=spec.serial_url, reply_timeout_s=spec.reply_timeout_s,
                  retries=spec.retries, keepalive_s=spec.keepalive_s, clock=clock)
    if spec.protocol == "ascii":
        dev: AsciiPanTilt | MaestroPanTilt = AsciiPanTilt(
            transport, ready_timeout_s=spec.ready_timeout_s, **common)
    else:
        dev = MaestroPanTilt(transport, pan_channel=spec.pan_channel,
                             tilt_channel=spec.tilt_channel, laser_channel=spec.laser_channel,
                             pan_center_us=spec.pan_center_us,
                             pan_us_per_deg=spec.pan_us_per_deg,
                             tilt_center_us=spec.tilt_center_us,
                             tilt_us_per_deg=spec.tilt_us_per_deg, **common)
    try:
        dev.connect()
    except BaseException:
        try:
            transport.close()
        except Exception:  # noqa: BLE001
            pass
        raise
    return dev
