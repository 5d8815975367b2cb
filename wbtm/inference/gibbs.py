"""One Gibbs sweep of the topic models (WBTM / CaTM / LDA as switch sets), exact and batched.

Partially collapsed Gibbs (docs/design.md, *Partially collapsed Gibbs and batching*): phi1 (K x Nw)
and phi12 (K x P x No) are drawn from their Dirichlet posteriors once per sweep, so videos are
conditionally independent and are all updated at once. Within a video the clips are coupled only
through the time term, so the z1 update scans positions in order, each step batched over videos,
with the time term of every candidate topic maintained from running per-topic sums of timestamps
(docs/design.md, *Exact running time statistics*): O(K) work per clip for the update and O(K) for
the logits. Without the time term z1 and z2 of all clips are drawn at once. z2_n (Eq. 2) depends
only on z1_n, so it is always drawn at once.

Full conditionals (Eq. 2 of the paper, phi explicit, time term tempered by the per-video
weight w_d):

    p(z1_n = k | .) ~ pi1_dk phi1[k, wh_n] phi12[k, z2_n, wo_n] (T_n(k))^w_d
    T_n(k) = prod_{m != n} Omega(t_m - t_n | theta[z1_m, k]) Omega(t_n - t_m | theta[k, z1_m])
    p(z2_n = p | .) ~ pi2_dp phi12[z1_n, p, wo_n]

Clips without an object-word have z2 = -1 (marginalised out) and no object term.
Draws are exact inverse-CDF draws with one uniform per clip, drawn for the whole sweep up
front. The z1 scan also accumulates the tempered pair statistics of the new z1 (for the time
moments and the log-likelihood), so no O(N_d^2) pass is ever needed.

Kernels: ``(hyper, state, batch, generator) -> state``; no config, no logging, no I/O.
Shapes: V videos, C clips, K action-topics, P object-topics, Nw / No, D = dim v_d.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import torch
import torch.nn.functional as F

from wbtm.inference import chain as _chain
from wbtm.inference import mh as _mh
from wbtm.inference import moments as _mom
from wbtm.inference import time_model as _tm
from wbtm.inference.state import Batch, Hyper, SamplerState
from wbtm.inference.stickbreak import inverse_stick_breaking, log_stick_breaking

__all__ = ["SweepInfo", "base_logits", "sample_phi", "sample_pi", "sample_z1", "sample_z2",
           "update_moments", "sweep", "init_state", "joint_loglik", "word_loglik",
           "z1_full_conditional", "z2_full_conditional", "counts_of",
           "weighted_pair_statistics"]


_DTYPES = {"float64": torch.float64, "float32": torch.float32}
_CHUNK = 16384  # clips per block of the one-factor draws


@dataclass(frozen=True)
class SweepInfo:
    """Diagnostics of one sweep: MH acceptance rates (NaN when not run): v_d's two kernels and
    the sticky chain's whole-video proposals (the time term's accept/reject)."""

    accept_independence: float = float("nan")
    accept_random_walk: float = float("nan")
    accept_chain: float = float("nan")


def _word_table(hyper: Hyper, state: SamplerState) -> torch.Tensor:
    """The rows :func:`_word_index` points at, (K columns): tau log phi1[:, w] (Nw rows); then
    tau log phi12[:, p, o] (P No rows, ``"conditional"``) or each video's marginal object factor
    (V No rows, ``"marginal"``, :func:`_object_marginal_into`); then a zero row."""
    K, tau = hyper.n_action_topics, hyper.word_weight
    lp1 = state.log_phi1.T
    objects = hyper.use_objects and state.log_phi12 is not None
    if objects and _marginal(hyper):  # written in place: the V No rows are the big part
        V, No, Nw = state.log_pi2.shape[0], hyper.n_object_words, lp1.shape[0]
        table = torch.empty(Nw + V * No + 1, K, dtype=lp1.dtype, device=lp1.device)
        torch.mul(lp1, tau, out=table[:Nw])
        _object_marginal_into(hyper, state, table[Nw:-1].view(V, No, K))
        table[-1] = 0.0
        return table
    parts = [lp1 if tau == 1.0 else lp1 * tau]
    if objects:
        lp = state.log_phi12.permute(1, 2, 0).reshape(-1, K)
        parts.append(lp if tau == 1.0 else lp * tau)
    parts.append(torch.zeros(1, K, dtype=lp1.dtype, device=lp1.device))
    return torch.cat(parts)


def _marginal(hyper: Hyper) -> bool:
    return hyper.use_objects and hyper.z1_objects == "marginal"


def _object_marginal_into(hyper: Hyper, state: SamplerState, out: torch.Tensor) -> torch.Tensor:
    """``out`` (V, No, K) := log sum_p pi2_dp phi12[k, p, o]^tau, the object-word factor of the
    action-topic update with the object-topic summed out: one matrix product of the phi12
    scaled by each (k, o)'s largest over p, then log in place."""
    K, P, No = state.log_phi12.shape
    V = out.shape[0]
    lp = state.log_phi12 * hyper.word_weight                            # (K, P, No)
    top = lp.amax(1, keepdim=True)
    scaled = torch.exp(lp - top).permute(1, 2, 0).reshape(P, No * K)    # [p, o * K + k]
    torch.mm(state.log_pi2.exp(), scaled, out=out.view(V, No * K))
    return out.log_().add_(top.squeeze(1).T)


