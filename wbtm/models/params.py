"""Padding a :class:`~wbtm.features.corpus.Corpus` into the kernels' :class:`Batch`, and the
per-video weights that go with it (the temporal weight of each video's time term).

The container types themselves live with the kernels (:mod:`wbtm.inference.state`).

Shapes: V videos, C clips (padded to the longest video).
"""

from __future__ import annotations

import numpy as np
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference.state import Batch

__all__ = ["make_batch", "temporal_weights", "own_frame_share", "word_weight"]


def own_frame_share(document: Document) -> float:
    """The share of a clip's frames not shared with the next clip: step / length (median over
    the document's ``frame_ranges``; 1 without ranges or with one clip, at most 1)."""
    r = None if document.frame_ranges is None else np.asarray(document.frame_ranges)
    if r is None or len(r) < 2:
        return 1.0
    length = float(np.median(r[:, 1] - r[:, 0]))
    step = float(np.median(np.diff(r[:, 0])))
    return 1.0 if length <= 0 else float(np.clip(step / length, 1e-6, 1.0))


def word_weight(corpus: Corpus, mode: str, scale: float = 1.0) -> float:
    """tau, the exponent of every word likelihood: ``scale`` times the median
    :func:`own_frame_share` of the documents, at most 1 (``"clip_overlap"``), or 1
    (``"none"``)."""
    if mode == "none" or not corpus.documents:
        return 1.0
    return min(1.0, scale * float(np.median([own_frame_share(d) for d in corpus.documents])))


def temporal_weights(n_clips: np.ndarray, weight: float, mode: str,
                     own_share: np.ndarray | None = None) -> np.ndarray:
    """Exponent of the time term per video (per pair of clips).

    ``"clip_overlap"``: ``weight * own_share`` (step / clip length, :func:`own_frame_share`);
    ``"inverse_other_clips"``: ``weight / (N_d - 1)``; ``"constant"``: ``weight``.
    """
    n = np.asarray(n_clips, dtype=np.float64)
    if mode == "constant":
        return np.full(n.shape, float(weight))
    if mode == "clip_overlap":
        share = np.ones(n.shape) if own_share is None else np.asarray(own_share, np.float64)
        return float(weight) * share
    return float(weight) / np.maximum(n - 1.0, 1.0)


def make_batch(corpus: Corpus, use_objects: bool, weight: float, mode: str,
               device: str | torch.device = "cpu") -> Batch:
    """Pad ``corpus`` into a :class:`Batch` (object-words ignored unless ``use_objects``)."""
    docs = corpus.documents
    n = np.array([d.num_clips for d in docs], dtype=np.int64)
    V, C = len(docs), int(n.max()) if len(docs) else 0
    human = np.zeros((V, C), np.int64)
    objects = np.zeros((V, C), np.int64)
    has_obj = np.zeros((V, C), bool)
    times = np.zeros((V, C), np.float64)
    mask = np.zeros((V, C), bool)
    for i, d in enumerate(docs):
        c = d.num_clips
        human[i, :c] = d.human_words
        times[i, :c] = d.timestamps
        mask[i, :c] = True
        if use_objects and d.object_words is not None:
            ow = np.asarray(d.object_words, dtype=np.int64)
            ok = ow != MISSING_WORD
            objects[i, :c] = np.where(ok, ow, 0)
            has_obj[i, :c] = ok
    tw = temporal_weights(n, weight, mode, np.array([own_frame_share(d) for d in docs]))
    dev = torch.device(device)
    return Batch(human=torch.from_numpy(human).to(dev), objects=torch.from_numpy(objects).to(dev),
                 has_object=torch.from_numpy(has_obj).to(dev),
                 times=torch.from_numpy(times).to(dev), mask=torch.from_numpy(mask).to(dev),
                 n_clips=torch.from_numpy(n).to(dev), temporal_weight=torch.from_numpy(tw).to(dev))
