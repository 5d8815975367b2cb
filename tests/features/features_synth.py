"""Synthetic fixtures for the feature tests: skeletons and small RGB-D scenes rendered exactly.

Scenes are camera-facing textured rectangles in front of a textured wall; depth and colour are
ray-cast separately through their own cameras (colour camera = depth camera moved by the
calibration's translation), so the registration in ``wbtm.features.objects`` is exercised.
"""

from __future__ import annotations

import numpy as np

from wbtm.data import KinectCamera, Video

SMALL_CAMERA = KinectCamera().resized(depth_size=(256, 212), color_size=(480, 270))


def standing_skeleton(t: int, rng: np.random.Generator, walk: float = 0.0) -> np.ndarray:
    """(T, 25, 3) a person about 2 m from the camera, waving the right arm; metres."""
    base = np.array([
        [0.00, 0.00, 0.00], [0.00, 0.25, 0.00], [0.00, 0.52, 0.00], [0.00, 0.65, 0.00],
        [-0.18, 0.45, 0.00], [-0.22, 0.20, 0.00], [-0.24, -0.02, 0.00], [-0.25, -0.10, 0.0],
        [0.18, 0.45, 0.00], [0.22, 0.20, 0.00], [0.24, -0.02, 0.00], [0.25, -0.10, 0.00],
        [-0.09, -0.05, 0.00], [-0.10, -0.45, 0.00], [-0.10, -0.85, 0.00], [-0.10, -0.90, 0.1],
        [0.09, -0.05, 0.00], [0.10, -0.45, 0.00], [0.10, -0.85, 0.00], [0.10, -0.90, 0.10],
        [0.00, 0.45, 0.00], [-0.26, -0.16, 0.0], [-0.23, -0.12, 0.03], [0.26, -0.16, 0.0],
        [0.23, -0.12, 0.03],
    ])
    # this body faces -z (towards the camera): flip x so left joints are on the person's left
    phase = np.linspace(0, 4 * np.pi, t)
    x = np.repeat(base[None], t, axis=0)
    arm = np.array([9, 10, 11, 23, 24])
    x[:, arm, 1] += 0.25 * np.sin(phase)[:, None] * np.linspace(0.3, 1.0, 5)[None]
    x[:, arm, 2] -= 0.2 * np.abs(np.sin(phase))[:, None]
    x[:, 13:20, 2] += 0.05 * np.sin(phase * 0.5)[:, None]
    x = x + np.array([0.1, 0.0, 2.0]) + rng.normal(0, 0.002, x.shape)
    x[:, :, 0] += walk * np.linspace(0, 1, t)[:, None]
    return x


def skeleton_video(joints: np.ndarray, states: np.ndarray | None = None, name: str = "v",
                   scene: str = "office", labels: np.ndarray | None = None,
                   camera: KinectCamera | None = None) -> Video:
    t = joints.shape[0]
    bodies = np.full((t, 6, 25, 3), np.nan, np.float32)
    bodies[:, 2] = joints
    tracked = np.zeros((t, 6), bool)
    tracked[:, 2] = True
    st = np.zeros((t, 6, 25), np.int8)
    st[:, 2] = 2 if states is None else states
    return Video.from_arrays(name, scene, bodies, tracked, st, labels=labels, camera=camera)


def rotation_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


# ------------------------------------------------------------------------------ RGB-D scene


def _hash(i: np.ndarray, j: np.ndarray, k: int) -> np.ndarray:
    h = (i.astype(np.int64) * 73856093) ^ (j.astype(np.int64) * 19349663) ^ (k * 83492791)
    return (h % 251).astype(np.float64)


