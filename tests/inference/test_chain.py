"""The sticky action-topic chain against exact targets: forward filtering against brute-force
sums, backward sampling and the whole-video Metropolis-Hastings step against enumerated
posteriors of tiny videos (chi-square), the switch augmentation against the numerically
integrated posterior of eps, and the eps -> 1 limit against the independent clips' conditionals.
Each goodness-of-fit test is paired with a wrong kernel that the same test rejects."""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from scipy import stats

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference import chain, gibbs

sys.path.insert(0, str(Path(__file__).parent))
from _topic_fixtures import (  # noqa: E402
    batch_of,
    brute_log_omega,
    random_state,
    random_tables,
    tiny_hyper,
)

N_CHAINS = 20000


def _brute_chain_logp(z, log_pi, eps):
    lp = float(log_pi[z[0]])
    for a, b in itertools.pairwise(z):
        lp += math.log((1 - eps) * (a == b) + eps * math.exp(float(log_pi[b])))
    return lp


def _chi2(samples, keys, probs):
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
    return stats.chi2.sf(((obs - exp) ** 2 / exp).sum(), len(obs) - 1)


def _random_chain_problem(rng, V, C, K):
    log_emit = torch.tensor(rng.normal(0, 1.5, size=(V, C, K)))
    log_pi = torch.log(torch.tensor(rng.dirichlet(np.ones(K), size=V)))
    return log_emit, log_pi


@pytest.mark.parametrize("eps", [0.2, 1.0])
def test_forward_normaliser_and_filter_match_brute_force(eps):
    rng = np.random.default_rng(0)
    V, C, K = 3, 5, 3
    log_emit, log_pi = _random_chain_problem(rng, V, C, K)
    lengths = torch.tensor([5, 3, 1])
    mask = torch.arange(C)[None] < lengths[:, None]
    garbage = log_emit.clone()                     # padding emissions must not matter
    garbage[1, 3:], garbage[2, 1:] = float("nan"), -float("inf")
    alpha, log_z = chain.forward(garbage.transpose(0, 1).contiguous(), log_pi,
                                 torch.tensor(eps, dtype=torch.float64), mask.T)
    assert alpha.shape == (C, V, K)
    la = alpha.transpose(0, 1).log()
    for v in range(V):
        L = int(lengths[v])
        total, last = [], np.zeros(K)
        for z in itertools.product(range(K), repeat=L):
            lp = _brute_chain_logp(z, log_pi[v], eps) + sum(float(log_emit[v, n, z[n]])
                                                             for n in range(L))
            total.append(lp)
            last[z[-1]] += math.exp(lp)
        assert float(log_z[v]) == pytest.approx(np.logaddexp.reduce(total), abs=1e-10)
        np.testing.assert_allclose(la[v, L - 1].exp().numpy(), last / last.sum(), atol=1e-10)
        np.testing.assert_allclose(la[v, L:].exp().sum(-1).numpy(), 1.0)  # padding: finite
    if eps == 1.0:  # independent clips: each filter row is the clip's own conditional
        ind = torch.log_softmax(log_emit + log_pi[:, None], -1)
        np.testing.assert_allclose(la[0].numpy(), ind[0].numpy(), atol=1e-12)


def test_forward_falls_back_to_log_space_when_the_scaled_filter_underflows(monkeypatch):
    """Emissions and a prior so extreme that the scaled filter's normaliser underflows: the
    video (and only it) is filtered in log space and still matches brute force."""
    calls = []
    log_forward = chain._forward_log
    monkeypatch.setattr(chain, "_forward_log",
                        lambda e, *a: calls.append(e.shape[1]) or log_forward(e, *a))
    log_pi = torch.tensor([[0.0, -700.0], [math.log(0.5), math.log(0.5)]], dtype=torch.float64)
    log_emit = torch.tensor([[[0.0, -900.0], [-1000.0, 0.0], [-5.0, 0.0]]] * 2,
                            dtype=torch.float64)
    mask = torch.ones(2, 3, dtype=torch.bool)
    eps = 0.01
    alpha, log_z = chain.forward(log_emit.transpose(0, 1), log_pi,
                                 torch.tensor(eps, dtype=torch.float64), mask.T)
    alpha = alpha.transpose(0, 1)
    for v in range(2):
        lps, last = [], np.full(2, -np.inf)
        for z in itertools.product(range(2), repeat=3):
            lp = _brute_chain_logp(z, log_pi[v], eps) + sum(float(log_emit[v, n, z[n]])
                                                             for n in range(3))
            lps.append(lp)
            last[z[-1]] = np.logaddexp(last[z[-1]], lp)
        assert float(log_z[v]) == pytest.approx(np.logaddexp.reduce(lps), rel=1e-12)
        np.testing.assert_allclose(alpha[v, 2].numpy(), np.exp(last - np.logaddexp.reduce(last)),
                                   atol=1e-12)
    assert torch.isfinite(log_z).all()
    assert calls == [1]


