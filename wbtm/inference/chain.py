"""The sticky topic chains (action-topics; in WBTM also object-topics, given the action-topics):
forward filtering and backward sampling of each video's whole topic sequence, batched over
padded videos, and the switch statistics of a chain.

The chain (a hidden topic Markov model, Gruber, Rosen-Zvi and Weiss, AISTATS 2007): the first
clip of video d draws its topic from pi_d; every later clip keeps the previous clip's topic with
probability 1 - eps, else draws a fresh one from pi_d (which may be the same topic again):

    p(z_n = k | z_{n-1} = j) = (1 - eps) [k = j] + eps pi_dk.

The transition matrix is a rank-one update of the identity, so one forward step costs O(K)
per video instead of O(K^2). Given a per-clip emission log-likelihood ``log_emit`` (V, C, K),
:func:`forward` filters and :func:`backward_sample` draws the whole sequence exactly from
p(z | emissions, pi, eps). Switch indicators (was clip n a fresh draw?) are not kept in the
state: :func:`fresh_counts` draws them given z when pi or eps is updated (data augmentation),
so pi_d and eps have their usual conjugate (or MH) updates from counts of fresh draws.

Pure tensor functions with explicit generators; no config, no logging, no I/O. The filter is
the scaled forward algorithm (each clip's emissions divided by their maximum and the filter
renormalised, which is exact); a video whose normaliser would underflow is filtered again in log
space, so no video length or emission range underflows.
Shapes: V videos, C clips (padded), K action-topics; the filter and the sampler are time-major
((C, V, K): each step reads and writes contiguous memory), the switch statistics video-major.
"""

from __future__ import annotations

import torch

__all__ = ["forward", "backward_sample", "transition_counts", "fresh_counts",
           "chain_loglik", "sample_switch_prob"]


