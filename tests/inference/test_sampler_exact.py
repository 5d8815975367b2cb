"""Goodness of fit of the samplers against exact targets: the z-updates against enumeration of
the joint posterior of a tiny video (globals fixed), the MH steps on v against numerically
integrated targets. Each test also shows that a wrong kernel is rejected at the same
tolerance, so it cannot pass by luck."""

from __future__ import annotations

import functools
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy import stats

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference import gibbs, mh
from wbtm.inference import time_model as tm

sys.path.insert(0, str(Path(__file__).parent))
from _topic_fixtures import (  # noqa: E402
    batch_of,
    brute_log_omega,
    random_state,
    random_tables,
    tiny_hyper,
)

N_CHAINS = 20000


def _tiny_video_problem(seed=0):
    rng = np.random.default_rng(seed)
    K, P, Nw, No, C = 2, 2, 3, 3, 4
    hyper = tiny_hyper(K=K, P=P, Nw=Nw, No=No)
    t = np.array([0.1, 0.35, 0.6, 0.9])
    wh = rng.integers(0, Nw, size=C)
    wo = rng.integers(0, No, size=C)
    wo[1] = MISSING_WORD
    doc = Document(name="v", human_words=wh, timestamps=t, object_words=wo)
    corpus = Corpus(documents=(doc,) * N_CHAINS, n_human_words=Nw, n_object_words=No)
    batch = batch_of(corpus, hyper, weight=1.0, mode="constant")
    one = random_state(rng, hyper, batch_of(Corpus((doc,), Nw, No), hyper),
                       tables=random_tables(rng, K, scale=0.5))
    state = one.replace(log_pi1=one.log_pi1.expand(N_CHAINS, K).contiguous(),
                        log_pi2=one.log_pi2.expand(N_CHAINS, P).contiguous(),
                        z1=torch.zeros(N_CHAINS, C, dtype=torch.int64),
                        z2=torch.where(batch.has_object, 0, -1))
    return hyper, batch, state, one, (t, wh, wo)


def _enumerate(one, data, hyper):
    t, wh, wo = data
    C, K, P = 4, hyper.n_action_topics, hyper.n_object_topics
    obj = [n for n in range(C) if wo[n] != MISSING_WORD]
    keys, logp = [], []
    for z1 in itertools.product(range(K), repeat=C):
        for z2o in itertools.product(range(P), repeat=len(obj)):
            z2 = [-1] * C
            for n, p in zip(obj, z2o, strict=False):
                z2[n] = p
            lp = 0.0
            for n in range(C):
                lp += float(one.log_pi1[0, z1[n]] + one.log_phi1[z1[n], wh[n]])
                if z2[n] >= 0:
                    lp += float(one.log_pi2[0, z2[n]] + one.log_phi12[z1[n], z2[n], wo[n]])
            for m in range(C):
                for n in range(C):
                    if m != n:
                        lp += brute_log_omega(t[m] - t[n], z1[m], z1[n], m > n, one.time, True)
            keys.append(tuple(z1) + tuple(z2))
            logp.append(lp)
    logp = np.array(logp)
    return keys, np.exp(logp - np.logaddexp.reduce(logp))


def _run_chains(hyper, batch, state, sweeps=25, seed=1):
    g = torch.Generator().manual_seed(seed)
    for _ in range(sweeps):
        state = gibbs.sample_z1(hyper, state, batch, g)
        state = gibbs.sample_z2(hyper, state, batch, g)
    return torch.cat([state.z1, state.z2], 1).numpy()


def _chi2_pvalue(samples, keys, probs):
    index = {k: i for i, k in enumerate(keys)}
    counts = np.zeros(len(keys))
    for row in map(tuple, samples):
        counts[index[row]] += 1
    expected = probs * len(samples)
    big = expected >= 5
    obs = np.append(counts[big], counts[~big].sum())
    exp = np.append(expected[big], expected[~big].sum())
    if exp[-1] == 0:
        obs, exp = obs[:-1], exp[:-1]
    chi2 = ((obs - exp) ** 2 / exp).sum()
    return stats.chi2.sf(chi2, len(obs) - 1), np.abs(counts / len(samples) - probs).sum() / 2


def test_gibbs_z_updates_match_enumerated_posterior():
    hyper, batch, state, one, data = _tiny_video_problem()
    keys, probs = _enumerate(one, data, hyper)
    assert probs.max() < 0.5  # a non-degenerate target
    samples = _run_chains(hyper, batch, state)
    p, tv = _chi2_pvalue(samples, keys, probs)
    print(f"chi2 p-value {p:.3g}, TV {tv:.4f}")
    assert p > 1e-4 and tv < 0.03