def _enumerated(log_emit, log_pi, eps, L, extra=None, chain_logp=None):
    """Every sequence of length L and its posterior probability; ``chain_logp(z, log_pi, eps)``
    is the chain's prior (default the plain chain's)."""
    K = log_pi.shape[-1]
    chain_logp = chain_logp or _brute_chain_logp
    keys, lps = [], []
    for z in itertools.product(range(K), repeat=L):
        lp = chain_logp(z, log_pi, eps) + sum(float(log_emit[n, z[n]]) for n in range(L))
        if extra is not None:
            lp += extra(z)
        keys.append(z)
        lps.append(lp)
    lps = np.array(lps)
    return keys, np.exp(lps - np.logaddexp.reduce(lps))


def _replicated(log_emit, log_pi, lengths, seed):
    """One video's emissions as two videos of ``lengths`` side by side, repeated over N_CHAINS
    rows: (L, emit (C, V, K) time-major, pi, mask (C, V), uniforms (C, V, 2))."""
    C, K = log_emit.shape[1:]
    L = torch.tensor(lengths).repeat(N_CHAINS)
    V = L.numel()
    emit = log_emit.expand(V, C, K).transpose(0, 1).clone()
    pi = log_pi.expand(V, K).clone()
    mask = (torch.arange(C)[None] < L[:, None]).T
    u = torch.rand(V, C, 2, dtype=torch.float64, generator=torch.Generator().manual_seed(seed))
    return L, emit, pi, mask, u.transpose(0, 1)


def _check_against_enumeration(z, lengths, enumerate_length, label, wrong):
    """z (C, V) from :func:`_replicated` rows against the enumerated posterior of each length
    (chi-square); a wrong kernel must be rejected."""
    z = z.T.numpy()
    for i, length in enumerate(lengths):
        rows = z[i::len(lengths)]
        keys, probs = enumerate_length(length)
        assert np.all(rows[:, length:] == 0)
        p = _chi2(rows[:, :length], keys, probs)
        print(f"{label}length {length} wrong={wrong}: chi2 p {p:.3g}")
        assert (p < 1e-10) if wrong else (p > 1e-4)


@pytest.mark.parametrize("wrong", [False, True])
def test_backward_sampling_matches_enumerated_posterior(wrong):
    rng = np.random.default_rng(1)
    K, eps = 3, 0.3
    log_emit, log_pi = _random_chain_problem(rng, 1, 4, K)
    L, emit, pi, mask, u = _replicated(log_emit, log_pi, (4, 2), seed=2)
    e = torch.tensor(eps, dtype=torch.float64)
    alpha, _ = chain.forward(emit, pi, e, mask)
    if wrong:  # sampling each clip from its filter alone ignores the chain's coupling
        z = chain.backward_sample(alpha, pi, torch.tensor(1.0, dtype=torch.float64), L, u)
    else:
        z = chain.backward_sample(alpha, pi, e, L, u)
    _check_against_enumeration(
        z, (4, 2), lambda length: _enumerated(log_emit[0], log_pi[0], eps, length), "", wrong)


