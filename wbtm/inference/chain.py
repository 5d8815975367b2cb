"""The sticky topic chains (action-topics; in WBTM also object-topics, given the action-topics):
forward filtering and backward sampling of each video's whole topic sequence, batched over
padded videos, and the switch statistics of a chain.

The chain (a hidden topic Markov model, Gruber, Rosen-Zvi and Weiss, AISTATS 2007): the first
clip of video d draws its topic from pi_d; every later clip keeps the previous clip's topic with
probability 1 - eps, else draws a fresh one from pi_d (which may be the same topic again):

    p(z_n = k | z_{n-1} = j) = (1 - eps) [k = j] + eps pi_dk.

The transition matrix is a rank-one update of the identity, so one forward step costs O(K)
per video instead of O(K^2). With learned transitions (``trans``), a fresh draw comes from pi_d
with probability lam and otherwise from row j of a K x K transition matrix A shared by all
videos:

    p(z_n = k | z_{n-1} = j) = (1 - eps) [k = j] + eps (lam pi_dk + (1 - lam) A_jk),

one (V, K) x (K, K) product per step. Given a per-clip emission log-likelihood ``log_emit``
(V, C, K), :func:`forward` filters and :func:`backward_sample` draws the whole sequence exactly from
p(z | emissions, pi, eps). Switch indicators (was clip n a fresh draw, and from where?) are
not kept in the state: :func:`fresh_counts` (or :func:`source_counts` with learned transitions)
draws them given z when pi or eps is updated (data augmentation), so pi_d, eps, lam and A have
their usual conjugate (or MH) updates from counts of fresh draws.

Pure tensor functions with explicit generators; no config, no logging, no I/O. The filter is
the scaled forward algorithm (each clip's emissions divided by their maximum and the filter
renormalised, which is exact); a video whose normaliser would underflow is filtered again in log
space, so no video length or emission range underflows.
Shapes: V videos, C clips (padded), K action-topics; the filter and the sampler are time-major
((C, V, K): each step reads and writes contiguous memory), the switch statistics video-major.
"""

from __future__ import annotations

import torch

__all__ = ["Transitions", "forward", "backward_sample", "transition_counts", "fresh_counts",
           "source_counts", "chain_loglik", "sample_switch_prob", "sample_transitions"]


Transitions = tuple[torch.Tensor, torch.Tensor]  # (lam 0-d, A (K, K) row-stochastic): see above


def forward(log_emit: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
            mask: torch.Tensor, trans: Transitions | None = None
            ) -> tuple[torch.Tensor, torch.Tensor]:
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
    trans : (lam, A), optional
        Learned transitions: a fresh draw comes from pi_d with probability lam, else from
        A[z_{n-1}]. None: always from pi_d (lam = 1).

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
    stay = 1.0 - e
    norm = torch.empty(C, V, 1, dtype=dt, device=alpha.device)
    pred = torch.empty(V, K, dtype=dt, device=alpha.device)
    if trans is None:
        fresh = e * pi                                                 # eps pi (V, K)
    else:  # alpha[n - 1] sums to 1: eps lam pi + alpha[n - 1] @ ((1 - eps) I + eps (1 - lam) A)
        lam, A = trans[0].to(dt), trans[1].to(dt)
        fresh = e * lam * pi
        move = e * (1.0 - lam) * A + stay * torch.eye(K, dtype=dt, device=alpha.device)
    for n in range(C):  # alpha[n] holds the emissions until it is overwritten by the filter
        a = alpha[n]
        if n == 0:
            a.mul_(pi)
        elif trans is None:
            a.mul_(torch.addcmul(fresh, alpha[n - 1], stay, out=pred))
        else:
            a.mul_(torch.addmm(fresh, alpha[n - 1], move, out=pred))
        torch.sum(a, -1, keepdim=True, out=norm[n])
        a.div_(norm[n])
    norm = norm.squeeze(-1)
    log_z = ((torch.log(norm) + top.squeeze(-1)) * mask).sum(0)
    bad = ~((norm > torch.finfo(dt).tiny * 1e20) | ~mask).all(0)
    if bool(bad.any()):
        la, lz = _forward_log(log_emit[:, bad], log_pi[bad], e, mask[:, bad], trans)
        alpha[:, bad], log_z[bad] = la.exp(), lz
    return alpha, log_z