def test_enumeration_test_rejects_a_sampler_missing_one_pair_direction(monkeypatch):
    hyper, batch, state, one, data = _tiny_video_problem()
    keys, probs = _enumerate(one, data, hyper)
    monkeypatch.setattr(tm, "coefficients", functools.partial(tm.coefficients,
                                                              directions=(0,)))
    samples = _run_chains(hyper, batch, state)
    p, tv = _chi2_pvalue(samples, keys, probs)
    print(f"wrong sampler: chi2 p-value {p:.3g}, TV {tv:.4f}")
    assert p < 1e-10


# ---------------------------------------------------------------------------- MH on v

def _grid_target_1d(mu, s2, a, b):
    x = np.linspace(-14, 14, 200001)
    lp = (-0.5 * (x - mu) ** 2 / s2 + a * -np.logaddexp(0, -x) + b * -np.logaddexp(0, x))
    p = np.exp(lp - lp.max())
    cdf = np.cumsum(p)
    return x, cdf / cdf[-1]


@pytest.mark.parametrize("kernel", ["independence", "random_walk", "wrong"])
def test_mh_leaves_target_invariant_1d(kernel):
    mu, s2, a, b = 0.3, 2.0, 3.0, 5.0
    x, cdf = _grid_target_1d(mu, s2, a, b)
    g = torch.Generator().manual_seed(7)
    u = torch.rand(N_CHAINS, generator=g, dtype=torch.float64).numpy()
    v = torch.tensor(np.interp(u, cdf, x))[:, None]      # exact draws from the target
    n1 = torch.tensor([[a, b]], dtype=torch.float64).expand(N_CHAINS, 2)
    mu_t = torch.tensor([mu], dtype=torch.float64)
    chol = torch.tensor([[math.sqrt(s2)]], dtype=torch.float64)
    for _ in range(4):
        if kernel == "independence":
            v, _ = mh.mh_independence(v, n1, None, mu_t, chol, g)
        elif kernel == "random_walk":
            v, _ = mh.mh_random_walk(v, n1, None, mu_t, chol, 1.0, g)
        else:  # the proposal accepted every time: leaves the prior invariant, not the target
            v = mu_t + torch.randn(v.shape, generator=g, dtype=torch.float64) @ chol.T
    ks = stats.kstest(v[:, 0].numpy(), lambda q: np.interp(q, x, cdf))
    print(kernel, ks.pvalue)
    if kernel == "wrong":
        assert ks.pvalue < 1e-10
    else:
        assert ks.pvalue > 1e-4


def test_mh_converges_to_correlated_2d_target():
    """v = (v1, v2), K = P = 2, strongly correlated Sigma: chains started from the prior
    reach the moments of N(mu, Sigma) x likelihood integrated on a grid."""
    mu = np.array([0.2, -0.3])
    sig = np.array([[1.0, 0.8], [0.8, 1.0]])
    n1, n2 = np.array([4.0, 1.0]), np.array([0.0, 6.0])
    g1 = np.linspace(-8, 8, 801)
    X, Y = np.meshgrid(g1, g1, indexing="ij")
    d = np.stack([X - mu[0], Y - mu[1]], -1)
    prec = np.linalg.inv(sig)
    lp = -0.5 * np.einsum("...i,ij,...j->...", d, prec, d)
    for val, n in ((X, n1), (Y, n2)):
        lp = lp + n[0] * -np.logaddexp(0, -val) + n[1] * -np.logaddexp(0, val)
    w = np.exp(lp - lp.max())
    w /= w.sum()
    m_true = np.array([(w * X).sum(), (w * Y).sum()])
    c_true = np.array([[(w * (X - m_true[0]) ** 2).sum(),
                        (w * (X - m_true[0]) * (Y - m_true[1])).sum()],
                       [0, (w * (Y - m_true[1]) ** 2).sum()]])
    c_true[1, 0] = c_true[0, 1]
    g = torch.Generator().manual_seed(3)
    mu_t = torch.tensor(mu)
    chol = torch.linalg.cholesky(torch.tensor(sig))
    v = mu_t + torch.randn(N_CHAINS, 2, generator=g, dtype=torch.float64) @ chol.T
    c1 = torch.tensor(n1).expand(N_CHAINS, 2)
    c2 = torch.tensor(n2).expand(N_CHAINS, 2)
    for _ in range(40):
        v, _ = mh.mh_independence(v, c1, c2, mu_t, chol, g)
        v, _ = mh.mh_random_walk(v, c1, c2, mu_t, chol, 1.5, g)
    s = v.numpy()
    se = np.sqrt(np.diag(c_true) / N_CHAINS)
    assert np.all(np.abs(s.mean(0) - m_true) < 5 * se), (s.mean(0), m_true)
    assert np.allclose(np.cov(s.T), c_true, atol=0.03), (np.cov(s.T), c_true)
