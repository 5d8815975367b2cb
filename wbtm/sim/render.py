"""RGB-D rendering of simulated frames: the room and furniture by ray casting (once per video),
then per frame the person (capsules and a head sphere), the objects (shaded polyhedra) and the
screens, z-buffered against the room, into a colour image and a uint16 depth image in mm.

Kinect geometry comes from :class:`~wbtm.data.camera.KinectCamera` (mirrored images, colour
camera offset from the depth camera). The renderer only returns arrays: it does not write files.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from wbtm.data.camera import Intrinsics, KinectCamera
from wbtm.sim.motion import Performance
from wbtm.sim.scene import SceneDef, SceneObject
from wbtm.sim.views import CameraPose

__all__ = ["Renderer", "RenderParams", "box_faces", "object_corners", "segments_blocked",
           "scene_boxes"]

_LIGHT = np.array([0.35, 0.85, -0.4])
_LIGHT /= np.linalg.norm(_LIGHT)

# (joint a, joint b, radius m for a 1.75 m person, part: 0 shirt, 1 trousers, 2 skin)
_CAPSULES = (
    (0, 1, 0.14, 0), (1, 20, 0.15, 0), (20, 2, 0.06, 2), (4, 8, 0.07, 0),
    (4, 5, 0.055, 0), (5, 6, 0.045, 0), (6, 7, 0.04, 2), (7, 21, 0.03, 2),
    (8, 9, 0.055, 0), (9, 10, 0.045, 0), (10, 11, 0.04, 2), (11, 23, 0.03, 2),
    (12, 16, 0.1, 1), (12, 13, 0.08, 1), (13, 14, 0.06, 1), (14, 15, 0.045, 1),
    (16, 17, 0.08, 1), (17, 18, 0.06, 1), (18, 19, 0.045, 1),
)


@dataclass(frozen=True)
class RenderParams:
    """color_size / depth_size : (width, height); depth_noise : sd in mm at 1 m (grows with z);
    color_noise : sd of pixel noise in grey levels; hole_rate : share of invalid depth pixels."""

    color_size: tuple[int, int] = (480, 270)
    depth_size: tuple[int, int] = (256, 212)
    depth_noise: float = 1.5
    color_noise: float = 3.0
    hole_rate: float = 0.01


def scene_boxes(scene: SceneDef) -> list[tuple[np.ndarray, np.ndarray, tuple, str]]:
    """Static boxes: (min corner, max corner, colour, texture) of furniture and fixed objects."""
    out = []
    for f in scene.furniture:
        c, s = np.array(f.center), np.array(f.size)
        out.append((c - s / 2, c + s / 2, f.color, f.texture))
    for o in scene.objects:
        if not o.movable:
            c, s = np.array(o.home), np.array(o.size)
            out.append((c - s / 2, c + s / 2, o.color, o.texture))
    return out


def object_corners(obj: SceneObject, center: np.ndarray) -> np.ndarray:
    """(..., 8, 3) corners of an object's bounding box at centre(s) ``center`` (..., 3)."""
    s = np.array(obj.size) / 2
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return np.asarray(center)[..., None, :] + signs * s