def _word_index(hyper: Hyper, state: SamplerState, batch: Batch) -> torch.Tensor:
    """(V, C, 1 or 2) rows of :func:`_word_table` summed into each clip's word term: its human
    word, and its object word's row (the zero row where it has none)."""
    ih = batch.human
    if not (hyper.use_objects and state.log_phi12 is not None):
        return ih[..., None]
    Nw, No = hyper.n_human_words, hyper.n_object_words
    if _marginal(hyper):
        V = batch.n_videos
        io = Nw + torch.arange(V, device=ih.device)[:, None] * No + batch.objects
        zero = Nw + V * No
    else:
        io = Nw + state.z2.clamp_min(0) * No + batch.objects
        zero = Nw + hyper.n_object_topics * No
    io = torch.where(batch.has_object, io, torch.full_like(io, zero))
    return torch.stack([ih, io], -1)


def base_logits(hyper: Hyper, state: SamplerState, batch: Batch,
                time_major: bool = False) -> torch.Tensor:
    """log pi1_dk + log phi1[k, wh_n] + log phi12[k, z2_n, wo_n] (object term only where the
    clip has an object-word), no time term. (V, C, K), or (C, V, K) with ``time_major``."""
    words = word_logits(hyper, state, batch, time_major)
    return words.add_(state.log_pi1[None] if time_major else state.log_pi1[:, None])


def word_logits(hyper: Hyper, state: SamplerState, batch: Batch,
                time_major: bool = False) -> torch.Tensor:
    """The tempered word terms of the action-topic update, tau (log phi1[k, wh_n] + object
    term): the object term is log phi12[k, z2_n, wo_n] (``z1_objects="conditional"``) or
    log sum_p pi2_dp phi12[k, p, wo_n] (``"marginal"``; tau inside the sum). (V, C, K), or
    (C, V, K) with ``time_major``; one table lookup per clip either way."""
    K = hyper.n_action_topics
    idx = _word_index(hyper, state, batch)
    if time_major:
        idx = idx.transpose(0, 1)
    shape = idx.shape[:2]
    return F.embedding_bag(idx.reshape(-1, idx.shape[-1]), _word_table(hyper, state),
                           mode="sum").view(*shape, K)