def forward(log_emit: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
            mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Forward filtering of every video at once, time-major.

    Each step is computed in probability space, the emissions of a clip scaled by their maximum
    and the filter renormalised (exact: the scale factors only add to ``log_z``); a video whose
    normaliser would underflow is filtered again in log space.

    Parameters
    ----------
    log_emit : (C, V, K)
        Emission log-likelihood of each clip under each topic (any additive constant per clip);
        time-major, so that every step reads and writes contiguous memory.
    log_pi : (V, K)
        log pi_d.
    eps : scalar tensor in (0, 1]
        Switch probability (1: clips independent given pi_d).
    mask : (C, V) bool
        Real clips (each video's clips first, padding after).

    Returns
    -------
    alpha : (C, V, K)
        p(z_n = k | emissions of clips 0..n), normalised per clip. Past a video's end the rows
        are the chain's predictions without emissions (finite, not used by the sampler).
    log_z : (V,)
        log of the emissions' marginal likelihood sum_z p(z | pi, eps) prod_n emit_n(z_n).
    """
    C, V, K = log_emit.shape
    dt = log_emit.dtype
    pad = ~mask[..., None]
    top = log_emit.amax(-1, keepdim=True).masked_fill_(pad, 0.0)
    alpha = (log_emit - top).contiguous().masked_fill_(pad, 0.0).exp_()  # emissions, max 1
    e = eps.to(dt)
    pi = log_pi.exp()
    fresh = e * pi                                                     # eps pi (V, K)
    stay = 1.0 - e
    norm = torch.empty(C, V, 1, dtype=dt, device=alpha.device)
    pred = torch.empty(V, K, dtype=dt, device=alpha.device)
    for n in range(C):  # alpha[n] holds the emissions until it is overwritten by the filter
        a = alpha[n]
        a.mul_(pi if n == 0 else torch.addcmul(fresh, alpha[n - 1], stay, out=pred))
        torch.sum(a, -1, keepdim=True, out=norm[n])
        a.div_(norm[n])
    norm = norm.squeeze(-1)
    log_z = ((torch.log(norm) + top.squeeze(-1)) * mask).sum(0)
    bad = ~((norm > torch.finfo(dt).tiny * 1e20) | ~mask).all(0)
    if bool(bad.any()):
        la, lz = _forward_log(log_emit[:, bad], log_pi[bad], e, mask[:, bad])
        alpha[:, bad], log_z[bad] = la.exp(), lz
    return alpha, log_z


def _forward_log(log_emit, log_pi, eps, mask):
    """The same filter in log space (the underflow fallback of :func:`forward`)."""
    log_eps, log_stay = torch.log(eps), torch.log1p(-eps)
    out = torch.empty_like(log_emit)
    log_z = torch.zeros(log_emit.shape[1], dtype=log_emit.dtype, device=log_emit.device)
    prev = log_pi
    for n in range(log_emit.shape[0]):
        pred = log_pi if n == 0 else torch.logaddexp(prev + log_stay, log_pi + log_eps)
        a = torch.where(mask[n, :, None], log_emit[n], 0.0) + pred
        c = torch.logsumexp(a, -1, keepdim=True)
        a = a - c
        out[n] = a
        log_z += torch.where(mask[n], c.squeeze(-1), torch.zeros_like(log_z))
        prev = a
    return out, log_z


def backward_sample(alpha: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
                    n_clips: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """Backward sampling: z_{L-1} ~ alpha_{L-1}, then z_n ~ alpha_n(k) p(z_{n+1} | k).

    Given z_{n+1} = j, p(z_n = k | .) ~ alpha_n(k) (eps pi_j + (1 - eps) [k = j]): a mixture
    that keeps j with probability (1 - eps) alpha_n(j) / ((1 - eps) alpha_n(j) + eps pi_j)
    and otherwise draws from alpha_n. The draws from every alpha_n are made at once up front,
    so the backward loop only chooses between them.

    Parameters
    ----------
    alpha : (C, V, K) from :func:`forward`.
    log_pi : (V, K)
    eps : scalar tensor
    n_clips : (V,) int64, each video's length L (>= 1).
    u : (C, V, 2) uniforms, two per clip (any strides).

    Returns
    -------
    (C, V) int64, 0 in padding.
    """
    C, V, K = alpha.shape
    dt = alpha.dtype
    e = eps.to(dt)
    cum = torch.cumsum(alpha, -1)
    fresh = torch.searchsorted(cum, (u[..., 0].to(dt) * cum[..., -1]).contiguous()[..., None],
                               right=True).squeeze(-1).clamp_max(K - 1)   # (C, V)
    del cum
    flat = alpha.reshape(C, V * K)
    row = torch.arange(V, device=alpha.device) * K
    eps_pi = (e * log_pi.exp()).view(-1)
    pos = torch.arange(C, device=alpha.device)[:, None]
    inside = pos < (n_clips - 1)[None]                                 # a later clip exists
    real = pos < n_clips[None]
    z = torch.empty(C, V, dtype=torch.int64, device=alpha.device)
    nxt = fresh.gather(0, (n_clips - 1).clamp_min(0)[None]).squeeze(0)
    stay = 1.0 - e
    for n in range(C - 1, -1, -1):
        j = row + nxt
        a_j = flat[n].take(j) * stay
        keep = (u[n, :, 1] * (a_j + eps_pi.take(j)) < a_j) & inside[n]
        zn = torch.where(keep, nxt, fresh[n])
        z[n] = zn
        nxt = torch.where(real[n], zn, nxt)
    return z.masked_fill_(~real, 0)


def transition_counts(z: torch.Tensor, mask: torch.Tensor, n_topics: int
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """Per video and topic: ``jumps`` (the first clip, and clips whose topic differs from the
    previous one: certainly fresh draws) and ``stays`` (clips that keep the previous topic).

    Returns
    -------
    jumps, stays : (V, K) float64
    """
    V, C = z.shape
    dt = torch.float64
    first = torch.zeros(V, C, dtype=torch.bool, device=z.device)
    first[:, 0] = True
    same = torch.zeros_like(first)
    same[:, 1:] = z[:, 1:] == z[:, :-1]
    real = mask
    jumps = torch.zeros(V, n_topics, dtype=dt, device=z.device)
    stays = torch.zeros_like(jumps)
    jumps.scatter_add_(1, z, (real & (first | ~same)).to(dt))
    stays.scatter_add_(1, z, (real & ~first & same).to(dt))
    return jumps, stays


def fresh_counts(stays: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
                 generator: torch.Generator) -> torch.Tensor:
    """How many of the ``stays`` (V, K) were fresh draws that landed on the same topic:
    Binomial(stays_k, eps pi_k / (1 - eps + eps pi_k)) (the switch indicators given z; ``eps``
    a scalar or broadcastable to (V, K))."""
    e = eps.to(stays.dtype)
    pi = log_pi.exp()
    p = (e * pi / (1.0 - e + e * pi)).clamp(0.0, 1.0)
    return torch.binomial(stays, p, generator=generator)


def chain_loglik(z: torch.Tensor, mask: torch.Tensor, log_pi: torch.Tensor,
                 eps: torch.Tensor) -> torch.Tensor:
    """log p(z | pi, eps) per video (V,), switch indicators summed out."""
    jumps, stays = transition_counts(z, mask, log_pi.shape[-1])
    e = eps.to(log_pi.dtype)
    V, C = z.shape
    n_jump_transitions = jumps.sum(-1) - mask[:, 0].to(log_pi.dtype)
    stay_term = (stays * torch.log((1.0 - e) + e * log_pi.exp())).sum(-1)
    return (jumps * log_pi).sum(-1) + n_jump_transitions * torch.log(e) + stay_term


def sample_switch_prob(n_fresh: torch.Tensor, n_transitions: torch.Tensor, prior_a: float,
                       prior_b: float, generator: torch.Generator) -> torch.Tensor:
    """eps | switches ~ Beta(a + fresh draws, b + transitions that kept the topic)
    (``n_fresh`` and ``n_transitions`` count transitions only, not first clips; elementwise
    over tensors of any shape, 0-d for the model's one eps)."""
    f = torch.as_tensor(n_fresh, dtype=torch.float64)
    n = torch.as_tensor(n_transitions, dtype=torch.float64)
    ga = torch._standard_gamma(prior_a + f, generator=generator)
    gb = torch._standard_gamma(prior_b + (n - f), generator=generator)
    return ga / (ga + gb)
