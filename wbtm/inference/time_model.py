"""The relative-time model Omega (docs/design.md, *Relative-time distribution (Omega)*,
*Exact running time statistics*): log-densities, pair statistics, moment estimates, and the
coefficients that turn running per-topic sums of timestamps into the time term of the z1 full
conditional.

Omega(t_mn | theta_ab) for a clip m of topic a and a clip n of topic b, t_mn = t_m - t_n:
``b_ab N+(t_mn | mean_pos_ab, var_pos_ab)`` if m is after n, ``(1 - b_ab) N-(t_mn | mean_neg_ab,
var_neg_ab)`` if m is before n, where N+ / N- are normals optionally renormalised over their
half-line. "After" is by position (ties in time broken by position).

Because log N(t_m - t_n | s, var) is a quadratic in t_n, the sum over every clip m of topic l on one
side of n needs only (count, sum t_m, sum t_m^2) of those clips (docs/design.md,
*Exact running time statistics*).

Pure tensor functions: no sampling, no config, no logging, no I/O.
Shapes: V videos, C clips, K action-topics.
"""

from __future__ import annotations

import math

import torch

from wbtm.inference.state import TimeTables

__all__ = ["branch_constants", "log_omega", "coefficients", "pair_statistics",
           "estimate_tables", "time_loglik", "uniform_tables", "time_term_at"]

_LOG_2PI = math.log(2.0 * math.pi)


