"""Batched forward-backward, Viterbi and Baum-Welch statistics for discrete-state HMMs.

Many sequences of different lengths are processed at once: observations come as a padded
``(B, L, K)`` tensor of per-state emission log-probabilities plus the true ``lengths``; every
recursion step is one batched operation over all B sequences, so the Python loop runs L times
(the longest sequence), not once per sequence and step. Positions at or past a sequence's
length are padding: they never change the recursions, and their outputs are zero (posteriors) or
``-1`` (paths).

Everything is in log space. The recursions keep log-messages and take each step as
``log(exp(a - max a) @ A) + max a`` (one matrix product per step for all sequences) and the
E-step builds posteriors and pairwise posteriors from the scaled messages ``exp(a - max a)``
that this computes anyway, so no ``(B, L, K, K)`` tensor and no extra passes are needed. That
shortcut drops a term whose weight is below ``tiny`` (about 1e-308 in float64) times the
largest one; it matters only when the sum it belongs to is itself that small (forward and
backward evidence at odds beyond the float range, e.g. structural zeros in ``A``). Every step
therefore records its smallest sum, and any sequence where one falls below ``tiny / eps`` is
redone with a full ``(B, K, K)`` log-sum-exp per step: results are accurate to float rounding
in all cases, and the fast path is taken in all ordinary ones (exact zeros in ``A`` or in the
emissions, as maximum-likelihood EM can produce, send sequences down the slower exact path).
Zero-probability states give ``-inf``, never NaN, as long as every real position has some
reachable state with a finite emission log-probability.

These are pure functions of tensors: no model, no config, no logging, no I/O, no global seeding.
The caller chooses device and dtype (float64 is what the tests and hmmlearn parity use).

Shapes: B sequences (videos), L padded length (clips), K states.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

__all__ = [
    "BaumWelchStats",
    "length_mask",
    "forward",
    "backward",
    "posteriors",
    "baum_welch_stats",
    "viterbi",
]


def length_mask(lengths: Tensor, max_len: int) -> Tensor:
    """``(B, L)`` bool, True at the real (non-padded) positions ``t < lengths[b]``."""
    return torch.arange(max_len, device=lengths.device)[None, :] < lengths[:, None]


def _floor(x: Tensor) -> Tensor:
    # A row whose entries are all -inf has max -inf; subtracting it would give NaN. Clamping the
    # max to the most negative finite number keeps the row at -inf instead.
    return torch.clamp_min(x, torch.finfo(x.dtype).min)


def forward(log_start: Tensor, log_trans: Tensor, log_obs: Tensor,
            lengths: Tensor) -> tuple[Tensor, Tensor]:
    """Forward recursion in log space.

    Parameters
    ----------
    log_start : (K,)
        Log initial-state probabilities.
    log_trans : (K, K)
        Log transition probabilities, ``log_trans[j, k] = log p(s_t = k | s_{t-1} = j)``.
    log_obs : (B, L, K)
        Log emission probability of each position's observation under each state. Padded
        positions may hold anything finite.
    lengths : (B,) int64
        True lengths, each in ``[1, L]``.

    Returns
    -------
    log_alpha : (B, L, K)
        ``log p(x_1..x_t, s_t = k)``; at padded positions it repeats the last real value.
    log_lik : (B,)
        ``log p(x_1..x_{n_b})`` per sequence.
    """
    lo = _time_major(log_obs)
    la, log_lik, risky = _forward_tm(log_start, log_trans, lo, lengths)
    if bool(risky.any()):
        idx = risky.nonzero().flatten()
        la[:, idx], log_lik[idx], _ = _forward_tm(log_start, log_trans, lo[:, idx],
                                                  lengths[idx], mode="exact")
    return la.transpose(0, 1), log_lik


def backward(log_trans: Tensor, log_obs: Tensor, lengths: Tensor) -> Tensor:
    """Backward recursion in log space: ``(B, L, K)`` with ``log p(x_{t+1}..x_n | s_t = k)``,
    0 at the last real position and at the padding. Arguments as in :func:`forward`."""
    lo = _time_major(log_obs)
    lb, risky = _backward_tm(log_trans, lo, lengths)
    if bool(risky.any()):
        idx = risky.nonzero().flatten()
        lb[:, idx] = _backward_tm(log_trans, lo[:, idx], lengths[idx], mode="exact")[0]
    return lb.transpose(0, 1)


# Internally the recursions run time-major, (L, B, K): the slice of one step is then a
# contiguous block, which makes the per-step reads and writes cheap.


def _standard(lo: Tensor) -> Tensor:
    """``lo`` itself when it has the standard row-major strides, else a standard copy (the
    per-step slices must be contiguous blocks, and ``empty_like`` copies odd strides)."""
    L, B, K = lo.shape
    if lo.stride() == (B * K, K, 1):
        return lo
    return torch.empty(lo.shape, dtype=lo.dtype, device=lo.device).copy_(lo)


def _time_major(log_obs: Tensor) -> Tensor:
    # a fresh standard-layout copy (``contiguous`` may keep odd strides for size-1 dims, which
    # ``empty_like`` would copy)
    out = torch.empty((log_obs.shape[1], log_obs.shape[0], log_obs.shape[2]),
                      dtype=log_obs.dtype, device=log_obs.device)
    return out.copy_(log_obs.transpose(0, 1))


def _forward_tm(log_start, log_trans, lo, lengths, mode: str = "log"):
    """Time-major forward pass.

    ``mode="log"`` returns ``log_alpha``; ``"scaled"`` returns ``ea[t] = exp(a_t - max a_t)``
    (the scaled message the recursion computes anyway) in its place; ``"exact"`` returns
    ``log_alpha`` from a full ``(B, K, K)`` log-sum-exp per step (slow, never loses a term).
    The fast modes compute ``log(exp(a - max) @ A) + max``: a state whose forward probability
    is below ``tiny`` times the best one drops out of the sum. That matters only where the sum
    it belongs to is itself that small, so every step records the smallest sum; sequences
    where it falls below ``tiny / eps`` come back flagged in ``risky`` (B,) for an exact redo.

    Returns ``(messages (L, B, K), log_lik (B,), risky (B,) bool)``.
    """
    L, B, K = lo.shape
    mask = length_mask(lengths, L).T[..., None]  # (L, B, 1)
    trans = log_trans.exp()
    out = torch.empty_like(lo)
    a = log_start[None, :] + lo[0]
    scaled = mode == "scaled"
    if mode == "exact":
        out[0] = a
        for t in range(1, L):
            nxt = torch.logsumexp(a[:, :, None] + log_trans[None], 1) + lo[t]
            a = torch.where(mask[t], nxt, a)
            out[t] = a
        return out, torch.logsumexp(a, -1), torch.zeros(B, dtype=torch.bool, device=lo.device)
    smallest = torch.empty((L, B), dtype=lo.dtype, device=lo.device)
    smallest[0] = 1.0
    if not scaled:
        out[0] = a
    for t in range(1, L):
        m = _floor(a.amax(-1, keepdim=True))
        e = (a - m).exp()
        if scaled:
            out[t - 1] = e
        q = e @ trans
        smallest[t] = q.amin(-1)
        a = torch.where(mask[t], torch.log(q) + m + lo[t], a)
        if not scaled:
            out[t] = a
    if scaled:
        out[L - 1] = (a - _floor(a.amax(-1, keepdim=True))).exp()
    return out, torch.logsumexp(a, -1), _risky(smallest, mask[..., 0], lo.dtype)


def _risky(smallest: Tensor, mask: Tensor, dtype) -> Tensor:
    finfo = torch.finfo(dtype)
    return ((smallest < finfo.tiny / finfo.eps) & mask).any(0)


def _backward_tm(log_trans, lo, lengths, mode: str = "log"):
    """Time-major backward pass, modes as in :func:`_forward_tm`.

    ``"log"`` and ``"exact"`` return ``(log_beta, risky)``; ``"scaled"`` returns
    ``(eb, r, risky)`` with ``eb[t] = exp(lo_{t+1} + log_beta_{t+1} - max)`` (0 at ``L - 1``,
    garbage past a sequence's end) and ``r[t]`` proportional to ``beta_t`` (``A @ eb[t]``,
    exactly 1 from the last real position on).
    """
    L, B, K = lo.shape
    mask = length_mask(lengths, L).T[..., None]
    no_risk = torch.zeros(B, dtype=torch.bool, device=lo.device)
    b = torch.zeros_like(lo[0])
    zero = torch.zeros_like(b)
    if mode == "exact":
        lb = torch.empty_like(lo)
        lb[L - 1] = 0.0
        for t in range(L - 2, -1, -1):
            nxt = torch.logsumexp(log_trans[None] + (lo[t + 1] + b)[:, None, :], 2)
            b = torch.where(mask[t + 1], nxt, zero)
            lb[t] = b
        return lb, no_risk
    trans_t = log_trans.exp().T
    scaled = mode == "scaled"
    eb = torch.empty_like(lo) if scaled else None
    r = torch.empty_like(lo)  # A @ exp(v - max): kept in both modes for the risk check
    r[L - 1] = 1.0
    if scaled:
        eb[L - 1] = 0.0
    else:
        lb = torch.empty_like(lo)
        lb[L - 1] = 0.0
    for t in range(L - 2, -1, -1):
        v = lo[t + 1] + b
        m = _floor(v.amax(-1, keepdim=True))
        f = (v - m).exp()
        q = f @ trans_t
        r[t] = q
        if scaled:
            eb[t] = f
        b = torch.where(mask[t + 1], torch.log(q) + m, zero)
        if not scaled:
            lb[t] = b
    risky = (_risky(r[:-1].amin(-1), mask[1:, :, 0], lo.dtype) if L > 1 else no_risk)
    if not scaled:
        return lb, risky
    if L > 1:
        r[:-1] = torch.where(mask[1:], r[:-1], 1.0)
    return eb, r, risky


def _exact_tm(log_start, log_trans, lo, lengths, want_xi: bool):
    """Exact log-space posteriors (and summed pairwise posteriors) of a few sequences: the
    fallback where the fast recursions or the scaled products lose precision. Time-major."""
    L, B, K = lo.shape
    la, log_lik, _ = _forward_tm(log_start, log_trans, lo, lengths, mode="exact")
    lb, _ = _backward_tm(log_trans, lo, lengths, mode="exact")
    mask = length_mask(lengths, L).T
    gamma = torch.softmax(la + lb, -1) * mask[..., None]
    xi = None
    if want_xi and L > 1:
        lx = la[:-1, :, :, None] + log_trans + (lo[1:] + lb[1:])[:, :, None, :]
        lx = lx - torch.logsumexp(lx.reshape(L - 1, B, -1), -1)[..., None, None]
        has_next = length_mask(lengths - 1, L).T[:-1]
        xi = (lx.exp() * has_next[..., None, None]).sum((0, 1))
    return gamma, xi, log_lik


def _stats_tm(log_start, log_trans, lo, lengths, want_xi: bool):
    """Time-major posteriors ``(L, B, K)``, log-likelihoods and (optionally) the summed
    pairwise posteriors, from the scaled messages; sequences where a product underflows are
    redone exactly in log space."""
    L, B, K = lo.shape
    trans = log_trans.exp()
    ea, log_lik, risky_f = _forward_tm(log_start, log_trans, lo, lengths, mode="scaled")
    eb, r, risky_b = _backward_tm(log_trans, lo, lengths, mode="scaled")
    mask = length_mask(lengths, L).T
    finfo = torch.finfo(lo.dtype)
    tiny = finfo.tiny / finfo.eps
    xi = None
    redo = risky_f | risky_b
    if want_xi:
        xi = torch.zeros_like(trans)
        if L > 1:
            # xi_t(j, k) = ea_t(j) A(j, k) eb_t(k) / normaliser, summed over all (t, b) at once
            has_next = length_mask(lengths - 1, L).T
            ea2, eb2 = ea.reshape(-1, K), eb.reshape(-1, K)
            q = ea2 @ trans
            denom = q.mul_(eb2).sum(-1).reshape(L, B)
            redo |= ((denom < tiny) & has_next).any(0)
            w = torch.where(has_next & ~redo[None], 1.0 / denom.clamp_min(tiny), 0.0)
            xi = trans * (torch.mul(ea2, w.reshape(-1, 1), out=q).T @ eb2)
    g = ea.mul_(r)  # the scaled messages are not needed any more
    s = g.sum(-1, keepdim=True)
    redo |= ((s[..., 0] < tiny) & mask).any(0)
    g.div_(s.clamp_min(tiny)).mul_(mask[..., None])
    if bool(redo.any()):
        idx = redo.nonzero().flatten()
        g_ex, xi_ex, ll_ex = _exact_tm(log_start, log_trans, lo[:, idx], lengths[idx], want_xi)
        g[:, idx] = g_ex
        log_lik[idx] = ll_ex
        if xi_ex is not None:
            xi = xi + xi_ex
    return g, log_lik, xi


def posteriors(log_start: Tensor, log_trans: Tensor, log_obs: Tensor, lengths: Tensor,
               time_major: bool = False) -> tuple[Tensor, Tensor]:
    """Posterior state marginals.

    With ``time_major=True`` ``log_obs`` is ``(L, B, K)`` and so is ``gamma`` (the layout the
    kernels use internally: it saves two copies).

    Returns
    -------
    gamma : (B, L, K)
        ``p(s_t = k | x)``; rows sum to 1 at real positions and are 0 at the padding.
    log_lik : (B,)
    """
    lo = _standard(log_obs) if time_major else _time_major(log_obs)
    g, log_lik, _ = _stats_tm(log_start, log_trans, lo, lengths, want_xi=False)
    return (g if time_major else g.transpose(0, 1).contiguous()), log_lik


@dataclass(frozen=True)
class BaumWelchStats:
    """Expected sufficient statistics of one E-step over a batch (sums over its sequences).

    Attributes
    ----------
    log_lik : (B,)
        Forward log-likelihood of each sequence under the parameters used.
    gamma : (B, L, K), or (L, B, K) when computed with ``time_major=True``
        Posterior marginals (0 at padding); emission statistics are accumulated from it.
    start : (K,)
        Expected count of each state at the first position.
    trans : (K, K)
        Expected number of ``j -> k`` transitions.
    end : (K,)
        Expected count of each state at the last real position.
    """

    log_lik: Tensor
    gamma: Tensor
    start: Tensor
    trans: Tensor
    end: Tensor


def baum_welch_stats(log_start: Tensor, log_trans: Tensor, log_obs: Tensor,
                     lengths: Tensor, time_major: bool = False) -> BaumWelchStats:
    """E-step of Baum-Welch: posterior marginals and expected transition counts.

    The pairwise posterior ``xi_t(j, k) = p(s_t = j, s_{t+1} = k | x)`` is formed from the
    scaled forward and backward messages and normalised per position (it sums to 1 over
    ``(j, k)`` at every real step), so its sum over positions needs no ``(B, L, K, K)`` tensor:
    it is one ``(K, B*L) @ (B*L, K)`` product times ``A``. Sequences where a scaled product
    underflows (forward and backward evidence at odds by more than the float range) are
    recomputed exactly in log space. Arguments as in :func:`forward`; ``time_major`` as in
    :func:`posteriors`.
    """
    lo = _standard(log_obs) if time_major else _time_major(log_obs)
    L, B, K = lo.shape
    g, log_lik, xi = _stats_tm(log_start, log_trans, lo, lengths, want_xi=True)
    end = g[lengths - 1, torch.arange(B, device=lengths.device)].sum(0)
    return BaumWelchStats(log_lik=log_lik,
                          gamma=g if time_major else g.transpose(0, 1).contiguous(),
                          start=g[0].sum(0), trans=xi, end=end)


def viterbi(log_start: Tensor, log_trans: Tensor, log_obs: Tensor,
            lengths: Tensor) -> tuple[Tensor, Tensor]:
    """Most probable state path of each sequence (max-product in log space).

    Returns
    -------
    paths : (B, L) int64
        Viterbi states, ``-1`` at padded positions.
    log_prob : (B,)
        ``log p(x, s*)`` of the returned path.
    """
    B, L, K = log_obs.shape
    lo = _time_major(log_obs)
    mask = length_mask(lengths, L)
    mask_t = mask.T[..., None]
    ident = torch.arange(K, device=log_obs.device).expand(B, K)
    back = torch.empty((L, B, K), dtype=torch.int64, device=log_obs.device)
    back[0] = ident
    d = log_start[None, :] + lo[0]
    for t in range(1, L):
        best, arg = (d[:, :, None] + log_trans[None]).max(1)
        d = torch.where(mask_t[t], best + lo[t], d)
        back[t] = torch.where(mask_t[t], arg, ident)
    log_prob, state = d.max(-1)
    paths = torch.empty((L, B), dtype=torch.int64, device=log_obs.device)
    paths[L - 1] = state
    for t in range(L - 1, 0, -1):
        state = back[t].gather(1, state[:, None]).squeeze(1)
        paths[t - 1] = state
    return torch.where(mask, paths.T, -1), log_prob
