"""Tensors the sampler kernels read and write: the hyperparameters they need, the padded
corpus, the relative-time tables and the sampler state. Frozen dataclasses that can move to a
device.

This module only defines containers; it samples nothing, logs nothing and knows no corpus type
(padding a :class:`wbtm.features.corpus.Corpus` into a :class:`Batch` is
:func:`wbtm.models.params.make_batch`, the facade's job).

Shapes: V videos, C clips (padded to the longest video), K action-topics, P object-topics,
Nw / No vocabularies, D = (K - 1) + (P - 1) dimensions of v_d (K - 1 without objects).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import torch

__all__ = ["Hyper", "Batch", "TimeTables", "SamplerState", "to_device"]


@dataclass(frozen=True)
class Hyper:
    """The numbers and switches the kernels need (copied from the spec by the facade, so
    kernels never see a config object).

    ``chain``: the sticky action-topic chain (:mod:`wbtm.inference.chain`), its switch
    probability eps starting at ``switch_prob``, under a Beta(``switch_prior_a``,
    ``switch_prior_b``) prior and sampled when ``sample_switch`` (else fixed).
    ``z1_objects``: ``"marginal"`` sums the object-topic out of the action-topic update,
    ``"conditional"`` (the paper) conditions on the clip's current z2. ``word_weight``:
    exponent tau of every word likelihood (1: untempered).
    ``object_sharing``: concentration lambda of the shared object-topic base measure in the
    prior of phi12[k, p] (0: the paper's symmetric Dirichlet alone).
    ``object_chain``: the object-topics form a sticky chain of their own over each video's
    clips (switch probability eps2, same prior and starting value as eps), sampled in one block
    given z1; needs ``z1_objects="conditional"``.
    ``transitions``: the action-topic chain's fresh draws come from pi_d with probability lam,
    else from a learned K x K transition matrix A (rows under a symmetric
    Dirichlet(``transition_prior``), lam under the Beta prior of eps); needs ``chain``.
    """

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
    chain: bool = False
    switch_prob: float = 0.01
    switch_prior_a: float = 1.0
    switch_prior_b: float = 1.0
    sample_switch: bool = True
    z1_objects: str = "conditional"
    word_weight: float = 1.0
    object_sharing: float = 0.0
    object_chain: bool = False
    transitions: bool = False
    transition_prior: float = 0.5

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
        Object-topics, -1 where the clip has no object-word (z2 is then marginalised out);
        with the object chain (``Hyper.object_chain``) every real clip holds one (a clip
        without an object-word emits nothing) and -1 is padding.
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
    video_time_stats : (V, K, K, 3) float64 or None
        The same per video, kept by the chain block for its next Metropolis-Hastings ratio
        (None until the first block with the time term).
    eps : () float64 or None
        Switch probability of the sticky chain (``Hyper.chain``).
    eps2 : () float64 or None
        Switch probability of the object-topic chain (``Hyper.object_chain``).
    log_base12 : (P, No) float64 or None
        log of the shared object-topic base measure m_p (``Hyper.object_sharing`` > 0): the
        prior of phi12[k, p] is Dirichlet(beta12 + lambda m_p).
    trans : (K, K) float64 or None
        A, the learned transitions of the action-topic chain (``Hyper.transitions``): row j is
        where a fresh draw after topic j goes when it does not come from pi_d.
    trans_weight : () float64 or None
        lam, the share of fresh draws that come from pi_d (``Hyper.transitions``).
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
    video_time_stats: torch.Tensor | None = None
    eps: torch.Tensor | None = None
    eps2: torch.Tensor | None = None
    log_base12: torch.Tensor | None = None
    trans: torch.Tensor | None = None
    trans_weight: torch.Tensor | None = None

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
