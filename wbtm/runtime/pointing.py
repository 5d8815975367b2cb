"""Pointing the laser at a box seen by the Kinect ("Real Object Pointing", Sec. IV).

At every step: a laser-off frame from the pan/tilt camera gives a fresh homography Kinect colour
view -> camera view (ORB or SIFT keypoints, ratio test, RANSAC; refined on the matches around the
box so the object's own plane dominates); the laser-on minus laser-off difference gives the spot;
the head moves a small step toward the mapped box centre. It stops when the spot is inside the
box and close to its centre, and gives up cleanly (laser off, a result saying why) after a
bounded number of steps or seconds.

Pure image functions plus one loop over injected ``PanTilt`` and ``Camera`` objects; this module
must not open ports or decide what is safe (give it a ``SafePanTilt`` for that).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

from wbtm.runtime.devices import PanTilt
from wbtm.runtime.errors import InterlockError

__all__ = ["Camera", "PointingSpec", "PointingStep", "PointingResult", "Homography",
           "estimate_homography", "map_box", "find_spot", "point_at", "OpenCVCamera"]


@runtime_checkable
class Camera(Protocol):
    """The pan/tilt camera: ``grab()`` returns the next (H, W, 3) uint8 RGB image."""

    def grab(self) -> np.ndarray: ...


class OpenCVCamera:
    """A USB/V4L2 camera through ``cv2.VideoCapture`` (opened on first grab)."""

    def __init__(self, index: int | str = 0, flush: int = 2) -> None:
        self.index, self.flush = index, int(flush)
        self._cap = None

    def grab(self) -> np.ndarray:
        if self._cap is None:
            self._cap = cv2.VideoCapture(self.index)
            if not self._cap.isOpened():
                raise OSError(f"runtime.camera: cannot open camera {self.index!r}")
        for _ in range(self.flush):  # drop frames buffered before the last move
            self._cap.grab()
        ok, bgr = self._cap.read()
        if not ok:
            raise OSError(f"runtime.camera: camera {self.index!r} returned no frame")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None


@dataclass(frozen=True)
class PointingSpec:
    """Config group ``runtime.pointing``.

    ``deg_per_px``: pan/tilt degrees per camera pixel near the image centre (hfov / width);
    ``gain`` scales each step, ``max_step_deg`` caps it ("small steps"); success when the spot
    is in the box and within ``center_tolerance`` x half the box's smaller side (at least
    ``min_tolerance_px``) of its centre.
    """

    detector: str = "orb"
    n_features: int = 1500
    ratio: float = 0.8
    ransac_px: float = 4.0
    min_inliers: int = 12
    local_margin: float = 0.6
    reference_width: int = 640
    deg_per_px: float = 0.1875
    gain: float = 0.8
    max_step_deg: float = 4.0
    center_tolerance: float = 0.5
    min_tolerance_px: float = 2.0
    spot_min_contrast: float = 25.0
    max_steps: int = 25
    max_seconds: float = 10.0
    settle_s: float = 0.0
    settle_tolerance_deg: float = 0.05
    settle_timeout_s: float = 1.0

    def validate(self) -> PointingSpec:
        if self.detector not in ("orb", "sift"):
            raise ValueError(f"runtime.pointing.detector: expected 'orb' or 'sift', found "
                             f"{self.detector!r}")
        for name in ("deg_per_px", "gain", "max_step_deg", "max_seconds", "ransac_px"):
            if not getattr(self, name) > 0:
                raise ValueError(f"runtime.pointing.{name}: expected > 0, found "
                                 f"{getattr(self, name)!r}")
        if self.max_steps < 1 or self.min_inliers < 4:
            raise ValueError(f"runtime.pointing: expected max_steps >= 1 and min_inliers >= 4, "
                             f"found {self.max_steps}, {self.min_inliers}")
        return self


@dataclass(frozen=True)
class Homography:
    """A 3 x 3 map reference pixels -> camera pixels, with its match statistics."""

    matrix: np.ndarray
    n_matches: int
    n_inliers: int
    local: bool


@dataclass(frozen=True)
class PointingStep:
    pan_deg: float
    tilt_deg: float
    box: tuple[float, float, float, float] | None
    spot: tuple[float, float] | None
    n_inliers: int
    seconds: float


@dataclass(frozen=True)
class PointingResult:
    """``status``: ``"on_target"`` (laser left on), ``"max_steps"``, ``"timeout"``,
    ``"no_homography"``, ``"no_spot"``, ``"interlock"``, ``"cancelled"``."""

    status: str
    steps: tuple[PointingStep, ...]
    seconds: float
    spot: tuple[float, float] | None = None
    box: tuple[float, float, float, float] | None = None
    message: str = ""

    @property
    def success(self) -> bool:
        return self.status == "on_target"


def _gray(img: np.ndarray) -> np.ndarray:
    return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)


class _Features:
    def __init__(self, spec: PointingSpec) -> None:
        if spec.detector == "sift":
            self.det = cv2.SIFT_create(nfeatures=spec.n_features)
            self.norm = cv2.NORM_L2
        else:
            self.det = cv2.ORB_create(nfeatures=spec.n_features, scaleFactor=1.2, nlevels=8,
                                      fastThreshold=10)
            self.norm = cv2.NORM_HAMMING
        self.matcher = cv2.BFMatcher(self.norm)

    def compute(self, gray: np.ndarray):
        kp, des = self.det.detectAndCompute(gray, None)
        pts = np.array([k.pt for k in kp], np.float32).reshape(-1, 2)
        return pts, des


def estimate_homography(reference: np.ndarray, view: np.ndarray,
                        spec: PointingSpec = PointingSpec(),
                        box: tuple[float, float, float, float] | None = None,
                        _features=None, _ref=None) -> Homography | None:
    """Homography reference (H1, W1[, 3]) -> view (H2, W2[, 3]) pixels, or None if fewer than
    ``min_inliers`` RANSAC inliers. With ``box`` (reference pixels), matches within the box grown
    by ``local_margin`` re-fit it when they are enough (the object's plane, less parallax)."""
    feats = _features or _Features(spec)
    rp, rd = _ref if _ref is not None else feats.compute(_gray(reference))
    vp, vd = feats.compute(_gray(view))
    if rd is None or vd is None or len(rp) < 4 or len(vp) < 4:
        return None
    knn = feats.matcher.knnMatch(rd, vd, k=2)
    good = [m[0] for m in knn if len(m) == 2 and m[0].distance < spec.ratio * m[1].distance]
    if len(good) < spec.min_inliers:
        return None
    src = rp[[m.queryIdx for m in good]]
    dst = vp[[m.trainIdx for m in good]]
    h, mask = cv2.findHomography(src, dst, cv2.RANSAC, spec.ransac_px, maxIters=2000,
                                 confidence=0.995)
    if h is None or int(mask.sum()) < spec.min_inliers or not _plausible(h, box, reference):
        return None
    result = Homography(h, len(good), int(mask.sum()), False)
    if box is not None:
        x0, y0, x1, y1 = box
        mx, my = (x1 - x0) * spec.local_margin, (y1 - y0) * spec.local_margin
        near = ((src[:, 0] >= x0 - mx) & (src[:, 0] <= x1 + mx) & (src[:, 1] >= y0 - my)
                & (src[:, 1] <= y1 + my))
        if near.sum() >= spec.min_inliers:
            hl, ml = cv2.findHomography(src[near], dst[near], cv2.RANSAC, spec.ransac_px,
                                        maxIters=2000, confidence=0.995)
            if hl is not None and int(ml.sum()) >= spec.min_inliers and _plausible(hl, box,
                                                                                   reference):
                result = Homography(hl, len(good), int(ml.sum()), True)
    return result


def _plausible(h: np.ndarray, box: tuple[float, float, float, float] | None,
               reference: np.ndarray) -> bool:
    """Reject degenerate fits: the box (or the whole reference) must map to a convex quad
    with an area between 1/20 and 20 times its own (cameras of similar resolution)."""
    if box is None:
        box = (0.0, 0.0, float(reference.shape[1]), float(reference.shape[0]))
    x0, y0, x1, y1 = box
    c = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64)
    with np.errstate(all="ignore"):
        m = cv2.perspectiveTransform(c.reshape(-1, 1, 2), np.asarray(h, np.float64))
    m = m.reshape(-1, 2)
    if not np.isfinite(m).all():
        return False
    w = np.asarray(h, np.float64)[2] @ np.c_[c, np.ones(4)].T
    if not (np.all(w > 0) or np.all(w < 0)):  # the box straddles the horizon line
        return False
    if not cv2.isContourConvex(m.astype(np.float32).reshape(-1, 1, 2)):
        return False
    area = abs(cv2.contourArea(m.astype(np.float32)))
    own = max((x1 - x0) * (y1 - y0), 1e-9)
    return 0.05 <= area / own <= 20.0