def branch_constants(tables: TimeTables, normalise: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-entry log constants of the two branches: ``log b - log(2 pi var) / 2 [- log Phi]``.

    Returns
    -------
    lc_pos, lc_neg : (K, K)
    """
    lc_pos = tables.log_after - 0.5 * (_LOG_2PI + torch.log(tables.var_pos))
    lc_neg = tables.log_before - 0.5 * (_LOG_2PI + torch.log(tables.var_neg))
    if normalise:
        lc_pos = lc_pos - torch.special.log_ndtr(tables.mean_pos / tables.var_pos.sqrt())
        lc_neg = lc_neg - torch.special.log_ndtr(-tables.mean_neg / tables.var_neg.sqrt())
    return lc_pos, lc_neg


def log_omega(t_rel: torch.Tensor, a: torch.Tensor, b: torch.Tensor, after: torch.Tensor,
              tables: TimeTables, normalise: bool) -> torch.Tensor:
    """log Omega(t_rel | theta[a, b]) elementwise (broadcasting); ``after``: m after n."""
    lc_pos, lc_neg = branch_constants(tables, normalise)
    lp = lc_pos[a, b] - 0.5 * (t_rel - tables.mean_pos[a, b]) ** 2 / tables.var_pos[a, b]
    ln = lc_neg[a, b] - 0.5 * (t_rel - tables.mean_neg[a, b]) ** 2 / tables.var_neg[a, b]
    return torch.where(after, lp, ln)


def coefficients(tables: TimeTables, normalise: bool, directions: tuple[int, ...] = (0, 1)
                 ) -> tuple[torch.Tensor, torch.Tensor]:
    """Coefficient tensors of the time term of the z1 full conditional.

    A clip m of topic l with ``x_m = (1, t_m, t_m^2)`` that lies before (after) clip n adds
    ``x_m @ W[l]`` to a (3 powers, K) array Y of clip n, and the time term of candidate topic k
    is ``sum_p t_n^p Y[p, k]``. Both pair directions are included: for m before n,
    Omega(t_m - t_n | theta[l, k]) (negative branch) and Omega(t_n - t_m | theta[k, l])
    (positive branch); for m after n the mirror image.

    ``directions`` selects the pair directions to include (both, always, in the model; one
    only in the test that shows the exactness tests can tell the difference).

    Returns
    -------
    w_before, w_after : (K, 3, 3 * K) float64
        ``W[l, j, p * K + k]``: stat j in (count, sum t, sum t^2), power p of t_n.
    """
    lc_pos, lc_neg = branch_constants(tables, normalise)
    u_pos = 0.5 / tables.var_pos
    u_neg = 0.5 / tables.var_neg

    def side(dirs):
        # dirs: list of (lc, s, u), each (K_l, K_k); term: lc - u (t_m - t_n - s)^2
        K = lc_pos.shape[0]
        w = torch.zeros(K, 3, 3, K, dtype=lc_pos.dtype, device=lc_pos.device)
        for j, (lc, s, u) in enumerate(dirs):
            if j not in directions:
                continue
            w[:, 0, 0] += lc - u * s * s
            w[:, 1, 0] += 2.0 * u * s
            w[:, 2, 0] += -u
            w[:, 0, 1] += -2.0 * u * s
            w[:, 1, 1] += 2.0 * u
            w[:, 0, 2] += -u
        return w.reshape(K, 3, 3 * K)

    # m before n (z_m = l, candidate k): theta[l, k] negative branch, t_m - t_n - mean_neg;
    # theta[k, l] positive branch on t_n - t_m: (t_m - t_n + mean_pos[k, l])^2.
    w_before = side([(lc_neg, tables.mean_neg, u_neg),
                     (lc_pos.T, -tables.mean_pos.T, u_pos.T)])
    w_after = side([(lc_pos, tables.mean_pos, u_pos),
                    (lc_neg.T, -tables.mean_neg.T, u_neg.T)])
    return w_before, w_after


def time_term_at(times: torch.Tensor, z: torch.Tensor, mask: torch.Tensor, i: int,
                 w_before: torch.Tensor, w_after: torch.Tensor) -> torch.Tensor:
    """Untempered time term of every candidate topic for the clip at position ``i`` of every
    video, from the running statistics of the other clips (the conditional used by the scan,
    computed from scratch; for tests and one-off queries).

    Returns
    -------
    (V, K) float64
    """
    V, C = z.shape
    K = w_before.shape[0]
    x = torch.stack([torch.ones_like(times), times, times * times], -1) * mask[..., None]
    onehot = torch.nn.functional.one_hot(z, K).to(times.dtype)
    pos = torch.arange(C, device=z.device)
    before = torch.einsum("vck,vcj,c->vkj", onehot, x, (pos < i).to(times.dtype))
    after = torch.einsum("vck,vcj,c->vkj", onehot, x, (pos > i).to(times.dtype))
    y = (torch.einsum("vlj,ljq->vq", before, w_before)
         + torch.einsum("vlj,ljq->vq", after, w_after)).reshape(V, 3, K)
    t = times[:, i]
    return y[:, 0] + t[:, None] * y[:, 1] + (t * t)[:, None] * y[:, 2]


def pair_statistics(times: torch.Tensor, z: torch.Tensor, mask: torch.Tensor,
                    n_topics: int) -> torch.Tensor:
    """Per-video sums over ordered clip pairs (earlier e, later l) of ``(1, d, d^2)``,
    ``d = t_later - t_earlier``, by (topic of the earlier clip, topic of the later clip).

    Computed over runs of one topic: pairs inside a run from prefix sums of (1, t, t^2) along
    the video; pairs across runs from each run's (count, sum t, sum t^2) against the running
    totals, per topic, of the runs before it. O(V C + V R K) for at most R runs per video (R is
    small for coherent topic sequences, at most C).

    Returns
    -------
    (V, K, K, 3) float64: ``[v, e, l]`` = (count, sum d, sum d^2).
    """
    V, C = z.shape
    K = n_topics
    dt, dev = times.dtype, times.device
    out = torch.zeros(V, K, K, 3, dtype=dt, device=dev)
    if C == 0:
        return out
    m = mask.to(dt)
    x = torch.stack([m, times * m, times * times * m], -1)              # (V, C, 3)
    start = torch.ones(V, C, dtype=torch.bool, device=dev)
    start[:, 1:] = z[:, 1:] != z[:, :-1]
    start &= mask
    run = torch.cumsum(start, 1) - 1                                    # run index of each clip
    R = int(run.amax()) + 1
    run = run.clamp_min(0)
    ar = torch.arange(V, device=dev)[:, None]
    # per run: (count, sum t, sum t^2) and topic
    rs = torch.zeros(V * R, 3, dtype=dt, device=dev)
    rs.index_add_(0, (ar * R + run).reshape(-1), x.reshape(-1, 3))
    rs = rs.view(V, R, 3)
    key = (ar * R + run)[start]                                         # each run's first clip
    rz = torch.zeros(V * R, dtype=torch.int64, device=dev)
    rz[key] = z[start]
    rz = rz.view(V, R)
    # pairs inside a run: clip n against the earlier clips of its own run
    cx = torch.cumsum(x, 1) - x                                         # stats before n
    first = torch.zeros(V * R, 3, dtype=dt, device=dev)                 # stats before each run
    first[key] = cx[start]
    first = first.view(V, R, 3)
    inside = cx - first.gather(1, run[..., None].expand(V, C, 3))       # same run, before n
    t = times[..., None]
    q_in = torch.cat([inside[..., :1], t * inside[..., :1] - inside[..., 1:2],
                      inside[..., 2:] - 2 * t * inside[..., 1:2] + t * t * inside[..., :1]],
                     -1) * m[..., None]
    diag = torch.zeros(V * K, 3, dtype=dt, device=dev)
    diag.index_add_(0, (ar * K + z).reshape(-1), q_in.reshape(-1, 3))
    idx = torch.arange(K, device=dev)
    out[:, idx, idx] += diag.view(V, K, 3)
    # pairs across runs: run r against the runs before it, per topic of those runs
    per = torch.zeros(V, R, K, 3, dtype=dt, device=dev)
    per.scatter_(2, rz[..., None, None].expand(V, R, 1, 3), rs[:, :, None])
    before = torch.cumsum(per, 1) - per                                 # (V, R, K_e, 3)
    c, s1, s2 = (rs[..., j, None] for j in range(3))                    # this run's (V, R, 1)
    cross = torch.stack([c * before[..., 0],
                         before[..., 0] * s1 - c * before[..., 1],
                         before[..., 0] * s2 - 2 * s1 * before[..., 1] + c * before[..., 2]],
                        -1)                                             # (V, R, K_e, 3)
    acc = torch.zeros(V * K, K * 3, dtype=dt, device=dev)               # rows [v, l]
    acc.index_add_(0, (ar * K + rz).reshape(-1), cross.reshape(V * R, K * 3))
    return out + acc.view(V, K, K, 3).transpose(1, 2)


def estimate_tables(stats: torch.Tensor, pseudo_count: float, var_floor: float) -> TimeTables:
    """Moment estimates of theta from pair statistics summed over videos.

    Parameters
    ----------
    stats : (K, K, 3) float64, ``[e, l]`` = (count, sum d, sum d^2) over pairs (earlier topic
        e, later topic l), d = t_later - t_earlier >= 0.
    pseudo_count : float
        a: b_ab = (n_after + a) / (n + 2a); means and second moments shrunk toward the pooled
        moments of all pairs with weight a (the fallback for pairs never seen).
    var_floor : float

    Returns
    -------
    TimeTables
    """
    c, s1, s2 = stats[..., 0], stats[..., 1], stats[..., 2]
    total = c.sum()
    if total > 0:
        m0 = s1.sum() / total
        q0 = s2.sum() / total
    else:
        m0 = torch.tensor(0.25, dtype=stats.dtype, device=stats.device)
        q0 = torch.tensor(0.25 ** 2 + 0.05, dtype=stats.dtype, device=stats.device)
    q0 = torch.maximum(q0, m0 * m0 + var_floor)
    a = pseudo_count
    mean = (s1 + a * m0) / (c + a)           # [e, l], of d >= 0
    var = ((s2 + a * q0) / (c + a) - mean * mean).clamp_min(var_floor)
    # theta[a, b] positive branch: m (topic a) after n (topic b): earlier b, later a -> [b, a]
    n_after = c.T
    n_before = c
    p_after = (n_after + a) / (n_after + n_before + 2.0 * a)
    return TimeTables(log_after=torch.log(p_after), log_before=torch.log1p(-p_after),
                      mean_pos=mean.T.contiguous(), var_pos=var.T.contiguous(),
                      mean_neg=-mean, var_neg=var.clone())


def uniform_tables(n_topics: int, dtype=torch.float64, device="cpu") -> TimeTables:
    """Tables that carry no information (used before the first moment estimate)."""
    z = torch.zeros(n_topics, n_topics, dtype=dtype, device=device)
    return TimeTables(log_after=z + math.log(0.5), log_before=z + math.log(0.5),
                      mean_pos=z + 1 / 3, var_pos=z + 1 / 18,
                      mean_neg=z - 1 / 3, var_neg=z + 1 / 18)


def time_loglik(stats: torch.Tensor, tables: TimeTables, normalise: bool) -> torch.Tensor:
    """sum over ordered pairs (m, n), m != n, of log Omega(t_mn | theta[z_m, z_n]) per video.

    Parameters
    ----------
    stats : (V, K, K, 3) from :func:`pair_statistics`.

    Returns
    -------
    (V,) float64
    """
    lc_pos, lc_neg = branch_constants(tables, normalise)
    c, s1, s2 = stats[..., 0], stats[..., 1], stats[..., 2]
    # pair (earlier e, later l): positive branch theta[l, e] on d; negative theta[e, l] on -d.
    sp = tables.mean_pos.T            # [e, l] -> mean_pos[l, e]
    up = 0.5 / tables.var_pos.T
    pos = c * lc_pos.T - up * (s2 - 2.0 * sp * s1 + sp * sp * c)
    sn = -tables.mean_neg             # (-d - mean_neg)^2 = (d + mean_neg)^2 = (d - sn)^2
    un = 0.5 / tables.var_neg
    neg = c * lc_neg - un * (s2 - 2.0 * sn * s1 + sn * sn * c)
    return (pos + neg).sum((-1, -2))
