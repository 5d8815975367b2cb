"""The paper's evaluation metrics (Section V; docs/results.md, *The metrics*), as pure functions of
arrays.

From clips to frames, segments, and the five scores: Frame-Acc, Seg-Acc, Seg-AP, FA-Acc, FO-Acc.
This module reads no files, runs no model and knows nothing of estimators: callers pass per-clip
topics, per-frame labels and boxes as numpy arrays.

Conventions (each one is tested in ``tests/eval/test_metrics.py``):

* **Clips to frames**: :func:`wbtm.features.frames.frame_predictions` (rules ``"centre"``, the
  default, ``"start"`` and ``"majority"``; a frame no clip covers gets topic ``-1`` and counts as
  wrong in Frame-Acc).
* **Background.** Ground-truth frames labelled 0 (no action) take no part in any score: they are
  not counted in Frame-Acc, ground-truth segments are runs of one non-zero class, and segment
  IoU counts only frames whose ground-truth label is non-zero (a prediction that runs through a
  no-action gap is not penalised for the gap). Predicted class 0 means "topic mapped to no
  class": such frames are never correct and form no predicted segment.
* **Segments** are half-open frame intervals ``[start, end)`` of one value.
* **Seg-Acc**: a ground-truth segment is detected when some predicted segment of the same class
  in the same video has IoU > 0.4 with it; per class, detected / ground-truth segments; mean over
  classes that have ground-truth segments.
* **Seg-AP**: per class, all predicted segments of that class over all videos, ranked by their
  score (the mean confidence of their frames) highest first, ties kept in video/time order. Each
  is a true positive when it has IoU > 0.4 with a ground-truth segment of the same class in the
  same video that no higher-ranked prediction has taken (greedy, highest IoU first). AP is the
  non-interpolated area under the precision-recall curve:
  ``AP = (1 / n_gt) * sum over true positives at rank r of precision@r`` (as THUMOS'14 and
  scikit-learn's ``average_precision_score``). A class with ground truth but no prediction has
  AP 0. Mean over classes that have ground-truth segments.
* **FA-Acc**: for a video with a forgotten action, correct when a segment is returned and more
  than 50% of its frames (all of them, background included) carry the forgotten class in the
  ground truth of the video it was retrieved from; for a full video, correct when "none" is
  claimed.
* **FO-Acc**: over the videos with a forgotten action and a ground-truth object box: correct
  when a box is returned and its IoU with the ground-truth box is > 0.4. Boxes are
  ``(x0, y0, x1, y1)`` in pixels with area ``(x1 - x0) * (y1 - y0)``.

Shapes: C clips, T frames, K action-topics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wbtm.detection.calibration import FORGOTTEN_FRACTION, forgotten_correct

__all__ = [
    "SEGMENT_IOU",
    "FORGOTTEN_FRACTION",
    "BOX_IOU",
    "Segment",
    "ClassScores",
    "clip_confidence",
    "run_count",
    "segments",
    "segment_iou",
    "frame_accuracy",
    "segment_accuracy",
    "segment_average_precision",
    "average_precision",
    "forgotten_correct",
    "box_iou",
    "object_correct",
    "fraction_true",
]

SEGMENT_IOU = 0.4
"""A segment is matched when IoU > 0.4 (the paper, after Pirsiavash and Ramanan 2014)."""
BOX_IOU = 0.4
"""A returned object box is correct when IoU > 0.4 with the ground-truth box."""


@dataclass(frozen=True)
class Segment:
    """A run of one value: ``label`` over frames ``[start, end)``; ``score`` for predictions."""

    label: int
    start: int
    end: int
    score: float = 0.0

    @property
    def length(self) -> int:
        return self.end - self.start


@dataclass(frozen=True)
class ClassScores:
    """A class-averaged score: ``mean`` of ``per_class`` (class id -> score); NaN if no class."""

    mean: float
    per_class: dict[int, float]


def _class_mean(per_class: dict[int, float]) -> ClassScores:
    mean = float(np.mean(list(per_class.values()))) if per_class else float("nan")
    return ClassScores(mean, dict(sorted(per_class.items())))


def clip_confidence(action_topics: np.ndarray, action_probs: np.ndarray) -> np.ndarray:
    """Probability of each clip's assigned topic: ``action_probs[c, action_topics[c]]``, (C,)."""
    topics = np.asarray(action_topics, dtype=np.int64)
    probs = np.asarray(action_probs, dtype=np.float64)
    if probs.ndim != 2 or probs.shape[0] != topics.shape[0]:
        raise ValueError(
            f"action_probs: expected shape ({topics.shape[0]}, K), found {probs.shape}"
        )
    return probs[np.arange(topics.shape[0]), topics]


