"""The rig simulator: a pan/tilt camera with a rigidly mounted laser looking at a scene.

A :class:`Scene` is a colour image, a depth map and an object label map, all in the Kinect
colour view (made procedurally by :func:`synthetic_scene`, or from a real colour + depth frame by
:func:`scene_from_frame`). :class:`RigSim` renders the pan/tilt camera's view of it (forward
splatting with a z-buffer, radial distortion, sensor noise) with the laser spot where the beam
hits the scene, and models hobby servos (slew rate, per-move angle error, gear scale error).
:class:`SimDevice` speaks the wbtm ASCII protocol or the Maestro compact protocol for a rig;
``ptsim://`` (``protocol_ptsim.py``) and :class:`SimServer` (``socket://``) expose it to the
drivers exactly like hardware.

This module must not import the drivers, the pointing code or ``serial``.
"""

from __future__ import annotations

import argparse
import math
import signal
import socket
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import cv2
import numpy as np

from wbtm.data.camera import Intrinsics, KinectCamera
from wbtm.runtime import codec_ascii as ca
from wbtm.runtime import codec_maestro as cm
from wbtm.runtime.errors import ProtocolError
from wbtm.runtime.geometry import RigGeometry

__all__ = ["Scene", "CameraModel", "ServoModel", "SimSpec", "RigSim", "SimDevice", "SimCamera",
           "SimServer", "synthetic_scene", "scene_from_frame", "register_rig", "get_rig",
           "unregister_rig", "rig_from_spec", "main"]

_OBJECT_NAMES = ("book", "monitor", "milk", "bowl", "kettle", "mug", "laptop", "box")


@dataclass(frozen=True, eq=False)
class Scene:
    """What the rig looks at, in the Kinect colour view at a reduced resolution.

    Attributes
    ----------
    image : (H, W, 3) uint8 RGB
    depth : (H, W) float32, metres along the colour camera's z; 0 where unknown
    labels : (H, W) int16, 0 background, i + 1 for object ``names[i]``
    intrinsics : Intrinsics of this view
    names : object names
    boxes : (len(names), 4) float64 ``(x0, y0, x1, y1)`` in this view's pixels
    """

    image: np.ndarray
    depth: np.ndarray
    labels: np.ndarray
    intrinsics: Intrinsics
    names: tuple[str, ...]
    boxes: np.ndarray

    def box(self, name: str) -> tuple[float, float, float, float]:
        if name not in self.names:
            raise KeyError(f"scene has no object {name!r}; it has {self.names}")
        return tuple(float(x) for x in self.boxes[self.names.index(name)])

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """``(points (N, 3) W metres, colours (N, 3) uint8)`` of every pixel with depth."""
        v, u = np.nonzero(self.depth > 0)
        pts = self.intrinsics.unproject(u, v, self.depth[v, u].astype(np.float64))
        return pts, self.image[v, u]


