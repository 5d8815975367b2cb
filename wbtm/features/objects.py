"""Interactive-object trajectories from RGB-D frames (the paper's "Visual Features").

Per video, once (clips overlap with step 1, so clip features are read off the per-frame
tracks instead of redoing 20 frames of work per clip):

1. Working grid: the depth image resized to ``work_width`` columns; the colour frame is
   registered onto it through the depth (camera-space point -> colour pixel, ``cv2.remap``),
   giving aligned colour, depth and camera-space points.
2. Moving foreground: OpenCV MOG2 (or KNN) background subtractors on the registered colour and
   on the depth, OR-ed, drop the steady background.
3. Candidates, only around the hands (a window of ``hand_reach_m`` around each hand joint's
   projection): superpixels (scikit-image SLIC or Felzenszwalb) on Lab colour + depth; the
   person's own pixels are removed: those near its bones (3-D point-to-segment distance), plus
   the fringe a little beyond the bone radii that is depth-continuous with them (skeleton
   errors of a few centimetres leave strips of arm, torso and legs outside the bone radii, and
   they move with the person); a superpixel is kept when it is mostly moving foreground and
   lies within ``hand_distance_m`` of a hand in 3-D and ``hand_distance_px`` in pixels; kept
   superpixels are merged into connected regions, grown over connected pixels at their depth,
   whose boxes are the frame's candidates. A region lying wholly within the hand joints' error
   (``hand_radius_m + hand_margin_m``) of the hand bones is the hand itself and is dropped.
4. Tracking: every track's box is carried to the next frame by ORB keypoint matching inside the
   box and RANSAC (``cv2.estimateAffinePartial2D``), then snapped to the best-overlapping new
   candidate; a candidate left over continues an unsupported track whose box centre is within
   ``link_distance`` box diagonals of its own (an object missed for a few frames moves on, and
   its stale box no longer overlaps it); other unmatched candidates start tracks; a track with
   no candidate support for ``max_track_gap`` frames ends (its unsupported tail is dropped).
5. Per track and frame: the box (working grid and colour pixels), the 3-D distance of its centre
   to the nearest hand, and an appearance descriptor (see :func:`box_descriptor`).

A clip's trajectory is the track covering at least ``min_clip_coverage`` of the clip that is
closest to the hands on average (with ``clip_prefer_end``, among those reaching the clip's last
frame, where its box is read, when there are any); its per-frame descriptors (edge-filled) are
concatenated.
Clips with no such track have no object (``has_object`` False); the corpus marks them
``MISSING_WORD``.

The paper's "fast edge" superpixels (Dollar & Zitnick) need opencv-contrib, and its kernel
descriptors (Bo et al.) have no maintained Python implementation; SLIC/Felzenszwalb and the
histogram descriptors below are the stand-ins, SIFT is replaced by ORB (faster, same role).

This module reads no files (frames come in as arrays) and builds no dictionaries.

Shapes: T frames, N tracks, M track-frames (rows of all tracks), Dd descriptor dims, C clips.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import cv2
import numpy as np
from skimage.feature import local_binary_pattern
from skimage.segmentation import felzenszwalb, slic

from wbtm.data.camera import KinectCamera
from wbtm.data.skeleton import BONES
from wbtm.features.clips import Clips, clip_frame_index
from wbtm.features.spec import ObjectSpec

__all__ = ["ObjectTracks", "ObjectTracker", "track_objects", "clip_object_features",
           "box_descriptor", "DESCRIPTOR_DIM", "box_iou", "Candidate"]

HAND_JOINTS = (7, 11)  # HandLeft, HandRight
_HAND_BONES = {(6, 7), (7, 21), (6, 22), (10, 11), (11, 23), (10, 24)}
_BODY_BONES = np.array([b for b in BONES if b not in _HAND_BONES], dtype=np.int64)
# torso and head are much thicker than the limbs: their bones get a larger radius
_TORSO_BONES = {(0, 1), (1, 20), (20, 2), (0, 12), (0, 16), (20, 4), (20, 8), (2, 3)}
_IS_TORSO = np.array([tuple(b) in _TORSO_BONES for b in _BODY_BONES.tolist()])
_HAND_BONE_ARR = np.array(sorted(_HAND_BONES), dtype=np.int64)
# a linked candidate's box area lies within this factor of the track's (see ObjectTracker._link)
_LINK_AREA_RATIO = 3.0

_HOG_BINS, _HOG_CELLS = 9, 2
_HUE_BINS, _SAT_BINS, _VAL_BINS = 8, 4, 4
_LBP_P = 8
_DGRAD_BINS = 8
_NORMAL_BINS = 3
DESCRIPTOR_DIM = (_HOG_BINS * _HOG_CELLS * _HOG_CELLS + _HUE_BINS + _SAT_BINS + _VAL_BINS
                  + (_LBP_P + 2) + (_DGRAD_BINS + 1) + _NORMAL_BINS * _NORMAL_BINS + 3)
"""Dd: 36 gradient (HOG-like, 2 x 2 cells) + 16 colour (HSV) + 10 LBP + 9 depth gradient
+ 9 surface normal + 3 geometry (width, height in metres, depth spread)."""


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of boxes ``a`` (..., 4) and ``b`` (..., 4) ``(x0, y0, x1, y1)``, broadcast; 0 if NaN."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    iw = np.clip(np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]), 0, None)
    ih = np.clip(np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]), 0, None)
    inter = iw * ih
    area = lambda x: (x[..., 2] - x[..., 0]) * (x[..., 3] - x[..., 1])  # noqa: E731
    union = area(a) + area(b) - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        iou = np.where(union > 0, inter / union, 0.0)
    return np.nan_to_num(iou, nan=0.0)


@dataclass(frozen=True, eq=False)
class ObjectTracks:
    """All object tracks of one video, ragged: track i owns rows ``offsets[i]:offsets[i+1]``,
    one per frame from ``starts[i]``.

    Attributes
    ----------
    num_frames : int
    starts : (N,) int64
    offsets : (N + 1,) int64
    boxes : (M, 4) float32 working-grid boxes.
    color_boxes : (M, 4) float32 colour-image boxes at the video's colour resolution.
    hand_distance : (M,) float32 metres from the box centre to the nearest hand.
    descriptors : (M, Dd) float32.
    supported : (M,) bool, whether a candidate confirmed the box in that frame.
    """

    num_frames: int
    starts: np.ndarray
    offsets: np.ndarray
    boxes: np.ndarray
    color_boxes: np.ndarray
    hand_distance: np.ndarray
    descriptors: np.ndarray
    supported: np.ndarray

    @property
    def num_tracks(self) -> int:
        return int(self.starts.shape[0])

    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"num_frames": np.array(self.num_frames), "starts": self.starts,
                "offsets": self.offsets, "boxes": self.boxes, "color_boxes": self.color_boxes,
                "hand_distance": self.hand_distance, "descriptors": self.descriptors,
                "supported": self.supported}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> ObjectTracks:
        return cls(int(a["num_frames"]), np.asarray(a["starts"], np.int64),
                   np.asarray(a["offsets"], np.int64), np.asarray(a["boxes"], np.float32),
                   np.asarray(a["color_boxes"], np.float32),
                   np.asarray(a["hand_distance"], np.float32),
                   np.asarray(a["descriptors"], np.float32), np.asarray(a["supported"], bool))

    @classmethod
    def empty(cls, num_frames: int) -> ObjectTracks:
        z4 = np.zeros((0, 4), np.float32)
        return cls(num_frames, np.zeros(0, np.int64), np.zeros(1, np.int64), z4, z4.copy(),
                   np.zeros(0, np.float32), np.zeros((0, DESCRIPTOR_DIM), np.float32),
                   np.zeros(0, bool))

    def track_boxes(self, i: int, color: bool = True) -> np.ndarray:
        """(T, 4) boxes of track i over the whole video, NaN outside it."""
        out = np.full((self.num_frames, 4), np.nan, np.float32)
        s, a, b = int(self.starts[i]), int(self.offsets[i]), int(self.offsets[i + 1])
        out[s:s + b - a] = (self.color_boxes if color else self.boxes)[a:b]
        return out


@dataclass(frozen=True)
class Candidate:
    """One candidate object region in a frame (working-grid box)."""

    box: np.ndarray
    pixels: int
    hand_distance: float


# ----------------------------------------------------------------------------- descriptor


def _edge_directions(bins: int, period: float) -> np.ndarray:
    """(bins - 1, 2) unit vectors of the inner bin edges b * period / bins (b = 1 .. bins - 1),
    rounded to 12 digits so that the last bit of numpy's cos and sin (SIMD kernels that differ
    between CPUs) cannot move them."""
    t = np.arange(1, bins) * (period / bins)
    return np.round(np.stack([np.cos(t), np.sin(t)], axis=1), 12)


def orientation_bins(gx: np.ndarray, gy: np.ndarray, bins: int, signed: bool) -> np.ndarray:
    """Bin index (int64, shape of ``gx``) of each gradient's orientation.

    Bin b holds the angles in [b, b + 1) x period / bins, period 2 pi (``signed``) or pi (the
    direction only). The bins are found by the signs of cross products with the bin edges in
    float64, not by ``arctan2``: numpy's SIMD ``arctan2`` differs in the last bit between CPUs
    (AVX2 and AVX-512 builds), and gradients that lie on an edge, such as the diagonals of
    quantised depth, then fell into different bins on different machines. Here a gradient
    within 1e-12 rad of an edge belongs to the bin above it, on every CPU; a zero gradient to
    bin 0 (it carries no weight).
    """
    if signed and bins % 2:
        raise ValueError(f"a signed orientation histogram needs an even number of bins, got {bins}")
    x = np.asarray(gx, dtype=np.float64)
    y = np.asarray(gy, dtype=np.float64)
    # fold into the half-plane [0, pi); signed gradients there take the upper half of the bins
    lower = (y < 0) | ((y == 0) & (x < 0))
    x, y = np.where(lower, -x, x), np.where(lower, -y, y)
    half = bins // 2 if signed else bins
    edges = _edge_directions(half, np.pi)
    # sin(angle - edge) * |g|: >= 0 when the angle is at or above the edge (both in [0, pi))
    cross = edges[:, 0, None] * y.reshape(1, -1) - edges[:, 1, None] * x.reshape(1, -1)
    tol = 1e-12 * np.sqrt(x * x + y * y).reshape(1, -1)
    b = (cross >= -tol).sum(axis=0).reshape(x.shape)
    b[(x == 0) & (y == 0)] = 0
    return b + half * lower if signed else b


def _orient_hist(gx: np.ndarray, gy: np.ndarray, bins: int, signed: bool) -> np.ndarray:
    mag = np.sqrt(gx.astype(np.float64) ** 2 + gy.astype(np.float64) ** 2)
    b = orientation_bins(gx, gy, bins, signed)
    return np.bincount(b.ravel(), weights=mag.ravel(), minlength=bins)


def _l1(h: np.ndarray) -> np.ndarray:
    s = h.sum()
    return h / s if s > 0 else h


def box_descriptor(rgb: np.ndarray, z: np.ndarray, valid: np.ndarray, fx: float, fy: float,
                   size: int = 32) -> np.ndarray:
    """(Dd,) float32 appearance descriptor of one box crop.

    Parameters
    ----------
    rgb : (h, w, 3) uint8 registered colour crop.
    z : (h, w) float depth in metres; ``valid`` (h, w) bool where z is measured.
    fx, fy : working-grid focal lengths in pixels (for metric sizes and normals).
    size : crops are resized to ``size x size`` first.

    Blocks (each L1- or L2-normalised so that no block dominates by scale): HOG-like gradient
    orientation histograms over 2 x 2 cells (L2); hue histogram weighted by saturation, and
    saturation and value histograms (L1); uniform LBP(8, 1) histogram (L1); depth-gradient
    orientation histogram (L1) and mean depth-gradient magnitude; surface-normal histogram over
    a 3 x 3 grid of the normal's (x, y) (L1); width and height in metres and depth spread.
    """
    h, w = z.shape
    out = np.zeros(DESCRIPTOR_DIM, np.float32)
    if h < 2 or w < 2:
        return out
    zmed = float(np.median(z[valid])) if valid.any() else 0.0
    zc = np.where(valid, z, zmed).astype(np.float32)
    col = cv2.resize(rgb, (size, size), interpolation=cv2.INTER_AREA)
    dep = cv2.resize(zc, (size, size), interpolation=cv2.INTER_NEAREST)
    gray = cv2.cvtColor(col, cv2.COLOR_RGB2GRAY).astype(np.float32)
    gx = cv2.Sobel(gray, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(gray, cv2.CV_32F, 0, 1, ksize=3)
    parts = []
    half = size // _HOG_CELLS
    hog = []
    for i in range(_HOG_CELLS):
        for j in range(_HOG_CELLS):
            sl = (slice(i * half, (i + 1) * half), slice(j * half, (j + 1) * half))
            hog.append(_orient_hist(gx[sl], gy[sl], _HOG_BINS, signed=False))
    hog = np.concatenate(hog)
    n = np.linalg.norm(hog)
    parts.append(hog / n if n > 0 else hog)
    hsv = cv2.cvtColor(col, cv2.COLOR_RGB2HSV)  # H in [0, 180)
    hue, sat, val = hsv[..., 0].ravel(), hsv[..., 1].ravel() / 255.0, hsv[..., 2].ravel()
    parts.append(_l1(np.bincount(np.minimum(hue.astype(np.int64) * _HUE_BINS // 180,
                                            _HUE_BINS - 1), weights=sat, minlength=_HUE_BINS)))
    parts.append(_l1(np.bincount(np.minimum((sat * _SAT_BINS).astype(np.int64), _SAT_BINS - 1),
                                 minlength=_SAT_BINS).astype(np.float64)))
    parts.append(_l1(np.bincount(val.astype(np.int64) * _VAL_BINS // 256,
                                 minlength=_VAL_BINS).astype(np.float64)))
    lbp = local_binary_pattern(gray.astype(np.uint8), _LBP_P, 1, method="uniform")
    parts.append(_l1(np.bincount(lbp.astype(np.int64).ravel(), minlength=_LBP_P + 2)
                     .astype(np.float64)[:_LBP_P + 2]))
    # depth in metres; the pixel pitch at depth z is z / f metres
    pitch_x = max(zmed, 1e-3) / fx * (w / size)
    pitch_y = max(zmed, 1e-3) / fy * (h / size)
    dzx = cv2.Sobel(dep, cv2.CV_32F, 1, 0, ksize=3) / 8.0 / pitch_x
    dzy = cv2.Sobel(dep, cv2.CV_32F, 0, 1, ksize=3) / 8.0 / pitch_y
    dg = _orient_hist(dzx, dzy, _DGRAD_BINS, signed=True)
    parts.append(_l1(dg))
    parts.append(np.array([math.tanh(float(np.sqrt(dzx.astype(np.float64) ** 2
                                                   + dzy.astype(np.float64) ** 2).mean()))]))
    nrm = np.stack([-dzx, -dzy, np.ones_like(dzx)], axis=-1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    q = np.minimum(((nrm[..., :2] + 1.0) / 2.0 * _NORMAL_BINS).astype(np.int64), _NORMAL_BINS - 1)
    parts.append(_l1(np.bincount((q[..., 0] * _NORMAL_BINS + q[..., 1]).ravel(),
                                 minlength=_NORMAL_BINS ** 2).astype(np.float64)))
    spread = float(np.std(z[valid])) if valid.any() else 0.0
    parts.append(np.array([w * zmed / fx, h * zmed / fy, spread]))
    out[:] = np.concatenate(parts).astype(np.float32)
    return np.nan_to_num(out, nan=0.0, posinf=0.0, neginf=0.0)


# ----------------------------------------------------------------------------- per frame


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray,
              radius: np.ndarray | float = 0.0) -> np.ndarray:
    """(n,) min over segments a->b (s, 3) of (distance of points p (n, 3) - radius).

    One segment at a time on the points' coordinate columns: no (n, s, 3) temporaries, which
    made this the tracker's largest cost (each sum over x, y, z is added in that order, as a
    reduction over the last axis of length 3 adds it)."""
    ab = b - a
    den = np.maximum((ab * ab).sum(-1), 1e-12)
    rad = np.broadcast_to(np.asarray(radius, dtype=np.float64), den.shape)
    px, py, pz = (np.ascontiguousarray(p[:, i]) for i in range(3))
    out = np.full(p.shape[0], np.inf)
    for (ax, ay, az), (bx, by, bz), dd, r in zip(a, ab, den, rad, strict=True):
        dx, dy, dz = px - ax, py - ay, pz - az
        t = dx * bx
        t += dy * by
        t += dz * bz
        t /= dd
        np.clip(t, 0.0, 1.0, out=t)
        dx -= t * bx
        dy -= t * by
        dz -= t * bz
        dx *= dx
        dx += dy * dy
        dx += dz * dz
        np.sqrt(dx, out=dx)
        dx -= r
        np.minimum(out, dx, out=out)
    return out


@dataclass
class _Track:
    start: int
    boxes: list = field(default_factory=list)
    supported: list = field(default_factory=list)
    gap: int = 0

    @property
    def box(self) -> np.ndarray:
        return self.boxes[-1]


class ObjectTracker:
    """Streaming interactive-object tracker (one instance per video or live stream).

    Call :meth:`update` once per frame in order, then :meth:`finish`. Per-frame work is bounded
    by the windows around the hands, so it suits the online watcher as well as batch extraction.

    Parameters
    ----------
    camera : the recording's calibration (intrinsics at its own depth/colour resolution).
    spec : object settings.
    """

    def __init__(self, camera: KinectCamera, spec: ObjectSpec | None = None):
        self.camera = camera
        self.spec = spec or ObjectSpec()
        self._t = 0
        self._grid_shape: tuple[int, int] | None = None
        self._tracks: list[_Track] = []
        self._done: list[_Track] = []
        self._rows: dict[int, list] = {}
        self._prev_gray: np.ndarray | None = None
        s = self.spec
        if s.background == "mog2":
            mk = lambda: cv2.createBackgroundSubtractorMOG2(  # noqa: E731
                history=s.background_history, varThreshold=s.background_threshold,
                detectShadows=False)
        else:
            mk = lambda: cv2.createBackgroundSubtractorKNN(  # noqa: E731
                history=s.background_history, dist2Threshold=25.0 * s.background_threshold,
                detectShadows=False)
        self._bg_color, self._bg_depth = mk(), mk()
        self._orb = cv2.ORB_create(nfeatures=s.orb_features, scaleFactor=1.3, nlevels=2,
                                   edgeThreshold=9, patchSize=9, fastThreshold=5)
        self._matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)

    # -- geometry set-up on the first frame
    def _setup(self, depth_shape: tuple[int, int], color_shape: tuple[int, int]) -> None:
        dh, dw = depth_shape
        w = min(int(self.spec.work_width), dw)
        h = max(1, int(round(dh * w / dw)))
        cam = self.camera.resized(depth_size=(w, h), color_size=(color_shape[1], color_shape[0]))
        self._grid_shape = (h, w)
        self._cam = cam
        self._color_shape = color_shape
        di = cam.depth
        v, u = np.mgrid[0:h, 0:w].astype(np.float32)
        self._rx = (di.cx - u) / di.fx
        self._ry = (di.cy - v) / di.fy
        self._u, self._v = u, v
        self._rot = np.asarray(cam.rotation, np.float32).reshape(3, 3)
        self._trans = np.asarray(cam.translation, np.float32)
        self._px_scale = w / 256.0

    def _register(self, rgb: np.ndarray, depth: np.ndarray):
        h, w = self._grid_shape
        s = self.spec
        dz = cv2.resize(depth, (w, h), interpolation=cv2.INTER_NEAREST).astype(np.float32) / 1e3
        valid = (dz > 0) & (dz < s.depth_max_m)
        fill = float(np.median(dz[valid])) if valid.any() else 2.0
        z = np.where(valid, dz, fill).astype(np.float32)
        x, y = z * self._rx, z * self._ry
        r, t = self._rot, self._trans
        xc = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + t[0]
        yc = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + t[1]
        zc = np.maximum(r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + t[2], 1e-3)
        ci = self._cam.color
        mx = (ci.cx - ci.fx * xc / zc).astype(np.float32)
        my = (ci.cy - ci.fy * yc / zc).astype(np.float32)
        reg = cv2.remap(rgb, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        return reg, z, valid, np.stack([x, y, z], axis=-1)

    def _candidates(self, reg, z, valid, pts, fg, joints) -> list[Candidate]:
        s = self.spec
        h, w = self._grid_shape
        di = self._cam.depth
        hands = joints[list(HAND_JOINTS)].astype(np.float64)
        uv = di.project(hands)
        rois = []
        for k in range(len(HAND_JOINTS)):
            if not (np.isfinite(uv[k]).all() and hands[k, 2] > 0.1):
                continue
            r = di.fx * s.hand_reach_m / hands[k, 2]
            box = [int(max(0, uv[k, 0] - r)), int(max(0, uv[k, 1] - r)),
                   int(min(w, uv[k, 0] + r + 1)), int(min(h, uv[k, 1] + r + 1))]
            if box[2] - box[0] >= 4 and box[3] - box[1] >= 4:
                rois.append(box)
        if len(rois) == 2 and box_iou(np.array(rois[0]), np.array(rois[1])) > 0:
            a, b = rois
            rois = [[min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]]
        ok_hands = np.isfinite(uv).all(axis=1) & (hands[:, 2] > 0.1)
        if not ok_hands.any():
            return []
        hands, uv = hands[ok_hands], uv[ok_hands]
        out: list[Candidate] = []
        for x0, y0, x1, y1 in rois:
            out.extend(self._roi_candidates(reg, z, valid, pts, fg, joints, hands, uv,
                                            x0, y0, x1, y1))
        return out

    def _person(self, p: np.ndarray, z: np.ndarray, valid: np.ndarray, joints: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Person mask and distance to the hand bones of the ROI points.

        ``p`` (n, 3) camera-space points of the ROI, ``z`` / ``valid`` its (rh, rw) depth.
        Returns (n,) bool person and (n,) float metres to the nearest hand bone. A depth edge
        is a 3 x 3 depth range steeper than ``depth_edge_slope`` (depth over lateral distance).

        The person is every point within its bone radius of a body bone or ``hand_radius_m``
        of a hand bone, plus the points up to ``person_margin_m`` beyond the body-bone radii
        that are connected to those through pixels on no depth edge: skeleton errors put the true
        surface of a limb or the torso a few centimetres off its bones, and that fringe moves
        with the person. Points within ``hand_radius_m + person_margin_m`` of the hand bones
        are never added this way, so an object held in the hand is not taken for the arm it
        touches.
        """
        s = self.spec
        j = joints.astype(np.float64)
        radius = np.where(_IS_TORSO, s.torso_radius_m, s.body_radius_m)
        dbody = _seg_dist(p, j[_BODY_BONES[:, 0]], j[_BODY_BONES[:, 1]], radius)
        dhand = _seg_dist(p, j[_HAND_BONE_ARR[:, 0]], j[_HAND_BONE_ARR[:, 1]])
        core = (dbody < 0.0) | (dhand < s.hand_radius_m)
        if s.person_margin_m <= 0:
            return core, dhand
        k = np.ones((3, 3), np.uint8)
        zf = np.where(valid, z, 0.0).astype(np.float32)
        # a depth edge: neighbours (2 pixels apart across the 3 x 3 window) differ by more
        # than a surface inclined at ``depth_edge_slope`` (depth over lateral) would give
        pitch = 2.0 * zf / self._cam.depth.fx
        step = (cv2.dilate(zf, k) - cv2.erode(zf, k)) > s.depth_edge_slope * pitch
        smooth = (valid & ~step & ~cv2.dilate((~valid).astype(np.uint8), k).astype(bool)).ravel()
        band = (dbody < s.person_margin_m) & (dhand >= s.hand_radius_m + s.person_margin_m)
        grow = ((core | band) & smooth).reshape(z.shape).astype(np.uint8)
        ncomp, comp = cv2.connectedComponents(grow, connectivity=4)
        comp = comp.ravel()
        seeded = np.zeros(ncomp, bool)
        seeded[comp[core & smooth]] = True
        seeded[0] = False
        return core | (band & seeded[comp]), dhand

    def _roi_candidates(self, reg, z, valid, pts, fg, joints, hands, uv, x0, y0, x1, y1):
        s = self.spec
        sl = (slice(y0, y1), slice(x0, x1))
        rh, rw = y1 - y0, x1 - x0
        n = rh * rw
        p = pts[sl].reshape(-1, 3).astype(np.float64)
        val = valid[sl].ravel()
        body, dhand = self._person(p, z[sl], val.reshape(rh, rw), joints)
        d3 = np.sqrt(((p[:, None, :] - hands[None]) ** 2).sum(-1)).min(axis=1)
        uu = self._u[sl].ravel()[:, None] - uv[None, :, 0]
        vv = self._v[sl].ravel()[:, None] - uv[None, :, 1]
        dp = np.sqrt(uu * uu + vv * vv).min(axis=1)
        lab = cv2.cvtColor(np.ascontiguousarray(reg[sl]), cv2.COLOR_RGB2LAB).astype(np.float32)
        img = np.dstack([lab, np.where(valid[sl], z[sl], 0.0)[..., None] * 100.0])
        if s.superpixel == "slic":
            labels = slic(img, n_segments=max(1, n // max(1, s.superpixel_size_px)),
                          compactness=s.slic_compactness, channel_axis=-1, convert2lab=False,
                          start_label=0, enforce_connectivity=True)
        else:
            labels = felzenszwalb(img, scale=s.felzenszwalb_scale, sigma=0.5,
                                  min_size=max(1, s.superpixel_size_px // 4), channel_axis=-1)
        lab_f = labels.ravel().astype(np.int64)
        nreg = int(lab_f.max()) + 1
        usable = val & ~body
        cnt = np.bincount(lab_f, minlength=nreg)
        cnt_use = np.bincount(lab_f, weights=usable, minlength=nreg)
        fg_use = np.bincount(lab_f, weights=usable & fg[sl].ravel(), minlength=nreg)
        min3 = np.full(nreg, np.inf)
        np.minimum.at(min3, lab_f[usable], d3[usable])
        minp = np.full(nreg, np.inf)
        np.minimum.at(minp, lab_f[usable], dp[usable])
        keep = ((cnt_use >= s.min_region_px) & (fg_use >= s.min_foreground_fraction * cnt_use)
                & (cnt <= s.max_region_fraction * n) & (min3 <= s.hand_distance_m)
                & (minp <= s.hand_distance_px * self._px_scale))
        if not keep.any():
            return []
        near = usable & (d3 <= s.hand_reach_m)
        mask = (keep[lab_f] & near).reshape(rh, rw).astype(np.uint8)
        ncomp, comp, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        zf = z[sl].ravel()
        out = []
        for c in range(1, ncomp):
            area = int(stats[c, cv2.CC_STAT_AREA])
            if area < s.min_region_px:
                continue
            sel = comp.ravel() == c
            if s.grow_depth_m > 0:
                # grow over the connected pixels at the region's depth: a moving object is
                # often only partly foreground, and hands or the body split it
                zc = float(np.median(zf[sel]))
                grow = (near & (np.abs(zf - zc) <= s.grow_depth_m)).reshape(rh, rw)
                _, gl = cv2.connectedComponents(grow.astype(np.uint8), connectivity=8)
                ids = np.unique(gl.ravel()[sel])
                sel = np.isin(gl.ravel(), ids[ids > 0]) | sel
            if np.count_nonzero(dhand[sel] > s.hand_radius_m + s.hand_margin_m) < s.min_region_px:
                continue  # all within the hand joints' error of the hand: the hand itself
            ys, xs = np.divmod(np.nonzero(sel)[0], rw)
            out.append(Candidate(np.array([x0 + xs.min(), y0 + ys.min(), x0 + xs.max() + 1,
                                           y0 + ys.max() + 1], np.float32), int(sel.sum()),
                                 float(d3[sel].min())))
        return out

    def _propagate(self, box: np.ndarray, gray: np.ndarray) -> np.ndarray | None:
        """Carry ``box`` from the previous frame into ``gray`` by ORB matching + RANSAC."""
        s = self.spec
        h, w = self._grid_shape
        prev = self._prev_gray
        bw, bh = box[2] - box[0], box[3] - box[1]

        def window(m):
            return (int(max(0, box[0] - m * bw)), int(max(0, box[1] - m * bh)),
                    int(min(w, box[2] + m * bw)), int(min(h, box[3] + m * bh)))

        a = window(0.15)
        b = window(1.0)
        if a[2] - a[0] < 8 or a[3] - a[1] < 8:
            return None
        k1, d1 = self._orb.detectAndCompute(prev[a[1]:a[3], a[0]:a[2]], None)
        k2, d2 = self._orb.detectAndCompute(gray[b[1]:b[3], b[0]:b[2]], None)
        if d1 is None or d2 is None or len(k1) < s.min_inliers or len(k2) < s.min_inliers:
            return None
        matches = self._matcher.match(d1, d2)
        if len(matches) < s.min_inliers:
            return None
        p1 = np.float32([k1[m.queryIdx].pt for m in matches]) + np.float32([a[0], a[1]])
        p2 = np.float32([k2[m.trainIdx].pt for m in matches]) + np.float32([b[0], b[1]])
        m, inl = cv2.estimateAffinePartial2D(p1, p2, method=cv2.RANSAC,
                                             ransacReprojThreshold=s.ransac_threshold_px)
        if m is None or inl is None or int(inl.sum()) < s.min_inliers:
            return None
        corners = np.float32([[box[0], box[1]], [box[2], box[1]], [box[0], box[3]],
                              [box[2], box[3]]])
        moved = corners @ m[:, :2].T + m[:, 2]
        nb = np.array([moved[:, 0].min(), moved[:, 1].min(), moved[:, 0].max(),
                       moved[:, 1].max()], np.float32)
        nb[[0, 2]] = nb[[0, 2]].clip(0, w)
        nb[[1, 3]] = nb[[1, 3]].clip(0, h)
        if nb[2] - nb[0] < 2 or nb[3] - nb[1] < 2:
            return None
        return nb

    def _link(self, ref: np.ndarray, cands: list[Candidate], used_t: set, used_c: set) -> None:
        """Give candidates left over by the IoU association to nearby unsupported tracks.

        A track that lost its object for a few frames (occluded, blurred, turned) keeps a
        stale or drifted box that the object's reappearing candidate overlaps little; without
        this the candidate starts a second track of the same object, and the object's
        trajectory breaks into short pieces. A candidate continues the unsupported track whose
        predicted (or last) box centre lies within ``link_distance`` box diagonals of its own
        centre (nearest first; candidates nearest the hands choose first) when the two box
        areas differ by less than ``_LINK_AREA_RATIO``. ``ref`` (N, 4) are the tracks' boxes
        used for the IoU association; ``used_t`` / ``used_c`` are updated in place.
        """
        free = [i for i in range(len(self._tracks)) if i not in used_t]
        if not free:
            return
        fb = ref[free]
        fc = (fb[:, :2] + fb[:, 2:]) / 2
        fdiag = np.maximum(np.hypot(fb[:, 2] - fb[:, 0], fb[:, 3] - fb[:, 1]), 1.0)
        farea = np.maximum((fb[:, 2] - fb[:, 0]) * (fb[:, 3] - fb[:, 1]), 1.0)
        taken = np.zeros(len(free), bool)
        order = sorted((k for k in range(len(cands)) if k not in used_c),
                       key=lambda k: cands[k].hand_distance)
        for k in order:
            b = cands[k].box
            d = np.hypot(*((b[:2] + b[2:]) / 2 - fc).T) / fdiag
            ratio = max((b[2] - b[0]) * (b[3] - b[1]), 1.0) / farea
            ok = ~taken & (d <= self.spec.link_distance) & (ratio < _LINK_AREA_RATIO) \
                & (ratio > 1.0 / _LINK_AREA_RATIO)
            if not ok.any():
                continue
            j = int(np.argmin(np.where(ok, d, np.inf)))
            taken[j] = True
            used_t.add(free[j])
            used_c.add(k)
            tr = self._tracks[free[j]]
            tr.boxes.append(b)
            tr.supported.append(True)
            tr.gap = 0

    def _row(self, box, reg, z, valid, hands_ok):
        """Colour box, hand distance and descriptor of a working-grid box in this frame."""
        x0, y0 = int(np.floor(box[0])), int(np.floor(box[1]))
        x1, y1 = max(x0 + 1, int(np.ceil(box[2]))), max(y0 + 1, int(np.ceil(box[3])))
        zc, vc = z[y0:y1, x0:x1], valid[y0:y1, x0:x1]
        zm = float(np.median(zc[vc])) if vc.any() else float(np.median(zc))
        di = self._cam.depth
        corners = di.unproject(np.array([box[0], box[2], box[0], box[2]]),
                               np.array([box[1], box[1], box[3], box[3]]), np.full(4, zm))
        cp = self.camera.to_color_pixels(corners)
        cbox = np.array([cp[:, 0].min(), cp[:, 1].min(), cp[:, 0].max(), cp[:, 1].max()],
                        np.float32)
        centre = di.unproject(np.array([(box[0] + box[2]) / 2]),
                              np.array([(box[1] + box[3]) / 2]), np.array([zm]))[0]
        hd = float(np.linalg.norm(hands_ok - centre, axis=1).min()) if len(hands_ok) else 1e3
        desc = box_descriptor(self._reg[y0:y1, x0:x1], zc, vc, di.fx, di.fy,
                              self.spec.descriptor_size)
        return cbox, hd, desc

    def update(self, rgb: np.ndarray, depth: np.ndarray, joints: np.ndarray) -> list[Candidate]:
        """Process the next frame.

        Parameters
        ----------
        rgb : (H, W, 3) uint8 RGB colour frame (any resolution with the camera's field of view).
        depth : (h, w) uint16 depth in millimetres.
        joints : (J, 3) gap-filled camera-space joints of the main person, metres.

        Returns the frame's candidates (working-grid boxes).
        """
        rgb = np.asarray(rgb)
        depth = np.asarray(depth)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"frame {self._t}: colour must be (H, W, 3) uint8, found "
                             f"{rgb.shape} {rgb.dtype}")
        if depth.ndim != 2:
            raise ValueError(f"frame {self._t}: depth must be (H, W), found {depth.shape}")
        if self._grid_shape is None:
            self._setup(depth.shape, rgb.shape[:2])
        elif rgb.shape[:2] != self._color_shape:
            raise ValueError(f"frame {self._t}: colour is {rgb.shape[1]}x{rgb.shape[0]}, earlier "
                             f"frames were {self._color_shape[1]}x{self._color_shape[0]}")
        s = self.spec
        reg, z, valid, pts = self._register(rgb, depth)
        self._reg = reg
        lr = float(s.background_learning_rate)
        d8 = np.where(valid, z / s.depth_max_m * 255.0, 0).astype(np.uint8)
        fg = (self._bg_color.apply(reg, learningRate=lr) > 0)
        fg |= (self._bg_depth.apply(d8, learningRate=lr) > 0)
        joints = np.asarray(joints, dtype=np.float64)
        cands = self._candidates(reg, z, valid, pts, fg, joints) if np.isfinite(joints).all() \
            else []
        gray = cv2.cvtColor(reg, cv2.COLOR_RGB2GRAY)
        preds = []
        for tr in self._tracks:
            pb = self._propagate(tr.box, gray) if self._prev_gray is not None else None
            preds.append(pb)
        # greedy association by IoU between predicted (or last) boxes and candidates
        used_t, used_c = set(), set()
        if self._tracks and cands:
            ref = np.stack([p if p is not None else tr.box
                            for p, tr in zip(preds, self._tracks, strict=True)])
            cb = np.stack([c.box for c in cands])
            iou = box_iou(ref[:, None, :], cb[None, :, :])
            for flat in np.argsort(-iou, axis=None):
                i, k = np.unravel_index(flat, iou.shape)
                if iou[i, k] < s.match_iou:
                    break
                if i in used_t or k in used_c:
                    continue
                used_t.add(int(i))
                used_c.add(int(k))
                tr = self._tracks[i]
                tr.boxes.append(cands[k].box)
                tr.supported.append(True)
                tr.gap = 0
            if s.link_distance > 0:
                self._link(ref, cands, used_t, used_c)
        alive = []
        for i, tr in enumerate(self._tracks):
            if i not in used_t:
                tr.boxes.append(preds[i] if preds[i] is not None else tr.box.copy())
                tr.supported.append(False)
                tr.gap += 1
            if tr.gap > s.max_track_gap:
                self._close(tr)
            else:
                alive.append(tr)
        for k, c in enumerate(cands):
            if k not in used_c:
                alive.append(_Track(start=self._t, boxes=[c.box], supported=[True]))
        self._tracks = alive
        hands = joints[list(HAND_JOINTS)]
        hands_ok = hands[np.isfinite(hands).all(axis=1)]
        for tr in self._tracks:
            self._rows.setdefault(id(tr), []).append(self._row(tr.box, reg, z, valid, hands_ok))
        self._prev_gray = gray
        self._t += 1
        return cands

    def _close(self, tr: _Track) -> None:
        sup = np.asarray(tr.supported)
        if sup.any():
            keep = int(np.nonzero(sup)[0].max()) + 1
            tr.boxes = tr.boxes[:keep]
            tr.supported = tr.supported[:keep]
            self._rows[id(tr)] = self._rows[id(tr)][:keep]
            self._done.append(tr)
        else:
            self._rows.pop(id(tr), None)

    def finish(self) -> ObjectTracks:
        """Close all tracks and return them (the tracker is spent afterwards)."""
        for tr in self._tracks:
            self._close(tr)
        self._tracks = []
        done = sorted(self._done, key=lambda tr: tr.start)
        if not done:
            return ObjectTracks.empty(self._t)
        rows = [self._rows[id(tr)] for tr in done]
        lengths = np.array([len(r) for r in rows], np.int64)
        offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        flat = [row for r in rows for row in r]
        return ObjectTracks(
            num_frames=self._t,
            starts=np.array([tr.start for tr in done], np.int64),
            offsets=offsets,
            boxes=np.concatenate([np.stack(tr.boxes) for tr in done]).astype(np.float32),
            color_boxes=np.stack([r[0] for r in flat]).astype(np.float32),
            hand_distance=np.array([r[1] for r in flat], np.float32),
            descriptors=np.stack([r[2] for r in flat]).astype(np.float32),
            supported=np.concatenate([np.asarray(tr.supported, bool) for tr in done]),
        )


def track_objects(frames: Iterable[tuple[np.ndarray, np.ndarray]], joints: np.ndarray,
                  camera: KinectCamera, spec: ObjectSpec | None = None) -> ObjectTracks:
    """Run :class:`ObjectTracker` over a video.

    Parameters
    ----------
    frames : iterable of ``(rgb (H, W, 3) uint8, depth (h, w) uint16 mm)``, one per frame.
    joints : (T, J, 3) gap-filled camera-space joints of the main person (no NaN).
    camera : the recording's calibration.
    """
    tracker = ObjectTracker(camera, spec)
    joints = np.asarray(joints)
    n = 0
    for n, (rgb, depth) in enumerate(frames, start=1):
        if n > joints.shape[0]:
            raise ValueError(f"more frames than skeleton frames ({joints.shape[0]})")
        tracker.update(rgb, depth, joints[n - 1])
    if n != joints.shape[0]:
        raise ValueError(f"{n} frames for a skeleton of {joints.shape[0]} frames")
    return tracker.finish()


def clip_object_features(tracks: ObjectTracks, clips: Clips,
                         spec: ObjectSpec | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Interactive-object-trajectory features of every clip, from the video's tracks.

    Returns
    -------
    features : (C, L' Dd) float32, zeros where there is no object (L' = clip length, or
        ``descriptor_frames`` evenly spaced frames when that is > 0).
    has_object : (C,) bool.
    boxes : (C, 4) float32 colour-image box in the clip's last frame, NaN without object.
    """
    spec = spec or ObjectSpec()
    if clips.num_frames != tracks.num_frames:
        raise ValueError(f"clips were cut for {clips.num_frames} frames, the tracks cover "
                         f"{tracks.num_frames}")
    idx = clip_frame_index(clips)
    if spec.descriptor_frames > 0:
        pos = np.unique(np.linspace(0, clips.length - 1, spec.descriptor_frames).round()
                        .astype(np.int64))
    else:
        pos = np.arange(clips.length)
    c = idx.shape[0]
    feats = np.zeros((c, len(pos) * DESCRIPTOR_DIM), np.float32)
    boxes = np.full((c, 4), np.nan, np.float32)
    has = np.zeros(c, bool)
    if tracks.num_tracks == 0:
        return feats, has, boxes
    cs, ce = clips.frame_ranges[:, 0], clips.frame_ranges[:, 1]
    ts = tracks.starts[:, None]
    te = ts + tracks.lengths()[:, None]
    lo, hi = np.maximum(cs[None], ts), np.minimum(ce[None], te)
    overlap = np.clip(hi - lo, 0, None)
    cover = overlap / np.maximum(ce - cs, 1)[None]
    cum = np.concatenate([[0.0], np.cumsum(tracks.hand_distance, dtype=np.float64)])
    off = tracks.offsets[:-1, None]
    end = tracks.offsets[1:, None]
    a = np.minimum(np.clip(lo - ts, 0, None) + off, end)
    b = np.maximum(a, np.minimum(np.clip(hi - ts, 0, None) + off, end))
    mean_d = (cum[b] - cum[a]) / np.maximum(overlap, 1)
    score = np.where(cover >= spec.min_clip_coverage, mean_d, np.inf)
    if spec.clip_prefer_end:
        # the clip's box is read in its last frame: a track that ended earlier gives a stale
        # box, so tracks that reach the last frame win when there is one
        at_end = np.where(te >= ce[None], score, np.inf)
        score = np.where(np.isfinite(at_end).any(axis=0)[None], at_end, score)
    best = np.argmin(score, axis=0)
    has = np.isfinite(score[best, np.arange(c)])
    if not has.any():
        return feats, has, boxes
    ci = np.nonzero(has)[0]
    tr = best[ci]
    rel = idx[ci] - tracks.starts[tr][:, None]
    n_rows = tracks.lengths()[tr][:, None]
    rows = np.clip(rel, 0, n_rows - 1) + tracks.offsets[tr][:, None]
    feats[ci] = tracks.descriptors[rows[:, pos]].reshape(len(ci), -1)
    boxes[ci] = tracks.color_boxes[rows[:, -1]]
    return feats, has, boxes
