"""Logistic stick-breaking between v_d (R^(K-1)) and pi_d (the K-simplex), in log space.

pi_k = sigmoid(v_k) prod_{j<k} sigmoid(-v_j) for k < K, pi_K = prod_{j<K} sigmoid(-v_j)
(docs/design.md, *The model*). Pure tensor functions; no sampling, no config.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["log_stick_breaking", "inverse_stick_breaking", "stick_loglik"]


def log_stick_breaking(v: torch.Tensor) -> torch.Tensor:
    """log pi from v.

    Parameters
    ----------
    v : (..., K-1) float

    Returns
    -------
    (..., K) float: log pi, each row log-sums to 0.
    """
    ls_pos = F.logsigmoid(v)
    ls_neg = F.logsigmoid(-v)
    rest = torch.cumsum(ls_neg, dim=-1)
    prev = torch.cat([torch.zeros_like(rest[..., :1]), rest[..., :-1]], dim=-1)
    return torch.cat([ls_pos + prev, rest[..., -1:]], dim=-1)


def inverse_stick_breaking(pi: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    """v from pi: v_k = logit(pi_k / (1 - sum_{j<k} pi_j)), clipped to (eps, 1 - eps).

    Parameters
    ----------
    pi : (..., K) float, rows sum to 1 (strictly positive entries recommended).

    Returns
    -------
    (..., K-1) float
    """
    remaining = 1.0 - torch.cumsum(pi, dim=-1) + pi
    frac = (pi[..., :-1] / remaining[..., :-1].clamp_min(eps)).clamp(eps, 1.0 - eps)
    return torch.logit(frac)


def stick_loglik(v: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    """sum_k counts_k log pi_k(v) (the multinomial likelihood of topic counts, up to a constant).

    Parameters
    ----------
    v : (..., K-1), counts : (..., K) broadcastable.

    Returns
    -------
    (...) float
    """
    return (log_stick_breaking(v) * counts).sum(-1)
