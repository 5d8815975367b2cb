"""Locate the forgotten action's object in the current colour frame (Algorithm 1, steps 8-10).

Segment the frame into superpixels (scikit-image SLIC or Felzenszwalb: opencv-contrib's
structured edges are not available, NOTES 7), select the superpixels nearest to the object
extracted in the query and to the object of the retrieved training segment, merge the adjacent
selected ones and box the largest connected region.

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

__all__ = ["LocateSpec", "superpixels", "mean_lab", "locate_object"]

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
    """

    method: str = "slic"
    n_segments: int = 300
    compactness: float = 10.0
    felzenszwalb_scale: float = 100.0
    max_side: int = 480
    search_margin: float = 0.5
    color_threshold: float = 20.0
    min_inside: float = 0.5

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