def _draw(logits: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Inverse-CDF draw along the last axis (exact): ``u`` uniform, shape (..., 1)."""
    c = torch.cumsum(torch.exp(logits - logits.amax(-1, keepdim=True)), -1)
    return torch.searchsorted(c, u * c[..., -1:], right=True).squeeze(-1)


def _draw_product(factors: list[tuple[torch.Tensor, torch.Tensor]], log_prior: torch.Tensor,
                  u: torch.Tensor, dtype: torch.dtype = torch.float64) -> torch.Tensor:
    """Exact inverse-CDF draws for all clips at once from p(k) ~ prior_d[k] prod_f T_f[i_f, k]
    computed in probability space (each table row and each prior row scaled by its maximum,
    which leaves every conditional unchanged); rows whose total underflows are redone in log
    space.

    With one factor whose table is small next to the clips (the LDA sweep), the cumulative
    sums over topics of prior_d[k] T[i, k] are made once per (video, table row), topic-major
    (one plane per topic, summed in float64 and rounded once, as a CPU cumsum does), and each
    clip gathers its column and counts the sums at or below its threshold.

    Parameters
    ----------
    factors : list of (table (R, K) log-space, index (V, C) int64 rows of the table)
    log_prior : (V, K)
    u : (V, C, 1) uniforms
    dtype : float64 (default) or float32 (the probabilities rounded to single precision,
        about 1e-7 relative; faster)

    Returns
    -------
    (V, C) int64
    """
    V, C = u.shape[:2]
    K = log_prior.shape[-1]
    prior = torch.exp(log_prior - log_prior.amax(-1, keepdim=True)).to(dtype)
    scaled = [torch.exp(t - t.amax(-1, keepdim=True)).to(dtype) for t, _ in factors]
    R = scaled[0].shape[0]
    if len(factors) == 1 and R <= C:
        # planes[k, v * R + r] = sum_{j <= k} prior[v, j] table[r, j]
        planes = torch.empty(K, V * R, dtype=dtype, device=u.device)
        acc = torch.zeros(V, R, dtype=torch.float64, device=u.device)
        pt, tt = prior.T.contiguous(), scaled[0].T.contiguous()
        for k in range(K):
            acc.add_(torch.outer(pt[k], tt[k]))
            planes[k].copy_(acc.view(-1))
        rows = (torch.arange(V, device=u.device)[:, None] * R + factors[0][1]).reshape(-1)
        uu = u.reshape(-1).to(dtype)
        z = torch.empty(V * C, dtype=torch.int64, device=u.device)
        count_dtype = torch.uint8 if K <= 256 else torch.int64
        for s in range(0, V * C, _CHUNK):  # chunks of clips whose columns stay in cache
            w = planes.index_select(1, rows[s:s + _CHUNK])                # (K, chunk)
            below = w[:-1] <= uu[s:s + _CHUNK] * w[-1]
            z[s:s + _CHUNK] = below.view(torch.uint8).sum(0, dtype=count_dtype)
        z = z.view(V, C)  # at most K - 1: the last sum is never compared
        under = ~(planes[-1] > torch.finfo(dtype).tiny * 1e8)
        bad = (under[rows].view(V, C) if bool(under.any())
               else torch.zeros(V, C, dtype=torch.bool, device=u.device))
    else:
        # topic-major (K, V, C): every pass below is a contiguous, vectorised row operation
        w = None
        for tab, (_, index) in zip(scaled, factors, strict=True):
            rows = tab.T.contiguous().index_select(1, index.reshape(-1)).view(K, V, C)
            w = rows if w is None else w.mul_(rows)
        w.mul_(prior.T[:, :, None])
        w.cumsum_(0)
        total = w[-1]
        thr = u.view(V, C).to(dtype) * total
        z = (w[:-1] <= thr).sum(0)
        bad = ~(total > torch.finfo(dtype).tiny * 1e8)
    if bool(bad.any()):
        vi, ci = bad.nonzero(as_tuple=True)
        lg = log_prior[vi]
        for table, index in factors:
            lg = lg + table[index[vi, ci]]
        z[vi, ci] = _draw(lg, u[vi, ci])
    return z


def weighted_pair_statistics(hyper: Hyper, z1: torch.Tensor, batch: Batch) -> torch.Tensor:
    """(K, K, 3): pair statistics of ``z1`` summed over videos, each weighted by its
    temporal weight (so the moment step maximises the same tempered objective)."""
    st = _tm.pair_statistics(batch.times, z1, batch.mask, hyper.n_action_topics)
    return (st * batch.temporal_weight[:, None, None, None]).sum(0)


def counts_of(hyper: Hyper, state: SamplerState, batch: Batch):
    """Per-video topic counts (V, K), (V, P) or None."""
    n1 = _mom.topic_counts(state.z1, batch.mask, hyper.n_action_topics)
    n2 = (_mom.topic_counts(state.z2, batch.has_object, hyper.n_object_topics)
          if hyper.use_objects else None)
    return n1, n2


def sample_phi(hyper: Hyper, state: SamplerState, batch: Batch,
               generator: torch.Generator) -> SamplerState:
    """phi1 ~ Dir(beta1 + tau N1), phi12[k, p] ~ Dir(beta12 + lambda m_p + tau N12[k, p]) given
    the assignments (tau: ``word_weight``; lambda m_p: the shared object-topic base measure,
    absent when ``object_sharing`` is 0)."""
    n1, n12 = _word_counts(hyper, state, batch)
    tau = hyper.word_weight
    log_phi1 = _mom.log_dirichlet(tau * n1 + hyper.beta1, generator)
    log_phi12 = None
    if n12 is not None:
        log_phi12 = _mom.log_dirichlet(tau * n12 + _object_prior(hyper, state), generator)
    return state.replace(log_phi1=log_phi1, log_phi12=log_phi12)


def _word_counts(hyper: Hyper, state: SamplerState, batch: Batch):
    return _mom.word_counts(batch.human, batch.objects, batch.mask, batch.has_object,
                            state.z1, state.z2, hyper.n_action_topics,
                            hyper.n_object_topics if hyper.use_objects else 0,
                            hyper.n_human_words,
                            hyper.n_object_words if hyper.use_objects else 0)


def _object_prior(hyper: Hyper, state: SamplerState) -> torch.Tensor | float:
    """The Dirichlet concentration of phi12[k, p]: beta12 (+ lambda m_p, (1, P, No))."""
    if hyper.object_sharing <= 0 or state.log_base12 is None:
        return hyper.beta12
    return hyper.beta12 + hyper.object_sharing * state.log_base12.exp()[None]


def _trans(state: SamplerState) -> tuple[torch.Tensor, torch.Tensor] | None:
    """(lam, A) of the action-topic chain, or None without learned transitions."""
    return None if state.trans is None else (state.trans_weight, state.trans)


def _pi_counts(hyper: Hyper, state: SamplerState, batch: Batch, generator: torch.Generator):
    """Counts of the draws from pi1_d and pi2_d. With a sticky chain, only fresh draws come
    from pi_d: the switch indicators of the clips that kept their topic are drawn given z
    (:func:`wbtm.inference.chain.fresh_counts`; with learned transitions every transition's
    source, :func:`wbtm.inference.chain.source_counts`). Also returns, per chain, (fresh draws
    among transitions, transitions) for its switch probability, or None without that chain,
    and (moves drawn from A, fresh draws from pi_d among transitions) or None."""
    n1, n2 = counts_of(hyper, state, batch)
    switches = switches2 = sources = None
    if hyper.chain and hyper.transitions:
        n1, moves, n_pi = _chain.source_counts(state.z1, batch.mask, state.log_pi1, state.eps,
                                               _trans(state), generator)
        switches, sources = (n_pi + moves.sum(), _n_transitions(batch)), (moves, n_pi)
    elif hyper.chain:
        n1, switches = _fresh(state.z1, batch, hyper.n_action_topics, state.log_pi1, state.eps,
                              generator)
    if hyper.use_objects and hyper.object_chain:
        n2, switches2 = _fresh(state.z2.clamp_min(0), batch, hyper.n_object_topics,
                               state.log_pi2, state.eps2, generator)
    return n1, n2, switches, switches2, sources


def _fresh(z: torch.Tensor, batch: Batch, n_topics: int, log_pi: torch.Tensor,
           eps: torch.Tensor, generator: torch.Generator):
    """Fresh draws per video and topic of one chain, and (fresh draws among transitions,
    transitions)."""
    jumps, stays = _chain.transition_counts(z, batch.mask, n_topics)
    fresh = _chain.fresh_counts(stays, log_pi, eps, generator)
    first = batch.mask[:, 0].to(torch.float64).sum()
    return jumps + fresh, (jumps.sum() - first + fresh.sum(), _n_transitions(batch))


def _n_transitions(batch: Batch) -> torch.Tensor:
    """Clip-to-clip transitions in the corpus (each video's clips less one), float64."""
    return (batch.n_clips - 1).clamp_min(0).sum().to(torch.float64)


def sample_pi(hyper: Hyper, state: SamplerState, batch: Batch, generator: torch.Generator,
              update_switch: bool = True) -> tuple[SamplerState, SweepInfo]:
    """pi1_d, pi2_d given the counts: MH on v_d (correlated prior) or Dir(alpha + counts); with
    a sticky chain and ``update_switch`` (and ``sample_switch``), its switch probability (eps,
    eps2) from its Beta conditional given the same switch indicators; with learned transitions
    and ``update_switch``, lam and A from theirs."""
    n1, n2, switches, switches2, sources = _pi_counts(hyper, state, batch, generator)
    for name, sw in (("eps", switches), ("eps2", switches2)):
        if sw is not None and update_switch and hyper.sample_switch:
            e = _chain.sample_switch_prob(sw[0], sw[1], hyper.switch_prior_a,
                                          hyper.switch_prior_b, generator)
            state = state.replace(**{name: e.to(state.log_pi1.device)})
    if sources is not None and update_switch:
        lam, A = _chain.sample_transitions(*sources, hyper.transition_prior,
                                           hyper.switch_prior_a, hyper.switch_prior_b, generator)
        state = state.replace(trans=A, trans_weight=lam)
    if not hyper.use_correlation:
        lp1 = _mom.log_dirichlet(n1 + hyper.alpha, generator)
        lp2 = None if n2 is None else _mom.log_dirichlet(n2 + hyper.alpha, generator)
        return state.replace(log_pi1=lp1, log_pi2=lp2), SweepInfo()
    chol = torch.linalg.cholesky(state.sigma)
    v = state.v
    acc_i, acc_r = [], []
    for _ in range(hyper.mh_independence_steps):
        v, a = _mh.mh_independence(v, n1, n2, state.mu, chol, generator)
        acc_i.append(a.to(torch.float64).mean())
    for _ in range(hyper.mh_random_walk_steps):
        v, a = _mh.mh_random_walk(v, n1, n2, state.mu, chol, hyper.mh_rw_scale, generator)
        acc_r.append(a.to(torch.float64).mean())
    k1 = hyper.n_action_topics - 1
    lp1 = log_stick_breaking(v[:, :k1])
    lp2 = log_stick_breaking(v[:, k1:]) if hyper.use_objects else None
    info = SweepInfo(float(torch.stack(acc_i).mean()) if acc_i else float("nan"),
                     float(torch.stack(acc_r).mean()) if acc_r else float("nan"))
    return state.replace(v=v, log_pi1=lp1, log_pi2=lp2), info


def _powers(batch: Batch) -> torch.Tensor:
    t = batch.times
    return torch.stack([torch.ones_like(t), t, t * t], -1)


def _naive_time_term(hyper: Hyper, state: SamplerState, batch: Batch, z: torch.Tensor,
                     i: int) -> torch.Tensor:
    """Untempered time term (V, K) of position i by a direct sum over all other clips."""
    tab = state.time
    lc_pos, lc_neg = _tm.branch_constants(tab, hyper.time_normalise)
    C = z.shape[1]
    pos = torch.arange(C, device=z.device)
    after = (pos > i)[None, :, None]
    valid = (batch.mask & (pos != i)[None, :]).to(batch.times.dtype)[..., None]
    rel = (batch.times - batch.times[:, i:i + 1])[..., None]   # t_m - t_n
    # Omega(t_m - t_n | theta[z_m, k]): rows z_m of the tables
    a = torch.where(after,
                    lc_pos[z] - 0.5 * (rel - tab.mean_pos[z]) ** 2 / tab.var_pos[z],
                    lc_neg[z] - 0.5 * (rel - tab.mean_neg[z]) ** 2 / tab.var_neg[z])
    # Omega(t_n - t_m | theta[k, z_m]): n after m iff m before n
    b = torch.where(after,
                    lc_neg.T[z] - 0.5 * (-rel - tab.mean_neg.T[z]) ** 2 / tab.var_neg.T[z],
                    lc_pos.T[z] - 0.5 * (-rel - tab.mean_pos.T[z]) ** 2 / tab.var_pos.T[z])
    return ((a + b) * valid).sum(1)


def sample_z1(hyper: Hyper, state: SamplerState, batch: Batch,
              generator: torch.Generator) -> SamplerState:
    """Draw every z1 from its full conditional (scan over positions when the time term is on)
    and, with time, the tempered pair statistics of the new z1 (``state.time_stats``)."""
    if hyper.chain:
        return sample_z1_chain(hyper, state, batch, generator)[0]
    if state.video_time_stats is not None:  # only the chain block keeps them current
        state = state.replace(video_time_stats=None)
    V, C = batch.n_videos, batch.n_positions
    K = hyper.n_action_topics
    dev = batch.human.device
    if not hyper.use_time:
        U = torch.rand(V, C, 1, dtype=torch.float64, device=dev, generator=generator)
        if _marginal(hyper):  # the object factor depends on pi2_d: no shared table
            return state.replace(z1=_draw(base_logits(hyper, state, batch), U) * batch.mask)
        tau = hyper.word_weight
        factors = [(state.log_phi1.T * tau, batch.human)]
        idx = _word_index(hyper, state, batch)
        if idx.shape[-1] == 2:
            K = hyper.n_action_topics
            t2 = torch.cat([state.log_phi12.permute(1, 2, 0).reshape(-1, K) * tau,
                            torch.zeros(1, K, dtype=torch.float64, device=dev)])
            factors.append((t2, idx[..., 1] - hyper.n_human_words))
        z = _draw_product(factors, state.log_pi1, U, _DTYPES[hyper.draw_dtype])
        return state.replace(z1=z * batch.mask)
    U = torch.rand(C, V, 1, dtype=torch.float64, device=dev, generator=generator)
    L = base_logits(hyper, state, batch, time_major=True)               # (C, V, K)
    if hyper.naive_time:
        z = state.z1.clone()
        tw = batch.temporal_weight[:, None]
        for i in range(C):
            lt = _naive_time_term(hyper, state, batch, z, i)
            zi = _draw(L[i] + tw * lt, U[i])
            z[:, i] = torch.where(batch.mask[:, i], zi, z[:, i])
        z = z * batch.mask
        return state.replace(z1=z, time_stats=weighted_pair_statistics(hyper, z, batch))
    dt, dev = L.dtype, L.device
    t = batch.times.T.contiguous()                                       # (C, V)
    m = batch.mask.T.to(dt)
    tw = batch.temporal_weight[None, :, None]
    one = torch.ones_like(t)
    x = torch.stack([one, t, t * t], -1) * m[..., None]                  # stats increments
    tpw = torch.stack([one, t, t * t], -1) * tw                          # tempered powers of t_n
    # duplicated before-stats layout [c, S1, S2, c, S1, c] and the powers of t_n they meet
    xdup = x[..., [0, 1, 2, 0, 1, 0]].contiguous()                        # (C, V, 6)
    rw6 = (tpw * m[..., None])[..., [0, 0, 0, 1, 1, 2]].unsqueeze(-2)    # (C, V, 1, 6)
    w_before, w_after = _tm.coefficients(state.time, hyper.time_normalise)
    q = 3 * K
    table = torch.cat([w_before.reshape(q, q), w_after.reshape(q, q)])  # (6K, 3K)
    zold = state.z1.T.contiguous()                                       # (C, V)
    ar3 = torch.arange(3, device=dev)
    arv = torch.arange(V, device=dev)
    # Y: time-term coefficients (3 powers x K) of the clip at the current position; starts
    # with every clip but the first on the "after" side.
    s_after = torch.zeros(V * K, 3, dtype=dt, device=dev)
    if C > 1:
        s_after.index_add_(0, (arv[None] * K + zold[1:]).reshape(-1), x[1:].reshape(-1, 3))
    y = torch.einsum("vlj,ljq->vq", s_after.view(V, K, 3), w_after).contiguous()
    y0, y1, y2 = y[:, :K], y[:, K:2 * K], y[:, 2 * K:]
    # per step, one embedding bag adds x_i W_before[z_i] and removes x_{i+1} W_after[z_{i+1}]
    idx = torch.empty(C, V, 6, dtype=torch.int64, device=dev)
    idx[:-1, :, 3:] = q + zold[1:, :, None] * 3 + ar3
    idx[-1, :, 3:] = q
    wts = torch.cat([x, -torch.cat([x[1:], torch.zeros_like(x[:1])])], -1)  # (C, V, 6)
    s_before = torch.zeros(V, K, 6, dtype=dt, device=dev)                # duplicated layout
    sb_rows = s_before.view(V * K, 6)
    arvk = arv * K
    acc = torch.zeros(K, 6 * K, dtype=dt, device=dev)                    # [l, e * 6 + block]
    z = torch.empty(C, V, dtype=torch.int64, device=dev)
    on_cuda = dev.type == "cuda"
    for i in range(C):
        tp = tpw[i]
        lg = torch.addcmul(L[i], y0, tp[:, 0:1])
        lg.addcmul_(y1, tp[:, 1:2]).addcmul_(y2, tp[:, 2:3])
        e = torch.exp(lg - lg.amax(-1, keepdim=True))
        c = torch.cumsum(e, -1)
        zi = torch.searchsorted(c, U[i] * c[:, -1:], right=True)         # (V, 1)
        z[i] = zi.view(V)
        feats = (s_before * rw6[i]).view(V, 6 * K)
        if on_cuda:  # index_add_ would add colliding rows in a nondeterministic order
            acc.addmm_(F.one_hot(zi.view(V), K).T.to(dt), feats)
        else:
            acc.index_add_(0, zi.view(V), feats)
        sb_rows.index_add_(0, arvk + zi.view(V), xdup[i])
        torch.add(ar3, zi, alpha=3, out=idx[i, :, :3])
        y.add_(F.embedding_bag(idx[i], table, per_sample_weights=wts[i], mode="sum"))
    h = acc.view(K, K, 6)                                                # [l, e, block]
    stats = torch.stack([h[..., 0], h[..., 3] - h[..., 1],
                         h[..., 5] - 2.0 * h[..., 4] + h[..., 2]], -1)
    return state.replace(z1=z.T * batch.mask, time_stats=stats.transpose(0, 1).contiguous())


def video_time_statistics(hyper: Hyper, z1: torch.Tensor, batch: Batch) -> torch.Tensor:
    """(V, K, K, 3): each video's pair statistics of ``z1`` times its temporal weight."""
    st = _tm.pair_statistics(batch.times, z1, batch.mask, hyper.n_action_topics)
    return st * batch.temporal_weight[:, None, None, None]


def sample_z1_chain(hyper: Hyper, state: SamplerState, batch: Batch,
                    generator: torch.Generator) -> tuple[SamplerState, torch.Tensor | None]:
    """Every video's whole action-topic sequence in one block (the sticky chain).

    Forward filtering and backward sampling draw z1_d exactly from p(z1_d | pi1_d, eps, word
    terms) (:func:`word_logits`: the object-topic summed out or given, per ``z1_objects``).
    Without the time term that is the full conditional. With it, the draw is a proposal for the
    full conditional, which also holds the tempered pairwise time term T_d(z1_d) (not Markov):
    the proposal's density cancels everything but the time term, so the Metropolis-Hastings
    ratio is exp(w_d T_d(z') - w_d T_d(z)), one accept / reject per video. Also returns the
    per-video acceptance (V,) bool (None without time) and leaves the tempered pair statistics
    of the new z1 in ``time_stats``.
    """
    V, C = batch.n_videos, batch.n_positions
    dev = batch.human.device
    emit = word_logits(hyper, state, batch, time_major=True)
    alpha, _ = _chain.forward(emit, state.log_pi1, state.eps, batch.mask.T, _trans(state))
    del emit
    u = torch.rand(V, C, 2, dtype=torch.float64, device=dev, generator=generator)
    z = _chain.backward_sample(alpha, state.log_pi1, state.eps, batch.n_clips,
                               u.transpose(0, 1), _trans(state)).T.contiguous()
    del alpha
    if not hyper.use_time:
        return state.replace(z1=z, video_time_stats=None), None
    st_new = video_time_statistics(hyper, z, batch)
    st_old = state.video_time_stats
    if st_old is None:
        st_old = video_time_statistics(hyper, state.z1, batch)
    norm = hyper.time_normalise
    log_a = _tm.time_loglik(st_new, state.time, norm) - _tm.time_loglik(st_old, state.time, norm)
    u2 = torch.rand(V, dtype=torch.float64, device=dev, generator=generator)
    acc = torch.log(u2) < log_a
    z = torch.where(acc[:, None], z, state.z1)
    st = torch.where(acc[:, None, None, None], st_new, st_old)
    return state.replace(z1=z, time_stats=st.sum(0), video_time_stats=st), acc


def sample_z2(hyper: Hyper, state: SamplerState, batch: Batch,
              generator: torch.Generator) -> SamplerState:
    """Draw every z2 at once: p(z2_n = p) ~ pi2_dp phi12[z1_n, p, wo_n]^tau; with the object
    chain, each video's whole object-topic sequence given z1 (:func:`sample_z2_chain`)."""
    if not hyper.use_objects:
        return state
    if hyper.object_chain:
        return sample_z2_chain(hyper, state, batch, generator)
    K, P, No = hyper.n_action_topics, hyper.n_object_topics, hyper.n_object_words
    V, C = batch.n_videos, batch.n_positions
    table = state.log_phi12.permute(0, 2, 1).reshape(K * No, P) * hyper.word_weight
    u = torch.rand(V, C, 1, dtype=torch.float64, device=batch.human.device, generator=generator)
    z2 = _draw_product([(table, state.z1 * No + batch.objects)], state.log_pi2, u,
                       _DTYPES[hyper.draw_dtype])
    return state.replace(z2=torch.where(batch.has_object, z2, torch.full_like(z2, -1)))


def sample_z2_chain(hyper: Hyper, state: SamplerState, batch: Batch,
                    generator: torch.Generator) -> SamplerState:
    """Every video's whole object-topic sequence in one block given z1 (the object chain):
    forward filtering and backward sampling of p(z2_d | z1_d, pi2_d, eps2, phi12), the
    emission of clip n being phi12[z1_n, p, wo_n]^tau, or nothing (1) for a clip without an
    object-word. Exact: no other term of the model depends on z2."""
    K, P, No = hyper.n_action_topics, hyper.n_object_topics, hyper.n_object_words
    V, C = batch.n_videos, batch.n_positions
    dev = batch.human.device
    table = torch.cat([state.log_phi12.permute(0, 2, 1).reshape(K * No, P) * hyper.word_weight,
                       torch.zeros(1, P, dtype=state.log_phi12.dtype, device=dev)])
    row = torch.where(batch.has_object, state.z1 * No + batch.objects, K * No)
    emit = F.embedding(row.T, table)                                    # (C, V, P)
    alpha, _ = _chain.forward(emit, state.log_pi2, state.eps2, batch.mask.T)
    del emit
    u = torch.rand(V, C, 2, dtype=torch.float64, device=dev, generator=generator)
    z2 = _chain.backward_sample(alpha, state.log_pi2, state.eps2, batch.n_clips,
                                u.transpose(0, 1)).T
    return state.replace(z2=torch.where(batch.mask, z2, torch.full_like(z2, -1)))


def update_moments(hyper: Hyper, state: SamplerState, batch: Batch) -> SamplerState:
    """mu, Sigma from the v_d; theta from the tempered pair statistics of z1 (method of
    moments; each video's pairs weighted by its temporal weight, the weighted moments being
    the maximiser of the tempered complete-data likelihood); the shared object-topic base
    measure m_p from the object-words of each object-topic pooled over action-topics."""
    changes = {}
    if hyper.use_correlation:
        changes["mu"], changes["sigma"] = _mom.gaussian_moments(state.v, hyper.sigma_reg)
    if hyper.use_time:
        stats = state.time_stats
        if stats is None:
            stats = weighted_pair_statistics(hyper, state.z1, batch)
            changes["time_stats"] = stats
        changes["time"] = _tm.estimate_tables(stats, hyper.time_pseudo_count,
                                              hyper.time_var_floor)
    if hyper.use_objects and hyper.object_sharing > 0:
        changes["log_base12"] = base_measure(hyper, state, batch)
    return state.replace(**changes)


def base_measure(hyper: Hyper, state: SamplerState, batch: Batch) -> torch.Tensor:
    """log m_p (P, No): (sum_k N12[k, p, o] + beta12) normalised over o."""
    _, n12 = _word_counts(hyper, state, batch)
    return _mom.log_mean_dirichlet(n12.sum(0), hyper.beta12)


def sweep(hyper: Hyper, state: SamplerState, batch: Batch, generator: torch.Generator,
          fixed_globals: bool = False) -> tuple[SamplerState, SweepInfo]:
    """One sweep: phi | z; pi (v) and eps | z; z1 | .; z2 | z1; moments. With
    ``fixed_globals`` (inference on new videos) phi, eps, mu, Sigma, theta and the base
    measure are left as they are."""
    if not fixed_globals:
        state = sample_phi(hyper, state, batch, generator)
    state, info = sample_pi(hyper, state, batch, generator, update_switch=not fixed_globals)
    if hyper.chain:
        state, acc = sample_z1_chain(hyper, state, batch, generator)
        if acc is not None:
            info = replace(info, accept_chain=float(acc.to(torch.float64).mean()))
    else:
        state = sample_z1(hyper, state, batch, generator)
    state = sample_z2(hyper, state, batch, generator)
    if not fixed_globals:
        state = update_moments(hyper, state, batch)
    return state, info


def init_state(hyper: Hyper, batch: Batch, generator: torch.Generator, lda_sweeps: int,
               log_phi1: torch.Tensor | None = None, log_phi12: torch.Tensor | None = None,
               mu: torch.Tensor | None = None, sigma: torch.Tensor | None = None,
               time=None, eps: torch.Tensor | None = None,
               eps2: torch.Tensor | None = None,
               trans: tuple[torch.Tensor, torch.Tensor] | None = None,
               z1: torch.Tensor | None = None) -> SamplerState:
    """Initial state (docs/design.md, *Initialisation*): random topics (or the action-topics
    ``z1`` (V, C) given, e.g. :func:`wbtm.models.params.window_topics`), ``lda_sweeps`` plain
    LDA sweeps (alpha, beta; with the sticky chain, if the model has one, its eps kept at
    ``switch_prob``), v_d by inverse stick-breaking of the smoothed LDA proportions, mu / Sigma /
    theta by moments. Globals passed in (inference with fixed globals) are kept and used in the
    LDA sweeps instead of being sampled. Learned transitions (``trans``: (lam, A)) start at
    lam = 1/2 and uniform rows unless given."""
    V, C = batch.n_videos, batch.n_positions
    K, P = hyper.n_action_topics, hyper.n_object_topics
    dev = batch.human.device
    fixed = log_phi1 is not None
    z1 = (torch.randint(0, K, (V, C), generator=generator, device=dev) if z1 is None
          else z1.to(dev)) * batch.mask
    if hyper.use_objects:
        z2 = torch.randint(0, P, (V, C), generator=generator, device=dev)
        z2 = torch.where(batch.mask if hyper.object_chain else batch.has_object, z2,
                         torch.full_like(z2, -1))
    else:
        z2 = torch.full((V, C), -1, dtype=torch.int64, device=dev)
    # the LDA sweeps keep eps at its starting value: drawn from the random first topics (one
    # switch per clip) it would start near 1 and the chain could stay there
    lda = Hyper(**{**hyper.__dict__, "use_correlation": False, "use_time": False,
                   "sample_switch": False})
    state = SamplerState(z1=z1, z2=z2,
                         log_pi1=torch.full((V, K), -torch.log(torch.tensor(float(K))).item(),
                                            dtype=torch.float64, device=dev),
                         log_phi1=log_phi1 if fixed else torch.zeros(K, hyper.n_human_words,
                                                                     dtype=torch.float64,
                                                                     device=dev),
                         log_pi2=(torch.full((V, P), -torch.log(torch.tensor(float(P))).item(),
                                             dtype=torch.float64, device=dev)
                                  if hyper.use_objects else None),
                         log_phi12=log_phi12,
                         eps=_switch(hyper.chain, eps, hyper, dev),
                         eps2=_switch(hyper.use_objects and hyper.object_chain, eps2, hyper,
                                      dev))
    if hyper.chain and hyper.transitions:
        lam, A = trans if trans is not None else (
            torch.tensor(0.5, dtype=torch.float64, device=dev),
            torch.full((K, K), 1.0 / K, dtype=torch.float64, device=dev))
        state = state.replace(trans=A, trans_weight=lam)
    if fixed:
        # start from the word likelihoods under the fixed globals
        state = sample_z1(lda, state, batch, generator)
        state = sample_z2(lda, state, batch, generator)
    for _ in range(lda_sweeps):
        state, _ = sweep(lda, state, batch, generator, fixed_globals=fixed)
    if not fixed:
        state = sample_phi(hyper, state, batch, generator)
    n1, n2 = counts_of(hyper, state, batch)
    if hyper.use_correlation:
        p1 = (n1 + hyper.alpha) / (n1 + hyper.alpha).sum(-1, keepdim=True)
        v = inverse_stick_breaking(p1)
        lp1, lp2 = log_stick_breaking(v), None
        if hyper.use_objects:
            p2 = (n2 + hyper.alpha) / (n2 + hyper.alpha).sum(-1, keepdim=True)
            v2 = inverse_stick_breaking(p2)
            lp2 = log_stick_breaking(v2)
            v = torch.cat([v, v2], -1)
        state = state.replace(v=v, log_pi1=lp1, log_pi2=lp2)
        if mu is None:
            mu, sigma = _mom.gaussian_moments(v, hyper.sigma_reg)
        state = state.replace(mu=mu, sigma=sigma)
    if hyper.use_time:
        stats = weighted_pair_statistics(hyper, state.z1, batch)
        if time is None:
            time = _tm.estimate_tables(stats, hyper.time_pseudo_count, hyper.time_var_floor)
        state = state.replace(time=time, time_stats=stats)
    return state


def _switch(on: bool, given: torch.Tensor | None, hyper: Hyper, dev) -> torch.Tensor | None:
    """A chain's starting switch probability: ``given`` (fixed globals) or ``switch_prob``."""
    if not on:
        return None
    return given if given is not None else torch.tensor(hyper.switch_prob, dtype=torch.float64,
                                                        device=dev)


def z1_full_conditional(hyper: Hyper, state: SamplerState, batch: Batch, i: int) -> torch.Tensor:
    """Normalised log full conditional of z1 at position ``i`` of every video (V, K), from the
    running-statistics time term (computed from scratch)."""
    lg = base_logits(hyper, state, batch)[:, i]
    if hyper.use_time:
        wb, wa = _tm.coefficients(state.time, hyper.time_normalise)
        lt = _tm.time_term_at(batch.times, state.z1, batch.mask, i, wb, wa)
        lg = lg + batch.temporal_weight[:, None] * lt
    return lg - torch.logsumexp(lg, -1, keepdim=True)


def z2_full_conditional(hyper: Hyper, state: SamplerState, batch: Batch, i: int) -> torch.Tensor:
    """Normalised log full conditional of z2 at position ``i`` (V, P); the prior where the clip
    has no object-word."""
    lg = state.log_phi12.permute(0, 2, 1)[state.z1[:, i], batch.objects[:, i]]
    lg = lg * batch.has_object[:, i, None] + state.log_pi2
    return lg - torch.logsumexp(lg, -1, keepdim=True)


def word_loglik(hyper: Hyper, state: SamplerState, batch: Batch) -> tuple[torch.Tensor, int]:
    """Log-likelihood of the words with the topics summed out, given pi and phi:
    sum_n log sum_{k,p} pi1_k pi2_p phi1[k, wh] phi12[k, p, wo] (object factor only where the
    clip has an object-word). Returns (total, number of words)."""
    lh = state.log_phi1.T[batch.human] + state.log_pi1[:, None, :]       # (V, C, K)
    n_words = int(batch.mask.sum())
    if hyper.use_objects and state.log_phi12 is not None:
        # log sum_p pi2_p phi12[k, p, wo]: (V, C, K)
        g = state.log_phi12.permute(2, 0, 1)[batch.objects]              # (V, C, K, P)
        lo = torch.logsumexp(g + state.log_pi2[:, None, None, :], -1)
        lh = lh + lo * batch.has_object[..., None]
        n_words += int(batch.has_object.sum())
    ll = torch.logsumexp(lh, -1) * batch.mask
    return ll.sum(), n_words


def joint_loglik(hyper: Hyper, state: SamplerState, batch: Batch) -> dict[str, torch.Tensor]:
    """Terms of log p(w, z, t, v | globals) of the current state: ``words`` (untempered),
    ``topics`` (log p(z | pi, eps): the sticky chains', switch indicators summed out, or the
    independent draws'), ``time`` (tempered), ``prior_v``; ``joint`` is the sampler's target,
    the words tempered by ``word_weight``."""
    m = batch.mask
    out = {}
    lw = state.log_phi1[state.z1, batch.human]
    total_w = (lw * m).sum()
    if hyper.chain:
        total_z = _chain.chain_loglik(state.z1, m, state.log_pi1, state.eps,
                                      _trans(state)).sum()
    else:
        total_z = (state.log_pi1.gather(1, state.z1) * m).sum()
    if hyper.use_objects and state.log_phi12 is not None:
        z2 = state.z2.clamp_min(0)
        lo = state.log_phi12[state.z1, z2, batch.objects]
        total_w = total_w + (lo * batch.has_object).sum()
        if hyper.object_chain:
            total_z = total_z + _chain.chain_loglik(z2, m, state.log_pi2, state.eps2).sum()
        else:
            total_z = total_z + (state.log_pi2.gather(1, z2) * batch.has_object).sum()
    out["words"] = total_w
    out["topics"] = total_z
    if hyper.use_time and state.time is not None:
        stats = state.time_stats
        if stats is None:
            stats = weighted_pair_statistics(hyper, state.z1, batch)
        out["time"] = _tm.time_loglik(stats[None], state.time, hyper.time_normalise).sum()
    if hyper.use_correlation and state.v is not None:
        chol = torch.linalg.cholesky(state.sigma)
        out["prior_v"] = _mh.gaussian_logpdf(state.v, state.mu, chol).sum()
    out["joint"] = sum(v for k, v in out.items() if k != "words") \
        + hyper.word_weight * total_w
    return out