def _forward_log(log_emit, log_pi, eps, mask, trans=None):
    """The same filter in log space (the underflow fallback of :func:`forward`)."""
    log_eps, log_stay = torch.log(eps), torch.log1p(-eps)
    if trans is not None:
        lam = trans[0].to(log_emit.dtype)
        log_fresh = log_pi + log_eps + torch.log(lam)
        log_move = torch.log(trans[1].to(log_emit.dtype)) + log_eps + torch.log1p(-lam)
    out = torch.empty_like(log_emit)
    log_z = torch.zeros(log_emit.shape[1], dtype=log_emit.dtype, device=log_emit.device)
    prev = log_pi
    for n in range(log_emit.shape[0]):
        if n == 0:
            pred = log_pi
        elif trans is None:
            pred = torch.logaddexp(prev + log_stay, log_pi + log_eps)
        else:
            moved = torch.logsumexp(prev[:, :, None] + log_move[None], 1)
            pred = torch.logaddexp(torch.logaddexp(prev + log_stay, log_fresh), moved)
        a = torch.where(mask[n, :, None], log_emit[n], 0.0) + pred
        c = torch.logsumexp(a, -1, keepdim=True)
        a = a - c
        out[n] = a
        log_z += torch.where(mask[n], c.squeeze(-1), torch.zeros_like(log_z))
        prev = a
    return out, log_z


def backward_sample(alpha: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
                    n_clips: torch.Tensor, u: torch.Tensor,
                    trans: Transitions | None = None) -> torch.Tensor:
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
    trans : (lam, A), optional
        Learned transitions (:func:`forward`): then every step draws z_n from
        alpha_n(k) ((1 - eps) [k = j] + eps (lam pi_j + (1 - lam) A_kj)) by inverse CDF with
        the clip's first uniform.

    Returns
    -------
    (C, V) int64, 0 in padding.
    """
    if trans is not None:
        return _backward_sample_moves(alpha, log_pi, eps, n_clips, u, trans)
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


def _backward_sample_moves(alpha, log_pi, eps, n_clips, u, trans):
    """:func:`backward_sample` with learned transitions: one inverse-CDF draw per step."""
    C, V, K = alpha.shape
    dt = alpha.dtype
    e = eps.to(dt)
    lam, A = trans[0].to(dt), trans[1].to(dt)
    move_t = (e * (1.0 - lam) * A).T.contiguous()                     # [j, k] = eps (1-lam) A_kj
    eps_pi = e * lam * log_pi.exp()                                    # (V, K)
    stay = 1.0 - e
    pos = torch.arange(C, device=alpha.device)[:, None]
    inside = pos < (n_clips - 1)[None]
    real = pos < n_clips[None]
    arv = torch.arange(V, device=alpha.device)
    last = (n_clips - 1).clamp_min(0)
    z = torch.zeros(C, V, dtype=torch.int64, device=alpha.device)
    nxt = _inverse_cdf(alpha[last, arv], u[last, arv, 0])
    z[last, arv] = nxt
    w = torch.empty(V, K, dtype=dt, device=alpha.device)
    for n in range(C - 2, -1, -1):
        a = alpha[n]
        torch.add(move_t[nxt], eps_pi.gather(1, nxt[:, None]), out=w)  # p(z_{n+1} = j | k)
        w[arv, nxt] += stay
        zn = _inverse_cdf(w.mul_(a), u[n, :, 0])
        nxt = torch.where(inside[n], zn, nxt)
        z[n] = torch.where(inside[n], zn, z[n])
    return z.masked_fill_(~real, 0)


def _inverse_cdf(weights: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """(V,) draws from the rows of ``weights`` (V, K) >= 0, one uniform each."""
    c = torch.cumsum(weights, -1)
    return torch.searchsorted(c, (u.to(c.dtype) * c[:, -1]).contiguous()[:, None],
                              right=True).squeeze(-1).clamp_max(weights.shape[-1] - 1)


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


def source_counts(z: torch.Tensor, mask: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
                  trans: Transitions, generator: torch.Generator
                  ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The switch indicators given z under learned transitions, drawn per transition j -> k
    from (kept: (1 - eps) [k = j], fresh from pi_d: eps lam pi_dk, moved by A: eps (1 - lam)
    A_jk).

    Returns
    -------
    from_pi : (V, K) float64
        Draws from pi_d: each video's first clip and the fresh draws from pi_d.
    moves : (K, K) float64
        Transitions drawn from A, [j, k].
    n_pi : () float64
        Fresh draws from pi_d among the transitions (``from_pi`` less the first clips).
    """
    V, C = z.shape
    K = log_pi.shape[-1]
    dt = torch.float64
    j, k = z[:, :-1], z[:, 1:]
    real = mask[:, 1:]
    w_keep, w_pi, w_move = _source_weights(z, log_pi.to(dt), eps, trans)
    u = torch.rand(V, max(C - 1, 0), dtype=dt, device=z.device, generator=generator)
    u.mul_(w_keep + w_pi + w_move)
    is_pi = (u >= w_keep) & (u < w_keep + w_pi) & real
    is_move = (u >= w_keep + w_pi) & real
    from_pi = torch.zeros(V, K, dtype=dt, device=z.device)
    from_pi.scatter_add_(1, z[:, :1], mask[:, :1].to(dt))
    from_pi.scatter_add_(1, k, is_pi.to(dt))
    moves = torch.bincount((j * K + k)[is_move], minlength=K * K).to(dt).view(K, K)
    return from_pi, moves, is_pi.sum().to(dt)


