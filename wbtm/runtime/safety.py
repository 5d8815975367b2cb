"""Software safety around any :class:`PanTilt`: limits, laser on-time, eye-safety interlock,
and the laser off on every exit path.

:class:`SafePanTilt` wraps a driver: angles outside the limits are clamped (or refused), moves
are rate limited, the laser switches itself off after ``max_laser_on_s``, and the interlock never
turns the laser on, or moves it while on, when the beam would pass within ``head_cone_deg`` (plus
the head's angular radius) of a tracked person's head. Heads come from the Kinect bodies via
:meth:`SafePanTilt.update_bodies`; the beam from the configured :class:`RigGeometry`.
:func:`laser_guard` turns SIGTERM into :class:`Terminated` and switches the laser off on any
exception, Ctrl-C or SIGTERM.

This module must not encode bytes or open ports.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from wbtm.data.camera import KinectCamera
from wbtm.runtime.devices import PanTilt
from wbtm.runtime.errors import InterlockError, SafetyError, Terminated
from wbtm.runtime.geometry import RigGeometry

__all__ = ["SafetySpec", "SafePanTilt", "beam_clearance_deg", "heads_from_bodies",
           "laser_guard", "HEAD"]

HEAD = 3  # Kinect v2 JointType.Head


@dataclass(frozen=True)
class SafetySpec:
    """Config group ``runtime.safety``.

    ``clamp``: clamp out-of-range angles (True) or refuse them with :class:`SafetyError`;
    ``max_speed_deg_s``: commanded slew rate; ``max_laser_on_s``: longest continuous on-time;
    ``head_cone_deg`` + ``head_radius_m``: the interlock's keep-out around each head;
    ``heads_stale_s``: bodies older than this count as unknown, and with
    ``require_fresh_bodies`` the laser is then refused.
    """

    pan_limits: tuple[float, float] = (-60.0, 60.0)
    tilt_limits: tuple[float, float] = (-30.0, 30.0)
    clamp: bool = True
    max_speed_deg_s: float = 120.0
    speed_segment_s: float = 0.02
    max_laser_on_s: float = 15.0
    head_cone_deg: float = 10.0
    head_radius_m: float = 0.15
    interlock_step_deg: float = 0.5
    heads_stale_s: float = 1.0
    require_fresh_bodies: bool = False
    geometry: RigGeometry = field(default_factory=RigGeometry)

    def __post_init__(self) -> None:
        for name in ("pan_limits", "tilt_limits"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 2:
                raise ValueError(f"runtime.safety.{name}: expected (low, high), found {v}")
            object.__setattr__(self, name, v)

    def validate(self) -> SafetySpec:
        for name in ("pan_limits", "tilt_limits"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"runtime.safety.{name}: expected (low, high) with low < high, "
                                 f"found {(lo, hi)}")
        for name in ("max_speed_deg_s", "max_laser_on_s", "speed_segment_s",
                     "interlock_step_deg", "heads_stale_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"runtime.safety.{name}: expected > 0, found "
                                 f"{getattr(self, name)!r}")
        if not 0 <= self.head_cone_deg < 90 or self.head_radius_m < 0:
            raise ValueError(f"runtime.safety: expected 0 <= head_cone_deg < 90 and "
                             f"head_radius_m >= 0, found {self.head_cone_deg}, "
                             f"{self.head_radius_m}")
        return self


def heads_from_bodies(bodies: np.ndarray, camera: KinectCamera | None = None) -> np.ndarray:
    """(6, 25, 3) camera-space bodies (NaN untracked) -> (N, 3) heads in the colour frame."""
    b = np.asarray(bodies, dtype=np.float64)
    if b.ndim != 3 or b.shape[1:] != (25, 3):
        raise ValueError(f"bodies: expected (6, 25, 3), found {b.shape}")
    heads = b[:, HEAD]
    heads = heads[np.isfinite(heads).all(axis=1)]
    cam = camera or KinectCamera()
    r = np.asarray(cam.rotation).reshape(3, 3)
    return heads @ r.T + np.asarray(cam.translation)


def beam_clearance_deg(origin: np.ndarray, direction: np.ndarray, heads: np.ndarray,
                       head_radius_m: float = 0.15) -> float:
    """Smallest angle (degrees) between the beam and any head's edge; +inf without heads.

    A head's edge is its centre's angle minus its angular radius ``asin(r / distance)``; a head
    behind the aperture still counts (angle > 90 deg), and 0 when the aperture is in the head.
    """
    h = np.asarray(heads, dtype=np.float64).reshape(-1, 3)
    if len(h) == 0:
        return math.inf
    v = h - origin
    dist = np.linalg.norm(v, axis=1)
    cos = np.clip((v @ direction) / np.maximum(dist, 1e-9), -1.0, 1.0)
    ang = np.degrees(np.arccos(cos))
    rad = np.degrees(np.arcsin(np.clip(head_radius_m / np.maximum(dist, 1e-9), 0.0, 1.0)))
    return float(np.maximum(ang - rad, 0.0).min())


class SafePanTilt:
    """A :class:`PanTilt` that enforces :class:`SafetySpec` around another one.

    ``clock``/``sleep`` are injectable for tests; the on-time limit runs on a timer thread.
    ``events`` logs ``(time, what, detail)`` for refusals, clamps and automatic laser-offs.
    """

    def __init__(self, device: PanTilt, spec: SafetySpec = SafetySpec(),
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.device = device
        self.spec = spec.validate()
        self._clock, self._sleep = clock, sleep
        self._lock = threading.RLock()
        self._laser = False
        self._on_since: float | None = None
        self._timer: threading.Timer | None = None
        self._heads = np.zeros((0, 3))
        self._heads_time: float | None = None
        self._commanded: tuple[float, float] | None = None
        self._locked: str | None = None
        self.events: list[tuple[float, str, str]] = []

    # -- interlock --------------------------------------------------------------------------
    def update_heads(self, heads: np.ndarray) -> None:
        """New tracked heads (N, 3) in the Kinect colour frame; if the beam is on and now too
        close to one, the laser goes off at once."""
        with self._lock:
            self._heads = np.asarray(heads, dtype=np.float64).reshape(-1, 3)
            self._heads_time = self._clock()
            if self._laser and self._commanded is not None:
                c = self._clearance(*self._commanded)
                if c < self.spec.head_cone_deg:
                    self._off(f"interlock: a head came within {c:.1f} deg of the beam")

    def update_bodies(self, bodies: np.ndarray, camera: KinectCamera | None = None) -> None:
        """Same as :meth:`update_heads` from (6, 25, 3) camera-space bodies."""
        self.update_heads(heads_from_bodies(bodies, camera))

    def _clearance(self, pan: float, tilt: float) -> float:
        o, d = self.spec.geometry.beam(pan, tilt)
        return beam_clearance_deg(o, d, self._heads, self.spec.head_radius_m)

    def _check_beam(self, poses: list[tuple[float, float]], what: str) -> None:
        if self.spec.require_fresh_bodies and (
                self._heads_time is None
                or self._clock() - self._heads_time > self.spec.heads_stale_s):
            raise InterlockError(f"{what}: no fresh body tracking (older than "
                                 f"{self.spec.heads_stale_s} s); laser refused")
        for p in poses:
            c = self._clearance(*p)
            if c < self.spec.head_cone_deg:
                raise InterlockError(f"{what}: the beam at pan {p[0]:.2f}, tilt {p[1]:.2f} deg "
                                     f"passes {c:.1f} deg from a head (limit "
                                     f"{self.spec.head_cone_deg} deg)")

    # -- limits -----------------------------------------------------------------------------
    def _limit(self, pan: float, tilt: float) -> tuple[float, float]:
        (plo, phi), (tlo, thi) = self.spec.pan_limits, self.spec.tilt_limits
        if not (math.isfinite(pan) and math.isfinite(tilt)):
            raise SafetyError(f"move_to: angles must be finite, found {pan}, {tilt}")
        if plo <= pan <= phi and tlo <= tilt <= thi:
            return pan, tilt
        if not self.spec.clamp:
            raise SafetyError(f"move_to: ({pan:.2f}, {tilt:.2f}) deg is outside the limits pan "
                              f"{self.spec.pan_limits}, tilt {self.spec.tilt_limits}")
        c = (min(max(pan, plo), phi), min(max(tilt, tlo), thi))
        self.events.append((self._clock(), "clamp", f"({pan:.2f}, {tilt:.2f}) -> {c}"))
        return c

    # -- PanTilt ----------------------------------------------------------------------------
    def position(self) -> tuple[float, float]:
        p = self.device.position()
        if self._commanded is None:
            self._commanded = p
        return p

    def move_to(self, pan_deg: float, tilt_deg: float) -> None:
        """Move within limits at most ``max_speed_deg_s``, in segments; refused (laser off) if
        the laser is on and the beam would sweep past a head on the way."""
        with self._lock:
            target = self._limit(float(pan_deg), float(tilt_deg))
            start = self._commanded if self._commanded is not None else self.position()
            dist = max(abs(target[0] - start[0]), abs(target[1] - start[1]))
            n = max(1, math.ceil(dist / (self.spec.max_speed_deg_s * self.spec.speed_segment_s)))
            path = [(start[0] + (target[0] - start[0]) * k / n,
                     start[1] + (target[1] - start[1]) * k / n) for k in range(1, n + 1)]
            if self._laser:
                m = max(1, math.ceil(dist / self.spec.interlock_step_deg))
                sweep = [(start[0] + (target[0] - start[0]) * k / m,
                          start[1] + (target[1] - start[1]) * k / m) for k in range(m + 1)]
                try:
                    self._check_beam(sweep, "move_to with the laser on")
                except InterlockError:
                    self._off("interlock refused a move with the laser on")
                    raise
            try:
                for k, p in enumerate(path):
                    if k:
                        self._sleep(self.spec.speed_segment_s)
                    self.device.move_to(*p)
                    self._commanded = p
                    self._check_on_time()
            except BaseException:
                self._off("exception during move")
                raise

    def laser(self, on: bool) -> None:
        with self._lock:
            if not on:
                self._off(None)
                return
            if self._locked is not None:
                raise SafetyError(f"laser on refused: locked out ({self._locked})")
            pose = self._commanded if self._commanded is not None else self.position()
            try:
                self._check_beam([pose], "laser on")
            except InterlockError:
                self._off("interlock refused laser on")
                raise
            if not self._laser:
                self._on_since = self._clock()
            try:
                self.device.laser(True)
            except BaseException:
                self._off("exception while switching on")
                raise
            self._laser = True
            self._start_timer()

    def _start_timer(self) -> None:
        if self._timer is not None:
            return
        remaining = self.spec.max_laser_on_s - (self._clock() - (self._on_since or 0))
        self._timer = threading.Timer(max(0.0, remaining), self._timeout)
        self._timer.daemon = True
        self._timer.start()

    def _timeout(self) -> None:
        with self._lock:
            self._timer = None
            if self._laser:
                self._off(f"laser on longer than max_laser_on_s={self.spec.max_laser_on_s}")

    def _check_on_time(self) -> None:
        if self._laser and self._on_since is not None and \
                self._clock() - self._on_since >= self.spec.max_laser_on_s:
            self._off(f"laser on longer than max_laser_on_s={self.spec.max_laser_on_s}")

    def _off(self, why: str | None) -> None:
        """Laser off; never raises (used on failure paths)."""
        timer, self._timer = self._timer, None
        if timer is not None and timer is not threading.current_thread():
            timer.cancel()
        was = self._laser
        self._laser = False
        self._on_since = None
        if why is not None:
            self.events.append((self._clock(), "laser_off", why))
        try:
            self.device.laser(False)
        except Exception as e:  # noqa: BLE001 - the driver has already tried its emergency off
            self.events.append((self._clock(), "laser_off_failed", f"{e}"))
            if why is None and was:
                raise

    def lockout(self, reason: str) -> None:
        """Laser off, and every later ``laser(True)`` refused (shutdown, abort). Never raises."""
        self._locked = reason
        with self._lock:
            try:
                self._off(f"lockout: {reason}")
            except Exception:  # noqa: BLE001
                pass

    @property
    def laser_is_on(self) -> bool:
        with self._lock:
            self._check_on_time()
            return self._laser

    def close(self) -> None:
        with self._lock:
            try:
                self._off(None)
            except Exception:  # noqa: BLE001
                pass
            finally:
                self.device.close()

    def __enter__(self) -> SafePanTilt:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@contextlib.contextmanager
def laser_guard(device: PanTilt, handle_sigterm: bool = True) -> Iterator[PanTilt]:
    """``with laser_guard(dev):`` the laser is off when the block ends, however it ends, and a
    :class:`SafePanTilt` is locked out (no thread can switch it on again).

    With ``handle_sigterm`` (main thread only) SIGTERM raises :class:`Terminated` inside the
    block, so ``finally`` clauses run; the previous handler is restored afterwards.
    """
    previous = None
    installed = handle_sigterm and threading.current_thread() is threading.main_thread()
    if installed:
        def on_term(signum, frame):  # noqa: ARG001
            raise Terminated("SIGTERM")

        previous = signal.signal(signal.SIGTERM, on_term)
    try:
        yield device
    finally:
        try:
            lockout = getattr(device, "lockout", None)
            if callable(lockout):  # off, and no other thread may switch it on again
                lockout("laser_guard exited")
            else:
                device.laser(False)
        except Exception:  # noqa: BLE001 - the drivers have tried their emergency off
            pass
        if installed:
            signal.signal(signal.SIGTERM, previous)
