"""Counts, Dirichlet draws and moment estimates of the topic models (the "accumulate
statistics" and "update from statistics" halves of a sweep).

Pure tensor functions; random draws take an explicit ``torch.Generator``. No config, no logging,
no I/O. Shapes: V videos, C clips, K action-topics, P object-topics, Nw / No vocabularies.
"""

from __future__ import annotations

import torch

__all__ = ["log_dirichlet", "word_counts", "topic_counts", "gaussian_moments", "log_mean_dirichlet"]


def log_dirichlet(concentration: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """log of a Dirichlet draw along the last axis, exact and underflow-free for small
    concentrations: log G = log Gamma(a + 1) + log(U) / a  (G ~ Gamma(a)), then normalised.

    Parameters
    ----------
    concentration : (..., N) float64, > 0

    Returns
    -------
    (..., N) float64, logsumexp over the last axis = 0.
    """
    a = concentration
    g = torch._standard_gamma(a + 1.0, generator=generator)
    u = torch.rand(a.shape, dtype=a.dtype, device=a.device, generator=generator)
    logg = torch.log(g) + torch.log(u) / a
    return logg - torch.logsumexp(logg, dim=-1, keepdim=True)


def log_mean_dirichlet(counts: torch.Tensor, prior: float) -> torch.Tensor:
    """log of the posterior mean (counts + prior) / sum along the last axis."""
    c = counts + prior
    return torch.log(c) - torch.log(c.sum(-1, keepdim=True))


def word_counts(human: torch.Tensor, objects: torch.Tensor, mask: torch.Tensor,
                has_object: torch.Tensor, z1: torch.Tensor, z2: torch.Tensor, n_topics: int,
                n_object_topics: int, n_human_words: int, n_object_words: int
                ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """N1 (K, Nw): human-words per action-topic; N12 (K, P, No): object-words per topic pair
    (None when ``n_object_words`` is 0). float64."""
    K, P, Nw, No = n_topics, n_object_topics, n_human_words, n_object_words
    n1 = _bincount_where(torch.add(human, z1, alpha=Nw), mask, K * Nw).reshape(K, Nw)
    if No == 0 or P == 0:
        return n1, None
    n12 = _bincount_where((z1 * P + z2.clamp_min(0)) * No + objects, has_object, K * P * No)
    return n1, n12.reshape(K, P, No)


def _bincount_where(idx: torch.Tensor, keep: torch.Tensor, n: int) -> torch.Tensor:
    """float64 counts of ``idx[keep]`` in [0, n): the dropped entries go to an extra bin
    (cheaper than gathering the kept ones; ``idx`` may be overwritten)."""
    if not bool(keep.all()):
        idx = idx.masked_fill_(~keep, n)
    return torch.bincount(idx.reshape(-1), minlength=n + 1)[:n].to(torch.float64)


def topic_counts(z: torch.Tensor, valid: torch.Tensor, n_topics: int) -> torch.Tensor:
    """(V, K) float64: how many valid clips of each video have each topic (``z`` in [0, K)
    wherever ``valid``)."""
    V = z.shape[0]
    offset = torch.arange(V, device=z.device)[:, None] * n_topics
    return _bincount_where(z + offset, valid, V * n_topics).view(V, n_topics)


def gaussian_moments(v: torch.Tensor, reg: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Sample mean and covariance of the rows of ``v`` (V, D), plus ``reg`` on the diagonal
    (positive definite for any V >= 1 when reg > 0)."""
    mu = v.mean(0)
    d = v - mu
    cov = d.T @ d / max(1, v.shape[0] - 1)
    cov = 0.5 * (cov + cov.T)
    return mu, cov + reg * torch.eye(v.shape[1], dtype=v.dtype, device=v.device)
