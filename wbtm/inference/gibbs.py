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

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from wbtm.inference import mh as _mh
from wbtm.inference import moments as _mom
from wbtm.inference import time_model as _tm
from wbtm.inference.stickbreak import inverse_stick_breaking, log_stick_breaking
from wbtm.models.params import Batch, Hyper, SamplerState

__all__ = ["SweepInfo", "base_logits", "sample_phi", "sample_pi", "sample_z1", "sample_z2",
           "update_moments", "sweep", "init_state", "joint_loglik", "word_loglik",
           "z1_full_conditional", "z2_full_conditional", "counts_of",
           "weighted_pair_statistics"]


_DTYPES = {"float64": torch.float64, "float32": torch.float32}


@dataclass(frozen=True)
class SweepInfo:
    """Diagnostics of one sweep: MH acceptance rates (NaN when not run)."""

    accept_independence: float = float("nan")
    accept_random_walk: float = float("nan")


def _word_table(hyper: Hyper, state: SamplerState) -> torch.Tensor:
    """(Nw [+ P No] + 1, K): rows log phi1[:, w], log phi12[:, p, o] and a zero row."""
    K = hyper.n_action_topics
    parts = [state.log_phi1.T]
    if hyper.use_objects and state.log_phi12 is not None:
        parts.append(state.log_phi12.permute(1, 2, 0).reshape(-1, K))
    parts.append(torch.zeros(1, K, dtype=state.log_phi1.dtype, device=state.log_phi1.device))
    return torch.cat(parts)


def _word_index(hyper: Hyper, state: SamplerState, batch: Batch) -> torch.Tensor:
    """(V, C, 1 or 2) rows of :func:`_word_table` summed into each clip's word term."""
    ih = batch.human
    if not (hyper.use_objects and state.log_phi12 is not None):
        return ih[..., None]
    Nw, No, P = hyper.n_human_words, hyper.n_object_words, hyper.n_object_topics
    io = Nw + state.z2.clamp_min(0) * No + batch.objects
    io = torch.where(batch.has_object, io, torch.full_like(io, Nw + P * No))
    return torch.stack([ih, io], -1)


def base_logits(hyper: Hyper, state: SamplerState, batch: Batch,
                time_major: bool = False) -> torch.Tensor:
    """log pi1_dk + log phi1[k, wh_n] + log phi12[k, z2_n, wo_n] (object term only where the
    clip has an object-word), no time term. (V, C, K), or (C, V, K) with ``time_major``."""
    K = hyper.n_action_topics
    idx = _word_index(hyper, state, batch)
    if time_major:
        idx = idx.transpose(0, 1)
    shape = idx.shape[:2]
    words = F.embedding_bag(idx.reshape(-1, idx.shape[-1]), _word_table(hyper, state),
                            mode="sum").view(*shape, K)
    return words + (state.log_pi1[None] if time_major else state.log_pi1[:, None])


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
    # topic-major (K, V, C): every pass below is a contiguous, vectorised row operation
    w = None
    for table, index in factors:
        scaled = torch.exp(table - table.amax(-1, keepdim=True)).to(dtype).T.contiguous()
        rows = scaled.index_select(1, index.reshape(-1)).view(K, V, C)
        w = rows if w is None else w.mul_(rows)
    prior = torch.exp(log_prior - log_prior.amax(-1, keepdim=True)).to(dtype)
    w.mul_(prior.T[:, :, None])
    w.cumsum_(0)
    total = w[-1]
    thr = u.view(V, C).to(dtype) * total
    z = torch.zeros(V, C, dtype=torch.int64, device=u.device)
    for k in range(K - 1):  # z = number of cumulative sums <= u * total (inverse CDF)
        z += w[k] <= thr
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
    """phi1 ~ Dir(beta1 + N1), phi12 ~ Dir(beta12 + N12) given the assignments."""
    n1, n12 = _mom.word_counts(batch.human, batch.objects, batch.mask, batch.has_object,
                               state.z1, state.z2, hyper.n_action_topics,
                               hyper.n_object_topics if hyper.use_objects else 0,
                               hyper.n_human_words,
                               hyper.n_object_words if hyper.use_objects else 0)
    log_phi1 = _mom.log_dirichlet(n1 + hyper.beta1, generator)
    log_phi12 = None if n12 is None else _mom.log_dirichlet(n12 + hyper.beta12, generator)
    return state.replace(log_phi1=log_phi1, log_phi12=log_phi12)


