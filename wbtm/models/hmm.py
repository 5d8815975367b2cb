"""The HMM baseline of the paper (Table I): action states and object states, fitted by Baum-Welch.

The paper (Section V, Baselines) sets "action states which generate both human and object
trajectory features of each clip, and object states which generate object trajectory features",
and says (Results) that HMM, like LDA, "models action and object independently". This module
therefore uses a **factorised pair of independent chains**, each a first-order HMM over the clips
of a video and each fitted by its own Baum-Welch:

- the *action chain* (K states) emits the clip's human word and, when the corpus has objects and
  ``action_emits_objects`` is set, also its object word: ``p(w^h | a) p(w^o | a)``;
- the *object chain* (P states) emits the clip's object word ``p(w^o | o)``.

Why not a product state (K x P states) or a coupled factorial HMM: the paper's baseline has no
action-object coupling (that coupling is exactly what WBTM adds, and what Table I measures); a
product chain costs O(C K^2 P^2) per E-step (400x the pair of chains at K = P = 20: about
7e9 operations per iteration on Watch-n-Patch, too slow for a baseline on a CPU) and its K x P
states are identifiable only up to a joint relabelling that does not split into an action label
and an object label, which the cluster-to-class mapping needs. Each chain here is a proper
generative model of its own view; the object word is seen by both chains, so the two
log-likelihoods are not one joint likelihood (:meth:`HMM.score` averages them over all emitted
tokens and says so).

Emissions: categorical over the words (``MISSING_WORD`` and documents with ``object_words`` None
emit nothing on the object side), or, with ``emission="gaussian"``, diagonal Gaussians over
per-clip feature vectors given as ``features`` (human side, (C, F) per document) and optionally
``object_features`` ((C, Fo), NaN rows = no object) to :meth:`HMM.fit` / :meth:`HMM.infer` /
:meth:`HMM.score`. Without those arguments the facade looks for documented ``Document``
attributes ``clip_features`` / ``object_clip_features`` (not defined by ``wbtm.features.corpus``
at the time of writing).

Learning: k-means++ (seeded, in torch) on per-clip window histograms of words (or on the
features) gives hard labels, from which the initial emissions, transitions, start and end
distributions are counted; then Baum-Welch EM (:mod:`wbtm.inference.forward_backward`, batched
over videos, log space). A state whose expected size falls below ``reseed_mass`` clips is
re-seeded on the worst-explained clip (emission from its neighbourhood, a small inbound
transition), so no state stays empty and no NaN appears. Pseudo-counts are added in the M-step
(a Dirichlet MAP estimate; 0 gives maximum likelihood, which is what hmmlearn does with its
default priors of 1).

Forgotten-action candidates come from the transition probabilities (the paper: "the segments
with the inferred missing topics by transition probabilities for HMM"): see
:meth:`HMM.forgotten_candidates`.

This module must not read files other than its checkpoints, know about the evaluation metrics,
or touch global random state.

Shapes: V videos, C clips, K action states, P object states, Nw / No vocabularies, F features,
B batched sequences, L padded length.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference.forward_backward import baum_welch_stats, posteriors, viterbi
from wbtm.models.base import Assignment, Candidate, CorpusMismatchError
from wbtm.models.checkpoint import load_checkpoint, require_compatible, save_checkpoint
from wbtm.models.monitor import TrainingMonitor

__all__ = [
    "HMMSpec",
    "ChainParams",
    "ChainData",
    "EStepResult",
    "HMM",
    "build_chain_data",
    "init_chain",
    "e_step",
    "m_step",
    "chain_log_obs",
    "kmeans_pp",
]

CHECKPOINT_NAME = "last.pt"  # the topic models' name, so tools find either
_EMISSIONS = ("categorical", "gaussian")
_DECODE = ("posterior", "viterbi")
_CANDIDATE_SCORES = ("insertion_ratio", "path")
_DTYPES = {"float64": torch.float64, "float32": torch.float32}
# spec fields that may change between a checkpoint and a resumed / loaded run
_RUNTIME_FIELDS = {"n_iter", "tol", "checkpoint_every", "device", "decode", "candidate_score",
                   "max_batch_cells", "progress"}


@dataclass(frozen=True)
class HMMSpec:
    """Hyperparameters of the HMM baseline (also the ``conf/model/hmm.yaml`` schema).

    The state counts are named like the topic models' fields so that one sweep key
    (``model.n_action_topics``) covers every model.

    Attributes
    ----------
    name : str
        Model name for the training app's dispatch (``"hmm"``).
    n_action_topics : int
        K, number of action states.
    n_object_topics : int
        P, number of object states (unused when the corpus has no objects).
    emission : str
        ``"categorical"`` (words) or ``"gaussian"`` (diagonal Gaussians over clip features).
    action_emits_objects : bool
        Action states also emit the object word / object features (the paper's HMM).
    n_iter : int
        Maximum number of EM iterations.
    tol : float
        Stop when the mean log-likelihood per emitted token improves by less than this.
    start_pseudocount, transition_pseudocount, emission_pseudocount : float
        Added to the expected counts in the M-step (Dirichlet prior minus one); 0 gives ML.
    self_transition_pseudocount : float
        Added to the diagonal of the transition counts on top of ``transition_pseudocount``
        (a sticky prior on staying in a state, as the sticky HDP-HMM's kappa; MAP estimate);
        0: the paper's plain HMM.
    emission_weight : float
        Exponent of every emission likelihood in the E-step and in decoding, in (0, 1]: the
        topic models' remedy for overlapping clips (``word_temper``) given to the baseline
        (neighbouring step-1 clips share 19 of 20 frames); 1: the paper's HMM.
    min_variance : float
        Added to every Gaussian variance after the M-step.
    init_window : int
        Half-width (clips) of the word-histogram window clustered by k-means at initialisation.
    init_max_clips : int
        At most this many clips (drawn with the seed) are used to fit the k-means centroids.
    kmeans_iter : int
        Lloyd iterations of the initial k-means.
    reseed_mass : float
        A state whose expected number of clips falls below this is re-seeded (0 disables).
    decode : str
        ``"posterior"`` (argmax of the marginals, as ``Assignment`` documents) or ``"viterbi"``.
    candidate_score : str
        ``"insertion_ratio"``: ``log A[a,k] + log A[k,b] - log A[a,b]`` (how much likelier the
        detour through k is than the direct step); ``"path"``: ``log A[a,k] + log A[k,b]``.
    max_batch_cells : int
        Videos are batched so that (videos x longest length) stays below this.
    seed : int
        Seed of the k-means initialisation (EM itself is deterministic).
    device : str
        Torch device, ``"cpu"`` by default.
    dtype : str
        ``"float64"`` (default) or ``"float32"``.
    checkpoint_every : int
        Write a checkpoint every this many EM iterations when a checkpoint folder is given.
    progress : bool
        Show a progress bar when ``fit`` creates its own monitor.
    """

    name: str = "hmm"
    n_action_topics: int = 20
    n_object_topics: int = 20
    emission: str = "categorical"
    action_emits_objects: bool = True
    n_iter: int = 50
    tol: float = 1e-5
    start_pseudocount: float = 1.0
    transition_pseudocount: float = 1.0
    self_transition_pseudocount: float = 0.0
    emission_weight: float = 1.0
    emission_pseudocount: float = 0.01
    min_variance: float = 1e-3
    init_window: int = 10
    init_max_clips: int = 5000
    kmeans_iter: int = 25
    reseed_mass: float = 1.0
    decode: str = "posterior"
    candidate_score: str = "insertion_ratio"
    max_batch_cells: int = 2_000_000
    seed: int = 0
    device: str = "cpu"
    dtype: str = "float64"
    checkpoint_every: int = 10
    progress: bool = False

    def validate(self) -> HMMSpec:
        """Raise ``ValueError`` naming the parameter when a value is out of range."""
        def bad(name, expected):
            raise ValueError(f"model.{name}: expected {expected}, "
                             f"found {getattr(self, name)!r}")
        if self.n_action_topics < 1:
            bad("n_action_topics", "an integer >= 1")
        if self.n_object_topics < 1:
            bad("n_object_topics", "an integer >= 1")
        if self.emission not in _EMISSIONS:
            bad("emission", f"one of {_EMISSIONS}")
        if self.decode not in _DECODE:
            bad("decode", f"one of {_DECODE}")
        if self.candidate_score not in _CANDIDATE_SCORES:
            bad("candidate_score", f"one of {_CANDIDATE_SCORES}")
        if self.dtype not in _DTYPES:
            bad("dtype", f"one of {tuple(_DTYPES)}")
        if self.n_iter < 0:
            bad("n_iter", ">= 0")
        for name in ("start_pseudocount", "transition_pseudocount", "emission_pseudocount",
                     "self_transition_pseudocount", "min_variance", "reseed_mass", "tol"):
            if not getattr(self, name) >= 0:
                bad(name, ">= 0")
        if not 0 < self.emission_weight <= 1:
            bad("emission_weight", "a value in (0, 1]")
        if self.init_window < 0 or self.init_max_clips < 1 or self.kmeans_iter < 0:
            bad("init_window" if self.init_window < 0 else
                "init_max_clips" if self.init_max_clips < 1 else "kmeans_iter", "a valid count")
        if self.max_batch_cells < 1 or self.checkpoint_every < 1:
            bad("max_batch_cells" if self.max_batch_cells < 1 else "checkpoint_every", ">= 1")
        return self


# --------------------------------------------------------------------------------------------
# parameters and data


@dataclass(frozen=True)
class ChainParams:
    """Parameters of one chain (probabilities, not logs).

    Attributes
    ----------
    start : (K,)
    trans : (K, K)
        Row-stochastic, ``trans[j, k] = p(s_t = k | s_{t-1} = j)``.
    end : (K,)
        Distribution of the state at a video's last clip (for end-of-video candidates).
    categorical : tuple of (K, V_i)
        One emission matrix per categorical view.
    means, variances : tuple of (K, F_i)
        One diagonal Gaussian per Gaussian view.
    """

    start: Tensor
    trans: Tensor
    end: Tensor
    categorical: tuple[Tensor, ...] = ()
    means: tuple[Tensor, ...] = ()
    variances: tuple[Tensor, ...] = ()

    @property
    def n_states(self) -> int:
        return int(self.start.shape[0])

    def to(self, device, dtype=None) -> ChainParams:
        def mv(t):
            return t.to(device=device, dtype=dtype or t.dtype)
        return ChainParams(mv(self.start), mv(self.trans), mv(self.end),
                           tuple(mv(t) for t in self.categorical),
                           tuple(mv(t) for t in self.means), tuple(mv(t) for t in self.variances))


@dataclass(frozen=True)
class _Batch:
    lengths: Tensor                 # (B,)
    words: tuple[Tensor, ...]       # (B, L) int64 per categorical view, pads / missing -> 0
    word_valid: tuple[Tensor, ...]  # (B, L) bool
    feats: tuple[Tensor, ...]       # (B, L, F) per Gaussian view, NaN -> 0
    feat_valid: tuple[Tensor, ...]  # (B, L) bool
    feats_tm: tuple[Tensor, ...]    # (L, B, F) time-major copies for the E-step
    feats_sq_tm: tuple[Tensor, ...]  # (L, B, F) their squares
    docs: np.ndarray                # (B,) document index


@dataclass(frozen=True)
class ChainData:
    """The observations of one chain for a set of documents, batched for forward-backward.

    Attributes
    ----------
    batches : tuple
        Padded batches of documents sorted by length.
    vocab : tuple of int
        Vocabulary size of each categorical view.
    dims : tuple of int
        Dimension of each Gaussian view.
    lengths : (V,) int64
        Clips per document (in the order the documents were given).
    n_tokens : int
        Number of emitted observations (valid words / feature vectors) in all views.
    """

    batches: tuple[_Batch, ...]
    vocab: tuple[int, ...]
    dims: tuple[int, ...]
    lengths: np.ndarray
    n_tokens: int


def build_chain_data(words: Sequence[Sequence[np.ndarray]], vocab: Sequence[int],
                     feats: Sequence[Sequence[np.ndarray]] = (), *,
                     max_batch_cells: int = 2_000_000, device: str | torch.device = "cpu",
                     dtype: torch.dtype = torch.float64) -> ChainData:
    """Pad and batch the observations of one chain.

    Parameters
    ----------
    words : per categorical view, a sequence over documents of (C,) int arrays
        ``MISSING_WORD`` (-1) means no emission at that clip.
    vocab : per categorical view, its vocabulary size.
    feats : per Gaussian view, a sequence over documents of (C, F) float arrays
        Rows containing NaN mean no emission at that clip.
    """
    views = [list(v) for v in words]
    fviews = [list(v) for v in feats]
    if not views and not fviews:
        raise ValueError("build_chain_data: a chain needs at least one view")
    n_docs = len(views[0]) if views else len(fviews[0])
    lengths = np.array([len(views[0][d]) if views else len(fviews[0][d])
                        for d in range(n_docs)], dtype=np.int64)
    order = np.argsort(-lengths, kind="stable")
    batches = []
    i = 0
    n_tokens = 0
    while i < n_docs:
        L = int(lengths[order[i]])
        cap = max(1, max_batch_cells // max(L, 1))
        idx = order[i:i + cap]
        i += len(idx)
        B = len(idx)
        lens = torch.tensor(lengths[idx], device=device)
        ws, wv, fs, fv = [], [], [], []
        for view in views:
            arr = np.zeros((B, L), dtype=np.int64)
            val = np.zeros((B, L), dtype=bool)
            for b, d in enumerate(idx):
                w = np.asarray(view[d], dtype=np.int64)
                arr[b, :len(w)] = np.maximum(w, 0)
                val[b, :len(w)] = w != MISSING_WORD
            n_tokens += int(val.sum())
            ws.append(torch.from_numpy(arr).to(device))
            wv.append(torch.from_numpy(val).to(device))
        for view in fviews:
            F = np.asarray(view[idx[0]]).shape[1]
            arr = np.zeros((B, L, F), dtype=np.float64)
            val = np.zeros((B, L), dtype=bool)
            for b, d in enumerate(idx):
                x = np.asarray(view[d], dtype=np.float64)
                ok = ~np.isnan(x).any(axis=1)
                arr[b, :len(x)] = np.where(ok[:, None], x, 0.0)
                val[b, :len(x)] = ok
            n_tokens += int(val.sum())
            fs.append(torch.from_numpy(arr).to(device=device, dtype=dtype))
            fv.append(torch.from_numpy(val).to(device))
        ftm = tuple(f.transpose(0, 1).contiguous() for f in fs)
        batches.append(_Batch(lens, tuple(ws), tuple(wv), tuple(fs), tuple(fv), ftm,
                              tuple(f * f for f in ftm), idx))
    dims = tuple(int(np.asarray(v[0]).shape[1]) for v in fviews)
    return ChainData(tuple(batches), tuple(int(v) for v in vocab), dims, lengths, n_tokens)


def chain_log_obs(params: ChainParams, batch: _Batch, time_major: bool = False) -> Tensor:
    """``(B, L, K)`` emission log-probabilities of a batch (0 where a view emits nothing);
    ``(L, B, K)`` with ``time_major`` (the layout of the forward-backward kernels)."""
    B, L = batch.lengths.shape[0], int(batch.lengths.max())
    K = params.n_states

    def lay(t: Tensor) -> Tensor:
        # a standard-layout copy: indexing and elementwise ops keep their input's strides
        return t.transpose(0, 1).contiguous() if time_major else t
    out = None
    for phi, w, ok in zip(params.categorical, batch.words, batch.word_valid, strict=True):
        lp = phi.clamp_min(0).log().T  # (V, K)
        term = lp[lay(w)].masked_fill_(~lay(ok)[..., None], 0.0)
        out = term if out is None else out.add_(term)
    if out is None:
        shape = (L, B, K) if time_major else (B, L, K)
        out = torch.zeros(shape, dtype=params.start.dtype, device=params.start.device)
    for i, (mu, var) in enumerate(zip(params.means, params.variances, strict=True)):
        inv = 1.0 / var
        const = -0.5 * (mu.shape[-1] * math.log(2 * math.pi) + var.log().sum(-1)
                        + (mu * mu * inv).sum(-1))
        # one (L*B, F) @ (F, K) product per term on the stored time-major copies
        x, xx = batch.feats_tm[i], batch.feats_sq_tm[i]
        F = x.shape[-1]
        quad = (xx.reshape(-1, F) @ (-0.5 * inv.T)).addmm_(x.reshape(-1, F), (mu * inv).T)
        quad = quad.add_(const).reshape(L, B, K)
        quad = quad.masked_fill_(~batch.feat_valid[i].T[..., None], 0.0)
        out = out.add_(quad if time_major else quad.transpose(0, 1))
    return out


# --------------------------------------------------------------------------------------------
# EM kernels


@dataclass(frozen=True)
class EStepResult:
    """Expected sufficient statistics of one chain over all its documents.

    Attributes
    ----------
    log_lik : float
        Total forward log-likelihood under the parameters used.
    start, end, mass : (K,)
        Expected first-clip, last-clip and total counts per state.
    trans : (K, K)
        Expected transition counts.
    categorical : tuple of (K, V_i)
        Expected word counts per state.
    g_sum, g_x, g_xx : tuples of (K,), (K, F_i), (K, F_i)
        Posterior weight, weighted sum and weighted sum of squares per Gaussian view.
    worst : list of (float, int, int, int)
        The clips explained worst by their best state: (score, batch, row, position).
    """

    log_lik: float
    start: Tensor
    end: Tensor
    mass: Tensor
    trans: Tensor
    categorical: tuple[Tensor, ...]
    g_sum: tuple[Tensor, ...]
    g_x: tuple[Tensor, ...]
    g_xx: tuple[Tensor, ...]
    worst: list


def e_step(params: ChainParams, data: ChainData, n_worst: int = 0,
           emission_weight: float = 1.0) -> EStepResult:
    """Baum-Welch E-step over every batch of ``data``, the emission log-likelihoods times
    ``emission_weight`` (``log_lik`` is then the tempered one)."""
    K = params.n_states
    z = torch.zeros(K, dtype=params.start.dtype, device=params.start.device)
    start, end, mass, trans = z.clone(), z.clone(), z.clone(), torch.zeros_like(params.trans)
    cat = [torch.zeros((K, v), dtype=z.dtype, device=z.device) for v in data.vocab]
    g_sum = [z.clone() for _ in data.dims]
    g_x = [torch.zeros((K, f), dtype=z.dtype, device=z.device) for f in data.dims]
    g_xx = [torch.zeros((K, f), dtype=z.dtype, device=z.device) for f in data.dims]
    log_start = params.start.clamp_min(0).log()
    log_trans = params.trans.clamp_min(0).log()
    log_lik = 0.0
    worst: list = []
    for bi, batch in enumerate(data.batches):
        log_obs = chain_log_obs(params, batch, time_major=True)  # (L, B, K)
        if emission_weight != 1.0:
            log_obs = log_obs * emission_weight
        st = baum_welch_stats(log_start, log_trans, log_obs, batch.lengths, time_major=True)
        log_lik += float(st.log_lik.sum())
        start += st.start
        end += st.end
        trans += st.trans
        g = st.gamma
        mass += g.sum((0, 1))
        flat = g.reshape(-1, K)  # rows in (position, video) order
        for i, (w, ok) in enumerate(zip(batch.words, batch.word_valid, strict=True)):
            cat[i] += torch.zeros_like(cat[i].T).index_add_(
                0, w.T.reshape(-1), flat * ok.T.reshape(-1, 1)).T
        for i, ok in enumerate(batch.feat_valid):
            gf = flat * ok.T.reshape(-1, 1)
            F = batch.feats_tm[i].shape[-1]
            g_sum[i] += gf.sum(0)
            g_x[i] += gf.T @ batch.feats_tm[i].reshape(-1, F)
            g_xx[i] += gf.T @ batch.feats_sq_tm[i].reshape(-1, F)
        if n_worst:
            L, B = log_obs.shape[:2]
            mask = torch.arange(L, device=log_obs.device)[:, None] < batch.lengths[None, :]
            best = torch.where(mask, log_obs.amax(-1), torch.inf).reshape(-1)
            k = min(n_worst, int(mask.sum()))
            vals, pos = torch.topk(best, k, largest=False)
            worst.extend((float(v), bi, int(p) % B, int(p) // B)
                         for v, p in zip(vals, pos, strict=True))
    worst.sort()
    return EStepResult(log_lik, start, end, mass, trans, tuple(cat), tuple(g_sum), tuple(g_x),
                       tuple(g_xx), worst[:n_worst])


def _normalise(counts: Tensor) -> Tensor:
    """Rows normalised to sum 1; rows with no mass become uniform."""
    tot = counts.sum(-1, keepdim=True)
    uni = torch.full_like(counts, 1.0 / counts.shape[-1])
    return torch.where(tot > 0, counts / torch.where(tot > 0, tot, 1.0), uni)


def m_step(stats: EStepResult, spec: HMMSpec, data: ChainData | None = None,
           params: ChainParams | None = None) -> tuple[ChainParams, list[int]]:
    """Maximisation step from expected counts plus pseudo-counts; re-seeds empty states.

    Returns the new parameters and the list of re-seeded states. Re-seeding (when
    ``spec.reseed_mass`` > 0 and ``data`` is given) needs ``stats.worst`` from
    :func:`e_step` with ``n_worst`` >= K.
    """
    start = _normalise(stats.start + spec.start_pseudocount)
    end = _normalise(stats.end + spec.start_pseudocount)
    sticky = spec.self_transition_pseudocount * torch.eye(
        stats.trans.shape[-1], dtype=stats.trans.dtype, device=stats.trans.device)
    trans = _normalise(stats.trans + spec.transition_pseudocount + sticky)
    cat = [_normalise(c + spec.emission_pseudocount) for c in stats.categorical]
    means, variances = [], []
    for gs, gx, gxx in zip(stats.g_sum, stats.g_x, stats.g_xx, strict=False):
        den = gs.clamp_min(1e-5)[:, None]
        mu = gx / den
        var = (gxx / den - mu * mu).clamp_min(0) + spec.min_variance
        empty = gs <= 0
        if params is not None and bool(empty.any()):
            i = len(means)
            mu = torch.where(empty[:, None], params.means[i], mu)
            var = torch.where(empty[:, None], params.variances[i], var)
        means.append(mu)
        variances.append(var)
    new = ChainParams(start, trans, end, tuple(cat), tuple(means), tuple(variances))
    reseeded: list[int] = []
    if spec.reseed_mass > 0 and data is not None:
        empty = [int(k) for k in torch.nonzero(stats.mass < spec.reseed_mass).flatten()]
        if empty:
            new = _reseed(new, empty, stats.worst, data, spec)
            reseeded = empty
    return new, reseeded


def _reseed(params: ChainParams, states: list[int], worst: list, data: ChainData,
            spec: HMMSpec) -> ChainParams:
    """Put each empty state on a distinct worst-explained clip: its emission becomes the
    neighbourhood of that clip (window histogram for words, the clip's features for Gaussians
    with the mean variance of the other states), and every state (and the start) gets a small
    probability ``eps`` = 1 / (mean video length) of moving into it."""
    K = params.n_states
    trans, start = params.trans.clone(), params.start.clone()
    cat = [c.clone() for c in params.categorical]
    means = [m.clone() for m in params.means]
    variances = [v.clone() for v in params.variances]
    eps = 1.0 / max(float(np.mean(data.lengths)), 2.0)
    keep = torch.ones(K, dtype=torch.bool, device=trans.device)
    keep[states] = False
    for k, (_, bi, row, pos) in zip(states, worst, strict=False):
        batch = data.batches[bi]
        n = int(batch.lengths[row])
        lo, hi = max(0, pos - spec.init_window), min(n, pos + spec.init_window + 1)
        for i, (w, ok) in enumerate(zip(batch.words, batch.word_valid, strict=False)):
            h = torch.zeros(cat[i].shape[1], dtype=cat[i].dtype, device=cat[i].device)
            h.index_add_(0, w[row, lo:hi], ok[row, lo:hi].to(h.dtype))
            cat[i][k] = _normalise(h + spec.emission_pseudocount)
        for i, x in enumerate(batch.feats):
            means[i][k] = x[row, pos]
            other = variances[i][keep] if bool(keep.any()) else variances[i]
            variances[i][k] = other.mean(0)
        trans = trans * (1 - eps)
        trans[:, k] += eps
        trans[k] = _normalise(params.trans[keep].mean(0, keepdim=True) if bool(keep.any())
                              else params.trans[k:k + 1])[0]
        start = start * (1 - eps)
        start[k] += eps
    return ChainParams(start, trans, params.end, tuple(cat), tuple(means), tuple(variances))


# --------------------------------------------------------------------------------------------
# initialisation


def kmeans_pp(x: Tensor, k: int, n_iter: int, generator: torch.Generator) -> Tensor:
    """Seeded k-means++ then Lloyd iterations (squared Euclidean); returns (k, F) centroids.

    Stops early once no assignment changes. Empty clusters are moved to the point farthest
    from its centroid. Deterministic for a given generator state.
    """
    n = x.shape[0]
    if n == 0:
        raise ValueError("kmeans_pp: no points to cluster")
    x2 = (x * x).sum(-1)
    first = int(torch.randint(n, (1,), generator=generator, device="cpu"))
    cent = [x[first]]
    d2 = (x2 - 2 * x @ x[first] + x2[first]).clamp_min(0)
    for _ in range(1, k):
        tot = float(d2.sum())
        if tot > 0:
            i = int(torch.multinomial((d2 / tot).cpu().double(), 1, generator=generator))
        else:
            i = int(torch.randint(n, (1,), generator=generator, device="cpu"))
        cent.append(x[i])
        d2 = torch.minimum(d2, (x2 - 2 * x @ x[i] + x2[i]).clamp_min(0))
    c = torch.stack(cent)
    prev = None
    for _ in range(n_iter):
        dist = x2[:, None] - 2 * x @ c.T + (c * c).sum(-1)[None]
        lab = dist.argmin(-1)
        if prev is not None and torch.equal(lab, prev):
            break  # assignments stable: the centroids are final
        prev = lab
        cnt = torch.bincount(lab, minlength=k).to(x.dtype)
        s = torch.zeros_like(c).index_add_(0, lab, x)
        new = s / cnt.clamp_min(1)[:, None]
        if bool((cnt == 0).any()):
            far = dist.gather(1, lab[:, None]).squeeze(1)
            for j in torch.nonzero(cnt == 0).flatten().tolist():
                p = int(far.argmax())
                new[j] = x[p]
                far[p] = -1.0
        c = new
    return c


def _clip_vectors(data: ChainData, batch: _Batch, rows: Tensor, pos: Tensor,
                  window: int) -> Tensor:
    """(S, sum V_i + sum F_i) description of clips used by the k-means initialisation: per
    categorical view the normalised word histogram in a window of +-``window`` clips, per
    Gaussian view the clip's features (0 where missing)."""
    parts = []
    n = batch.lengths[rows]
    offs = torch.arange(-window, window + 1, device=pos.device)
    p = pos[:, None] + offs[None]
    inside = (p >= 0) & (p < n[:, None])
    pc = p.clamp(0, batch.words[0].shape[1] - 1 if batch.words else 0)
    for w, ok, V in zip(batch.words, batch.word_valid, data.vocab, strict=False):
        ww = w[rows[:, None], pc]
        vv = (ok[rows[:, None], pc] & inside).to(torch.float64)
        h = torch.zeros((len(rows), V), dtype=torch.float64, device=w.device)
        h.scatter_add_(1, ww, vv)
        parts.append(h / h.sum(-1, keepdim=True).clamp_min(1))
    for x, ok in zip(batch.feats, batch.feat_valid, strict=False):
        parts.append((x[rows, pos] * ok[rows, pos][:, None]).to(torch.float64))
    return torch.cat(parts, -1)


def init_chain(data: ChainData, n_states: int, spec: HMMSpec, generator: torch.Generator,
               dtype: torch.dtype = torch.float64) -> ChainParams:
    """Initial parameters: k-means++ on clip vectors, then counts from the hard labels."""
    K = n_states
    # all (batch, row, pos) of real clips
    sizes = [int(b.lengths.sum()) for b in data.batches]
    total = sum(sizes)
    S = min(total, spec.init_max_clips)
    pick = torch.randperm(total, generator=generator)[:S].sort().values
    cum = np.concatenate([[0], np.cumsum(sizes)])
    sample = []
    for bi, batch in enumerate(data.batches):
        sel = pick[(pick >= cum[bi]) & (pick < cum[bi + 1])] - int(cum[bi])
        if len(sel) == 0:
            continue
        rows, pos = _flat_to_rowpos(batch.lengths.cpu(), sel)
        dev = batch.lengths.device
        sample.append(_clip_vectors(data, batch, rows.to(dev), pos.to(dev), spec.init_window))
    x = torch.cat(sample)
    if data.dims:  # standardise feature columns so no view dominates by scale
        off = sum(data.vocab)
        sd = x[:, off:].std(0).clamp_min(1e-12)
        scale = torch.ones(x.shape[1], dtype=x.dtype, device=x.device)
        scale[off:] = 1.0 / sd
    else:
        scale = torch.ones(x.shape[1], dtype=x.dtype, device=x.device)
    # float32 is ample for choosing clusters and halves the cost of the k-means
    cent = kmeans_pp((x * scale).float(), K, spec.kmeans_iter, generator).double()

    dev = data.batches[0].lengths.device
    start = torch.zeros(K, dtype=torch.float64, device=dev)
    end, trans = start.clone(), torch.zeros((K, K), dtype=torch.float64, device=dev)
    cat = [torch.zeros((K, V), dtype=torch.float64, device=dev) for V in data.vocab]
    g_sum = [start.clone() for _ in data.dims]
    g_x = [torch.zeros((K, F), dtype=torch.float64, device=dev) for F in data.dims]
    g_xx = [torch.zeros((K, F), dtype=torch.float64, device=dev) for F in data.dims]
    c2 = (cent * cent).sum(-1)
    for batch in data.batches:
        B, L = batch.lengths.shape[0], int(batch.lengths.max())
        lab = torch.zeros((B, L), dtype=torch.int64, device=dev)
        mask = torch.arange(L, device=dev)[None] < batch.lengths[:, None]
        rows, pos = torch.nonzero(mask, as_tuple=True)
        for s in range(0, len(rows), 4096):
            v = _clip_vectors(data, batch, rows[s:s + 4096], pos[s:s + 4096],
                              spec.init_window) * scale
            lab[rows[s:s + 4096], pos[s:s + 4096]] = (c2[None] - 2 * v @ cent.T).argmin(-1)
        oh = torch.nn.functional.one_hot(lab, K).to(torch.float64) * mask[..., None]
        start += oh[:, 0].sum(0)
        end += oh[torch.arange(B, device=dev), batch.lengths - 1].sum(0)
        if L > 1:
            trans += oh[:, :-1].reshape(-1, K).T @ oh[:, 1:].reshape(-1, K)
        flat = oh.reshape(-1, K)
        for i, (w, ok) in enumerate(zip(batch.words, batch.word_valid, strict=False)):
            cat[i] += torch.zeros_like(cat[i].T).index_add_(0, w.reshape(-1),
                                                            flat * ok.reshape(-1, 1)).T
        for i, (x_, ok) in enumerate(zip(batch.feats, batch.feat_valid, strict=False)):
            gf = flat * ok.reshape(-1, 1)
            xf = x_.reshape(-1, x_.shape[-1]).to(torch.float64)
            g_sum[i] += gf.sum(0)
            g_x[i] += gf.T @ xf
            g_xx[i] += gf.T @ (xf * xf)
    # at least one pseudo-count so that no transition starts at exactly zero
    init_spec = replace(spec, start_pseudocount=max(spec.start_pseudocount, 1.0),
                        transition_pseudocount=max(spec.transition_pseudocount, 1.0),
                        emission_pseudocount=max(spec.emission_pseudocount, 1e-2),
                        reseed_mass=0.0)
    stats = EStepResult(0.0, start, end, start, trans, tuple(cat), tuple(g_sum), tuple(g_x),
                        tuple(g_xx), [])
    params, _ = m_step(stats, init_spec)
    if data.dims:  # clusters with < 1 point keep their centroid, < 2 the pooled variance
        off = sum(data.vocab)
        raw = cent / scale
        means, var = [], []
        for i, gs in enumerate(g_sum):
            lo = off + sum(data.dims[:i])
            hi = lo + data.dims[i]
            tot = gs.sum().clamp_min(1e-12)
            pooled = ((g_xx[i].sum(0) / tot - (g_x[i].sum(0) / tot) ** 2).clamp_min(0)
                      + spec.min_variance)
            means.append(torch.where((gs < 1)[:, None], raw[:, lo:hi], params.means[i]))
            var.append(torch.where((gs < 2)[:, None], pooled[None], params.variances[i]))
        params = replace(params, means=tuple(means), variances=tuple(var))
    return params.to(dev, dtype)


def _flat_to_rowpos(lengths: Tensor, flat: Tensor) -> tuple[Tensor, Tensor]:
    """Map indices into the concatenation of a batch's real clips to (row, position)."""
    cum = torch.cumsum(lengths, 0)
    rows = torch.searchsorted(cum, flat, right=True)
    pos = flat - (cum[rows] - lengths[rows])
    return rows, pos


# --------------------------------------------------------------------------------------------
# the estimator facade


def _check_corpus(corpus: Corpus) -> None:
    if len(corpus) == 0:
        raise ValueError("HMM: the corpus has no documents")
    for d in corpus.documents:
        w = np.asarray(d.human_words)
        if w.ndim != 1 or w.shape[0] == 0:
            raise ValueError(f"HMM: document {d.name!r}: human_words must be a non-empty 1-D "
                             f"array, found shape {w.shape}")
        if w.min() < 0 or w.max() >= corpus.n_human_words:
            raise ValueError(f"HMM: document {d.name!r}: human word ids must be in "
                             f"[0, {corpus.n_human_words}), found [{w.min()}, {w.max()}]")
        if d.object_words is not None:
            o = np.asarray(d.object_words)
            if o.shape != w.shape:
                raise ValueError(f"HMM: document {d.name!r}: object_words shape {o.shape}, "
                                 f"expected {w.shape}")
            bad = (o != MISSING_WORD) & ((o < 0) | (o >= corpus.n_object_words))
            if bad.any():
                raise ValueError(f"HMM: document {d.name!r}: object word ids must be in "
                                 f"[0, {corpus.n_object_words}) or {MISSING_WORD}, found "
                                 f"{o[bad][0]}")


def _features(corpus: Corpus, given, attr: str, required: bool) -> list[np.ndarray] | None:
    if given is None:
        vals = [getattr(d, attr, None) for d in corpus.documents]
        if all(v is None for v in vals):
            if required:
                raise ValueError(f"HMM(emission='gaussian'): no per-clip features; pass "
                                 f"features=[(C, F) array per document] or set Document.{attr}")
            return None
        given = vals
    given = list(given)
    if len(given) != len(corpus):
        raise ValueError(f"HMM: {attr}: expected one array per document ({len(corpus)}), "
                         f"found {len(given)}")
    out, dim = [], None
    for d, x in zip(corpus.documents, given, strict=False):
        if x is None:
            x = np.full((d.num_clips, dim or 0), np.nan)
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != d.num_clips:
            raise ValueError(f"HMM: {attr} of document {d.name!r}: expected shape "
                             f"({d.num_clips}, F), found {x.shape}")
        if dim is not None and x.shape[1] != dim:
            raise ValueError(f"HMM: {attr} of document {d.name!r}: expected {dim} columns, "
                             f"found {x.shape[1]}")
        dim = x.shape[1]
        out.append(x)
    return out


class HMM:
    """HMM baseline estimator (see the module docstring for the model).

    Fitted attributes end in ``_``: ``action_params_``, ``object_params_`` (None without
    objects), ``n_iter_`` (EM iterations done), ``converged_``, ``history_`` (one dict per
    iteration), ``layout_`` (what each chain emits).
    """

    def __init__(self, spec: HMMSpec | None = None, train_spec=None, **overrides) -> None:
        """``train_spec`` (optional, e.g. a ``wbtm.models.spec.TrainSpec``) supplies ``seed``,
        ``device`` and, when > 0, ``checkpoint_every``, so one ``train`` config group serves
        every model; EM's own length stays ``HMMSpec.n_iter``. ``overrides`` replace spec
        fields."""
        spec = spec or HMMSpec()
        if train_spec is not None:
            take = {k: getattr(train_spec, k) for k in ("seed", "device")
                    if hasattr(train_spec, k)}
            if getattr(train_spec, "checkpoint_every", 0) > 0:
                take["checkpoint_every"] = int(train_spec.checkpoint_every)
            spec = replace(spec, **take)
        self.spec = replace(spec, **overrides)

    # -- small properties
    @property
    def n_action_topics(self) -> int:
        return self.spec.n_action_topics

    @property
    def n_object_topics(self) -> int:
        return self.spec.n_object_topics

    def _torch(self):
        return torch.device(self.spec.device), _DTYPES[self.spec.dtype]

    # -- data layout
    def _layout(self, corpus: Corpus, features, object_features) -> dict:
        gauss = self.spec.emission == "gaussian"
        has_obj = corpus.has_objects
        fh = _features(corpus, features, "clip_features", True) if gauss else None
        fo = _features(corpus, object_features, "object_clip_features", False) if gauss else None
        if gauss:
            has_obj = fo is not None
        return {"gauss": gauss, "has_obj": has_obj, "fh": fh, "fo": fo,
                "act_obj": bool(has_obj and self.spec.action_emits_objects)}

    def _chain_data(self, corpus: Corpus, lay: dict, which: str,
                    docs: Sequence[int] | None = None) -> ChainData:
        device, dtype = self._torch()
        idx = list(range(len(corpus))) if docs is None else list(docs)
        D = [corpus.documents[i] for i in idx]

        def objw(d):
            return (np.full(d.num_clips, MISSING_WORD) if d.object_words is None
                    else np.asarray(d.object_words))
        words, vocab, feats = [], [], []
        if which == "action":
            if lay["gauss"]:
                feats.append([lay["fh"][i] for i in idx])
                if lay["act_obj"]:
                    feats.append([lay["fo"][i] for i in idx])
            else:
                words.append([np.asarray(d.human_words) for d in D])
                vocab.append(corpus.n_human_words)
                if lay["act_obj"]:
                    words.append([objw(d) for d in D])
                    vocab.append(corpus.n_object_words)
        else:
            if lay["gauss"]:
                feats.append([lay["fo"][i] for i in idx])
            else:
                words.append([objw(d) for d in D])
                vocab.append(corpus.n_object_words)
        return build_chain_data(words, vocab, feats, max_batch_cells=self.spec.max_batch_cells,
                                device=device, dtype=dtype)

    def _signature(self, corpus: Corpus, lay: dict) -> dict:
        return {"n_human_words": corpus.n_human_words,
                "n_object_words": corpus.n_object_words if lay["has_obj"] else 0,
                "has_object_chain": bool(lay["has_obj"]),
                "action_object_view": bool(lay["act_obj"]),
                "feature_dim": None if lay["fh"] is None else lay["fh"][0].shape[1],
                "object_feature_dim": None if lay["fo"] is None else lay["fo"][0].shape[1]}

    # -- fit
    def fit(self, corpus: Corpus, monitor: TrainingMonitor | None = None,
            checkpoint_dir: str | Path | None = None, resume: bool = True,
            features: Sequence[np.ndarray] | None = None,
            object_features: Sequence[np.ndarray] | None = None) -> HMM:
        """Initialise by k-means and run Baum-Welch on both chains; returns self.

        Parameters
        ----------
        corpus : Corpus
        monitor : TrainingMonitor, optional
            Receives per-iteration scalars (``loglik/...``, ``states/...``, ``time/...``) and
            the transition matrices as images; one without TensorBoard is made when None.
        checkpoint_dir : path, optional
            ``last.pt`` is written there every ``checkpoint_every`` iterations and at the end.
        resume : bool
            Continue from ``checkpoint_dir/last.pt`` when it exists (same spec and corpus
            vocabulary required, else ``CheckpointError``); EM after the k-means start is
            deterministic, so the result equals an uninterrupted run.
        features, object_features : sequence of (C, F) arrays, optional
            Per-clip features for ``emission="gaussian"`` (NaN rows = nothing emitted).
        """
        spec = self.spec.validate()
        _check_corpus(corpus)
        device, dtype = self._torch()
        lay = self._layout(corpus, features, object_features)
        sig = self._signature(corpus, lay)
        act = self._chain_data(corpus, lay, "action")
        obj = None
        if lay["has_obj"]:
            if lay["gauss"]:
                keep = [i for i, x in enumerate(lay["fo"]) if (~np.isnan(x).any(1)).any()]
            else:
                keep = [i for i, d in enumerate(corpus.documents) if d.object_words is not None
                        and (np.asarray(d.object_words) != MISSING_WORD).any()]
            obj = self._chain_data(corpus, lay, "object", keep) if keep else None
        self.layout_ = sig

        ckpt = None if checkpoint_dir is None else Path(checkpoint_dir) / CHECKPOINT_NAME
        it0 = 0
        self.history_: list[dict] = []
        self.converged_ = False
        if ckpt is not None and resume and ckpt.is_file():
            tensors, meta = load_checkpoint(ckpt, map_location=device)
            self._check_meta(ckpt, meta, sig)
            self._set_from_checkpoint(tensors, meta)
            it0 = self.n_iter_
        else:
            gen = torch.Generator().manual_seed(spec.seed)
            self.action_params_ = init_chain(act, spec.n_action_topics, spec, gen, dtype)
            self.object_params_ = (init_chain(obj, spec.n_object_topics, spec, gen, dtype)
                                   if obj is not None else None)
            self.n_iter_ = 0
        own = monitor is None
        if own:
            monitor = TrainingMonitor(None, total=spec.n_iter, desc="hmm EM",
                                      progress=spec.progress, start=it0)
        n_tok = act.n_tokens + (obj.n_tokens if obj is not None else 0)
        prev = self.history_[-1]["loglik/per_word"] if self.history_ else -math.inf
        try:
            for it in range(it0, spec.n_iter):
                if self.converged_:
                    break
                t0 = time.perf_counter()
                row: dict[str, float] = {}
                ll = 0.0
                for name, data in (("action", act), ("object", obj)):
                    if data is None:
                        continue
                    p = getattr(self, f"{name}_params_")
                    st = e_step(p, data, n_worst=p.n_states if spec.reseed_mass > 0 else 0,
                                emission_weight=spec.emission_weight)
                    new, reseeded = m_step(st, spec, data, p)
                    setattr(self, f"{name}_params_", new)
                    ll += st.log_lik
                    sizes = st.mass.cpu().numpy()
                    row[f"loglik/{name}"] = st.log_lik
                    row[f"loglik/{name}_per_word"] = st.log_lik / max(data.n_tokens, 1)
                    row[f"states/{name}_min_size"] = float(sizes.min())
                    row[f"states/{name}_max_size"] = float(sizes.max())
                    row[f"states/{name}_used"] = float((sizes >= 1.0).sum())
                    row[f"states/{name}_reseeded"] = float(len(reseeded))
                    for k, v in enumerate(sizes):
                        row[f"state_size/{name}_k{k:02d}"] = float(v)
                per_word = ll / max(n_tok, 1)
                row = {"loglik/per_word": per_word, "loglik/joint": ll, **row,
                       "time/em_iteration_s": time.perf_counter() - t0}
                self.n_iter_ = it + 1
                self.history_.append({"step": float(it + 1), **row})
                monitor.record(it + 1, row)
                monitor.image("transitions/action", self.action_params_.trans.cpu().numpy(),
                              it + 1)
                if self.object_params_ is not None:
                    monitor.image("transitions/object",
                                  self.object_params_.trans.cpu().numpy(), it + 1)
                if (per_word - prev < spec.tol and it > 0
                        and not any(row.get(f"states/{n}_reseeded", 0) for n in
                                    ("action", "object"))):
                    self.converged_ = True
                prev = per_word
                if ckpt is not None and ((it + 1) % spec.checkpoint_every == 0
                                         or self.converged_):
                    self.save(ckpt)
            if self.history_ and it0 < self.n_iter_:
                last = self.history_[-1]
                monitor.text("top_words", str(self.top_words(10)), self.n_iter_)
                monitor.hparams({f"model.{k}": v for k, v in asdict(spec).items()},
                                {k.replace("/", "_"): last[k]
                                 for k in ("loglik/joint", "loglik/per_word")})
        finally:
            if own:
                monitor.close()
        if ckpt is not None:
            self.save(ckpt)
        return self

    # -- inference
    def _require_fitted(self) -> None:
        if not hasattr(self, "action_params_"):
            raise RuntimeError("HMM: call fit() or HMM.load() first")

    def _posteriors(self, corpus: Corpus, features, object_features):
        self._require_fitted()
        _check_corpus(corpus)
        lay = self._layout(corpus, features, object_features)
        sig = self._signature(corpus, lay)
        act_obj = bool(self.layout_["action_object_view"])
        need_obj = act_obj or self.object_params_ is not None
        keys = ("n_human_words", "feature_dim") + (
            ("n_object_words",) if need_obj and lay["has_obj"] else ())
        for k in keys:
            if sig[k] != self.layout_[k]:
                raise CorpusMismatchError(
                    f"HMM: the corpus has {k} {sig[k]}, the model was fitted on "
                    f"{self.layout_[k]}: they come from different runs (use the corpus the "
                    "model was trained on)")
        if need_obj and not lay["has_obj"] and lay["gauss"]:
            # the model has objects, this corpus has none: nothing is emitted on that side
            lay = {**lay, "fo": [np.full((d.num_clips, self.layout_["object_feature_dim"]),
                                         np.nan) for d in corpus.documents]}
        lay = {**lay, "has_obj": need_obj, "act_obj": act_obj}
        out = {}
        for name in ("action", "object"):
            p = getattr(self, f"{name}_params_")
            if p is None:
                continue
            data = self._chain_data(corpus, lay, name)
            res = [None] * len(corpus)
            ls, lt = p.start.clamp_min(0).log(), p.trans.clamp_min(0).log()
            total = 0.0
            for b in data.batches:
                lo = chain_log_obs(p, b)
                if self.spec.emission_weight != 1.0:
                    lo = lo * self.spec.emission_weight
                gamma, ll = posteriors(ls, lt, lo, b.lengths)
                paths = viterbi(ls, lt, lo, b.lengths)[0] if self.spec.decode == "viterbi" \
                    else None
                total += float(ll.sum())
                for r, d in enumerate(b.docs):
                    n = int(b.lengths[r])
                    g = gamma[r, :n].double().cpu().numpy()
                    g = g / g.sum(-1, keepdims=True)
                    s = (paths[r, :n].cpu().numpy() if paths is not None else g.argmax(-1))
                    res[d] = (s.astype(np.int64), g, float(ll[r]))
            out[name] = (res, total, data.n_tokens)
        return out

    def infer(self, corpus: Corpus, features: Sequence[np.ndarray] | None = None,
              object_features: Sequence[np.ndarray] | None = None) -> list[Assignment]:
        """Posterior marginals (``action_probs``, rows sum to 1) and decoded states per clip,
        parameters fixed; object states likewise when the model has an object chain."""
        post = self._posteriors(corpus, features, object_features)
        out = []
        for i, d in enumerate(corpus.documents):
            s, g, _ = post["action"][0][i]
            o = post["object"][0][i] if "object" in post else None
            out.append(Assignment(name=d.name, action_topics=s, action_probs=g,
                                  object_topics=None if o is None else o[0],
                                  object_probs=None if o is None else o[1]))
        return out

    def predict(self, corpus: Corpus, features: Sequence[np.ndarray] | None = None,
                object_features: Sequence[np.ndarray] | None = None) -> list[np.ndarray]:
        """The action state of every clip, one (C,) int64 array per document (the
        ``action_topics`` of :meth:`infer`: Viterbi or per-clip argmax, as ``spec.decode``)."""
        return [a.action_topics for a in self.infer(corpus, features, object_features)]

    def score(self, corpus: Corpus, features: Sequence[np.ndarray] | None = None,
              object_features: Sequence[np.ndarray] | None = None) -> float:
        """Mean log-likelihood per emitted token, over both chains' tokens (the object word
        counts once per chain that emits it; the tempered likelihood when ``emission_weight`` is
        below 1). For Gaussian emissions a token is a clip's feature vector and the value is a
        log-density."""
        post = self._posteriors(corpus, features, object_features)
        ll = sum(v[1] for v in post.values())
        n = sum(v[2] for v in post.values())
        return ll / max(n, 1)

    # -- forgotten actions
    def forgotten_candidates(self, document: Document, assignment: Assignment,
                             boundary_times: np.ndarray) -> list[Candidate]:
        """Missing action states at each boundary, ranked by the transition probabilities.

        For a boundary at time ``tau`` the clip before is the last with timestamp < ``tau`` and
        the clip after the first with timestamp >= ``tau``; let a, b be their action states.
        A state k missing from ``assignment.action_topics`` scores ``log A[a,k] + log A[k,b]``
        (``candidate_score="path"``) minus ``log A[a,b]`` (``"insertion_ratio"``, default).
        Before the first clip ``log A[a,k]`` becomes ``log start[k]``; after the last,
        ``log A[k,b]`` becomes ``log end[k]`` (the learned last-clip distribution). The object
        state p of a candidate is scored the same way on the object chain around the boundary
        (all P object states: the forgotten action's object may well appear elsewhere in the
        video), and ``log_score`` is the sum. No missing action state gives an empty list.
        """
        self._require_fitted()
        times = np.asarray(document.timestamps, dtype=np.float64)
        bt = np.asarray(boundary_times, dtype=np.float64).reshape(-1)
        acts = np.asarray(assignment.action_topics)
        if acts.shape[0] != times.shape[0]:
            raise ValueError(f"HMM.forgotten_candidates: assignment of {assignment.name!r} has "
                             f"{acts.shape[0]} clips, document has {times.shape[0]}")
        K = self.n_action_topics
        missing = sorted(set(range(K)) - {int(a) for a in acts})
        if not missing or bt.size == 0:
            return []
        ratio = self.spec.candidate_score == "insertion_ratio"

        def insertion(p: ChainParams, states: np.ndarray, i_before: int, i_after: int):
            lA = p.trans.double().clamp_min(0).log().cpu().numpy()
            ls = p.start.double().clamp_min(0).log().cpu().numpy()
            le = p.end.double().clamp_min(0).log().cpu().numpy()
            a = int(states[i_before]) if i_before >= 0 else None
            b = int(states[i_after]) if i_after < len(states) else None
            into = ls if a is None else lA[a]
            out = le if b is None else lA[:, b]
            s = into + out
            if ratio:
                if a is not None and b is not None:
                    s = s - lA[a, b]
                elif a is None and b is not None:
                    s = s - ls[b]
                elif a is not None:
                    s = s - le[a]
            return s
        objs = None if assignment.object_topics is None or self.object_params_ is None \
            else np.asarray(assignment.object_topics)
        cands = []
        for j, tau in enumerate(bt):
            i_after = int(np.searchsorted(times, tau, side="left"))
            sa = insertion(self.action_params_, acts, i_after - 1, i_after)
            so = None if objs is None else insertion(self.object_params_, objs, i_after - 1,
                                                     i_after)
            for k in missing:
                if so is None:
                    cands.append(Candidate(k, None, j, float(sa[k])))
                else:
                    for p_ in range(len(so)):
                        cands.append(Candidate(k, p_, j, float(sa[k] + so[p_])))
        cands.sort(key=lambda c: (-c.log_score, c.boundary, c.action_topic,
                                  -1 if c.object_topic is None else c.object_topic))
        return cands

    # -- persistence
    def _tensors(self) -> dict[str, Tensor]:
        out = {}
        for name in ("action", "object"):
            p = getattr(self, f"{name}_params_", None)
            if p is None:
                continue
            out[f"{name}.start"], out[f"{name}.trans"], out[f"{name}.end"] = \
                p.start, p.trans, p.end
            for i, c in enumerate(p.categorical):
                out[f"{name}.categorical{i}"] = c
            for i, (m, v) in enumerate(zip(p.means, p.variances, strict=False)):
                out[f"{name}.means{i}"] = m
                out[f"{name}.variances{i}"] = v
        return out

    def save(self, path: str | Path) -> Path:
        """Write the fitted model to ``path`` (``wbtm.models.checkpoint`` format)."""
        self._require_fitted()
        meta = {"model": "hmm", "spec": asdict(self.spec), "n_iter": self.n_iter_,
                "converged": self.converged_, "history": self.history_, "layout": self.layout_}
        return save_checkpoint(path, self._tensors(), meta)

    def _check_meta(self, path, meta: dict, sig: dict) -> None:
        if meta.get("model") != "hmm":
            from wbtm.models.checkpoint import CheckpointError
            raise CheckpointError(f"{path}: checkpoint of model {meta.get('model')!r}, "
                                  f"expected 'hmm'")
        want = {k: v for k, v in asdict(self.spec).items() if k not in _RUNTIME_FIELDS}
        require_compatible(path, meta["spec"], want)
        require_compatible(path, meta["layout"], sig)

    def _set_from_checkpoint(self, tensors: dict[str, Tensor], meta: dict) -> None:
        device, dtype = self._torch()
        for name in ("action", "object"):
            if f"{name}.start" not in tensors:
                setattr(self, f"{name}_params_", None)
                continue

            def grab(prefix, name=name):
                out, i = [], 0
                while f"{name}.{prefix}{i}" in tensors:
                    out.append(tensors[f"{name}.{prefix}{i}"])
                    i += 1
                return tuple(out)
            p = ChainParams(tensors[f"{name}.start"], tensors[f"{name}.trans"],
                            tensors[f"{name}.end"], grab("categorical"), grab("means"),
                            grab("variances"))
            setattr(self, f"{name}_params_", p.to(device, dtype))
        self.n_iter_ = int(meta["n_iter"])
        self.converged_ = bool(meta["converged"])
        self.history_ = list(meta["history"])
        self.layout_ = dict(meta["layout"])

    @classmethod
    def load(cls, path: str | Path, device: str | None = None) -> HMM:
        """Read a model written by :meth:`save` (optionally onto another ``device``)."""
        tensors, meta = load_checkpoint(path)
        if meta.get("model") != "hmm":
            from wbtm.models.checkpoint import CheckpointError
            raise CheckpointError(f"{path}: checkpoint of model {meta.get('model')!r}, "
                                  f"expected 'hmm'")
        known = {f.name for f in fields(HMMSpec)}
        spec = HMMSpec(**{k: v for k, v in meta["spec"].items() if k in known})
        if device is not None:
            spec = replace(spec, device=device)
        model = cls(spec)
        model._set_from_checkpoint(tensors, meta)
        return model

    # -- reporting
    def top_words(self, n: int = 10) -> dict[str, list[list[int]]]:
        """Most probable word ids of each state, per categorical view of each chain."""
        self._require_fitted()
        out = {}
        for name in ("action", "object"):
            p = getattr(self, f"{name}_params_")
            if p is None:
                continue
            for i, c in enumerate(p.categorical):
                out[f"{name}.view{i}"] = torch.topk(c, min(n, c.shape[1]), -1).indices.tolist()
        return out

    def summary(self) -> str:
        """A short text description of the fitted model."""
        self._require_fitted()
        lines = [f"HMM ({self.spec.emission}), K={self.n_action_topics} action states"
                 + (f", P={self.n_object_topics} object states" if self.object_params_
                    is not None else ", no object chain"),
                 f"EM iterations: {self.n_iter_}, converged: {self.converged_}"]
        if self.history_:
            lines.append(f"log-likelihood per token: {self.history_[-1]['loglik/per_word']:.4f}")
        for name in ("action", "object"):
            p = getattr(self, f"{name}_params_")
            if p is not None:
                stay = torch.diagonal(p.trans).cpu().numpy()
                lines.append(f"{name}: mean self-transition {stay.mean():.3f}, "
                             f"expected run {1 / max(1 - stay.mean(), 1e-12):.1f} clips")
        return "\n".join(lines)
