"""Cluster-to-class mapping: each action-topic becomes the ground-truth class it shares most frames
with, counted on the training set (as in Wu et al. CVPR 2015 and the paper's Section V).

Frames labelled 0 (no action) and frames no clip covers (topic -1) take no part in the counts. A
topic that shares no frame with any class maps to class 0 ("no class"): its frames are then
never counted as correct. Ties go to the smallest class id. Pure functions; no I/O, no models.

Shapes: T frames, K action-topics, L = largest class id + 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["topic_class_counts", "map_topics", "apply_mapping", "fit_mapping"]


def topic_class_counts(
    frame_topics: Sequence[np.ndarray],
    labels: Sequence[np.ndarray],
    n_topics: int,
    n_classes: int | None = None,
) -> np.ndarray:
    """Frames shared by each topic and each class, (K, L) int64 (column 0 stays 0).

    Parameters
    ----------
    frame_topics : sequence of (T_v,) int
        Per-frame topic of each video (-1 where uncovered).
    labels : sequence of (T_v,) int
        Per-frame ground-truth class ids (0 = no action).
    n_topics : int
        K.
    n_classes : int, optional
        L; defaults to the largest label + 1.
    """
    if len(frame_topics) != len(labels):
        raise ValueError(
            f"topic_class_counts: {len(frame_topics)} topic arrays but {len(labels)} label arrays"
        )
    ys, zs = [], []
    for i, (z, y) in enumerate(zip(frame_topics, labels, strict=True)):
        z = np.asarray(z, dtype=np.int64)
        y = np.asarray(y, dtype=np.int64)
        if z.shape != y.shape:
            raise ValueError(
                f"topic_class_counts: video {i}: topics {z.shape} but labels {y.shape}"
            )
        if np.any(z >= n_topics):
            raise ValueError(
                f"topic_class_counts: video {i}: topic {int(z.max())} >= n_topics {n_topics}"
            )
        keep = (y > 0) & (z >= 0)
        ys.append(y[keep])
        zs.append(z[keep])
    y = np.concatenate(ys) if ys else np.zeros(0, np.int64)
    z = np.concatenate(zs) if zs else np.zeros(0, np.int64)
    width = int(y.max()) + 1 if y.size else 1
    if n_classes is not None:
        if n_classes < width:
            raise ValueError(
                f"n_classes: expected >= {width} (largest label + 1), found {n_classes}"
            )
        width = n_classes
    counts = np.zeros((n_topics, width), dtype=np.int64)
    np.add.at(counts, (z, y), 1)
    return counts


def map_topics(counts: np.ndarray) -> np.ndarray:
    """Class of each topic from :func:`topic_class_counts`: (K,) int64, 0 where a topic shares no
    frame with any class; ties go to the smallest class id."""
    counts = np.asarray(counts)
    if counts.shape[1] <= 1:
        return np.zeros(counts.shape[0], dtype=np.int64)
    best = np.argmax(counts[:, 1:], axis=1) + 1
    return np.where(counts[:, 1:].sum(axis=1) > 0, best, 0).astype(np.int64)


def apply_mapping(frame_topics: np.ndarray, topic_classes: np.ndarray) -> np.ndarray:
    """Per-frame class ids from per-frame topics; frames with topic -1 get class 0."""
    z = np.asarray(frame_topics, dtype=np.int64)
    cls = np.asarray(topic_classes, dtype=np.int64)
    out = np.zeros(z.shape, dtype=np.int64)
    ok = z >= 0
    out[ok] = cls[z[ok]]
    return out


def fit_mapping(
    frame_topics: Sequence[np.ndarray], labels: Sequence[np.ndarray], n_topics: int
) -> np.ndarray:
    """:func:`map_topics` of :func:`topic_class_counts` in one call: (K,) int64."""
    return map_topics(topic_class_counts(frame_topics, labels, n_topics))