def _time_problem(seed=0):
    """One tiny video with words, object words (one missing) and random time tables."""
    rng = np.random.default_rng(seed)
    K, P, Nw, No, C = 2, 2, 3, 3, 4
    hyper = tiny_hyper(K=K, P=P, Nw=Nw, No=No)
    t = np.array([0.1, 0.35, 0.6, 0.9])
    wh = rng.integers(0, Nw, size=C)
    wo = rng.integers(0, No, size=C)
    wo[1] = MISSING_WORD
    doc = Document(name="v", human_words=wh, timestamps=t, object_words=wo)
    one = random_state(rng, hyper, batch_of(Corpus((doc,), Nw, No), hyper),
                       tables=random_tables(rng, K, scale=0.5))
    return hyper, doc, one, (t, wh, wo)


TIME_WEIGHT = 0.3
SEED = 1


def _replicate(hyper, doc, one, eps):
    corpus = Corpus(documents=(doc,) * N_CHAINS, n_human_words=hyper.n_human_words,
                    n_object_words=hyper.n_object_words)
    batch = batch_of(corpus, hyper, weight=TIME_WEIGHT, mode="constant")
    K, P, C = hyper.n_action_topics, hyper.n_object_topics, doc.num_clips
    state = one.replace(log_pi1=one.log_pi1.expand(N_CHAINS, K).contiguous(),
                        log_pi2=one.log_pi2.expand(N_CHAINS, P).contiguous(),
                        z1=torch.zeros(N_CHAINS, C, dtype=torch.int64),
                        z2=torch.where(batch.has_object, 0, -1),
                        eps=torch.tensor(eps, dtype=torch.float64))
    return batch, state


@pytest.mark.parametrize("tau", [1.0, 0.5])
@pytest.mark.parametrize("variant", ["exact", "no_mh"])
def test_chain_block_with_time_matches_enumerated_posterior(variant, tau):
    """z1 (object-topics summed out, words tempered by tau) under the sticky chain and the
    pairwise time term, by FFBS + MH, against enumeration of p(z1 | globals); z2 | z1 after
    it. Skipping the MH step (accepting every FFBS proposal) is rejected."""
    hyper, doc, one, (t, wh, wo) = _time_problem(seed=SEED)
    eps = 0.4
    hyper = tiny_hyper(K=2, P=2, Nw=3, No=3).__class__(**{
        **hyper.__dict__, "chain": True, "z1_objects": "marginal", "word_weight": tau,
        "sample_switch": False})
    batch, state = _replicate(hyper, doc, one, eps)
    C = 4
    pi2 = one.log_pi2[0].exp().numpy()
    phi12 = one.log_phi12.exp().numpy()

    def extra(z):
        lp = 0.0
        for n in range(C):
            if wo[n] != MISSING_WORD:
                lp += math.log(float(np.sum(pi2 * phi12[z[n], :, wo[n]] ** tau)))
        for m in range(C):
            for n in range(C):
                if m != n:
                    lp += TIME_WEIGHT * brute_log_omega(t[m] - t[n], z[m], z[n], m > n,
                                                        one.time, True)
        return lp

    emit = tau * one.log_phi1[:, wh].T.numpy()
    keys, probs = _enumerated(torch.tensor(emit), one.log_pi1[0], eps, C, extra)
    assert probs.max() < 0.6
    g = torch.Generator().manual_seed(5)
    if variant == "no_mh":
        hyper = hyper.__class__(**{**hyper.__dict__, "use_time": False})
    for _ in range(25):
        state, _ = gibbs.sample_z1_chain(hyper, state, batch, g)
    p = _chi2(state.z1.numpy(), keys, probs)
    print(f"{variant} tau={tau}: chi2 p {p:.3g}")
    assert (p > 1e-4) if variant == "exact" else (p < 1e-10)


