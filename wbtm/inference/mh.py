"""Metropolis-Hastings updates of the stick-breaking vectors v_d (docs/design.md,
*Metropolis-Hastings for v*).

Target per video: N(v | mu, Sigma) * prod_k pi1_k(v1)^n1_k * prod_p pi2_p(v2)^n2_p (given the
topic counts). Both kernels propose the whole vector and accept or reject it once, so they are
exact for any Sigma; all videos are updated at once.

Pure tensor functions with an explicit ``torch.Generator``; no config, no logging, no I/O.
Shapes: V videos, D = (K - 1) + (P - 1), K action-topics, P object-topics.
"""

from __future__ import annotations

import math

import torch

from wbtm.inference.stickbreak import stick_loglik

__all__ = ["v_loglik", "gaussian_logpdf", "mh_independence", "mh_random_walk"]


def v_loglik(v: torch.Tensor, n1: torch.Tensor, n2: torch.Tensor | None) -> torch.Tensor:
    """Multinomial log-likelihood of the topic counts given v (V, D) -> (V,)."""
    k1 = n1.shape[-1] - 1
    ll = stick_loglik(v[..., :k1], n1)
    if n2 is not None:
        ll = ll + stick_loglik(v[..., k1:], n2)
    return ll


def gaussian_logpdf(v: torch.Tensor, mu: torch.Tensor, chol: torch.Tensor) -> torch.Tensor:
    """log N(v | mu, L L^T) for rows of v (V, D) -> (V,)."""
    d = (v - mu).T
    sol = torch.linalg.solve_triangular(chol, d, upper=False)
    D = v.shape[-1]
    return (-0.5 * (sol * sol).sum(0) - torch.log(torch.diagonal(chol)).sum()
            - 0.5 * D * math.log(2 * math.pi))


def mh_independence(v: torch.Tensor, n1: torch.Tensor, n2: torch.Tensor | None,
                    mu: torch.Tensor, chol: torch.Tensor, generator: torch.Generator
                    ) -> tuple[torch.Tensor, torch.Tensor]:
    """One independence-sampler step, proposal N(mu, Sigma) (the paper's sampler).

    Returns
    -------
    v_new : (V, D), accepted : (V,) bool
    """
    eps = torch.randn(v.shape, dtype=v.dtype, device=v.device, generator=generator)
    prop = mu + eps @ chol.T
    log_a = v_loglik(prop, n1, n2) - v_loglik(v, n1, n2)
    u = torch.rand(v.shape[0], dtype=v.dtype, device=v.device, generator=generator)
    acc = torch.log(u) < log_a
    return torch.where(acc[:, None], prop, v), acc


def mh_random_walk(v: torch.Tensor, n1: torch.Tensor, n2: torch.Tensor | None,
                   mu: torch.Tensor, chol: torch.Tensor, scale: float,
                   generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """One random-walk step, proposal N(v, (scale^2 / D) Sigma) (symmetric).

    Returns
    -------
    v_new : (V, D), accepted : (V,) bool
    """
    D = v.shape[-1]
    eps = torch.randn(v.shape, dtype=v.dtype, device=v.device, generator=generator)
    prop = v + (scale / math.sqrt(D)) * (eps @ chol.T)
    log_a = (v_loglik(prop, n1, n2) + gaussian_logpdf(prop, mu, chol)
             - v_loglik(v, n1, n2) - gaussian_logpdf(v, mu, chol))
    u = torch.rand(v.shape[0], dtype=v.dtype, device=v.device, generator=generator)
    acc = torch.log(u) < log_a
    return torch.where(acc[:, None], prop, v), acc
