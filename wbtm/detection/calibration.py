"""Choosing the forget_score threshold of Algorithm 1 (step 7) on training videos
(docs/design.md, *Threshold and calibration*).

The paper's rule: the threshold that maximises FA-Acc of Algorithm 1 on the training split's
videos with a forgotten action (never retrieving from the query's own video).

Reads no file; the caller supplies the documents, their assignments and, for the labelled
rule, the forgotten-action ground truth of the training videos.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from wbtm.detection.bank import SegmentBank
from wbtm.detection.detect import Detection, detect
from wbtm.features.corpus import Document
from wbtm.models.base import Assignment, Estimator

__all__ = ["FORGOTTEN_FRACTION", "VideoTruth", "forgotten_correct", "retrieved_labels",
           "choose_threshold", "labelled_threshold"]

FORGOTTEN_FRACTION = 0.5
"""A returned forgotten segment is correct when more than 50% of it is the forgotten action."""


@dataclass(frozen=True)
class VideoTruth:
    """Forgotten-action ground truth of one video: the forgotten class id (None: a full video)
    and the related object's box ``(x0, y0, x1, y1)`` in the last colour frame, if known."""

    forgotten_class: int | None = None
    object_box: tuple[float, float, float, float] | None = None


def forgotten_correct(
    forgotten_class: int | None, claimed: bool, segment_labels: np.ndarray | None = None
) -> bool:
    """FA-Acc outcome of one query video.

    Parameters
    ----------
    forgotten_class : int or None
        Ground-truth forgotten class id; None (or 0) for a full video.
    claimed : bool
        Whether the method returned a forgotten segment (False: it claimed "none").
    segment_labels : (L,) int, optional
        Ground-truth labels of the returned segment's frames (in the video it came from).
    """
    if not forgotten_class:
        return not claimed
    if not claimed or segment_labels is None or len(segment_labels) == 0:
        return False
    return bool(np.mean(np.asarray(segment_labels) == forgotten_class) > FORGOTTEN_FRACTION)


def retrieved_labels(bank: SegmentBank, det: Detection) -> np.ndarray | None:
    """Ground-truth frame labels of the training segment a detection retrieved."""
    if det.video is None or det.start is None or det.end is None:
        return None
    return bank.frame_labels(det.video, det.start, det.end)


def choose_threshold(
    scores: Sequence[float | None],
    correct_if_claimed: Sequence[bool],
    is_forgotten: Sequence[bool],
) -> float:
    """The threshold maximising FA-Acc on the given (training) videos.

    A video claims a forgotten action when its best score is >= the threshold (a video with no
    candidate, score None or NaN, always claims none). Claiming is correct when
    ``correct_if_claimed``; claiming none is correct for a full video (``is_forgotten`` False).
    Thresholds tried: the lowest score (claim every video with a score), the midpoints between
    consecutive distinct scores, and +inf (claim none). Among equally good thresholds the
    largest is returned: on forgotten videos only (the paper's choice, NOTES 2.7) this is the
    most conservative one that keeps every correct detection, rather than -inf.
    """
    n = len(scores)
    if len(correct_if_claimed) != n or len(is_forgotten) != n:
        raise ValueError(
            f"choose_threshold: {n} scores, {len(correct_if_claimed)} outcomes, "
            f"{len(is_forgotten)} forgotten flags"
        )
    s = np.array([np.nan if x is None else float(x) for x in scores], dtype=np.float64)
    ok = np.asarray(correct_if_claimed, dtype=bool)
    forgot = np.asarray(is_forgotten, dtype=bool)
    finite = np.isfinite(s)
    u = np.unique(s[finite])
    if u.size == 0:
        return math.inf
    cands = np.concatenate([[u[0]], (u[:-1] + u[1:]) / 2, [math.inf]])
    best_t, best_acc = math.inf, -1.0
    for t in cands:
        claim = finite & (s >= t)
        acc = float(np.mean(np.where(claim, ok, ~forgot)))
        if acc >= best_acc:  # >= : ties go to the larger threshold (cands ascend)
            best_t, best_acc = float(t), acc
    return best_t


def labelled_threshold(estimator: Estimator, docs: Sequence[Document],
                       assignments: Sequence[Assignment], bank: SegmentBank,
                       truth_of: Callable[[str], VideoTruth], mapping: np.ndarray | None,
                       videos: str = "forgotten", include_video_ends: bool = False,
                       frame_rule: str = "centre", min_run_clips: int = 1) -> float | None:
    """The paper's rule: the forget_score threshold maximising FA-Acc of Algorithm 1 on the
    training videos with a forgotten action (``videos="forgotten"``) or on all of them
    (``"all"``), never retrieving from the query's own video; None when no video qualifies."""
    scores, oks, forgot = [], [], []
    for doc, a in zip(docs, assignments, strict=True):
        truth = truth_of(doc.name)
        if videos == "forgotten" and not truth.forgotten_class:
            continue
        det = detect(doc, a, estimator, bank, -math.inf, mapping, include_video_ends,
                     exclude_video=doc.name, frame_rule=frame_rule,
                     min_run_clips=min_run_clips)
        scores.append(det.score)
        oks.append(det.video is not None
                   and forgotten_correct(truth.forgotten_class, True, retrieved_labels(bank, det)))
        forgot.append(bool(truth.forgotten_class))
    return choose_threshold(scores, oks, forgot) if scores else None