def test_z2_given_z1_completes_the_joint_block():
    """(z1, z2) from the marginal z1 block then z2 | z1 match the enumerated joint."""
    hyper, doc, one, (t, wh, wo) = _time_problem(seed=3)
    hyper = hyper.__class__(**{**hyper.__dict__, "chain": True, "z1_objects": "marginal",
                               "use_time": False, "word_weight": 0.7, "sample_switch": False})
    batch, state = _replicate(hyper, doc, one, 0.5)
    g = torch.Generator().manual_seed(11)
    state, _ = gibbs.sample_z1_chain(hyper, state, batch, g)
    state = gibbs.sample_z2(hyper, state, batch, g)
    C, K, P = 4, 2, 2
    obj = [n for n in range(C) if wo[n] != MISSING_WORD]
    keys, lps = [], []
    for z1 in itertools.product(range(K), repeat=C):
        for z2o in itertools.product(range(P), repeat=len(obj)):
            z2 = [-1] * C
            for n, p in zip(obj, z2o, strict=True):
                z2[n] = p
            lp = _brute_chain_logp(z1, one.log_pi1[0], 0.5)
            for n in range(C):
                lp += 0.7 * float(one.log_phi1[z1[n], wh[n]])
                if z2[n] >= 0:
                    lp += float(one.log_pi2[0, z2[n]]) + 0.7 * float(
                        one.log_phi12[z1[n], z2[n], wo[n]])
            keys.append(tuple(z1) + tuple(z2))
            lps.append(lp)
    lps = np.array(lps)
    probs = np.exp(lps - np.logaddexp.reduce(lps))
    samples = torch.cat([state.z1, state.z2], 1).numpy()
    p = _chi2(samples, keys, probs)
    print(f"joint block: chi2 p {p:.3g}")
    assert p > 1e-4


def test_chain_loglik_sums_the_switch_indicators_out():
    rng = np.random.default_rng(4)
    K, C = 3, 6
    log_pi = torch.log(torch.tensor(rng.dirichlet(np.ones(K), size=2)))
    z = torch.tensor(rng.integers(0, K, size=(2, C)))
    z[1, 2:] = z[1, 1]
    mask = torch.ones(2, C, dtype=torch.bool)
    mask[1, 5:] = False
    eps = 0.25
    got = chain.chain_loglik(z, mask, log_pi, torch.tensor(eps, dtype=torch.float64))
    for v, L in ((0, 6), (1, 5)):
        assert float(got[v]) == pytest.approx(
            _brute_chain_logp(z[v, :L].tolist(), log_pi[v], eps), abs=1e-12)


@pytest.mark.parametrize("wrong", [False, True])
def test_switch_augmentation_samples_the_posterior_of_eps(wrong):
    """Given a fixed z and pi, alternating fresh_counts (switches | z, eps) and
    sample_switch_prob (eps | switches) leaves p(eps | z, pi) ~ Beta(a, b) p(z | pi, eps)
    invariant (KS against the posterior integrated on a grid). Counting only the topic changes
    as switches (no fresh draws among the stays) is rejected."""
    rng = np.random.default_rng(6)
    K, C = 3, 30
    pi = np.array([0.6, 0.3, 0.1])
    z = np.repeat([0, 0, 1, 0, 2], 6)[:C]
    a, b = 2.0, 3.0
    zt = torch.tensor(z)[None]
    mask = torch.ones(1, C, dtype=torch.bool)
    log_pi = torch.log(torch.tensor(pi))[None]
    grid = np.linspace(1e-4, 1 - 1e-4, 20001)
    lp = stats.beta.logpdf(grid, a, b)
    for i, j in itertools.pairwise(z):  # p(z | pi, eps) on the grid, transition by transition
        lp = lp + np.log((1 - grid) * (i == j) + grid * pi[j])
    cdf = np.cumsum(np.exp(lp - lp.max()))
    cdf /= cdf[-1]
    jumps, stays = chain.transition_counts(zt, mask, K)
    n_jumps = float(jumps.sum()) - 1.0
    g = torch.Generator().manual_seed(8)
    n = 20000  # independent chains, one per row, a few steps each
    e = torch.tensor(rng.uniform(0.05, 0.95, size=(n, 1)))
    stays = stays.expand(n, K)
    for _ in range(15):
        fresh = (torch.zeros(n) if wrong
                 else chain.fresh_counts(stays, log_pi.expand(n, K), e, g).sum(-1))
        e = chain.sample_switch_prob(n_jumps + fresh, torch.tensor(C - 1.0), a, b, g)[:, None]
    ks = stats.kstest(e[:, 0].numpy(), lambda q: np.interp(q, grid, cdf))
    print(f"wrong={wrong}: KS p {ks.pvalue:.3g}")
    assert (ks.pvalue < 1e-6) if wrong else (ks.pvalue > 1e-4)


