"""Benchmark of the HMM baseline's EM against hmmlearn on a Watch-n-Patch-sized problem.

Problem: 45,800 observations (458 videos of 60-140 clips, 100 on average, as in Watch-n-Patch
with one word per 20-frame window), K = 20 states; (a) categorical emissions over a 500-word
human vocabulary (hmmlearn ``CategoricalHMM``), (b) diagonal Gaussians on 30-d features
(hmmlearn ``GaussianHMM``, ``covariance_type="diag"``). Both libraries start from the same
parameters on the same data and run the same maximum-likelihood Baum-Welch iteration; the
log-likelihoods they report are compared as a row too, so a fast wrong answer shows. Both run
on one CPU thread (torch's thread count is restored afterwards).

This module must not write files or touch global random state.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from wbtm.models.hmm import ChainParams, HMMSpec, build_chain_data, e_step, m_step

__all__ = ["benchmark", "make_problem"]

_ML = HMMSpec(start_pseudocount=0.0, transition_pseudocount=0.0, emission_pseudocount=0.0,
              min_variance=0.0, reseed_mass=0.0)


def make_problem(n_obs: int = 45_800, n_docs: int = 458, K: int = 20, V: int = 500, F: int = 30,
                 seed: int = 0) -> dict:
    """Synthetic sequences drawn from a random sticky HMM, and perturbed initial parameters."""
    rng = np.random.default_rng(seed)
    lengths = rng.integers(60, 141, size=n_docs).astype(np.int64)
    lengths = np.maximum(1, np.round(lengths * n_obs / lengths.sum())).astype(np.int64)
    lengths[-1] += n_obs - lengths.sum()
    trans = rng.dirichlet(np.ones(K), size=K) * 0.1 + np.eye(K) * 0.9
    phi = rng.dirichlet(np.ones(V) * 0.05, size=K)
    mu = rng.normal(scale=3.0, size=(K, F))
    words, feats = [], []
    for n in lengths:
        s = np.empty(n, dtype=np.int64)
        s[0] = rng.integers(K)
        u = rng.random(n)
        cum = np.cumsum(trans, 1)
        for t in range(1, n):
            s[t] = min(int(np.searchsorted(cum[s[t - 1]], u[t])), K - 1)
        cphi = np.cumsum(phi, 1)
        words.append(np.minimum((cphi[s] < rng.random(n)[:, None]).sum(1), V - 1))
        feats.append(mu[s] + rng.normal(size=(n, F)))
    init = {
        "start": rng.dirichlet(np.ones(K)),
        "trans": rng.dirichlet(np.ones(K) * 5, size=K),
        # near the truth (as after a k-means start) so that no state is empty for hmmlearn
        "emission": 0.5 * phi + 0.5 * rng.dirichlet(np.ones(V), size=K),
        "means": mu + rng.normal(scale=1.0, size=(K, F)),
        "variances": rng.uniform(0.5, 2.0, size=(K, F)),
    }
    return {"lengths": lengths, "words": words, "feats": feats, "init": init, "K": K, "V": V,
            "F": F}


def _wbtm_iteration(data, params: ChainParams) -> tuple[ChainParams, float]:
    t0 = time.perf_counter()
    new, _ = m_step(e_step(params, data), _ML)
    return new, time.perf_counter() - t0


def _hmmlearn_iteration(model, X, lengths) -> float:
    t0 = time.perf_counter()
    model.fit(X, lengths)  # n_iter=1, init_params="": one E-step and one M-step
    return time.perf_counter() - t0


def _race(data, params, model, X, lengths, n_iter: int) -> tuple[float, float, ChainParams]:
    """Alternate one wbtm and one hmmlearn EM iteration ``n_iter`` times (both walk the same
    parameter path); returns the fastest iteration of each (the usual steady-state figure,
    least disturbed by other processes on a shared machine) and wbtm's final parameters."""
    tw, th = [], []
    p = params
    for _ in range(n_iter):
        p, t = _wbtm_iteration(data, p)
        tw.append(t)
        th.append(_hmmlearn_iteration(model, X, lengths))
    return min(tw), min(th), p


