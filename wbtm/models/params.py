"""Tensors of the topic models: the padded corpus, the hyperparameters the kernels need, the
relative-time tables and the sampler state. Frozen dataclasses that can move to a device.

This module only defines containers (and the padding of a :class:`Corpus` into a
:class:`Batch`); it samples nothing and logs nothing.

Shapes: V videos, C clips (padded to the longest video), K action-topics, P object-topics,
Nw / No vocabularies, D = (K - 1) + (P - 1) dimensions of v_d (K - 1 without objects).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document

__all__ = ["Hyper", "Batch", "TimeTables", "SamplerState", "make_batch", "to_device",
           "temporal_weights", "own_frame_share"]


@dataclass(frozen=True)
class Hyper:
    """The numbers and switches the kernels need (copied from the spec by the facade, so
    kernels never see a config object)."""

    n_action_topics: int
    n_object_topics: int
    n_human_words: int
    n_object_words: int
    beta1: float
    beta12: float
    alpha: float
    use_objects: bool
    use_correlation: bool
    use_time: bool
    time_pseudo_count: float
    time_var_floor: float
    time_normalise: bool
    sigma_reg: float
    mh_independence_steps: int
    mh_random_walk_steps: int
    mh_rw_scale: float
    naive_time: bool = False
    draw_dtype: str = "float64"

    @property
    def v_dims(self) -> int:
        """D: length of v_d."""
        return (self.n_action_topics - 1) + (self.n_object_topics - 1 if self.use_objects else 0)


@dataclass(frozen=True, eq=False)
class Batch:
    """A corpus padded to (V, C).

    Attributes
    ----------
    human : (V, C) int64
        Human-word ids, 0 in padding.
    objects : (V, C) int64
        Object-word ids, 0 where there is none (see ``has_object``).
    has_object : (V, C) bool
        Clip is real and has an object-word (False everywhere without objects).
    times : (V, C) float64
        Timestamps, 0 in padding.
    mask : (V, C) bool
        Clip is real (not padding).
    n_clips : (V,) int64
    temporal_weight : (V,) float64
        Exponent of each video's time term.
    """

    human: torch.Tensor
    objects: torch.Tensor
    has_object: torch.Tensor
    times: torch.Tensor
    mask: torch.Tensor
    n_clips: torch.Tensor
    temporal_weight: torch.Tensor

    @property
    def n_videos(self) -> int:
        return int(self.human.shape[0])

    @property
    def n_positions(self) -> int:
        return int(self.human.shape[1])


@dataclass(frozen=True, eq=False)
class TimeTables:
    """Parameters theta of the K^2 relative-time distributions Omega (docs/design.md,
    *Relative-time distribution (Omega)*).

    Entry ``[a, b]`` describes t_mn = t_m - t_n for a clip m of topic a and a clip n of topic b.
    "m after n" is decided by position in the video (equal to t_m > t_n for strictly
    increasing timestamps; ties are broken by position).

    Attributes
    ----------
    log_after, log_before : (K, K) float64
        log b_ab and log(1 - b_ab), b_ab = P(m after n).
    mean_pos, var_pos : (K, K) float64
        Normal on t_mn when m is after n (t_mn >= 0).
    mean_neg, var_neg : (K, K) float64
        Normal on t_mn when m is before n (t_mn <= 0).
    """

    log_after: torch.Tensor
    log_before: torch.Tensor
    mean_pos: torch.Tensor
    var_pos: torch.Tensor
    mean_neg: torch.Tensor
    var_neg: torch.Tensor


@dataclass(frozen=True, eq=False)
class SamplerState:
    """Everything one Gibbs sweep reads and writes.

    Attributes
    ----------
    z1 : (V, C) int64
        Action-topics (0 in padding).
    z2 : (V, C) int64
        Object-topics, -1 where the clip has no object-word (z2 is then marginalised out).
    v : (V, D) float64 or None
        Stick-breaking vectors (``use_correlation``).
    log_pi1 : (V, K) float64
    log_pi2 : (V, P) float64 or None
    log_phi1 : (K, Nw) float64
        The current draw of phi1 (docs/design.md, *Partially collapsed Gibbs and batching*).
    log_phi12 : (K, P, No) float64 or None
    mu : (D,) float64 or None
    sigma : (D, D) float64 or None
    time : TimeTables or None
    time_stats : (K, K, 3) float64 or None
        Pair statistics of the current z1 (see
        :func:`wbtm.inference.time_model.pair_statistics`) summed over videos with each
        video's temporal weight; accumulated during the z1 scan, read by the moment step.
    """

    z1: torch.Tensor
    z2: torch.Tensor
    log_pi1: torch.Tensor
    log_phi1: torch.Tensor
    v: torch.Tensor | None = None
    log_pi2: torch.Tensor | None = None
    log_phi12: torch.Tensor | None = None
    mu: torch.Tensor | None = None
    sigma: torch.Tensor | None = None
    time: TimeTables | None = None
    time_stats: torch.Tensor | None = None

    def replace(self, **changes) -> SamplerState:
        return replace(self, **changes)


def _move(obj, device):
    if obj is None:
        return None
    if isinstance(obj, torch.Tensor):
        return obj.to(device)
    if hasattr(obj, "__dataclass_fields__"):
        return replace(obj, **{f.name: _move(getattr(obj, f.name), device)
                               for f in fields(obj)
                               if isinstance(getattr(obj, f.name), torch.Tensor)
                               or hasattr(getattr(obj, f.name), "__dataclass_fields__")})
    return obj


def to_device(obj, device: str | torch.device):
    """A copy of a :class:`Batch`, :class:`TimeTables` or :class:`SamplerState` on ``device``."""
    return _move(obj, torch.device(device))


def own_frame_share(document: Document) -> float:
    """The share of a clip's frames not shared with the next clip: step / length (median over
    the document's ``frame_ranges``; 1 without ranges or with one clip, at most 1)."""
    r = None if document.frame_ranges is None else np.asarray(document.frame_ranges)
    if r is None or len(r) < 2:
        return 1.0
    length = float(np.median(r[:, 1] - r[:, 0]))
    step = float(np.median(np.diff(r[:, 0])))
    return 1.0 if length <= 0 else float(np.clip(step / length, 1e-6, 1.0))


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