def _object_chain_problem():
    hyper, doc, one, (t, wh, wo) = _time_problem(seed=3)
    hyper = hyper.__class__(**{**hyper.__dict__, "chain": True, "z1_objects": "conditional",
                               "object_chain": True, "use_time": False, "word_weight": 0.7,
                               "sample_switch": False})
    batch, state = _replicate(hyper, doc, one, 0.5)
    state = state.replace(z2=torch.where(batch.mask, 0, -1),
                          eps2=torch.tensor(0.3, dtype=torch.float64))
    return hyper, one, batch, state, wh, wo


def _object_chain_logp(one, z1, z2, wh, wo, eps, eps2, tau):
    lp = _brute_chain_logp(z1, one.log_pi1[0], eps) + _brute_chain_logp(z2, one.log_pi2[0], eps2)
    for n in range(len(z1)):
        lp += tau * float(one.log_phi1[z1[n], wh[n]])
        if wo[n] != MISSING_WORD:  # a clip without an object-word emits nothing
            lp += tau * float(one.log_phi12[z1[n], z2[n], wo[n]])
    return lp


@pytest.mark.parametrize("wrong", [False, True])
def test_object_chain_block_matches_enumerated_posterior(wrong):
    """z2 | z1 under the object-topic chain (every clip in the chain, the clip without an
    object-word emitting nothing), by FFBS, against enumeration; the same block with eps2 = 1
    (each clip's object-topic drawn on its own) is rejected."""
    hyper, one, batch, state, wh, wo = _object_chain_problem()
    z1 = (1, 0, 0, 1)
    state = state.replace(z1=torch.tensor(z1).expand_as(state.z1).contiguous())
    if wrong:
        state = state.replace(eps2=torch.tensor(1.0, dtype=torch.float64))
    state = gibbs.sample_z2(hyper, state, batch, torch.Generator().manual_seed(12))
    keys, lps = [], []
    for z2 in itertools.product(range(2), repeat=4):
        keys.append(z2)
        lps.append(_object_chain_logp(one, z1, z2, wh, wo, 0.5, 0.3, 0.7))
    lps = np.array(lps)
    probs = np.exp(lps - np.logaddexp.reduce(lps))
    p = _chi2(state.z2.numpy(), keys, probs)
    print(f"object chain wrong={wrong}: chi2 p {p:.3g}")
    assert (p < 1e-10) if wrong else (p > 1e-4)


def test_both_chains_alternated_sample_the_enumerated_joint():
    """Alternating the z1 block given z2 (conditional) and the z2 block given z1 leaves the
    joint of both chains invariant: after 30 rounds from a fixed start, (z1, z2) against the
    enumerated joint of the tiny video (256 states)."""
    hyper, one, batch, state, wh, wo = _object_chain_problem()
    g = torch.Generator().manual_seed(13)
    for _ in range(30):
        state, _ = gibbs.sample_z1_chain(hyper, state, batch, g)
        state = gibbs.sample_z2(hyper, state, batch, g)
    keys, lps = [], []
    for z1 in itertools.product(range(2), repeat=4):
        for z2 in itertools.product(range(2), repeat=4):
            keys.append(z1 + z2)
            lps.append(_object_chain_logp(one, z1, z2, wh, wo, 0.5, 0.3, 0.7))
    lps = np.array(lps)
    probs = np.exp(lps - np.logaddexp.reduce(lps))
    p = _chi2(torch.cat([state.z1, state.z2], 1).numpy(), keys, probs)
    print(f"both chains: chi2 p {p:.3g}")
    assert p > 1e-4


# ---------------------------------------------------------------- learned transitions

def _trans_problem(rng, K):
    A = torch.tensor(rng.dirichlet(np.full(K, 0.7), size=K))
    return torch.tensor(0.3, dtype=torch.float64), A


def _brute_trans_logp(z, log_pi, eps, trans):
    lam, A = float(trans[0]), trans[1].numpy()
    pi = np.exp(log_pi.numpy())
    lp = float(log_pi[z[0]])
    for a, b in itertools.pairwise(z):
        lp += math.log((1 - eps) * (a == b) + eps * (lam * pi[b] + (1 - lam) * A[a, b]))
    return lp


