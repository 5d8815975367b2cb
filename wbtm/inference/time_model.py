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

from wbtm.models.params import TimeTables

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


def pair_statistics(times: torch.Tensor, z: torch.Tensor, mask: torch.Tensor, n_topics: int,
                    chunk_elements: int = 2_000_000) -> torch.Tensor:
    """Per-video sums over ordered clip pairs (earlier e, later l) of ``(1, d, d^2)``,
    ``d = t_later - t_earlier``, by (topic of the earlier clip, topic of the later clip).

    O(V C K) by prefix sums; chunked over videos to bound memory.

    Returns
    -------
    (V, K, K, 3) float64: ``[v, e, l]`` = (count, sum d, sum d^2).
    """
    V, C = z.shape
    K = n_topics
    out = torch.zeros(V, K, K, 3, dtype=times.dtype, device=times.device)
    step = max(1, chunk_elements // max(1, C * K))
    for v0 in range(0, V, step):
        v1 = min(V, v0 + step)
        t = times[v0:v1]
        m = mask[v0:v1].to(t.dtype)
        onehot = torch.nn.functional.one_hot(z[v0:v1], K).to(t.dtype) * m[..., None]
        x = onehot[..., None] * torch.stack([torch.ones_like(t), t, t * t], -1)[:, :, None, :]
        pre = torch.cumsum(x, dim=1) - x  # (v, C, K_e, 3) stats of earlier clips
        tt = t[:, :, None]
        q = torch.stack([pre[..., 0],
                         tt * pre[..., 0] - pre[..., 1],
                         pre[..., 2] - 2.0 * tt * pre[..., 1] + tt * tt * pre[..., 0]], -1)
        # out[v, e, l] = sum_n [z_n = l] q[v, n, e]
        out[v0:v1] = torch.einsum("vnl,vnej->velj", onehot, q)
    return out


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
