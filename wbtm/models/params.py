"""Padding a :class:`~wbtm.features.corpus.Corpus` into the kernels' :class:`Batch`, the
per-video weights that go with it (the temporal weight of each video's time term), and the
windowed start of the action-topics (:func:`window_topics`).

The container types themselves live with the kernels (:mod:`wbtm.inference.state`).

Shapes: V videos, C clips (padded to the longest video).
"""

from __future__ import annotations

import numpy as np
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.features.dictionary import kmeans, pairwise_sqdist_argmin
from wbtm.inference.state import Batch

__all__ = ["make_batch", "temporal_weights", "own_frame_share", "word_weight",
           "window_histograms", "window_topics"]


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


def window_histograms(human: torch.Tensor, mask: torch.Tensor, n_words: int, window: int
                      ) -> torch.Tensor:
    """(V, C, n_words) float32: for every clip, the share of each human-word among the clips
    within ``window`` positions of it (both sides, clipped to the video; padding ignored),
    square-rooted (the Hellinger embedding, where Euclidean distance compares distributions).
    Padded positions are all zero."""
    V, C = human.shape
    one_hot = torch.zeros(V, C + 1, n_words, dtype=torch.float32, device=human.device)
    one_hot[:, 1:].scatter_(2, human[:, :, None], mask[:, :, None].to(torch.float32))
    cum = one_hot.cumsum_(1)
    pos = torch.arange(C, device=human.device)
    # the window [n - window, n + window] of each clip: cum[hi] - cum[lo]; the padding adds 0
    h = cum[:, (pos + window + 1).clamp_max(C)] - cum[:, (pos - window).clamp_min(0)]
    h = h / h.sum(-1, keepdim=True).clamp_min(1.0)
    return h.sqrt_() * mask[:, :, None]


def window_topics(batch: Batch, n_words: int, n_topics: int, window: int,
                  generator: torch.Generator, max_rows: int = 60_000, videos_per_block: int = 32
                  ) -> torch.Tensor:
    """(V, C) int64 starting action-topics (0 on padding): each clip's nearest of ``n_topics``
    k-means centres (k-means++, :func:`wbtm.features.dictionary.kmeans`) of the clips'
    :func:`window_histograms`, fitted on at most ``max_rows`` clips drawn with ``generator``.
    Neighbouring clips share most of their window, so the topics start in runs, and the same
    words in any video start in the same topic (docs/design.md, *Initialisation*). Built
    ``videos_per_block`` videos at a time, so memory stays (block, C, n_words)."""
    V, C = batch.n_videos, batch.n_positions
    dev = batch.human.device
    # k-means draws on the CPU; seeded from ``generator`` (which may live on a GPU)
    cpu = torch.Generator().manual_seed(int(torch.randint(
        2 ** 62, (1,), generator=generator, device=generator.device)))
    total = int(batch.mask.sum())
    take = torch.arange(total, device=dev) if total <= max_rows else torch.sort(
        torch.randperm(total, generator=cpu)[:max_rows].to(dev)).values
    rows, start = [], 0
    for s in range(0, V, videos_per_block):
        m = batch.mask[s:s + videos_per_block]
        h = window_histograms(batch.human[s:s + videos_per_block], m, n_words, window)[m]
        sel = take[(take >= start) & (take < start + h.shape[0])] - start
        rows.append(h[sel])
        start += h.shape[0]
    centres = kmeans(torch.cat(rows), n_topics, cpu).centers
    z = torch.zeros(V, C, dtype=torch.int64, device=dev)
    for s in range(0, V, videos_per_block):
        m = batch.mask[s:s + videos_per_block]
        h = window_histograms(batch.human[s:s + videos_per_block], m, n_words, window)[m]
        block = z[s:s + videos_per_block]
        block[m] = pairwise_sqdist_argmin(h, centres)[0]
    return z