def _source_weights(z: torch.Tensor, log_pi: torch.Tensor, eps: torch.Tensor,
                    trans: Transitions) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(V, C - 1) each: the joint weight of transition n -> n + 1 (j -> k) and its source, kept
    ((1 - eps) [k = j]), fresh from pi_d (eps lam pi_dk) or moved along A (eps (1 - lam) A_jk);
    their sum is p(z_{n+1} | z_n)."""
    dt = log_pi.dtype
    e, lam, A = eps.to(dt), trans[0].to(dt), trans[1].to(dt)
    j, k = z[:, :-1], z[:, 1:]
    return ((1.0 - e) * (j == k).to(dt), e * lam * log_pi.exp().gather(1, k),
            e * (1.0 - lam) * A[j, k])


def sample_transitions(moves: torch.Tensor, n_pi: torch.Tensor, prior: float, prior_a: float,
                       prior_b: float, generator: torch.Generator) -> Transitions:
    """(lam, A) given the switch indicators: each row of A ~ Dirichlet(prior + moves[j]),
    lam ~ Beta(a + fresh draws from pi_d, b + moves)."""
    g = torch._standard_gamma(moves + prior, generator=generator)
    A = g / g.sum(-1, keepdim=True)
    n_move = moves.sum()
    lam = sample_switch_prob(n_pi, n_pi + n_move, prior_a, prior_b, generator)
    return lam.to(moves.device), A


def chain_loglik(z: torch.Tensor, mask: torch.Tensor, log_pi: torch.Tensor,
                 eps: torch.Tensor, trans: Transitions | None = None) -> torch.Tensor:
    """log p(z | pi, eps) per video (V,), switch indicators summed out (``trans``: learned
    transitions, :func:`forward`)."""
    if trans is not None:
        w_keep, w_pi, w_move = _source_weights(z, log_pi, eps, trans)
        p = w_keep + w_pi + w_move
        return log_pi.gather(1, z[:, :1]).squeeze(1) + (torch.log(p) * mask[:, 1:]).sum(-1)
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