def segments(
    values: np.ndarray, background: int = 0, confidence: np.ndarray | None = None
) -> list[Segment]:
    """Runs of one value, skipping ``background`` and negative values.

    ``score`` of each run is the mean of ``confidence`` over its frames (0 when omitted).
    """
    v = np.asarray(values, dtype=np.int64)
    if v.size == 0:
        return []
    change = np.flatnonzero(np.diff(v)) + 1
    bounds = np.concatenate([[0], change, [v.size]])
    out = []
    for s, e in zip(bounds[:-1], bounds[1:], strict=True):
        label = int(v[s])
        if label == background or label < 0:
            continue
        score = 0.0 if confidence is None else float(np.mean(confidence[s:e]))
        out.append(Segment(label, int(s), int(e), score))
    return out


def _valid_prefix(valid: np.ndarray) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(valid.astype(np.int64))])


def segment_iou(a: Segment, b: Segment, valid: np.ndarray | None = None) -> float:
    """IoU of two frame intervals, counting only frames where ``valid`` (T,) bool is True."""
    if valid is None:
        inter = max(0, min(a.end, b.end) - max(a.start, b.start))
        union = a.length + b.length - inter
        return inter / union if union > 0 else 0.0
    return _iou_prefix(a, b, _valid_prefix(np.asarray(valid, dtype=bool)))


def _iou_prefix(a: Segment, b: Segment, prefix: np.ndarray) -> float:
    def count(s: int, e: int) -> int:
        return int(prefix[e] - prefix[s]) if e > s else 0

    inter = count(max(a.start, b.start), min(a.end, b.end))
    union = count(a.start, a.end) + count(b.start, b.end) - inter
    return inter / union if union > 0 else 0.0


def _check_pairs(name: str, truth: Sequence[np.ndarray], pred: Sequence[np.ndarray]) -> None:
    if len(truth) != len(pred):
        raise ValueError(f"{name}: {len(truth)} label arrays but {len(pred)} prediction arrays")
    for i, (t, p) in enumerate(zip(truth, pred, strict=True)):
        if np.shape(t) != np.shape(p):
            raise ValueError(
                f"{name}: video {i}: labels have shape {np.shape(t)}, predictions {np.shape(p)}"
            )


def frame_accuracy(labels: Sequence[np.ndarray], predicted: Sequence[np.ndarray]) -> ClassScores:
    """Frame-Acc: per ground-truth class, the fraction of its frames predicted as that class,
    pooled over videos, then averaged over the classes present (labels 0 ignored).

    ``labels[v]`` and ``predicted[v]`` are (T_v,) int arrays of class ids.
    """
    _check_pairs("frame_accuracy", labels, predicted)
    if not labels:
        return _class_mean({})
    y = np.concatenate([np.asarray(x, dtype=np.int64) for x in labels])
    p = np.concatenate([np.asarray(x, dtype=np.int64) for x in predicted])
    per = {}
    for c in np.unique(y[y > 0]):
        mask = y == c
        per[int(c)] = float(np.mean(p[mask] == c))
    return _class_mean(per)


def _video_segments(label: np.ndarray, pred: np.ndarray, conf: np.ndarray | None):
    gt = segments(label, background=0)
    ps = segments(pred, background=0, confidence=conf)
    return gt, ps, _valid_prefix(np.asarray(label) > 0)


def segment_accuracy(
    labels: Sequence[np.ndarray], predicted: Sequence[np.ndarray]
) -> ClassScores:
    """Seg-Acc: detected ground-truth segments / ground-truth segments, per class, averaged."""
    _check_pairs("segment_accuracy", labels, predicted)
    n_gt: dict[int, int] = {}
    n_hit: dict[int, int] = {}
    for label, pred in zip(labels, predicted, strict=True):
        gt, ps, prefix = _video_segments(label, pred, None)
        for g in gt:
            n_gt[g.label] = n_gt.get(g.label, 0) + 1
            hit = any(
                p.label == g.label and _iou_prefix(g, p, prefix) > SEGMENT_IOU for p in ps
            )
            n_hit[g.label] = n_hit.get(g.label, 0) + int(hit)
    return _class_mean({c: n_hit[c] / n_gt[c] for c in n_gt})