def _texture(x: np.ndarray, y: np.ndarray, rid: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 colour of surface points: wall (rid 0) random 8 cm cells, objects a
    two-colour checker of 3 cm cells with a per-object palette."""
    out = np.zeros(x.shape + (3,), np.float64)
    wall = rid == 0
    ci, cj = np.floor(x / 0.08), np.floor(y / 0.08)
    for ch in range(3):
        out[..., ch] = np.where(wall, 60 + 0.5 * _hash(ci, cj, ch), 0)
    palettes = {1: ((220, 40, 30), (250, 220, 40)), 2: ((30, 90, 220), (240, 240, 240)),
                3: ((40, 200, 60), (20, 20, 20))}
    oi, oj = np.floor(x / 0.03), np.floor(y / 0.03)
    par = ((oi + oj) % 2).astype(np.int64)
    for r, (c0, c1) in palettes.items():
        m = rid == r
        for ch in range(3):
            out[..., ch] = np.where(m, np.where(par == 0, c0[ch], c1[ch]), out[..., ch])
    return out.clip(0, 255).astype(np.uint8)


def _cast(intr, shape, offset, rects, wall_z):
    """Ray-cast rectangles; returns z (depth-camera frame), surface x, y, region id."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    rx, ry = (intr.cx - u) / intr.fx, (intr.cy - v) / intr.fy
    # point in this camera's frame = ray * zc; depth-camera frame = that - offset
    zc = np.full((h, w), wall_z + offset[2])
    rid = np.zeros((h, w), np.int64)
    for r, (cx, cy, cz, hx, hy) in rects:
        z = cz + offset[2]
        px, py = rx * z - offset[0], ry * z - offset[1]
        hit = (np.abs(px - cx) <= hx) & (np.abs(py - cy) <= hy) & (z < zc)
        zc = np.where(hit, z, zc)
        rid = np.where(hit, r, rid)
    x, y = rx * zc - offset[0], ry * zc - offset[1]
    return zc - offset[2], x, y, rid


def render_rgbd(camera: KinectCamera, rects, wall_z: float = 3.0,
                rng: np.random.Generator | None = None):
    """Render (rgb uint8, depth uint16 mm) of camera-facing rectangles.

    ``rects``: list of ``(id, cx, cy, cz, half_x, half_y)`` in depth-camera metres (ids 1..3).
    """
    rs = [(r[0], r[1:]) for r in rects]
    d = camera.depth
    z, _, _, _ = _cast(d, (d.height, d.width), np.zeros(3), rs, wall_z)
    c = camera.color
    t = np.asarray(camera.translation)
    # full-HD colour is ray-cast at a quarter of the size and upscaled (test speed)
    f = 4 if c.width >= 1280 else 1
    cs = c.scaled(c.width // f, c.height // f) if f > 1 else c
    _, x, y, rid = _cast(cs, (cs.height, cs.width), t, rs, wall_z)
    rgb = _texture(x, y, rid)
    if f > 1:
        import cv2

        rgb = cv2.resize(rgb, (c.width, c.height), interpolation=cv2.INTER_NEAREST)
    depth = z * 1000.0
    if rng is not None:
        depth = depth + rng.normal(0, 3.0, depth.shape)
        rgb = (rgb.astype(np.int16) + rng.integers(-3, 4, rgb.shape)).clip(0, 255).astype(np.uint8)
    return rgb, depth.round().astype(np.uint16)


def rect_color_box(camera: KinectCamera, rect) -> np.ndarray:
    """Exact colour-image box of a rectangle ``(id, cx, cy, cz, hx, hy)``."""
    _, cx, cy, cz, hx, hy = rect
    corners = np.array([[cx - hx, cy - hy, cz], [cx + hx, cy - hy, cz], [cx - hx, cy + hy, cz],
                        [cx + hx, cy + hy, cz]])
    p = camera.to_color_pixels(corners)
    return np.array([p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()])


def interaction_scene(t: int = 60, camera: KinectCamera = SMALL_CAMERA, seed: int = 0,
                      start: int = 10, stop: int | None = None):
    """A hand picks up a textured box, carries it, puts it down; distractors around.

    Returns ``frames`` (list of (rgb, depth)), ``joints`` (T, 25, 3), ``gt`` (T, 4) colour boxes
    of the held box and ``held`` (T,) bool.
    """
    rng = np.random.default_rng(seed)
    hx, hy = 0.08, 0.06
    stop = t - 10 if stop is None else stop
    s = np.clip((np.arange(t) - start) / max(stop - start, 1), 0, 1)
    ox = -0.15 - 0.35 * s
    oy = -0.20 + 0.25 * np.sin(np.pi * s) + 0.05 * s
    oz = 1.9 - 0.15 * np.sin(np.pi * s)
    frames, gt, joints = [], np.zeros((t, 4)), np.zeros((t, 25, 3))
    body0 = standing_skeleton(1, rng)[0] - np.array([0.1, 0.0, 2.0])
    for i in range(t):
        hand = np.array([ox[i] + hx + 0.03, oy[i], oz[i]])
        if i < start:  # approaching
            hand = hand + np.array([0.025 * (start - i), 0.0, 0.0])
        if i >= stop:  # retracting
            hand = hand + np.array([0.025 * (i - stop + 1), 0.005 * (i - stop + 1), 0.0])
        j = body0 + np.array([ox[i] + 0.6, 0.0, 2.1])
        j[11] = hand
        j[23] = hand + np.array([-0.02, 0.04, 0.0])
        j[24] = hand + np.array([0.0, 0.05, -0.02])
        j[10] = hand + np.array([0.07, 0.0, 0.02])
        j[9] = hand + np.array([0.25, 0.12, 0.12])
        joints[i] = j
        ang = 2 * np.pi * i / 30
        rects = [(1, ox[i], oy[i], oz[i], hx, hy),
                 (2, 0.9, -0.4, 2.6, 0.12, 0.1),                       # static, far
                 (3, -1.0 + 0.1 * np.cos(ang), 0.5 + 0.1 * np.sin(ang), 2.4, 0.1, 0.08)]
        frames.append(render_rgbd(camera, rects, rng=rng))
        gt[i] = rect_color_box(camera, rects[0])
    held = (np.arange(t) >= start) & (np.arange(t) < stop)
    return frames, joints, gt, held
