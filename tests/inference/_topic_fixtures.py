"""Tiny random topic-model inputs shared by the kernel tests (built with wbtm's own types)."""

from __future__ import annotations

import math

import numpy as np
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference.state import Hyper, SamplerState, TimeTables
from wbtm.models.params import make_batch


def tiny_hyper(K=3, P=2, Nw=6, No=4, use_objects=True, use_time=True, use_correlation=True,
               normalise=True):
    return Hyper(n_action_topics=K, n_object_topics=P, n_human_words=Nw, n_object_words=No,
                 beta1=0.01, beta12=0.01, alpha=0.1, use_objects=use_objects,
                 use_correlation=use_correlation, use_time=use_time, time_pseudo_count=1.0,
                 time_var_floor=1e-4, time_normalise=normalise, sigma_reg=0.01,
                 mh_independence_steps=1, mh_random_walk_steps=1, mh_rw_scale=0.5)


def tiny_corpus(rng, lengths, Nw=6, No=4, missing_at=()):
    docs = []
    for d, c in enumerate(lengths):
        t = np.sort(rng.uniform(0.02, 0.98, size=c))
        ow = rng.integers(0, No, size=c)
        for (dd, n) in missing_at:
            if dd == d:
                ow[n] = MISSING_WORD
        docs.append(Document(name=f"v{d}", human_words=rng.integers(0, Nw, size=c),
                             timestamps=t, object_words=ow))
    return Corpus(documents=tuple(docs), n_human_words=Nw, n_object_words=No)


def random_tables(rng, K, scale=1.0):
    b = rng.uniform(0.1, 0.9, size=(K, K))
    mp = rng.uniform(0.0, 0.6, size=(K, K))
    mn = -rng.uniform(0.0, 0.6, size=(K, K))
    vp = rng.uniform(0.02, 0.2, size=(K, K)) * scale
    vn = rng.uniform(0.02, 0.2, size=(K, K)) * scale
    f = lambda a: torch.tensor(a, dtype=torch.float64)  # noqa: E731
    return TimeTables(log_after=f(np.log(b)), log_before=f(np.log1p(-b)), mean_pos=f(mp),
                      var_pos=f(vp), mean_neg=f(mn), var_neg=f(vn))


def random_state(rng, hyper, batch, tables=None):
    V, C = batch.n_videos, batch.n_positions
    K, P = hyper.n_action_topics, hyper.n_object_topics
    f = lambda a: torch.tensor(a, dtype=torch.float64)  # noqa: E731
    pi1 = rng.dirichlet(np.ones(K), size=V)
    pi2 = rng.dirichlet(np.ones(P), size=V)
    phi1 = rng.dirichlet(np.ones(hyper.n_human_words), size=K)
    phi12 = rng.dirichlet(np.ones(hyper.n_object_words), size=(K, P))
    z1 = torch.tensor(rng.integers(0, K, size=(V, C))) * batch.mask
    z2 = torch.where(batch.has_object, torch.tensor(rng.integers(0, P, size=(V, C))),
                     torch.full((V, C), -1))
    return SamplerState(z1=z1, z2=z2, log_pi1=f(np.log(pi1)), log_phi1=f(np.log(phi1)),
                        log_pi2=f(np.log(pi2)), log_phi12=f(np.log(phi12)),
                        time=tables if tables is not None else random_tables(rng, K))


def batch_of(corpus, hyper, weight=1.0, mode="constant"):
    return make_batch(corpus, hyper.use_objects, weight, mode)


def _log_norm_cdf(x):
    return math.log(0.5 * math.erfc(-x / math.sqrt(2.0)))


def brute_log_omega(t, a, b, after, tab, normalise):
    """log Omega(t | theta[a, b]) written out with math, entry by entry."""
    if after:
        m, v, lb = (float(tab.mean_pos[a, b]), float(tab.var_pos[a, b]),
                    float(tab.log_after[a, b]))
        lz = _log_norm_cdf(m / math.sqrt(v)) if normalise else 0.0
    else:
        m, v, lb = (float(tab.mean_neg[a, b]), float(tab.var_neg[a, b]),
                    float(tab.log_before[a, b]))
        lz = _log_norm_cdf(-m / math.sqrt(v)) if normalise else 0.0
    return lb - 0.5 * math.log(2 * math.pi * v) - 0.5 * (t - m) ** 2 / v - lz