def average_precision(is_true_positive: Sequence[bool], n_positives: int) -> float:
    """Non-interpolated AP of a ranked list: ``sum_r TP_r * precision@r / n_positives``."""
    if n_positives <= 0:
        raise ValueError(f"n_positives: expected > 0, found {n_positives}")
    tp = np.asarray(is_true_positive, dtype=bool)
    if tp.size == 0:
        return 0.0
    precision = np.cumsum(tp) / np.arange(1, tp.size + 1)
    return float(np.sum(precision[tp]) / n_positives)


def segment_average_precision(
    labels: Sequence[np.ndarray],
    predicted: Sequence[np.ndarray],
    confidence: Sequence[np.ndarray],
) -> ClassScores:
    """Seg-AP: per-class AP of predicted segments ranked by mean frame confidence, averaged.

    ``confidence[v]`` (T_v,) is the per-frame confidence from :func:`frame_predictions`.
    """
    _check_pairs("segment_average_precision", labels, predicted)
    _check_pairs("segment_average_precision (confidence)", labels, confidence)
    gts: dict[int, int] = {}
    # per class: list of (-score, order, video, segment)
    preds: dict[int, list] = {}
    per_video = []
    order = 0
    for v, (label, pred, conf) in enumerate(zip(labels, predicted, confidence, strict=True)):
        gt, ps, prefix = _video_segments(label, pred, np.asarray(conf, dtype=np.float64))
        per_video.append((gt, prefix))
        for g in gt:
            gts[g.label] = gts.get(g.label, 0) + 1
        for p in ps:
            preds.setdefault(p.label, []).append((-p.score, order, v, p))
            order += 1
    per = {}
    for c, n in gts.items():
        ranked = sorted(preds.get(c, []), key=lambda x: (x[0], x[1]))
        taken: set[tuple[int, int]] = set()
        flags = []
        for _, _, v, p in ranked:
            gt, prefix = per_video[v]
            best, best_iou = -1, SEGMENT_IOU
            for j, g in enumerate(gt):
                if g.label != c or (v, j) in taken:
                    continue
                iou = _iou_prefix(g, p, prefix)
                if iou > best_iou:
                    best, best_iou = j, iou
            if best >= 0:
                taken.add((v, best))
            flags.append(best >= 0)
        per[c] = average_precision(flags, n)
    return _class_mean(per)


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    """IoU of two boxes ``(x0, y0, x1, y1)``; 0 for empty or NaN boxes."""
    ax0, ay0, ax1, ay1 = (float(x) for x in a)
    bx0, by0, bx1, by1 = (float(x) for x in b)
    if not np.all(np.isfinite([ax0, ay0, ax1, ay1, bx0, by0, bx1, by1])):
        return 0.0
    area_a = max(0.0, ax1 - ax0) * max(0.0, ay1 - ay0)
    area_b = max(0.0, bx1 - bx0) * max(0.0, by1 - by0)
    inter = max(0.0, min(ax1, bx1) - max(ax0, bx0)) * max(0.0, min(ay1, by1) - max(ay0, by0))
    union = area_a + area_b - inter
    return inter / union if union > 0 else 0.0


def object_correct(truth_box: Sequence[float], box: Sequence[float] | None) -> bool:
    """FO-Acc outcome: a box was returned and its IoU with ``truth_box`` is > 0.4."""
    return box is not None and box_iou(truth_box, box) > BOX_IOU


def run_count(sequence: Sequence[int] | np.ndarray, drop: int | None = None) -> int:
    """Number of runs of equal values in a 1-D sequence: the segments of a topic sequence, or,
    with ``drop=0`` (the no-action frames removed first), the ground-truth action segments."""
    x = np.asarray(sequence).ravel()
    if drop is not None:
        x = x[x != drop]
    return int(x.size > 0) + int(np.count_nonzero(np.diff(x)))


def fraction_true(outcomes: Sequence[bool]) -> float:
    """Mean of boolean outcomes (FA-Acc, FO-Acc); NaN for an empty list."""
    return float(np.mean(outcomes)) if len(outcomes) else float("nan")
