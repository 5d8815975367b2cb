"""The paper's forget_score: how well a candidate segment fits a segmentation point of the
query (Algorithm 1, step 6; docs/design.md, *forget_score windows*).

Pure functions of frame-feature arrays. Shapes: L frames of a segment, F frame-feature dims.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.distance import cdist

__all__ = ["WINDOW_FRACTION", "windows", "mean_distance", "forget_score"]

WINDOW_FRACTION = 0.2
"""front / middle / tail are 20% of a segment's length (the paper's footnote)."""


def windows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """front, middle and tail of a segment's frames ``x`` (L, F): ``ceil(0.2 L)`` frames each."""
    n_frames = x.shape[0]
    if n_frames == 0:
        raise ValueError("windows: empty segment")
    n = max(1, math.ceil(round(WINDOW_FRACTION * n_frames, 9)))
    mid = n_frames // 2
    s = min(max(0, mid - n // 2), n_frames - n)
    return x[:n], x[s : s + n], x[n_frames - n :]


def mean_distance(a: np.ndarray, b: np.ndarray) -> float:
    """D(a, b): mean Euclidean distance over all pairs of a row of ``a`` and a row of ``b``."""
    return float(np.mean(cdist(np.asarray(a, np.float64), np.asarray(b, np.float64))))


def forget_score(
    segment: np.ndarray, before: np.ndarray | None, after: np.ndarray | None
) -> float:
    """The paper's forget_score of a candidate segment inserted at a segmentation point.

    ``ave(D(f_pm, f_qf), D(f_pm, f_qt)) - max(D(f_pf, f_qt), D(f_pt, f_qf))``, where f_pf, f_pm,
    f_pt are the front, middle and tail of the candidate, f_qt the tail of the query segment
    before the point and f_qf the front of the one after it. At a video end only the existing
    neighbour's terms enter the average and the maximum.

    Parameters
    ----------
    segment : (L, F)
        Frame features of the candidate (training) segment.
    before, after : (Lb, F) and (La, F) or None
        Frame features of the query segments before and after the point.
    """
    if before is None and after is None:
        raise ValueError("forget_score: a segmentation point needs a segment on one side")
    pf, pm, pt = windows(segment)
    differ, similar = [], []
    if before is not None:
        qt = windows(before)[2]
        differ.append(mean_distance(pm, qt))
        similar.append(mean_distance(pf, qt))
    if after is not None:
        qf = windows(after)[0]
        differ.append(mean_distance(pm, qf))
        similar.append(mean_distance(pt, qf))
    return float(np.mean(differ) - max(similar))