def _texture(rng: np.random.Generator, h: int, w: int, n_shapes: int, base=None) -> np.ndarray:
    img = np.empty((h, w, 3), np.uint8)
    img[:] = rng.integers(40, 220, 3) if base is None else base
    for _ in range(n_shapes):
        col = tuple(int(c) for c in rng.integers(0, 256, 3))
        kind = rng.integers(0, 4)
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        s = int(rng.integers(2, max(3, min(h, w) // 4)))
        if kind == 0:
            cv2.rectangle(img, (x, y), (x + s, y + int(rng.integers(2, s + 2))), col, -1)
        elif kind == 1:
            cv2.circle(img, (x, y), max(1, s // 2), col, -1)
        elif kind == 2:
            cv2.line(img, (x, y), (int(rng.integers(0, w)), int(rng.integers(0, h))), col,
                     int(rng.integers(1, 3)))
        else:
            txt = "".join(chr(int(c)) for c in rng.integers(65, 91, int(rng.integers(2, 5))))
            cv2.putText(img, txt, (x, y), cv2.FONT_HERSHEY_SIMPLEX, float(rng.uniform(0.3, 0.8)),
                        col, 1, cv2.LINE_AA)
    return img


def synthetic_scene(seed: int = 0, width: int = 480, n_objects: int = 4,
                    camera: KinectCamera | None = None) -> Scene:
    """A textured room (slanted back wall, floor) with ``n_objects`` box-like objects at
    1.3-2.4 m, seen by the Kinect colour camera resized to ``width`` pixels wide."""
    if not 1 <= n_objects <= len(_OBJECT_NAMES):
        raise ValueError(f"n_objects: expected 1..{len(_OBJECT_NAMES)}, found {n_objects}")
    rng = np.random.default_rng(seed)
    cam = camera or KinectCamera()
    height = int(round(width * cam.color.height / cam.color.width))
    intr = cam.color.scaled(width, height)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    wall = 3.2 + 0.4 * (u / width - 0.5)
    yn = (intr.cy - v) / intr.fy
    with np.errstate(divide="ignore"):
        floor = np.where(yn < -1e-3, -1.1 / yn, np.inf)
    depth = np.minimum(wall, floor).astype(np.float32)
    image = _texture(rng, height, width, 260)
    floor_tex = _texture(rng, height, width, 150)
    image[floor < wall] = floor_tex[floor < wall]
    labels = np.zeros((height, width), np.int16)
    boxes = []
    names = tuple(_OBJECT_NAMES[i] for i in rng.permutation(len(_OBJECT_NAMES))[:n_objects])
    for k in range(n_objects):
        for _ in range(100):
            z = float(rng.uniform(1.3, 2.4))
            bw = float(rng.uniform(0.22, 0.40)) * intr.fx / z
            bh = float(rng.uniform(0.22, 0.40)) * intr.fy / z
            x0 = float(rng.uniform(0.2 * width, 0.8 * width - bw))
            y0 = float(rng.uniform(0.25 * height, 0.8 * height - bh))
            box = np.array([x0, y0, x0 + bw, y0 + bh])
            if all(box[0] > b[2] + 4 or box[2] < b[0] - 4 or box[1] > b[3] + 4
                   or box[3] < b[1] - 4 for b in boxes):
                break
        xi0, yi0, xi1, yi1 = (int(round(c)) for c in box)
        image[yi0:yi1, xi0:xi1] = _texture(rng, yi1 - yi0, xi1 - xi0, 25)
        cv2.rectangle(image, (xi0, yi0), (xi1 - 1, yi1 - 1), (20, 20, 20), 1)
        depth[yi0:yi1, xi0:xi1] = z
        labels[yi0:yi1, xi0:xi1] = k + 1
        boxes.append(np.array([xi0, yi0, xi1, yi1], np.float64))
    return Scene(image, depth, labels, intr, names, np.array(boxes))


def scene_from_frame(rgb: np.ndarray, depth_mm: np.ndarray, boxes: Mapping[str, tuple],
                     camera: KinectCamera | None = None, width: int = 480) -> Scene:
    """A real Kinect frame re-projected: depth (424, 512) uint16 mm moved into the colour view,
    ``rgb`` (H, W, 3) uint8 at the camera's colour resolution, ``boxes`` name -> colour box."""
    cam = camera or KinectCamera()
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"rgb: expected (H, W, 3) uint8, found {rgb.shape} {rgb.dtype}")
    cam = cam.resized(color_size=(rgb.shape[1], rgb.shape[0]))
    height = int(round(width * rgb.shape[0] / rgb.shape[1]))
    intr = cam.color.scaled(width, height)
    pts = cam.point_cloud(depth_mm).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    r = np.asarray(cam.rotation).reshape(3, 3)
    pc = pts @ r.T + np.asarray(cam.translation)
    uv = intr.project(pc)
    ok = np.isfinite(uv).all(axis=1)
    iu, iv = np.floor(uv[ok, 0]).astype(int), np.floor(uv[ok, 1]).astype(int)
    z = pc[ok, 2]
    inside = (iu >= 0) & (iu < width) & (iv >= 0) & (iv < height)
    iu, iv, z = iu[inside], iv[inside], z[inside]
    depth = np.full(height * width, np.inf)
    np.minimum.at(depth, iv * width + iu, z)
    depth = depth.reshape(height, width)
    depth[~np.isfinite(depth)] = 0
    hole = depth == 0
    if hole.any() and not hole.all():
        # splatting gaps, depth holes and the colour view's margins the depth camera does not
        # cover: the nearest known depth (so the beam always meets a surface there)
        from scipy.ndimage import distance_transform_edt

        _, (iy, ix) = distance_transform_edt(hole, return_indices=True)
        depth = depth[iy, ix]
    image = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
    labels = np.zeros((height, width), np.int16)
    names = tuple(boxes)
    sx, sy = width / rgb.shape[1], height / rgb.shape[0]
    out = []
    for k, name in enumerate(names):
        x0, y0, x1, y1 = (float(c) for c in boxes[name])
        b = np.array([x0 * sx, y0 * sy, x1 * sx, y1 * sy])
        labels[int(b[1]):int(math.ceil(b[3])), int(b[0]):int(math.ceil(b[2]))] = k + 1
        out.append(b)
    return Scene(image, depth.astype(np.float32), labels, intr, names,
                 np.array(out).reshape(-1, 4))


@dataclass(frozen=True)
class CameraModel:
    """The pan/tilt camera: pixels, horizontal field of view, radial distortion ``k1``
    (normalised coordinates), sensor noise sigma in grey levels, exposure (scene brightness
    factor: laser-pointing setups run the camera under-exposed so the spot does not saturate)."""

    width: int = 320
    height: int = 240
    hfov_deg: float = 60.0
    k1: float = -0.08
    noise_sigma: float = 2.0
    exposure: float = 0.75

    def intrinsics(self) -> Intrinsics:
        fx = (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)
        return Intrinsics(fx, fx, (self.width - 1) / 2, (self.height - 1) / 2, self.width,
                          self.height)


@dataclass(frozen=True)
class ServoModel:
    """Hobby servos: slew rate, mechanical limits, and what makes a move inexact: a random
    per-move angle error (deadband) and a gear scale error on both axes."""

    speed_deg_s: float = 400.0
    pan_limits: tuple[float, float] = (-90.0, 90.0)
    tilt_limits: tuple[float, float] = (-45.0, 45.0)
    error_sigma_deg: float = 0.25
    scale_error: float = 0.03

    def __post_init__(self) -> None:
        for name in ("pan_limits", "tilt_limits"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 2 or not v[0] < v[1]:
                raise ValueError(f"runtime.sim.servo.{name}: expected (low, high), found {v}")
            object.__setattr__(self, name, v)


@dataclass(frozen=True)
class SimSpec:
    """Config group ``runtime.sim``: the simulated rig behind ``ptsim://``."""

    seed: int = 0
    scene_width: int = 480
    n_objects: int = 4
    watchdog_ms: int = 1000
    camera: CameraModel = field(default_factory=CameraModel)
    servo: ServoModel = field(default_factory=ServoModel)
    geometry: RigGeometry = field(default_factory=RigGeometry)


class RigSim:
    """The physical rig: servos, the laser and the pan/tilt camera over a :class:`Scene`.

    ``clock`` gives seconds (servo slewing, the laser watchdog); ``events`` logs
    ``(time, what, value)`` for every command and watchdog trip.
    """

    def __init__(self, scene: Scene, geometry: RigGeometry | None = None,
                 camera: CameraModel | None = None, servo: ServoModel | None = None,
                 watchdog_s: float = 1.0, seed: int = 0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.scene = scene
        self.geometry = geometry or RigGeometry()
        self.camera = camera or CameraModel()
        self.servo = servo or ServoModel()
        self.watchdog_s = float(watchdog_s)
        self.clock = clock
        self._rng = np.random.default_rng(seed)
        pts, self._cols = scene.points()
        self._pts = pts.astype(np.float32)
        self._intr = self.camera.intrinsics()
        self._lock = threading.RLock()
        self._start = np.zeros(2)
        self._target = np.zeros(2)
        self._t0 = clock()
        self._error = np.zeros(2)
        self._laser = False
        self.last_command = clock()
        self.events: list[tuple[float, str, object]] = []

    def set_scene(self, scene: Scene) -> None:
        """Look at another scene (e.g. the latest Kinect frame re-projected)."""
        pts, cols = scene.points()
        with self._lock:
            self.scene = scene
            self._pts, self._cols = pts.astype(np.float32), cols

    # -- state ------------------------------------------------------------------------------
    def _slewed(self, now: float) -> tuple[np.ndarray, bool]:
        d = self._target - self._start
        dist = float(np.max(np.abs(d)))
        if dist == 0:
            return self._target.copy(), False
        frac = min(1.0, (now - self._t0) * self.servo.speed_deg_s / dist)
        return self._start + frac * d, frac < 1.0

    def touch(self) -> None:
        """A command arrived: feeds the watchdog."""
        with self._lock:
            self._check_watchdog()
            self.last_command = self.clock()

    def _check_watchdog(self) -> None:
        if self._laser and self.clock() - self.last_command > self.watchdog_s:
            self._laser = False
            self.events.append((self.clock(), "watchdog", False))

    def command_move(self, pan_deg: float, tilt_deg: float) -> None:
        with self._lock:
            now = self.clock()
            self._start, _ = self._slewed(now)
            lo = np.array([self.servo.pan_limits[0], self.servo.tilt_limits[0]])
            hi = np.array([self.servo.pan_limits[1], self.servo.tilt_limits[1]])
            self._target = np.clip([pan_deg, tilt_deg], lo, hi).astype(np.float64)
            self._t0 = now
            self._error = self._rng.normal(0.0, self.servo.error_sigma_deg, 2)
            self.events.append((now, "move", (float(pan_deg), float(tilt_deg))))

    def set_laser(self, on: bool) -> None:
        with self._lock:
            self._laser = bool(on)
            self.events.append((self.clock(), "laser", bool(on)))

    @property
    def laser_on(self) -> bool:
        with self._lock:
            self._check_watchdog()
            return self._laser

    def reported_position(self) -> tuple[float, float, bool]:
        """What the firmware reports: the commanded, slewed position (no feedback)."""
        with self._lock:
            p, moving = self._slewed(self.clock())
            return float(p[0]), float(p[1]), moving

    def true_angles(self) -> tuple[float, float]:
        """The physical angles: the slewed command with gear scale and per-move error."""
        with self._lock:
            p, _ = self._slewed(self.clock())
            return tuple(float(x) for x in p * (1.0 + self.servo.scale_error) + self._error)

    # -- optics -----------------------------------------------------------------------------
    def _project(self, pts: np.ndarray, r: np.ndarray, c: np.ndarray):
        pc = (pts - c.astype(pts.dtype)) @ r.astype(pts.dtype)
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xn, yn = -pc[:, 0] / z, -pc[:, 1] / z
        f = 1.0 + self.camera.k1 * (xn * xn + yn * yn)
        i = self._intr
        return i.cx + i.fx * xn * f, i.cy + i.fy * yn * f, z

    def laser_hit(self) -> tuple[np.ndarray | None, int]:
        """Where the beam meets the scene (``W`` point or None) and the label there."""
        pan, tilt = self.true_angles()
        o, d = self.geometry.beam(pan, tilt)
        t = np.arange(0.05, 8.0, 0.004)
        p = o + t[:, None] * d
        s = self.scene
        uv = s.intrinsics.project(p)
        h, w = s.depth.shape
        ok = np.isfinite(uv).all(axis=1)
        iu = np.full(len(t), -1)
        iv = np.full(len(t), -1)
        iu[ok] = np.floor(uv[ok, 0] + 0.5).astype(int)
        iv[ok] = np.floor(uv[ok, 1] + 0.5).astype(int)
        ok &= (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
        surf = np.zeros(len(t))
        surf[ok] = s.depth[iv[ok], iu[ok]]
        hit = np.nonzero(ok & (surf > 0) & (p[:, 2] >= surf))[0]
        if len(hit) == 0:
            # beyond what the Kinect saw: a backdrop at the scene's far depth, so the spot
            # stays visible (label 0) instead of vanishing
            if d[2] <= 1e-6:
                return None, 0
            far = float(s.depth.max())
            return o + (far - o[2]) / d[2] * d, 0
        k = hit[0]
        return p[k], int(s.labels[iv[k], iu[k]])

    def render(self, laser: bool | None = None) -> np.ndarray:
        """The pan/tilt camera's image (H, W, 3) uint8 RGB, with the spot if the laser is on."""
        cam = self.camera
        pan, tilt = self.true_angles()
        r, c = self.geometry.camera_pose(pan, tilt)
        u, v, z = self._project(self._pts, r, c)
        ok = (z > 0.05) & (u > -1) & (u < cam.width) & (v > -1) & (v < cam.height)
        u, v, z, col = u[ok], v[ok], z[ok], self._cols[ok]
        order = np.argsort(z, kind="stable")
        u, v, z, col = u[order], v[order], z[order], col[order]
        iu0, iv0 = np.floor(u).astype(np.int32), np.floor(v).astype(np.int32)
        n_pix = cam.height * cam.width
        # 2 x 2 splat; rows stay in near-to-far order, so np.unique's first hit is the nearest
        idx = np.empty((len(u), 4), np.int32)
        for k, (du, dv) in enumerate(((0, 0), (1, 0), (0, 1), (1, 1))):
            iu, iv = iu0 + du, iv0 + dv
            m = (iu >= 0) & (iu < cam.width) & (iv >= 0) & (iv < cam.height)
            idx[:, k] = np.where(m, iv * cam.width + iu, n_pix)
        uniq, first = np.unique(idx.ravel(), return_index=True)
        keep = uniq < n_pix
        uniq, src = uniq[keep], first[keep] // 4
        img = np.full((cam.height * cam.width, 3), 90.0)
        zbuf = np.full(cam.height * cam.width, np.inf)
        img[uniq] = col[src]
        zbuf[uniq] = z[src]
        img = cv2.GaussianBlur(img.reshape(cam.height, cam.width, 3).astype(np.float32), (3, 3),
                               0.6) * cam.exposure
        on = self.laser_on if laser is None else laser
        if on:
            p, _ = self.laser_hit()
            if p is not None:
                su, sv, sz = self._project(p[None, :].astype(np.float64), r, c)
                su, sv, sz = float(su[0]), float(sv[0]), float(sz[0])
                iu, iv = int(round(su)), int(round(sv))
                # visible unless something clearly nearer covers it (splats are coarse far away)
                if sz > 0 and 0 <= iu < cam.width and 0 <= iv < cam.height and \
                        zbuf[iv * cam.width + iu] >= sz - max(0.05, 0.04 * sz):
                    yy, xx = np.mgrid[0:cam.height, 0:cam.width]
                    g = np.exp(-((xx - su) ** 2 + (yy - sv) ** 2) / (2 * 1.6 ** 2))
                    img += g[..., None] * np.array([230.0, 110.0, 100.0], np.float32)
        img += self._rng.normal(0.0, cam.noise_sigma, img.shape).astype(np.float32)
        return np.clip(img, 0, 255).astype(np.uint8)

    def spot_pixel(self) -> tuple[float, float] | None:
        """Ground truth: where the laser spot is in the camera image (None if it hits nothing)."""
        p, _ = self.laser_hit()
        if p is None:
            return None
        r, c = self.geometry.camera_pose(*self.true_angles())
        su, sv, _ = self._project(p[None, :], r, c)
        return float(su[0]), float(sv[0])


class SimCamera:
    """The pan/tilt camera of a :class:`RigSim` as a ``Camera`` (``grab() -> RGB image``)."""

    def __init__(self, rig: RigSim) -> None:
        self.rig = rig

    def grab(self) -> np.ndarray:
        return self.rig.render()

    def close(self) -> None:
        pass


class SimDevice:
    """The firmware of a simulated rig: bytes in, reply bytes out.

    ``protocol="ascii"`` behaves like ``docs/firmware/watchbot_pantilt``; ``"maestro"`` like a
    Maestro with servos on ``pan_channel``/``tilt_channel`` and the laser as a digital output on
    ``laser_channel`` (``us = center_us + deg * us_per_deg``; a serial timeout turns it low).
    """

    def __init__(self, rig: RigSim, protocol: str = "ascii", pan_channel: int = 0,
                 tilt_channel: int = 1, laser_channel: int = 2, center_us: float = 1500.0,
                 us_per_deg: float = 10.0) -> None:
        if protocol not in ("ascii", "maestro"):
            raise ValueError(f"protocol: expected 'ascii' or 'maestro', found {protocol!r}")
        self.rig = rig
        self.protocol = protocol
        self.channels = (pan_channel, tilt_channel, laser_channel)
        self.map = (center_us, us_per_deg)
        self._in = bytearray()
        self._targets = [0] * (cm.MAX_CHANNEL + 1)
        self._errors = 0
        self._discard = False
        self.received: list[object] = []

    def banner(self) -> bytes:
        """Bytes sent on reset (the Arduino resets when the port opens)."""
        return ca.encode_reply(ca.Ready(ca.VERSION)) if self.protocol == "ascii" else b""

    def feed(self, data: bytes) -> bytes:
        self._in += data
        out = bytearray()
        while self._in:
            if self._discard:  # rest of an overlong line: dropped without a reply
                end = self._in.find(b"\n")
                if end < 0:
                    self._in.clear()
                    break
                del self._in[:end + 1]
                self._discard = False
                continue
            try:
                if self.protocol == "ascii":
                    cmd, n = ca.decode_command(bytes(self._in))
                else:
                    cmd, n = cm.decode_command(bytes(self._in))
            except ProtocolError as e:
                line = bytes(self._in[:max(1, e.consumed)])
                del self._in[:max(1, e.consumed)]
                self.rig.touch()
                if self.protocol == "ascii":
                    out += ca.encode_reply(self._ascii_error(line, str(e)))
                else:
                    self._errors |= 0x0010
                continue
            if cmd is None:
                break
            del self._in[:n]
            self.received.append(cmd)
            self.rig.touch()
            out += self._ascii(cmd) if self.protocol == "ascii" else self._maestro(cmd)
        return bytes(out)

    def _ascii_error(self, line: bytes, why: str) -> ca.Error:
        """The firmware's error codes (docs/protocol.md)."""
        if not line.endswith(b"\n"):
            self._discard = True
            return ca.Error(ca.ERR_OVERLONG, "overlong")
        if line[:1] in (b"M", b"L", b"P", b"H"):
            if "range" in why:
                return ca.Error(ca.ERR_RANGE, "range")
            return ca.Error(ca.ERR_ARGUMENT, "argument")
        return ca.Error(ca.ERR_UNKNOWN, "unknown")

    def _ascii(self, cmd: ca.Command) -> bytes:
        rig = self.rig
        if isinstance(cmd, ca.Move):
            pan, tilt = cmd.pan_cdeg / 100, cmd.tilt_cdeg / 100
            lp, lt = rig.servo.pan_limits, rig.servo.tilt_limits
            if not (lp[0] <= pan <= lp[1] and lt[0] <= tilt <= lt[1]):
                return ca.encode_reply(ca.Error(ca.ERR_RANGE, "range"))
            rig.command_move(pan, tilt)
            return ca.encode_reply(ca.Ok())
        if isinstance(cmd, ca.QueryPosition):
            p, t, moving = rig.reported_position()
            return ca.encode_reply(ca.Position(ca.deg_to_cdeg(p), ca.deg_to_cdeg(t),
                                               rig.laser_on, moving))
        if isinstance(cmd, ca.SetLaser):
            rig.set_laser(cmd.on)
            return ca.encode_reply(ca.Ok())
        return ca.encode_reply(ca.Ok())  # Ping

    def _maestro(self, cmd: cm.MaestroCommand) -> bytes:
        rig = self.rig
        pc, tc, lc = self.channels
        if isinstance(cmd, cm.SetTarget):
            self._targets[cmd.channel] = cmd.target
            if cmd.channel in (pc, tc):
                pan = cm.target_to_angle(self._targets[pc], *self.map)
                tilt = cm.target_to_angle(self._targets[tc], *self.map)
                rig.command_move(pan, tilt)
            elif cmd.channel == lc:
                rig.set_laser(cmd.target >= 6000)
            return b""
        if isinstance(cmd, cm.GetPosition):
            if cmd.channel in (pc, tc):
                p, t, _ = rig.reported_position()
                deg = p if cmd.channel == pc else t
                return cm.encode_u16(cm.angle_to_target(deg, *self.map))
            if cmd.channel == lc:
                return cm.encode_u16(cm.OUTPUT_HIGH if rig.laser_on else cm.OUTPUT_LOW)
            return cm.encode_u16(self._targets[cmd.channel])
        if isinstance(cmd, cm.GetMovingState):
            return cm.encode_u8(int(rig.reported_position()[2]))
        if isinstance(cmd, cm.GetErrors):
            err = self._errors
            self._errors = 0
            return cm.encode_u16(err)
        return b""  # speed / acceleration: accepted, not modelled


_RIGS: dict[str, RigSim] = {}
_RIGS_LOCK = threading.Lock()


def register_rig(name: str, rig: RigSim) -> RigSim:
    """Make ``ptsim://NAME`` reach ``rig``."""
    with _RIGS_LOCK:
        _RIGS[name] = rig
    return rig


def unregister_rig(name: str) -> None:
    with _RIGS_LOCK:
        _RIGS.pop(name, None)


def rig_from_spec(spec: SimSpec, clock: Callable[[], float] = time.monotonic) -> RigSim:
    scene = synthetic_scene(spec.seed, spec.scene_width, spec.n_objects)
    return RigSim(scene, spec.geometry, spec.camera, spec.servo, spec.watchdog_ms / 1000.0,
                  spec.seed, clock)


def get_rig(name: str, spec: SimSpec | None = None) -> RigSim:
    """The rig registered as ``name``; a new one built from ``spec`` if there is none."""
    with _RIGS_LOCK:
        rig = _RIGS.get(name)
        if rig is None:
            rig = _RIGS[name] = rig_from_spec(spec or SimSpec())
        return rig


class SimServer:
    """Serve a rig's firmware on a loopback TCP port (``socket://127.0.0.1:PORT``).

    Each connection gets a fresh :class:`SimDevice` and, after ``boot_s``, the banner (like an
    Arduino resetting when its port opens).
    """

    def __init__(self, rig: RigSim, protocol: str = "ascii", host: str = "127.0.0.1",
                 port: int = 0, boot_s: float = 0.2) -> None:
        self.rig = rig
        self.boot_s = float(boot_s)
        self.protocol = protocol
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._sock.bind((host, port))
        self._sock.listen(1)
        self._sock.settimeout(0.1)
        self.port = self._sock.getsockname()[1]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="ptsim-server", daemon=True)
        self.devices: list[SimDevice] = []

    @property
    def url(self) -> str:
        return f"socket://127.0.0.1:{self.port}"

    def start(self) -> SimServer:
        self._thread.start()
        return self

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self._sock.accept()
            except (TimeoutError, OSError):
                continue
            dev = SimDevice(self.rig, self.protocol)
            self.devices.append(dev)
            conn.settimeout(0.05)
            with conn:
                try:
                    # the client flushes its input right after connecting; a board boots
                    self._stop.wait(self.boot_s)
                    conn.sendall(dev.banner())
                    while not self._stop.is_set():
                        try:
                            data = conn.recv(4096)
                        except TimeoutError:
                            continue
                        if not data:
                            break
                        out = dev.feed(data)
                        if out:
                            conn.sendall(out)
                except OSError:
                    pass

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._sock.close()

    def __enter__(self) -> SimServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> None:
    """``python -m wbtm.runtime.sim --port 0 --protocol ascii --seed 0``: serve a simulated
    rig; prints ``LISTENING <port>`` and runs until SIGTERM or Ctrl-C."""
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--port", type=int, default=0)
    ap.add_argument("--protocol", default="ascii", choices=("ascii", "maestro"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--watchdog-ms", type=int, default=1000)
    a = ap.parse_args(argv)
    rig = rig_from_spec(SimSpec(seed=a.seed, watchdog_ms=a.watchdog_ms))
    server = SimServer(rig, a.protocol, port=a.port).start()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    print(f"LISTENING {server.port}", flush=True)
    try:
        while not stop.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


if __name__ == "__main__":
    main()