def benchmark(quick: bool = False) -> list[dict]:
    """Seconds per EM iteration for wbtm's HMM and for hmmlearn, and their ratio.

    Iterations of the two libraries alternate and the fastest of each is reported (see
    :func:`_race`). ``quick=True`` uses a quarter of the problem and 2 iterations (a smoke
    run); the full run uses 45,800 observations and 5 iterations per library.
    """
    n_obs, n_docs, n_iter = (11_450, 115, 2) if quick else (45_800, 458, 5)
    prob = make_problem(n_obs=n_obs, n_docs=n_docs)
    K, V, F = prob["K"], prob["V"], prob["F"]
    ini = prob["init"]
    size = f"{n_obs} observations, {n_docs} sequences, K={K}"
    rows: list[dict] = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        start = torch.tensor(ini["start"])
        trans = torch.tensor(ini["trans"])
        cat_params = ChainParams(start, trans, torch.full((K,), 1.0 / K),
                                 (torch.tensor(ini["emission"]),))
        gau_params = ChainParams(start, trans, torch.full((K,), 1.0 / K), (),
                                 (torch.tensor(ini["means"]),), (torch.tensor(ini["variances"]),))
        cat_data = build_chain_data([prob["words"]], [V])
        gau_data = build_chain_data([], [], [prob["feats"]])
        ll_cat = e_step(cat_params, cat_data).log_lik  # also warms up
        ll_gau = e_step(gau_params, gau_data).log_lik
        try:
            from hmmlearn import hmm
        except ImportError:
            t_cat = min(_wbtm_iteration(cat_data, cat_params)[1] for _ in range(n_iter))
            t_gau = min(_wbtm_iteration(gau_data, gau_params)[1] for _ in range(n_iter))
            return [
                {"name": "hmm/wbtm_categorical_em_iter", "value": t_cat, "unit": "s",
                 "note": f"wbtm HMM, categorical V={V}, {size}, float64, 1 thread"},
                {"name": "hmm/wbtm_gaussian_diag_em_iter", "value": t_gau, "unit": "s",
                 "note": f"wbtm HMM, diagonal Gaussian F={F}, {size}, float64, 1 thread"},
                {"name": "hmm/hmmlearn", "value": float("nan"), "unit": "",
                 "note": "hmmlearn not installed (pip install wbtm[bench]): no ratio"}]
        lengths = prob["lengths"]
        Xc = np.concatenate(prob["words"])[:, None]
        ref_c = hmm.CategoricalHMM(n_components=K, n_features=V, init_params="", params="ste",
                                   n_iter=1, tol=-np.inf, implementation="log")
        ref_c.startprob_, ref_c.transmat_ = ini["start"].copy(), ini["trans"].copy()
        ref_c.emissionprob_ = ini["emission"].copy()
        hll_cat = ref_c.score(Xc, lengths)
        t_cat, h_cat, p_cat = _race(cat_data, cat_params, ref_c, Xc, lengths, n_iter)
        Xg = np.concatenate(prob["feats"])
        ref_g = hmm.GaussianHMM(n_components=K, covariance_type="diag", init_params="",
                                params="stmc", n_iter=1, tol=-np.inf, covars_prior=0.0,
                                implementation="log")
        ref_g.startprob_, ref_g.transmat_ = ini["start"].copy(), ini["trans"].copy()
        ref_g.means_, ref_g.covars_ = ini["means"].copy(), ini["variances"].copy()
        hll_gau = ref_g.score(Xg, lengths)
        t_gau, h_gau, p_gau = _race(gau_data, gau_params, ref_g, Xg, lengths, n_iter)
        rows += [
            {"name": "hmm/wbtm_categorical_em_iter", "value": t_cat, "unit": "s",
             "note": f"wbtm HMM, categorical V={V}, {size}, float64, 1 thread, fastest of "
                     f"{n_iter}"},
            {"name": "hmm/wbtm_gaussian_diag_em_iter", "value": t_gau, "unit": "s",
             "note": f"wbtm HMM, diagonal Gaussian F={F}, {size}, float64, 1 thread, fastest "
                     f"of {n_iter}"},
        ]
        rows += [
            {"name": "hmm/hmmlearn_categorical_em_iter", "value": h_cat, "unit": "s",
             "note": f"hmmlearn CategoricalHMM (log implementation), same data and init, "
                     f"{size}, fastest of {n_iter}, interleaved with wbtm's"},
            {"name": "hmm/speedup_categorical", "value": h_cat / t_cat, "unit": "x",
             "note": "hmmlearn s/iter divided by wbtm s/iter, same run (goal >= 5)"},
            {"name": "hmm/hmmlearn_gaussian_diag_em_iter", "value": h_gau, "unit": "s",
             "note": f"hmmlearn GaussianHMM diag (log implementation), same data and init, "
                     f"{size}, fastest of {n_iter}, interleaved with wbtm's"},
            {"name": "hmm/speedup_gaussian_diag", "value": h_gau / t_gau, "unit": "x",
             "note": "hmmlearn s/iter divided by wbtm s/iter, same run (goal >= 5)"},
            {"name": "hmm/loglik_rel_diff", "value": max(abs(ll_cat - hll_cat) / abs(hll_cat),
                                                         abs(ll_gau - hll_gau) / abs(hll_gau)),
             "unit": "", "note": "largest relative difference of the initial log-likelihoods "
                                 "(wbtm vs hmmlearn), both emission types"},
            {"name": "hmm/params_max_abs_diff", "value": max(
                float(np.abs(p_cat.trans.numpy() - ref_c.transmat_).max()),
                float(np.abs(p_cat.categorical[0].numpy() - ref_c.emissionprob_).max()),
                float(np.abs(p_gau.trans.numpy() - ref_g.transmat_).max()),
                float(np.abs(p_gau.means[0].numpy() - ref_g.means_).max())),
             "unit": "", "note": f"largest difference of transitions, emissions and means "
                                 f"after the {n_iter} EM iterations of both libraries"},
        ]
    finally:
        torch.set_num_threads(threads)
    return rows