def map_box(h: np.ndarray, box: tuple[float, float, float, float]) -> tuple[float, ...]:
    """The axis-aligned bounding box of ``box``'s four corners mapped by homography ``h``."""
    x0, y0, x1, y1 = box
    c = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], np.float64).reshape(-1, 1, 2)
    m = cv2.perspectiveTransform(c, np.asarray(h, np.float64)).reshape(-1, 2)
    return (float(m[:, 0].min()), float(m[:, 1].min()), float(m[:, 0].max()),
            float(m[:, 1].max()))


def find_spot(on: np.ndarray, off: np.ndarray, min_contrast: float = 25.0
              ) -> tuple[float, float] | None:
    """The laser spot (x, y) in pixels from a laser-on and a laser-off image (H, W, 3) uint8.

    The red-weighted positive difference is smoothed; its peak must exceed ``min_contrast``
    grey levels. A red object does not fool it: it is in both frames.
    """
    if on.shape != off.shape:
        raise ValueError(f"find_spot: laser-on image is {on.shape}, laser-off {off.shape}")
    d = on.astype(np.float32) - off.astype(np.float32)
    if d.ndim == 3:
        d = 0.6 * d[..., 0] + 0.2 * d[..., 1] + 0.2 * d[..., 2]
    d = cv2.GaussianBlur(np.maximum(d, 0), (5, 5), 1.0)
    _, peak, _, (x, y) = cv2.minMaxLoc(d)
    if peak < min_contrast:
        return None
    y0, y1, x0, x1 = max(0, y - 3), min(d.shape[0], y + 4), max(0, x - 3), min(d.shape[1], x + 4)
    w = d[y0:y1, x0:x1]
    w = np.maximum(w - 0.5 * peak, 0)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    s = float(w.sum())
    return float((xx * w).sum() / s), float((yy * w).sum() / s)