def box_faces(obj: SceneObject, center: np.ndarray, sides: int = 12
              ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Faces (polygon (n, 3), outward normal (3,)) of a box or an n-gon prism (cylinder)."""
    c = np.asarray(center, float)
    sx, sy, sz = np.array(obj.size) / 2
    faces = []
    if obj.shape == "cylinder":
        ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
        ring = np.stack([sx * np.cos(ang), np.zeros(sides), sz * np.sin(ang)], -1)
        top, bot = c + ring + [0, sy, 0], c + ring - [0, sy, 0]
        for i in range(sides):
            k = (i + 1) % sides
            n = np.array([np.cos(ang[i] + np.pi / sides), 0, np.sin(ang[i] + np.pi / sides)])
            faces.append((np.stack([bot[i], bot[k], top[k], top[i]]), n))
        faces.append((top, np.array([0.0, 1, 0])))
        faces.append((bot[::-1], np.array([0.0, -1, 0])))
        return faces
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sgn
            u_ax, v_ax = [a for a in range(3) if a != axis]
            half = np.array([sx, sy, sz])
            pts = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = c.copy()
                p[axis] += sgn * half[axis]
                p[u_ax] += du * half[u_ax]
                p[v_ax] += dv * half[v_ax]
                pts.append(p)
            faces.append((np.stack(pts), n))
    return faces


def _slab(o: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Ray/box slab test. o (3,) or (N, 3), d (N, 3): t_near, t_far, axis of t_near, of t_far."""
    inv = 1.0 / np.where(d == 0, np.float32(1e-30), d)
    t1 = (lo - o).astype(d.dtype) * inv
    t2 = (hi - o).astype(d.dtype) * inv
    tmin, tmax = np.minimum(t1, t2), np.maximum(t1, t2)
    an, af = tmin.argmax(1), tmax.argmin(1)
    idx = np.arange(len(d))
    return tmin[idx, an], tmax[idx, af], an, af


def segments_blocked(a: np.ndarray, b: np.ndarray,
                     boxes: list[tuple[np.ndarray, np.ndarray, tuple, str]]) -> np.ndarray:
    """(N,) bool: does the segment a->b (N, 3 each) pass through any of the boxes?"""
    d = b - a
    hit = np.zeros(len(a), bool)
    for lo, hi, _, _ in boxes:
        tn, tf, _, _ = _slab(a, d, lo, hi)
        hit |= (tn < tf) & (tn > 0.0) & (tn < 0.97)
    return hit


def _texture(tex: str, p: np.ndarray, axis: np.ndarray, color: np.ndarray, lo, hi) -> np.ndarray:
    """Modulate ``color`` (N, 3) at hit points ``p`` (N, 3) by a procedural texture."""
    if tex == "wood":
        k = 1.0 + 0.07 * np.sin(p[:, 0] * 37 + p[:, 2] * 41 + 3 * np.sin(p[:, 1] * 9))
        return color * k[:, None]
    if tex == "stripes":
        k = np.where(((p[:, 1] * 10).astype(int) % 2) == 0, 1.0, 0.7)
        return color * k[:, None]
    if tex in ("checker", "tiles"):
        step = 0.5 if tex == "checker" else 0.3
        a, b = p[:, 0] / step, p[:, 2] / step
        if tex == "tiles":
            b = np.where(np.abs(p[:, 1] - lo[1]) > 0.01, p[:, 1] / step, b)
        k = np.where((np.floor(a) + np.floor(b)) % 2 == 0, 1.0, 0.86)
        grout = (np.minimum(a % 1, b % 1) < 0.03) if tex == "tiles" else np.zeros(len(p), bool)
        return color * np.where(grout, 0.7, k)[:, None]
    if tex == "shelves":
        rel = (p[:, 1] - lo[1]) % 0.38
        board = rel < 0.03
        front = axis != 1
        slot = np.floor(p[:, 0] / 0.035 + p[:, 2] / 0.035).astype(np.int64)
        pal = np.array([[150, 40, 40], [40, 70, 140], [60, 120, 60], [200, 180, 80],
                        [90, 60, 120], [210, 210, 200], [30, 30, 30]], float)
        books = pal[(slot * 2654435761 % 7 + ((p[:, 1] - lo[1]) // 0.38).astype(np.int64)) % 7]
        is_book = front & ~board & (rel < 0.3) & ((slot % 9) != 0)
        out = np.where(is_book[:, None], books, color)
        return np.where(board[:, None], color * 1.15, out)
    if tex == "cabinets":
        line = (np.abs(((p[:, 0] - lo[0]) % 0.6) - 0.3) > 0.29) | (np.abs(p[:, 1] - lo[1]) < 0.08)
        handle = ((np.abs(((p[:, 0] - lo[0]) % 0.6) - 0.5) < 0.02)
                  & (np.abs(p[:, 1] - hi[1] + 0.12) < 0.05))
        k = np.where(line, 0.6, 1.0) * np.where(handle, 0.45, 1.0)
        return color * k[:, None]
    if tex == "fridge":
        line = np.abs(p[:, 1] - (lo[1] + 0.66 * (hi[1] - lo[1]))) < 0.012
        handle = (np.abs(p[:, 0] - (lo[0] + 0.08)) < 0.02) & (np.abs(p[:, 1] - 1.0) < 0.25)
        k = np.where(line, 0.55, 1.0) * np.where(handle, 0.5, 1.0)
        return color * k[:, None]
    if tex == "label":
        k = np.where(np.abs(((p[:, 1] - lo[1]) / max(hi[1] - lo[1], 1e-6)) - 0.5) < 0.2, 0.55, 1.0)
        return color * k[:, None]
    return color


def _box_rays(lo: np.ndarray, hi: np.ndarray, intr: Intrinsics, to_img) -> np.ndarray | None:
    """Indices of the pixels (row-major) whose rays can hit the box, None for all of them."""
    signs = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
    corners = lo + signs * (hi - lo)
    pc = to_img(corners)
    if (pc[:, 2] <= 0.05).any():
        return None
    uv = intr.project(pc)
    u0 = int(np.clip(np.floor(uv[:, 0].min()) - 1, 0, intr.width))
    u1 = int(np.clip(np.ceil(uv[:, 0].max()) + 2, 0, intr.width))
    v0 = int(np.clip(np.floor(uv[:, 1].min()) - 1, 0, intr.height))
    v1 = int(np.clip(np.ceil(uv[:, 1].max()) + 2, 0, intr.height))
    if u1 <= u0 or v1 <= v0:
        return np.zeros(0, np.int64)
    return np.add.outer(np.arange(v0, v1) * intr.width, np.arange(u0, u1)).reshape(-1)


def _raycast(scene: SceneDef, boxes, origin_w: np.ndarray, dirs_w: np.ndarray,
             light: float, tint: np.ndarray, intr: Intrinsics | None = None,
             to_img=None) -> tuple[np.ndarray, np.ndarray]:
    """Colour (N, 3) float and ray parameter t (N,) of the first static surface along each ray.

    With ``intr`` and ``to_img`` (world -> image camera frame), each box is tested only against
    the rays of the pixels its projection covers."""
    r = scene.room
    lo = np.array([r["x"][0], 0.0, r["z"][0]])
    hi = np.array([r["x"][1], float(r["height"]), r["z"][1]])
    n = len(dirs_w)
    _, tf, _, af = _slab(origin_w[None], dirs_w, lo, hi)
    t = tf.copy()
    hitp = origin_w + dirs_w * t[:, None]
    normal_axis = af
    col = np.tile(np.array(r["wall"], float) * tint, (n, 1))
    floor = (af == 1) & (dirs_w[:, 1] < 0)
    ceil = (af == 1) & (dirs_w[:, 1] > 0)
    col[floor] = np.array(r["floor"], float)
    col[ceil] = np.array(r["ceiling"], float)
    if floor.any():
        col[floor] = _texture(r.get("floor_texture", "checker"), hitp[floor], af[floor],
                              col[floor], lo, hi)
    sign = -np.sign(dirs_w[np.arange(n), af])       # inside the room: normals face inward
    for blo, bhi, bcol, btex in boxes:
        idx = None if intr is None else _box_rays(blo, bhi, intr, to_img)
        if idx is None:
            idx = np.arange(n)
        if idx.size == 0:
            continue
        d = dirs_w[idx]
        tn, tf2, an, _ = _slab(origin_w[None], d, blo, bhi)
        hit = (tn < tf2) & (tn > 1e-3) & (tn < t[idx])
        if not hit.any():
            continue
        m = idx[hit]
        t[m] = tn[hit]
        normal_axis[m] = an[hit]
        sign[m] = -np.sign(dirs_w[m, an[hit]])
        p = origin_w + dirs_w[m] * tn[hit, None]
        col[m] = _texture(btex, p, an[hit], np.tile(np.array(bcol, float), (m.size, 1)),
                          blo, bhi)
    nrm = np.zeros((n, 3))
    nrm[np.arange(n), normal_axis] = sign
    shade = 0.5 + 0.5 * np.clip(nrm @ _LIGHT, 0, 1)
    dist = t * np.linalg.norm(dirs_w, axis=1)
    shade = shade * (1.05 - 0.04 * np.clip(dist, 0, 6))
    return np.clip(col * (shade * light)[:, None], 0, 255), t


class Renderer:
    """Renders the frames of one performance seen from one camera pose.

    ``frames(perf)`` yields ``(rgb (Hc, Wc, 3) uint8, depth (Hd, Wd) uint16 mm)`` per frame.
    """

    def __init__(self, scene: SceneDef, pose: CameraPose, camera: KinectCamera,
                 params: RenderParams, rng: np.random.Generator):
        self.scene, self.pose, self.cam, self.p = scene, pose, camera, params
        self.rng = rng
        self.boxes = scene_boxes(scene)
        light = float(rng.uniform(0.85, 1.12))
        tint = rng.uniform(0.9, 1.1, 3)
        rot = np.asarray(camera.rotation).reshape(3, 3)
        trans = np.asarray(camera.translation)
        # depth camera rays
        di = camera.depth
        dd = self._dirs(di)
        _, td = _raycast(scene, self.boxes, pose.position, dd @ pose.rotation, light, tint,
                         di, pose.to_camera)
        self.bg_z_d = td.reshape(di.height, di.width).astype(np.float32)   # z = t (dir z = 1)
        # colour camera rays: origin and directions moved from the colour frame
        ci = camera.color
        dc = self._dirs(ci) @ rot                       # colour frame -> depth frame
        oc = -rot.T @ trans
        col, tc = _raycast(scene, self.boxes, pose.to_world(oc), dc @ pose.rotation, light, tint,
                           ci, lambda p: pose.to_camera(p) @ rot.T + trans)
        self.bg_rgb = col.reshape(ci.height, ci.width, 3).astype(np.uint8)
        self.bg_z_c = tc.reshape(ci.height, ci.width).astype(np.float32)   # colour-frame z
        self.light, self.tint = light, tint
        self._rot, self._trans = rot, trans
        # sensor noise banks
        nb = 4
        self.cnoise_pos, self.cnoise_neg = [], []
        for _ in range(nb):
            g = rng.standard_normal((ci.height, ci.width, 1), dtype=np.float32)
            g = params.color_noise * (g + 0.4 * rng.standard_normal((ci.height, ci.width, 3),
                                                                    dtype=np.float32))
            self.cnoise_pos.append(np.clip(g, 0, 255).astype(np.uint8))
            self.cnoise_neg.append(np.clip(-g, 0, 255).astype(np.uint8))
        # depth noise in 2 x 2 blocks (Kinect v2 noise is spatially correlated)
        hh, ww = (di.height + 1) // 2, (di.width + 1) // 2
        self.dnoise = [np.kron(rng.standard_normal((hh, ww), dtype=np.float32),
                               np.ones((2, 2), np.float32))
                       [:di.height, :di.width].astype(np.float32) for _ in range(nb)]
        self.holes = [rng.random((di.height, di.width)) < params.hole_rate for _ in range(nb)]
        # invalid depth at strong discontinuities of the room (Kinect edge dropouts)
        gz = self.bg_z_d
        edge = np.zeros_like(gz, bool)
        edge[:, 1:] |= np.abs(np.diff(gz, axis=1)) > 0.25
        edge[1:, :] |= np.abs(np.diff(gz, axis=0)) > 0.25
        self.edge = edge & (rng.random(gz.shape) < 0.5)

    @staticmethod
    def _dirs(intr: Intrinsics) -> np.ndarray:
        v, u = np.mgrid[0:intr.height, 0:intr.width]
        x = (intr.cx - u.reshape(-1)) / intr.fx
        y = (intr.cy - v.reshape(-1)) / intr.fy
        return np.stack([x, y, np.ones_like(x)], -1).astype(np.float32)

    # ------------------------------------------------------------------------ primitives
    def _to_color_frame(self, p_cam: np.ndarray) -> np.ndarray:
        return p_cam @ self._rot.T + self._trans

    def _setup_dynamic(self, perf: Performance) -> None:
        """Per-performance constants: capsule colours and radii, object face templates."""
        sub = perf.subject
        cl = np.array(sub.clothes, float) * self.light
        self._cap_a = np.array([c[0] for c in _CAPSULES])
        self._cap_b = np.array([c[1] for c in _CAPSULES])
        self._cap_r = np.array([c[2] for c in _CAPSULES]) * sub.scale
        self._cap_col = cl[[c[3] for c in _CAPSULES]]
        self._skin, self._hair = cl[2], cl[3]
        self._faces = {}
        for o in self.scene.objects:
            if not o.movable:
                continue
            faces = box_faces(o, np.zeros(3), sides=10)
            n = max(len(f[0]) for f in faces)
            verts = np.stack([np.concatenate([f[0], np.repeat(f[0][-1:], n - len(f[0]), 0)])
                              for f in faces])
            counts = np.array([len(f[0]) for f in faces])
            normals = np.stack([f[1] for f in faces])
            shade = 0.55 + 0.45 * np.clip(normals @ _LIGHT, 0, None)
            cols = np.array(o.color, float)[None] * shade[:, None] * self.light
            label = None
            if o.texture in ("label", "stripes"):
                lab = np.array([40, 90, 170], float) if sum(o.color) > 450 else \
                    np.clip(np.array(o.color, float) * 1.6 + 40, 0, 255)
                label = lab[None] * shade[:, None] * self.light
            self._faces[o.name] = (verts, counts, normals, cols, label, o.texture)
        self._screens = {o.name: self._screen_quad(o)[0] for o in self.scene.objects
                         if not o.movable and o.screen}
        self._dyn_for = id(perf)

    def _prims(self, perf: Performance, f: int, colour: bool) -> list:
        """Drawable primitives of frame f for one image, as (z, kind, data, movable object's
        name or None)."""
        if getattr(self, "_dyn_for", None) != id(perf):
            self._setup_dynamic(perf)
        pose = self.pose
        intr = self.cam.color if colour else self.cam.depth
        origin = -self._rot.T @ self._trans if colour else np.zeros(3)
        prims = []
        if not perf.outside[f]:
            jc = pose.to_camera(perf.joints[f])
            jz = self._to_color_frame(jc) if colour else jc
            uv = intr.project(jz)
            za, zb = jz[self._cap_a, 2], jz[self._cap_b, 2]
            zm = 0.5 * (za + zb)
            dirv = jz[self._cap_b] - jz[self._cap_a]
            k = 0.8 + 0.2 * np.abs(dirv[:, 1]) / (np.linalg.norm(dirv, axis=1) + 1e-9)
            cols = np.clip(self._cap_col * k[:, None], 0, 255).astype(int).tolist()
            th = np.maximum(np.round(2 * self._cap_r * intr.fx / np.maximum(zm, 0.2)), 1)
            ok = (za > 0.2) & (zb > 0.2) & np.isfinite(uv[self._cap_a]).all(1) \
                & np.isfinite(uv[self._cap_b]).all(1)
            pa = np.round(np.nan_to_num(uv[self._cap_a])).clip(-10000, 10000).astype(int).tolist()
            pb = np.round(np.nan_to_num(uv[self._cap_b])).clip(-10000, 10000).astype(int).tolist()
            zf = (zm - self._cap_r).tolist()
            thl = th.astype(int).tolist()
            for i in np.flatnonzero(ok).tolist():
                prims.append((zf[i], 0, (pa[i], pb[i], thl[i], cols[i]), None))
            zh = float(jz[3, 2])
            if zh > 0.2 and np.isfinite(uv[3]).all():
                sub = perf.subject
                rh = max(int(round(0.11 * sub.scale * intr.fx / zh)), 1)
                prims.append((zh - 0.1 * sub.scale, 1, (uv[3], rh, uv[2]), None))
        for name, (verts, counts, normals, cols, label, tex) in self._faces.items():
            if not perf.obj_visible[name][f]:
                continue
            pc = pose.to_camera(verts + perf.obj_pos[name][f])         # (F, n, 3)
            nc = normals @ pose.rotation.T
            pz = self._to_color_frame(pc) if colour else pc
            front = ((pc.mean(1) - origin) * nc).sum(1) < 0
            front &= (pz[..., 2] > 0.2).all(1)
            if not front.any():
                continue
            uvf = intr.project(pz)
            zmean = pz[..., 2].mean(1)
            for fi in np.flatnonzero(front).tolist():
                poly = uvf[fi, :counts[fi]]
                prims.append((float(zmean[fi]), 2, (poly, cols[fi], False), name))
                if label is not None and colour and abs(normals[fi, 1]) < 0.5:
                    ctr = poly.mean(0)
                    inner = ctr + (poly - ctr) * (0.55 if tex == "label" else 0.3)
                    prims.append((float(zmean[fi]) - 0.002, 2, (inner, label[fi], False), name))
        if colour:
            for name, quad in self._screens.items():
                qc = self._to_color_frame(pose.to_camera(quad))
                if (qc[:, 2] <= 0.2).any():
                    continue
                o_on = bool(perf.screen_on[name][f])
                o = next(x for x in self.scene.objects if x.name == name)
                colr = np.array(o.screen["on" if o_on else "off"], float)
                prims.append((float(qc[:, 2].mean()) - 0.005, 2, (intr.project(qc), colr, o_on),
                              None))
        return prims

    def _screen_quad(self, o: SceneObject) -> tuple[np.ndarray, np.ndarray]:
        c, s = np.array(o.home), np.array(o.size) / 2
        face = o.screen.get("face", "-x")
        axis = "xyz".index(face[1])
        sgn = -1.0 if face[0] == "-" else 1.0
        n = np.zeros(3)
        n[axis] = sgn
        u_ax, v_ax = [a for a in range(3) if a != axis]
        pts = []
        for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = c.copy()
            p[axis] += sgn * (s[axis] + 0.004)
            p[u_ax] += du * s[u_ax] * 0.86
            p[v_ax] += dv * s[v_ax] * 0.86
            pts.append(p)
        return np.stack(pts), n

    def _draw(self, prims: list, shape: tuple[int, int], colour: bool
              ) -> tuple[np.ndarray | None, np.ndarray, tuple]:
        """Painter's algorithm into a colour layer and a z layer; returns them and the bbox."""
        h, w = shape
        lay = np.zeros((h, w, 3), np.uint8) if colour else None
        lz = np.full((h, w), np.inf, np.float32)
        x0, y0, x1, y1 = w, h, 0, 0
        for z, kind, data, _ in sorted(prims, key=lambda p: -p[0]):
            if kind == 0:
                pa, pb, th, col = data
                if lay is not None:
                    cv2.line(lay, pa, pb, col, th, cv2.LINE_8)
                cv2.line(lz, pa, pb, z, th, cv2.LINE_8)
                rr = th // 2 + 1
                x0, x1 = min(x0, pa[0] - rr, pb[0] - rr), max(x1, pa[0] + rr, pb[0] + rr)
                y0, y1 = min(y0, pa[1] - rr, pb[1] - rr), max(y1, pa[1] + rr, pb[1] + rr)
            elif kind == 1:
                ctr, ri, neck = data
                cc = (int(round(ctr[0])), int(round(ctr[1])))
                if lay is not None:
                    cv2.circle(lay, cc, ri, tuple(int(v) for v in np.clip(self._skin, 0, 255)), -1)
                    if np.isfinite(neck).all():   # hair on the half away from the neck
                        dv = np.array(cc) - neck
                        dv = dv / (np.linalg.norm(dv) + 1e-9)
                        hc = (int(round(cc[0] + 0.35 * ri * dv[0])),
                              int(round(cc[1] + 0.35 * ri * dv[1])))
                        cv2.circle(lay, hc, max(int(ri * 0.8), 1),
                                   tuple(int(v) for v in np.clip(self._hair, 0, 255)), -1)
                cv2.circle(lz, cc, ri, float(z), -1)
                x0, x1 = min(x0, cc[0] - ri - 1), max(x1, cc[0] + ri + 1)
                y0, y1 = min(y0, cc[1] - ri - 1), max(y1, cc[1] + ri + 1)
            else:
                uv, c, on = data
                if not np.isfinite(uv).all() or np.abs(uv).max() > 20000:
                    continue
                pts = np.round(uv).astype(np.int32)
                if lay is not None:
                    cv2.fillConvexPoly(lay, pts, tuple(int(v) for v in np.clip(c, 0, 255)))
                    if on:   # a lit screen shows some content
                        ctr = pts.mean(0)
                        hgt = pts[:, 1].max() - pts[:, 1].min()
                        for k in (-0.25, 0.0, 0.25):
                            q = np.round(ctr + 0.6 * (pts - ctr)).astype(np.int32)
                            q[:, 1] = np.clip(q[:, 1], ctr[1] + k * hgt - hgt * 0.06,
                                              ctr[1] + k * hgt + hgt * 0.06).astype(np.int32)
                            cv2.fillConvexPoly(lay, q, (60, 80, 110))
                cv2.fillConvexPoly(lz, pts, float(z))
                x0, x1 = min(x0, int(pts[:, 0].min())), max(x1, int(pts[:, 0].max()) + 1)
                y0, y1 = min(y0, int(pts[:, 1].min())), max(y1, int(pts[:, 1].max()) + 1)
        bbox = (max(int(x0), 0), max(int(y0), 0), min(int(x1) + 1, w), min(int(y1) + 1, h))
        return lay, lz, bbox

    def frame(self, perf: Performance, f: int, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Render frame ``f``; ``i`` picks the sensor-noise pattern."""
        ci, di = self.cam.color, self.cam.depth
        rgb = self.bg_rgb.copy()
        lay, lz, (x0, y0, x1, y1) = self._draw(self._prims(perf, f, True), (ci.height, ci.width),
                                               True)
        if x1 > x0 and y1 > y0:
            m = lz[y0:y1, x0:x1] < self.bg_z_c[y0:y1, x0:x1]
            sub = rgb[y0:y1, x0:x1]
            sub[m] = lay[y0:y1, x0:x1][m]
        k = i % len(self.dnoise)
        rgb = cv2.subtract(cv2.add(rgb, self.cnoise_pos[k]), self.cnoise_neg[k])
        z = self.bg_z_d.copy()
        _, lzd, (x0, y0, x1, y1) = self._draw(self._prims(perf, f, False), (di.height, di.width),
                                              False)
        if x1 > x0 and y1 > y0:
            np.minimum(z[y0:y1, x0:x1], lzd[y0:y1, x0:x1], out=z[y0:y1, x0:x1])
        zmm = z * 1000.0 + self.dnoise[k] * (self.p.depth_noise * z)
        zmm[(z < 0.5) | (z > 8.0) | self.holes[k] | self.edge] = 0
        return rgb, np.clip(np.round(zmm), 0, 65535).astype(np.uint16)

    def object_visibility(self, perf: Performance) -> dict[str, np.ndarray]:
        """Per movable object, (T,) float32: the share of its pixels in the depth image (the
        object drawn alone) that the full frame shows (not hidden by the person, furniture or
        another object); 0 where it is out of view. The same drawing as :meth:`frame`, without
        sensor noise."""
        di = self.cam.depth
        shape = (di.height, di.width)
        t = perf.labels.shape[0]
        if getattr(self, "_dyn_for", None) != id(perf):
            self._setup_dynamic(perf)
        out = {name: np.zeros(t, np.float32) for name in self._faces}
        for f in range(t):
            prims = self._prims(perf, f, False)
            names = {p[3] for p in prims if p[3] is not None}
            if not names:
                continue
            _, lz, _ = self._draw(prims, shape, False)
            z = np.minimum(self.bg_z_d, lz)
            for name in names:
                _, alone, _ = self._draw([p for p in prims if p[3] == name], shape, False)
                m = np.isfinite(alone)
                n = int(np.count_nonzero(m))
                if n:
                    out[name][f] = np.count_nonzero(alone[m] <= z[m]) / n
        return out

    def frames(self, perf: Performance):
        for f in range(perf.labels.shape[0]):
            yield self.frame(perf, f, int(self.rng.integers(0, 1 << 30)))
