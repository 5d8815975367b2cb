"""Where forgotten-action detection loses its detections: the stages of Algorithm 1 measured one
by one over the test queries, beside two controls (``attribution.json``, ``attribution.md``).

Stages, as shares of the forgotten test queries (each from the detection records of
:func:`wbtm.eval.protocol.evaluate_run`):

``class_has_topic``
    the forgotten class owns at least one action-topic in the training mapping;
``topic_missing``
    such a topic is missing from the query;
``ranked_first`` / ``ranked_top3``
    the best-ranked candidate's topic (any of the best three's) maps to the forgotten class;
``retrieved_right``
    the retrieved training segment is more than 50% the forgotten class (claimed or not);
``recall``
    claimed, and correct (FA-Acc on forgotten queries);
``object_found``
    the returned box is on the object (FO-Acc over the forgotten queries with a box).

Over the full test queries: ``full_no_claim``, the share that claims nothing. ``fa_acc`` over
all queries, and ``auc``: the area under the ROC curve of the claim score separating forgotten
from full queries (a query without a candidate scores lowest; ties count half).

Controls computed in the same run: ``none`` (always claim nothing) and ``position`` (no model:
on the query's ground-truth segments, claim the class absent from the query that training
videos show most often at the relative time of one of its segmentation points). The position
prior also labels every frame with the class most often seen at its relative time
(:func:`position_labels`): the segmentation a model must beat to have learned more than where
in a video each action tends to happen.

Pure functions of records and arrays; the caller writes the files.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["STAGES", "stage_shares", "auc", "position_prior", "position_control",
           "position_labels", "attribution_table"]

STAGES = ("class_has_topic", "topic_missing", "ranked_first", "ranked_top3", "retrieved_right",
          "recall", "object_found", "full_no_claim", "fa_acc", "auc")


def _share(values: Sequence[bool]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def auc(scores_pos: Sequence[float | None], scores_neg: Sequence[float | None]) -> float | None:
    """P(score of a forgotten query > score of a full one), ties half; None scores lowest."""
    if not scores_pos or not scores_neg:
        return None

    def clean(x):
        return np.array([-np.inf if v is None or not np.isfinite(v) else float(v) for v in x])

    p, n = clean(scores_pos), clean(scores_neg)
    greater = (p[:, None] > n[None, :]).mean()
    ties = (p[:, None] == n[None, :]).mean()
    return float(greater + 0.5 * ties)


def stage_shares(records: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """The stages of the module docstring from one method's detection records (all seeds)."""
    forgot = [r for r in records if r.get("truth_forgotten_class")]
    full = [r for r in records if not r.get("truth_forgotten_class")]

    def said(key):
        return any(r.get(key) is not None for r in forgot)

    def hit(key, n=None):  # None: the records do not say (a control that ranks nothing)
        if not said(key):
            return None
        return _share([r["truth_forgotten_class"] in (r.get(key) or [])[:n] for r in forgot])

    def flag(key):
        return _share([bool(r.get(key)) for r in forgot]) if said(key) else None

    with_box = [r for r in forgot if r.get("fo_correct") is not None]
    return {
        "class_has_topic": flag("truth_class_topics"),
        "topic_missing": hit("missing_classes"),
        "ranked_first": hit("top_classes", 1),
        "ranked_top3": hit("top_classes", 3),
        "retrieved_right": flag("retrieved_correct"),
        "recall": _share([bool(r.get("fa_correct")) for r in forgot]),
        "object_found": _share([bool(r["fo_correct"]) for r in with_box]),
        "full_no_claim": _share([bool(r.get("fa_correct")) for r in full]),
        "fa_acc": _share([bool(r.get("fa_correct")) for r in records]),
        "auc": auc([r.get("score") for r in forgot], [r.get("score") for r in full]),
    }


def _bins(num_frames: int, n_bins: int) -> np.ndarray:
    """(T,) the bin of normalised time of each frame's centre."""
    return np.minimum((np.arange(num_frames) + 0.5) / num_frames * n_bins,
                      n_bins - 1).astype(int)


def position_prior(label_seqs: Sequence[np.ndarray], n_classes: int, n_bins: int = 20
                   ) -> np.ndarray:
    """(n_bins, n_classes): share of training frames of each class per bin of normalised time
    (class 0, no action, included)."""
    counts = np.zeros((n_bins, n_classes))
    for y in label_seqs:
        y = np.asarray(y, dtype=np.int64)
        if y.size == 0:
            continue
        np.add.at(counts, (_bins(y.size, n_bins), y), 1.0)
    return counts / np.maximum(counts.sum(1, keepdims=True), 1.0)


def position_labels(num_frames: int, prior: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The position prior's segmentation of a video of ``num_frames`` frames: (T,) int64 the
    class with the largest share at each frame's relative time (the lowest class on a tie), and
    (T,) float64 that share as the frame's confidence."""
    p = prior[_bins(num_frames, prior.shape[0])]
    return p.argmax(1).astype(np.int64), p.max(1)


def position_control(labels: np.ndarray, prior: np.ndarray) -> int | None:
    """The position-only control's class for one query: among the classes absent from its
    labels, the one with the largest prior at the relative time of one of its segmentation
    points (the changes of its ground-truth class); None without a point or an absent class."""
    y = np.asarray(labels, dtype=np.int64)
    n_bins, n_classes = prior.shape
    absent = np.setdiff1d(np.arange(1, n_classes), np.unique(y))
    points = np.flatnonzero(np.diff(y) != 0) + 1
    if absent.size == 0 or points.size == 0:
        return None
    bins = np.minimum(points / y.size * n_bins, n_bins - 1).astype(int)
    scores = prior[bins][:, absent]
    return int(absent[np.unravel_index(np.argmax(scores), scores.shape)[1]])


def attribution_table(attribution: dict[str, dict[str, dict[str, float | None]]]) -> str:
    """Markdown: one table per scene, a row per stage, a column per method and control."""
    out = []
    for scene, methods in attribution.items():
        names = list(methods)
        out.append(f"### {scene}\n")
        out.append("| stage | " + " | ".join(names) + " |")
        out.append("|---|" + "---|" * len(names))
        for stage in STAGES:
            cells = []
            for m in names:
                v = methods[m].get(stage)
                cells.append("-" if v is None else f"{100 * v:.1f}" if stage != "auc"
                             else f"{v:.2f}")
            out.append(f"| {stage} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