def _wait_settled(device: PanTilt, target: tuple[float, float], spec: PointingSpec,
                  clock: Callable[[], float], sleep: Callable[[float], None]) -> None:
    t_end = clock() + spec.settle_timeout_s
    while clock() < t_end:
        p = device.position()
        if max(abs(p[0] - target[0]), abs(p[1] - target[1])) <= spec.settle_tolerance_deg:
            break
        sleep(0.005)
    if spec.settle_s > 0:
        sleep(spec.settle_s)


def point_at(device: PanTilt, camera: Camera, reference: np.ndarray,
             box: tuple[float, float, float, float], spec: PointingSpec = PointingSpec(),
             clock: Callable[[], float] = time.monotonic,
             sleep: Callable[[float], None] = time.sleep,
             on_step: Callable[[PointingStep], None] | None = None,
             cancel: Callable[[], bool] | None = None) -> PointingResult:
    """Pan/tilt until the laser spot lies in ``box`` (Kinect colour pixels of ``reference``).

    Parameters
    ----------
    device : PanTilt (ideally a ``SafePanTilt``)
    camera : Camera, the pan/tilt camera
    reference : (H, W, 3) uint8 RGB Kinect colour frame the box refers to
    box : (x0, y0, x1, y1) in ``reference`` pixels

    Returns a :class:`PointingResult`; the laser stays on only when it is ``on_target``. Any
    exception leaves the laser off. ``cancel()`` returning True stops it before the next step
    (status ``"cancelled"``).
    """
    spec.validate()
    t0 = clock()
    scale = min(1.0, spec.reference_width / reference.shape[1])
    ref = reference if scale == 1.0 else cv2.resize(
        reference, (int(round(reference.shape[1] * scale)), int(round(reference.shape[0] * scale))),
        interpolation=cv2.INTER_AREA)
    rbox = tuple(float(c) * scale for c in box)
    feats = _Features(spec)
    ref_feats = feats.compute(_gray(ref))
    steps: list[PointingStep] = []
    success = False
    status, message = "max_steps", f"not on target after {spec.max_steps} steps"
    spot = cam_box = last_spot = good_pose = None
    misses = hom_misses = 0
    try:
        pan, tilt = device.position()
        for _ in range(spec.max_steps):
            if clock() - t0 > spec.max_seconds:
                status, message = "timeout", f"not on target after {spec.max_seconds} s"
                break
            if cancel is not None and cancel():
                status, message = "cancelled", "cancelled by the caller"
                break
            device.laser(False)
            off = camera.grab()
            hom = estimate_homography(ref, off, spec, rbox, feats, ref_feats)
            if hom is None:
                steps.append(PointingStep(pan, tilt, None, None, 0, clock() - t0))
                hom_misses += 1
                if hom_misses >= 3:
                    status, message = "no_homography", "too few keypoint matches, 3 times"
                    break
                if good_pose is not None and (pan, tilt) != good_pose:
                    # lost the view (turned away from what the Kinect saw): halve the way back
                    target = ((pan + good_pose[0]) / 2, (tilt + good_pose[1]) / 2)
                    device.move_to(*target)
                    _wait_settled(device, target, spec, clock, sleep)
                    pan, tilt = device.position()
                continue
            hom_misses = 0
            good_pose = (pan, tilt)
            cam_box = map_box(hom.matrix, rbox)
            try:
                device.laser(True)
            except InterlockError as e:
                status, message = "interlock", str(e)
                break
            on = camera.grab()
            device.laser(False)
            spot = find_spot(on, off, spec.spot_min_contrast)
            steps.append(PointingStep(pan, tilt, cam_box, spot, hom.n_inliers, clock() - t0))
            if on_step is not None:
                on_step(steps[-1])
            if spot is None:
                # occluded (parallax at an edge) or absorbed: the spot barely moves in the
                # camera image, so keep stepping from where it was last seen (at first: the
                # image centre, the laser being mounted along the optical axis)
                misses += 1
                if misses >= 3:
                    status, message = "no_spot", f"laser spot not visible, {misses} times"
                    break
            else:
                misses = 0
                last_spot = spot
            est = spot if spot is not None else (
                last_spot or ((off.shape[1] - 1) / 2, (off.shape[0] - 1) / 2))
            cx, cy = (cam_box[0] + cam_box[2]) / 2, (cam_box[1] + cam_box[3]) / 2
            ex, ey = cx - est[0], cy - est[1]
            half = min(cam_box[2] - cam_box[0], cam_box[3] - cam_box[1]) / 2
            tol = max(spec.center_tolerance * half, spec.min_tolerance_px)
            inside = spot is not None and (cam_box[0] <= spot[0] <= cam_box[2]
                                           and cam_box[1] <= spot[1] <= cam_box[3])
            if inside and math.hypot(ex, ey) <= tol:
                device.laser(True)
                success = True
                status, message = "on_target", ""
                break
            lim = spec.max_step_deg
            dpan = float(np.clip(spec.gain * ex * spec.deg_per_px, -lim, lim))
            dtilt = float(np.clip(-spec.gain * ey * spec.deg_per_px, -lim, lim))
            target = (pan + dpan, tilt + dtilt)
            device.move_to(*target)
            _wait_settled(device, target, spec, clock, sleep)
            pan, tilt = device.position()
    except InterlockError as e:
        status, message = "interlock", str(e)
    finally:
        if not success:
            device.laser(False)
    return PointingResult(status, tuple(steps), clock() - t0, spot, cam_box, message)