def sample_pi(hyper: Hyper, state: SamplerState, batch: Batch, generator: torch.Generator
              ) -> tuple[SamplerState, SweepInfo]:
    """pi1_d, pi2_d given the counts: MH on v_d (correlated prior) or Dir(alpha + counts)."""
    n1, n2 = counts_of(hyper, state, batch)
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
    V, C = batch.n_videos, batch.n_positions
    K = hyper.n_action_topics
    dev = batch.human.device
    if not hyper.use_time:
        U = torch.rand(V, C, 1, dtype=torch.float64, device=dev, generator=generator)
        factors = [(state.log_phi1.T, batch.human)]
        idx = _word_index(hyper, state, batch)
        if idx.shape[-1] == 2:
            K = hyper.n_action_topics
            t2 = torch.cat([state.log_phi12.permute(1, 2, 0).reshape(-1, K),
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


def sample_z2(hyper: Hyper, state: SamplerState, batch: Batch,
              generator: torch.Generator) -> SamplerState:
    """Draw every z2 at once: p(z2_n = p) ~ pi2_dp phi12[z1_n, p, wo_n]."""
    if not hyper.use_objects:
        return state
    K, P, No = hyper.n_action_topics, hyper.n_object_topics, hyper.n_object_words
    V, C = batch.n_videos, batch.n_positions
    table = state.log_phi12.permute(0, 2, 1).reshape(K * No, P)
    u = torch.rand(V, C, 1, dtype=torch.float64, device=batch.human.device, generator=generator)
    z2 = _draw_product([(table, state.z1 * No + batch.objects)], state.log_pi2, u,
                       _DTYPES[hyper.draw_dtype])
    return state.replace(z2=torch.where(batch.has_object, z2, torch.full_like(z2, -1)))


def update_moments(hyper: Hyper, state: SamplerState, batch: Batch) -> SamplerState:
    """mu, Sigma from the v_d; theta from the tempered pair statistics of z1 (method of
    moments; each video's pairs weighted by its temporal weight, the weighted moments being
    the maximiser of the tempered complete-data likelihood)."""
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
    return state.replace(**changes)


def sweep(hyper: Hyper, state: SamplerState, batch: Batch, generator: torch.Generator,
          fixed_globals: bool = False) -> tuple[SamplerState, SweepInfo]:
    """One sweep: phi | z; pi (v) | z; z1 | .; z2 | .; moments. With ``fixed_globals``
    (inference on new videos) phi, mu, Sigma and theta are left as they are."""
    if not fixed_globals:
        state = sample_phi(hyper, state, batch, generator)
    state, info = sample_pi(hyper, state, batch, generator)
    state = sample_z1(hyper, state, batch, generator)
    state = sample_z2(hyper, state, batch, generator)
    if not fixed_globals:
        state = update_moments(hyper, state, batch)
    return state, info


def init_state(hyper: Hyper, batch: Batch, generator: torch.Generator, lda_sweeps: int,
               log_phi1: torch.Tensor | None = None, log_phi12: torch.Tensor | None = None,
               mu: torch.Tensor | None = None, sigma: torch.Tensor | None = None,
               time=None) -> SamplerState:
    """Initial state (docs/design.md, *Initialisation*): random topics, ``lda_sweeps`` plain LDA
    sweeps (alpha, beta), v_d by inverse stick-breaking of the smoothed LDA proportions, mu / Sigma
    / theta by moments. Globals passed in (inference with fixed globals) are kept and used in the
    LDA sweeps instead of being sampled."""
    V, C = batch.n_videos, batch.n_positions
    K, P = hyper.n_action_topics, hyper.n_object_topics
    dev = batch.human.device
    fixed = log_phi1 is not None
    z1 = torch.randint(0, K, (V, C), generator=generator, device=dev) * batch.mask
    if hyper.use_objects:
        z2 = torch.randint(0, P, (V, C), generator=generator, device=dev)
        z2 = torch.where(batch.has_object, z2, torch.full_like(z2, -1))
    else:
        z2 = torch.full((V, C), -1, dtype=torch.int64, device=dev)
    lda = Hyper(**{**hyper.__dict__, "use_correlation": False, "use_time": False})
    state = SamplerState(z1=z1, z2=z2,
                         log_pi1=torch.full((V, K), -torch.log(torch.tensor(float(K))).item(),
                                            dtype=torch.float64, device=dev),
                         log_phi1=log_phi1 if fixed else torch.zeros(K, hyper.n_human_words,
                                                                     dtype=torch.float64,
                                                                     device=dev),
                         log_pi2=(torch.full((V, P), -torch.log(torch.tensor(float(P))).item(),
                                             dtype=torch.float64, device=dev)
                                  if hyper.use_objects else None),
                         log_phi12=log_phi12)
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
    """Terms of log p(w, z, t, v | globals) of the current state (time term tempered)."""
    m = batch.mask
    out = {}
    lw = state.log_phi1[state.z1, batch.human]
    lz = state.log_pi1.gather(1, state.z1)
    total_w = (lw * m).sum()
    total_z = (lz * m).sum()
    if hyper.use_objects and state.log_phi12 is not None:
        z2 = state.z2.clamp_min(0)
        lo = state.log_phi12[state.z1, z2, batch.objects]
        l2 = state.log_pi2.gather(1, z2)
        total_w = total_w + (lo * batch.has_object).sum()
        total_z = total_z + (l2 * batch.has_object).sum()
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
    out["joint"] = sum(out.values())
    return out
