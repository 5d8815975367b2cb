"""Locate the forgotten action's object in the current colour frame (Algorithm 1, steps 8-10).

Two cues, tried in this order by :func:`locate_forgotten`:

1. **What appeared** (not in the paper; ``change``): a forgotten action mostly leaves an object
   where it should not be (the book on the desk, the milk on the counter). With depth frames,
   :func:`appeared_regions` compares the current depth frame with the scene's depth when the
   activity began (:func:`background_depth`, the per-pixel median of its first frames) and
   keeps the connected groups of pixels that came at least ``change_depth_m`` nearer, away
   from every tracked person and not cut by the image border (someone walking out of view is
   no longer tracked but still seen); the largest one's box (its 3-D points projected into the
   colour image) is the answer. Depth, not colour, so that lighting and exposure do not count;
   the median, so that a person passing in front while the background is taken only hides a
   change (a missed object, never a phantom one). An object that changes without moving (a
   monitor left on) shows no depth change and falls to the second cue.
2. **The paper's rule** (:func:`locate_object`):

Segment the frame into superpixels (scikit-image SLIC or Felzenszwalb: opencv-contrib's structured
edges are not available, docs/design.md, *Where the object is*), select the superpixels nearest to
the object extracted in the query and to the object of the retrieved training segment, merge the
adjacent selected ones and box the largest connected region.

"Nearest", as decided here (the paper leaves it open):

* **Position** comes from the query, which was filmed by the same camera as the current frame:
  a superpixel is a candidate when its centroid lies inside the query's object box grown by
  ``search_margin`` times the box's width / height on every side. The retrieved segment is from
  another recording, usually from another view, so its box is used for position only when the
  query has none.
* **Appearance** comes from both: the target colours are the mean CIE-Lab colours of the
  central half (in width and height) of the object crops from the retrieved segment
  (``reference_patch``) and from the query (``query_patch``), whichever are given; the centre
  leaves out the background a box's border holds. A candidate is selected when its mean Lab
  colour is within ``color_threshold`` (Delta E 1976) of the closest target colour. With no
  crop at all, a candidate is selected when at least ``min_inside`` of its area lies inside
  the (ungrown) box.
* If no candidate matches the colour, the crops are ignored (the rule without crops); if still
  nothing is selected, the superpixel under the box's centre is taken alone.

Merging: the selected superpixels' union is split into 8-connected regions and the largest
region that touches the box is boxed (the largest overall when none touches it).

This module takes arrays and returns a box; it reads no files and knows nothing of models.
Boxes are ``(x0, y0, x1, y1)`` in pixels of the given image, ``x1``/``y1`` exclusive.

Shapes: H x W colour images.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from skimage.color import rgb2lab
from skimage.segmentation import felzenszwalb, slic

from wbtm.data.camera import KinectCamera

__all__ = ["LocateSpec", "superpixels", "mean_lab", "locate_object", "background_depth",
           "appeared_regions", "locate_forgotten"]

Box = tuple[float, float, float, float]
SUPERPIXEL_METHODS = ("slic", "felzenszwalb", "none")


@dataclass(frozen=True)
class LocateSpec:
    """Parameters of the object localisation (the ``locate`` part of ``conf/eval``).

    Attributes
    ----------
    method : {"slic", "felzenszwalb", "none"}
        Superpixels; ``"none"`` skips steps 8-10 and returns the query's box as it is (a
        baseline: on simulated data, where objects stay where they were last seen, it is the
        exact answer).
    n_segments : int
        SLIC: approximate number of superpixels.
    compactness : float
        SLIC: colour versus space trade-off (higher: more regular superpixels).
    felzenszwalb_scale : float
        Felzenszwalb: larger means larger segments.
    max_side : int
        The frame is shrunk so that its longer side is at most this (0: never) before
        segmentation; the box is returned in the original pixels.
    search_margin : float
        The search region is the box grown by this fraction of its width / height per side.
    color_threshold : float
        Largest Lab distance between a superpixel's mean colour and a target colour.
    min_inside : float
        Without crops: least fraction of a superpixel's area inside the box.
    change : bool
        Try the "what appeared" cue first when depth frames exist.
    background_frames : int
        The first this many depth frames of the activity make its background.
    change_depth_m : float
        Least depth decrease (metres) of a pixel that counts as something having appeared.
    change_person_m : float
        Pixels within this distance (metres) of a tracked joint are the person, not an object.
    change_min_px : int
        Smallest appeared region, in depth pixels (after a 3 x 3 opening).
    """

    method: str = "slic"
    n_segments: int = 300
    compactness: float = 10.0
    felzenszwalb_scale: float = 100.0
    max_side: int = 480
    search_margin: float = 0.5
    color_threshold: float = 20.0
    min_inside: float = 0.5
    change: bool = True
    background_frames: int = 30
    change_depth_m: float = 0.06
    change_person_m: float = 0.3
    change_min_px: int = 12

    def __post_init__(self) -> None:
        if self.method not in SUPERPIXEL_METHODS:
            raise ValueError(
                f"locate.method: expected one of {SUPERPIXEL_METHODS}, found {self.method!r}"
            )
        if self.n_segments < 2 or self.max_side < 0 or self.search_margin < 0:
            raise ValueError(
                "locate: expected n_segments >= 2, max_side >= 0 and search_margin >= 0, found "
                f"{self.n_segments}, {self.max_side}, {self.search_margin}"
            )
        if (self.background_frames < 1 or self.change_depth_m <= 0 or self.change_person_m < 0
                or self.change_min_px < 1):
            raise ValueError(
                "locate: expected background_frames >= 1, change_depth_m > 0, "
                "change_person_m >= 0 and change_min_px >= 1, found "
                f"{self.background_frames}, {self.change_depth_m}, {self.change_person_m}, "
                f"{self.change_min_px}"
            )


def _check_image(name: str, image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(f"{name}: expected an (H, W, 3) RGB image, found shape {image.shape}")
    if image.dtype != np.uint8:
        raise ValueError(f"{name}: expected uint8, found {image.dtype}")
    return image


def superpixels(image: np.ndarray, spec: LocateSpec = LocateSpec()) -> np.ndarray:
    """Superpixel labels (H, W) int64, numbered from 0, of an RGB uint8 image (``"none"``: one
    segment)."""
    image = _check_image("image", image)
    if spec.method == "none":
        return np.zeros(image.shape[:2], dtype=np.int64)
    if spec.method == "slic":
        labels = slic(image, n_segments=spec.n_segments, compactness=spec.compactness,
                      start_label=0, channel_axis=-1)
    else:
        labels = felzenszwalb(image, scale=spec.felzenszwalb_scale, sigma=0.8, min_size=20)
    return np.asarray(labels, dtype=np.int64)


def mean_lab(patch: np.ndarray, centre: bool = True) -> np.ndarray:
    """Mean CIE-Lab colour (3,) of an RGB uint8 patch (of its central half when ``centre`` and
    the patch is at least 4 pixels each way)."""
    patch = _check_image("patch", patch)
    h, w = patch.shape[:2]
    if centre and h >= 4 and w >= 4:
        patch = patch[h // 4 : h - h // 4, w // 4 : w - w // 4]
    return rgb2lab(patch).reshape(-1, 3).mean(axis=0)


def _valid_box(box: Sequence[float] | None) -> Box | None:
    if box is None:
        return None
    b = np.asarray(box, dtype=np.float64)
    if b.shape != (4,) or not np.all(np.isfinite(b)) or b[2] <= b[0] or b[3] <= b[1]:
        return None
    return tuple(float(v) for v in b)  # type: ignore[return-value]


def locate_object(
    image: np.ndarray,
    query_box: Sequence[float] | None,
    reference_box: Sequence[float] | None = None,
    reference_patch: np.ndarray | None = None,
    query_patch: np.ndarray | None = None,
    spec: LocateSpec = LocateSpec(),
) -> Box | None:
    """Box of the object in ``image`` (see the module docstring for the selection rule).

    Parameters
    ----------
    image : (H, W, 3) uint8
        The current colour frame (RGB).
    query_box : (4,) or None
        The object's box extracted in the query, in ``image`` pixels.
    reference_box : (4,) or None
        The object's box in the retrieved segment; used for position only without a query box.
    reference_patch, query_patch : (h, w, 3) uint8 or None
        Crops of the object from the retrieved segment's frame and from the query's frame.
    spec : LocateSpec

    Returns
    -------
    (x0, y0, x1, y1) or None
        None when there is no box to start from.
    """
    image = _check_image("image", image)
    box = _valid_box(query_box) or _valid_box(reference_box)
    if box is None:
        return None
    if spec.method == "none":
        return box
    targets = [mean_lab(p) for p in (reference_patch, query_patch) if p is not None]
    h, w = image.shape[:2]
    scale = 1.0
    if spec.max_side and max(h, w) > spec.max_side:
        scale = spec.max_side / max(h, w)
        small = cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))),
                           interpolation=cv2.INTER_AREA)
    else:
        small = image
    sh, sw = small.shape[:2]
    labels = superpixels(small, spec)
    n = int(labels.max()) + 1
    index = np.arange(n)
    x0, y0, x1, y1 = (v * scale for v in box)
    mx, my = spec.search_margin * (x1 - x0), spec.search_margin * (y1 - y0)

    ys, xs = np.mgrid[0:sh, 0:sw]
    area = np.bincount(labels.ravel(), minlength=n).astype(np.float64)
    safe = np.maximum(area, 1.0)
    cx = np.bincount(labels.ravel(), weights=(xs + 0.5).ravel(), minlength=n) / safe
    cy = np.bincount(labels.ravel(), weights=(ys + 0.5).ravel(), minlength=n) / safe
    near = (area > 0) & (cx >= x0 - mx) & (cx <= x1 + mx) & (cy >= y0 - my) & (cy <= y1 + my)

    selected = np.zeros(n, dtype=bool)
    if targets:
        lab = rgb2lab(small).reshape(-1, 3)
        colour = np.stack(
            [np.bincount(labels.ravel(), weights=lab[:, i], minlength=n) / safe for i in range(3)],
            axis=1,
        )
        dist = np.min([np.linalg.norm(colour - t, axis=1) for t in targets], axis=0)
        selected = near & (dist <= spec.color_threshold)
    if not selected.any():
        inside_px = (xs + 0.5 >= x0) & (xs + 0.5 <= x1) & (ys + 0.5 >= y0) & (ys + 0.5 <= y1)
        inside = np.bincount(labels.ravel(), weights=inside_px.ravel(), minlength=n) / safe
        selected = near & (inside >= spec.min_inside)
    if not selected.any():
        centre = labels[min(sh - 1, max(0, int((y0 + y1) / 2))),
                        min(sw - 1, max(0, int((x0 + x1) / 2)))]
        selected = index == centre

    mask = selected[labels]
    regions, count = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(regions.ravel(), minlength=count + 1)
    sizes[0] = 0
    r0, r1 = max(0, int(np.floor(y0))), min(sh, int(np.ceil(y1)))
    c0, c1 = max(0, int(np.floor(x0))), min(sw, int(np.ceil(x1)))
    touching = np.unique(regions[r0:r1, c0:c1])
    touching = touching[touching > 0]
    if touching.size:
        sizes = np.where(np.isin(np.arange(count + 1), touching), sizes, 0)
    rows, cols = np.nonzero(regions == int(np.argmax(sizes)))
    out = (cols.min() / scale, rows.min() / scale, (cols.max() + 1) / scale,
           (rows.max() + 1) / scale)
    return (float(min(out[0], w)), float(min(out[1], h)), float(min(out[2], w)),
            float(min(out[3], h)))


def background_depth(frames: Sequence[np.ndarray]) -> np.ndarray:
    """(H, W) uint16 per-pixel median of the valid (non-zero) depths of ``frames`` (0 where a
    pixel is never valid)."""
    if not len(frames):
        raise ValueError("background_depth: no depth frame")
    stack = np.stack([np.asarray(f) for f in frames]).astype(np.float32)
    if stack.ndim != 3:
        raise ValueError(f"background_depth: expected (H, W) depth frames, found {stack.shape[1:]}")
    stack[stack == 0] = np.nan
    valid = np.isfinite(stack).any(axis=0)
    med = np.zeros(stack.shape[1:], np.float32)
    if valid.any():
        med[valid] = np.nanmedian(stack[:, valid], axis=0)
    return np.rint(med).astype(np.uint16)


def appeared_regions(background_mm: np.ndarray, current_mm: np.ndarray, camera: KinectCamera,
                     people: np.ndarray | None, spec: LocateSpec = LocateSpec()
                     ) -> list[tuple[Box, int]]:
    """What appeared since the background was taken: ``(colour box, depth pixels)`` per region,
    largest first (see the module docstring). A region's box bounds its pixels' 3-D points
    projected into the colour image, ``x1``/``y1`` exclusive.

    Parameters
    ----------
    background_mm, current_mm : (H, W) uint16
        Depth in millimetres (0: no reading) at the camera's depth resolution.
    camera : KinectCamera
        Calibration of these frames (the box is in its colour image's pixels).
    people : (N, 3) or None
        Camera-space joints (metres) of everyone tracked in the current frame; NaN rows skipped.
    """
    bg, cur = np.asarray(background_mm), np.asarray(current_mm)
    shape = (camera.depth.height, camera.depth.width)
    if bg.shape != shape or cur.shape != shape:
        raise ValueError(f"appeared_regions: depth frames {bg.shape} and {cur.shape}, the camera "
                         f"expects {shape}")
    bgf, curf = bg.astype(np.float64), cur.astype(np.float64)
    mask = (bg > 0) & (cur > 0) & (curf < bgf - 1000.0 * spec.change_depth_m)
    pts = camera.point_cloud(cur)
    if people is not None and mask.any():
        j = np.asarray(people, dtype=np.float64).reshape(-1, 3)
        j = j[np.isfinite(j).all(axis=1)]
        if len(j):
            rows, cols = np.nonzero(mask)
            d = np.linalg.norm(pts[rows, cols][:, None, :] - j[None], axis=2).min(axis=1)
            mask[rows[d < spec.change_person_m], cols[d < spec.change_person_m]] = False
    mask = ndimage.binary_opening(mask, structure=np.ones((3, 3), dtype=bool))
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), dtype=bool))
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    # cut by the image border: someone entering or leaving the view (no longer tracked)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    sizes[edge] = 0
    out = []
    cw, ch = camera.color.width, camera.color.height
    for r in range(1, count + 1):
        if sizes[r] < spec.change_min_px:
            continue
        uv = camera.to_color_pixels(pts[labels == r])
        x0, y0 = np.clip(uv.min(axis=0), 0, [cw, ch])
        x1, y1 = np.clip(uv.max(axis=0) + 1.0, 0, [cw, ch])  # pixel i spans [i, i + 1)
        if x1 - x0 >= 1 and y1 - y0 >= 1:
            out.append(((float(x0), float(y0), float(x1), float(y1)), int(sizes[r])))
    return sorted(out, key=lambda region: -region[1])


def locate_forgotten(
    image: np.ndarray,
    query_box: Sequence[float] | None,
    reference_box: Sequence[float] | None = None,
    reference_patch: np.ndarray | None = None,
    query_patch: np.ndarray | None = None,
    appeared: Sequence[tuple[Box, int]] = (),
    spec: LocateSpec = LocateSpec(),
) -> tuple[Box | None, str | None]:
    """The object's box and how it was found: the largest of ``appeared``
    (:func:`appeared_regions`) when ``spec.change``, ``"depth_change"``; else
    :func:`locate_object`, ``"superpixels"``; ``(None, None)`` with nothing to start from."""
    if spec.change and len(appeared):
        return tuple(float(v) for v in appeared[0][0]), "depth_change"  # type: ignore[return-value]
    box = locate_object(image, query_box, reference_box, reference_patch, query_patch, spec)
    return box, None if box is None else "superpixels"