def test_forward_with_transitions_matches_brute_force_and_lam_one_is_the_plain_chain():
    rng = np.random.default_rng(20)
    V, C, K, eps = 2, 5, 3, 0.35
    log_emit, log_pi = _random_chain_problem(rng, V, C, K)
    trans = _trans_problem(rng, K)
    lengths = torch.tensor([5, 2])
    mask = torch.arange(C)[None] < lengths[:, None]
    e = torch.tensor(eps, dtype=torch.float64)
    alpha, log_z = chain.forward(log_emit.transpose(0, 1).contiguous(), log_pi, e, mask.T, trans)
    for v in range(V):
        L = int(lengths[v])
        lps, last = [], np.zeros(K)
        for z in itertools.product(range(K), repeat=L):
            lp = _brute_trans_logp(z, log_pi[v], eps, trans) + sum(
                float(log_emit[v, n, z[n]]) for n in range(L))
            lps.append(lp)
            last[z[-1]] += math.exp(lp)
        assert float(log_z[v]) == pytest.approx(np.logaddexp.reduce(lps), abs=1e-10)
        np.testing.assert_allclose(alpha[L - 1, v].numpy(), last / last.sum(), atol=1e-10)
    # the log-space fallback gives the same filter
    la, lz = chain._forward_log(log_emit.transpose(0, 1).contiguous(), log_pi, e, mask.T, trans)
    np.testing.assert_allclose(lz.numpy(), log_z.numpy(), atol=1e-10)
    np.testing.assert_allclose(la[:4, 0].exp().numpy(), alpha[:4, 0].numpy(), atol=1e-10)
    # lam = 1: every fresh draw from pi_d, the plain chain
    one = (torch.tensor(1.0, dtype=torch.float64), trans[1])
    a1, z1 = chain.forward(log_emit.transpose(0, 1).contiguous(), log_pi, e, mask.T, one)
    a0, z0 = chain.forward(log_emit.transpose(0, 1).contiguous(), log_pi, e, mask.T)
    np.testing.assert_allclose(a1.numpy(), a0.numpy(), atol=1e-12)
    np.testing.assert_allclose(z1.numpy(), z0.numpy(), atol=1e-12)
    np.testing.assert_allclose(
        chain.chain_loglik(torch.tensor([[0, 0, 2, 2, 1]]), mask[:1], log_pi[:1], e, trans),
        [_brute_trans_logp((0, 0, 2, 2, 1), log_pi[0], eps, trans)], atol=1e-12)


@pytest.mark.parametrize("wrong", [False, True])
def test_backward_sampling_with_transitions_matches_enumerated_posterior(wrong):
    """FFBS under learned transitions against enumeration (two lengths side by side); the
    backward pass that ignores A (the plain chain's) is rejected."""
    rng = np.random.default_rng(21)
    K, eps = 3, 0.5
    log_emit, log_pi = _random_chain_problem(rng, 1, 4, K)
    trans = _trans_problem(rng, K)
    trans = (torch.tensor(0.1, dtype=torch.float64), trans[1])
    L, emit, pi, mask, u = _replicated(log_emit, log_pi, (4, 3), seed=22)
    e = torch.tensor(eps, dtype=torch.float64)
    alpha, _ = chain.forward(emit, pi, e, mask, trans)
    z = chain.backward_sample(alpha, pi, e, L, u, None if wrong else trans)

    def chain_logp(z, log_pi, eps):
        return _brute_trans_logp(z, log_pi, eps, trans)

    _check_against_enumeration(
        z, (4, 3), lambda length: _enumerated(log_emit[0], log_pi[0], eps, length,
                                              chain_logp=chain_logp), "transitions, ", wrong)


def test_transition_sources_are_drawn_with_their_exact_probabilities():
    """For z = (0, 0, 1) repeated, the kept / from-pi / moved indicators of each transition
    come with (1 - eps) [k = j] : eps lam pi_k : eps (1 - lam) A_jk (binomial z-scores), and
    from_pi counts the first clips."""
    K, n = 2, 40000
    lam, A = torch.tensor(0.4, dtype=torch.float64), torch.tensor([[0.7, 0.3], [0.2, 0.8]],
                                                                  dtype=torch.float64)
    log_pi = torch.log(torch.tensor([[0.6, 0.4]], dtype=torch.float64)).expand(n, K)
    z = torch.tensor([[0, 0, 1]]).expand(n, 3)
    mask = torch.ones(n, 3, dtype=torch.bool)
    e = 0.3
    from_pi, moves, n_pi = chain.source_counts(z, mask, log_pi, torch.tensor(e), (lam, A),
                                               torch.Generator().manual_seed(23))
    p_keep_move = e * 0.6 * 0.7 / ((1 - e) + e * 0.4 * 0.6 + e * 0.6 * 0.7)   # 0 -> 0 moved
    p_keep_pi = e * 0.4 * 0.6 / ((1 - e) + e * 0.4 * 0.6 + e * 0.6 * 0.7)     # 0 -> 0 from pi
    p_switch_move = 0.6 * 0.3 / (0.4 * 0.4 + 0.6 * 0.3)                        # 0 -> 1 moved

    def zscore(count, p):
        return abs(float(count) - n * p) / math.sqrt(n * p * (1 - p))

    assert zscore(moves[0, 0], p_keep_move) < 4
    assert zscore(moves[0, 1], p_switch_move) < 4
    assert zscore(from_pi[:, 0].sum() - n, p_keep_pi) < 4      # less the first clips
    assert zscore(from_pi[:, 1].sum(), 1 - p_switch_move) < 4
    assert float(moves[1].sum()) == 0
    assert float(n_pi) == float(from_pi.sum()) - n
    lam2, A2 = chain.sample_transitions(moves, n_pi, 0.5, 1.0, 1.0, torch.Generator())
    np.testing.assert_allclose(A2.sum(-1).numpy(), 1.0)
    assert 0 < float(lam2) < 1


@pytest.mark.parametrize("wrong", [False, True])
def test_transition_augmentation_samples_the_posterior_of_lam(wrong):
    """Given z, pi, eps and A, alternating source_counts (sources | z, lam) and the lam draw of
    sample_transitions' Beta (lam | sources) leaves p(lam | z) ~ Beta(a, b) p(z | lam)
    invariant (KS against the posterior integrated on a grid); leaving the moves out of lam's
    Beta is rejected. z changes topic at every clip, so each row's moves are its transitions
    less its draws from pi_d."""
    K, C = 3, 16
    pi = np.array([0.5, 0.3, 0.2])
    A = torch.tensor([[0.1, 0.8, 0.1], [0.1, 0.1, 0.8], [0.6, 0.2, 0.2]], dtype=torch.float64)
    z = np.array([0, 1, 2, 0, 2, 1, 0, 1, 2, 0, 1, 0, 2, 0, 1, 2])
    eps, a, b = 0.4, 2.0, 2.0
    grid = np.linspace(1e-4, 1 - 1e-4, 20001)
    lp = stats.beta.logpdf(grid, a, b)
    for i, j in itertools.pairwise(z):
        lp = lp + np.log(grid * pi[j] + (1 - grid) * float(A[i, j]))
    cdf = np.cumsum(np.exp(lp - lp.max()))
    cdf /= cdf[-1]
    n = 20000
    zt = torch.tensor(z)[None].expand(n, C)
    mask = torch.ones(n, C, dtype=torch.bool)
    log_pi = torch.log(torch.tensor(pi))[None].expand(n, K)
    g = torch.Generator().manual_seed(24)
    lam = torch.tensor(np.random.default_rng(25).uniform(0.05, 0.95, size=(n, 1)))
    e = torch.tensor(eps, dtype=torch.float64)
    for _ in range(15):  # one chain per row: lam of shape (n, 1) broadcasts over the clips
        from_pi, _, _ = chain.source_counts(zt, mask, log_pi, e, (lam, A), g)
        n_pi = from_pi.sum(-1) - 1.0
        n_move = (C - 1) - n_pi
        lam = chain.sample_switch_prob(n_pi, n_pi + (0 if wrong else n_move), a, b, g)[:, None]
    ks = stats.kstest(lam[:, 0].numpy(), lambda q: np.interp(q, grid, cdf))
    print(f"lam wrong={wrong}: KS p {ks.pvalue:.3g}")
    assert (ks.pvalue < 1e-6) if wrong else (ks.pvalue > 1e-4)
