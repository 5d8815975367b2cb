"""Full conditionals of z1 / z2 against brute force (direct double loops, both pair
directions), and the running-statistics time term against the naive sum."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from wbtm.inference import gibbs
from wbtm.inference import time_model as tm

sys.path.insert(0, str(Path(__file__).parent))
from _topic_fixtures import (  # noqa: E402
    batch_of,
    brute_log_omega,
    random_state,
    tiny_corpus,
    tiny_hyper,
)


def brute_z1(hyper, state, batch, d, n):
    K = hyper.n_action_topics
    C = int(batch.n_clips[d])
    t = batch.times[d].tolist()
    z = state.z1[d].tolist()
    w = float(batch.temporal_weight[d])
    out = []
    for k in range(K):
        lp = float(state.log_pi1[d, k]) + float(state.log_phi1[k, batch.human[d, n]])
        if hyper.use_objects and bool(batch.has_object[d, n]):
            lp += float(state.log_phi12[k, state.z2[d, n], batch.objects[d, n]])
        lt = 0.0
        for m in range(C):
            if m == n:
                continue
            lt += brute_log_omega(t[m] - t[n], z[m], k, m > n, state.time,
                                  hyper.time_normalise)
            lt += brute_log_omega(t[n] - t[m], k, z[m], n > m, state.time,
                                  hyper.time_normalise)
        out.append(lp + (w * lt if hyper.use_time else 0.0))
    out = np.array(out)
    return out - np.logaddexp.reduce(out)


@pytest.mark.parametrize("normalise", [True, False])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_z1_conditional_matches_brute_force(seed, normalise):
    rng = np.random.default_rng(seed)
    hyper = tiny_hyper(K=3, P=2, normalise=normalise)
    corpus = tiny_corpus(rng, [7, 5], missing_at=[(0, 2)])
    batch = batch_of(corpus, hyper, weight=0.7)
    state = random_state(rng, hyper, batch)
    for n in range(7):
        got = gibbs.z1_full_conditional(hyper, state, batch, n)
        for d in range(2):
            if n >= int(batch.n_clips[d]):
                continue
            np.testing.assert_allclose(got[d].numpy(), brute_z1(hyper, state, batch, d, n),
                                       rtol=0, atol=1e-9)


def test_z1_conditional_detects_a_dropped_direction():
    """The brute force is sensitive to each direction: dropping one changes the answer."""
    rng = np.random.default_rng(5)
    hyper = tiny_hyper(K=3)
    corpus = tiny_corpus(rng, [6])
    batch = batch_of(corpus, hyper)
    state = random_state(rng, hyper, batch)
    wb, wa = tm.coefficients(state.time, True)
    full = tm.time_term_at(batch.times, state.z1, batch.mask, 2, wb, wa)
    t = batch.times[0].tolist()
    z = state.z1[0].tolist()
    one_dir = [sum(brute_log_omega(t[m] - t[2], z[m], k, m > 2, state.time, True)
                   for m in range(6) if m != 2) for k in range(3)]
    assert np.max(np.abs(full[0].numpy() - np.array(one_dir))) > 0.1


def test_z2_conditional_matches_brute_force():
    rng = np.random.default_rng(3)
    hyper = tiny_hyper(K=3, P=4)
    corpus = tiny_corpus(rng, [5, 4], missing_at=[(1, 1)])
    batch = batch_of(corpus, hyper)
    state = random_state(rng, hyper, batch)
    for n in range(4):
        got = gibbs.z2_full_conditional(hyper, state, batch, n)
        for d in range(2):
            lp = []
            for p in range(4):
                v = float(state.log_pi2[d, p])
                if bool(batch.has_object[d, n]):
                    v += float(state.log_phi12[state.z1[d, n], p, batch.objects[d, n]])
                lp.append(v)
            lp = np.array(lp)
            np.testing.assert_allclose(got[d].numpy(), lp - np.logaddexp.reduce(lp), atol=1e-12)


def test_running_scan_equals_naive_scan():
    """Same noise, same state: the O(K) running update and the direct O(C K) sum give the same
    draws (up to float rounding, checked on the conditionals beforehand)."""
    rng = np.random.default_rng(11)
    hyper = tiny_hyper(K=4, P=3)
    corpus = tiny_corpus(rng, [30, 22, 9], missing_at=[(0, 3)])
    batch = batch_of(corpus, hyper, weight=1.0, mode="inverse_other_clips")
    state = random_state(rng, hyper, batch)
    naive = tiny_hyper(K=4, P=3).__class__(**{**hyper.__dict__, "naive_time": True})
    for i in range(30):
        lt = gibbs._naive_time_term(naive, state, batch, state.z1, i)
        wb, wa = tm.coefficients(state.time, True)
        lr = tm.time_term_at(batch.times, state.z1, batch.mask, i, wb, wa)
        valid = batch.mask[:, i]
        np.testing.assert_allclose(lt[valid].numpy(), lr[valid].numpy(), rtol=1e-10, atol=1e-8)
    a = gibbs.sample_z1(hyper, state, batch, torch.Generator().manual_seed(4)).z1
    b = gibbs.sample_z1(naive, state, batch, torch.Generator().manual_seed(4)).z1
    assert torch.equal(a, b)
    assert not torch.equal(a, state.z1)


@pytest.mark.parametrize("runs", [False, True])
def test_pair_statistics_and_time_loglik_match_brute_force(runs):
    rng = np.random.default_rng(8)
    hyper = tiny_hyper(K=3)
    corpus = tiny_corpus(rng, [9, 4, 1])
    batch = batch_of(corpus, hyper)
    state = random_state(rng, hyper, batch)
    if runs:  # long runs of one topic, as the sticky chain makes them
        z1 = [[2, 2, 2, 0, 0, 2, 1, 1, 1], [1, 1, 1, 1, 0, 0, 0, 0, 0], [0] * 9]
        state = state.replace(z1=torch.tensor(z1) * batch.mask)
    stats = tm.pair_statistics(batch.times, state.z1, batch.mask, 3)
    ll = tm.time_loglik(stats, state.time, True)
    for d in range(3):
        C = int(batch.n_clips[d])
        t = batch.times[d].tolist()
        z = state.z1[d].tolist()
        want = np.zeros((3, 3, 3))
        tot = 0.0
        for m in range(C):
            for n in range(C):
                if m == n:
                    continue
                tot += brute_log_omega(t[m] - t[n], z[m], z[n], m > n, state.time, True)
                if m < n:
                    dd = t[n] - t[m]
                    want[z[m], z[n]] += [1, dd, dd * dd]
        np.testing.assert_allclose(stats[d].numpy(), want, atol=1e-12)
        assert abs(float(ll[d]) - tot) < 1e-9


def test_estimate_tables_recovers_moments_and_falls_back():
    # one pair type seen (earlier topic 0, later topic 1), the rest unseen
    d = np.array([0.1, 0.2, 0.3, 0.4])
    stats = torch.zeros(2, 2, 3, dtype=torch.float64)
    stats[0, 1] = torch.tensor([4.0, d.sum(), (d * d).sum()])
    tab = tm.estimate_tables(stats, pseudo_count=1e-9, var_floor=1e-6)
    assert abs(float(tab.mean_pos[1, 0]) - d.mean()) < 1e-6
    assert abs(float(tab.var_pos[1, 0]) - d.var()) < 1e-6
    assert abs(float(tab.mean_neg[0, 1]) + d.mean()) < 1e-6
    assert float(tab.log_after[1, 0].exp()) > 0.999       # 1 after 0, always
    assert float(tab.log_after[0, 1].exp()) < 0.001
    # unseen pairs fall back to the pooled moments, finite and floored
    assert abs(float(tab.mean_pos[0, 0]) - d.mean()) < 1e-6
    tab2 = tm.estimate_tables(torch.zeros(2, 2, 3, dtype=torch.float64), 1.0, 1e-3)
    assert torch.isfinite(tab2.var_pos).all() and (tab2.var_pos >= 1e-3).all()


def test_scan_accumulates_the_tempered_pair_statistics_of_the_new_topics():
    rng = np.random.default_rng(12)
    hyper = tiny_hyper(K=4, P=3)
    corpus = tiny_corpus(rng, [30, 22, 9], missing_at=[(0, 3)])
    batch = batch_of(corpus, hyper, weight=1.0, mode="inverse_other_clips")
    state = random_state(rng, hyper, batch)
    new = gibbs.sample_z1(hyper, state, batch, torch.Generator().manual_seed(0))
    want = gibbs.weighted_pair_statistics(hyper, new.z1, batch)
    np.testing.assert_allclose(new.time_stats.numpy(), want.numpy(), rtol=1e-10, atol=1e-12)
    assert (new.z1[~batch.mask] == 0).all()


def test_product_space_draws_match_softmax_including_underflow_rows():
    """The bulk z draws in probability space give the softmax of the summed log terms, also
    for rows whose product underflows (redone in log space)."""
    from scipy import stats

    g = torch.Generator().manual_seed(2)
    ta = torch.tensor([[0.0, -800.0, -1.0], [0.0, -2.0, -0.5]], dtype=torch.float64)
    tb = torch.tensor([[-800.0, 0.0, -801.0], [-1.0, 0.0, -3.0]], dtype=torch.float64)
    prior = torch.log(torch.tensor([[0.2, 0.5, 0.3]], dtype=torch.float64))
    N = 30000
    ia = torch.tensor([0, 1]).repeat(N // 2)[None]
    ib = torch.tensor([0, 1]).repeat(N // 2)[None]
    u = torch.rand(1, N, 1, dtype=torch.float64, generator=g)
    z = gibbs._draw_product([(ta, ia), (tb, ib)], prior, u)[0]
    for row in (0, 1):
        lg = ta[row] + tb[row] + prior[0]
        p = torch.softmax(lg, -1).numpy()
        counts = np.bincount(z[row::2].numpy(), minlength=3)
        keep = p > 0
        chi = stats.chisquare(counts[keep], p[keep] / p[keep].sum() * counts.sum())
        assert chi.pvalue > 1e-4, (row, counts, p)


def test_one_factor_draws_match_softmax_including_underflow_rows():
    """The one-factor path (cumulative rows per video and word) against the softmax, with a
    video whose prior puts its mass where its word has none: the product underflows to 0 in
    every topic (e^-799 and e^-800), and the draws are redone in log space."""
    from scipy import stats

    g = torch.Generator().manual_seed(4)
    ta = torch.tensor([[0.0, -3.0, -1.0], [-2.0, 0.0, -0.5], [-800.0, 0.0, -1.0]],
                      dtype=torch.float64)
    prior = torch.tensor([[math.log(0.2), math.log(0.5), math.log(0.3)], [0.0, -799.0, -1000.0]],
                         dtype=torch.float64)
    N = 20000
    index = torch.stack([torch.tensor([0, 1]).repeat(N // 2), torch.full((N,), 2)])
    u = torch.rand(2, N, 1, dtype=torch.float64, generator=g)
    z = gibbs._draw_product([(ta, index)], prior, u)
    for v, row, picks in ((0, 0, slice(0, None, 2)), (0, 1, slice(1, None, 2)),
                          (1, 2, slice(None))):
        p = torch.softmax(ta[row] + prior[v], -1).numpy()
        counts = np.bincount(z[v, picks].numpy(), minlength=3)
        keep = p > 1e-12
        chi = stats.chisquare(counts[keep], p[keep] / p[keep].sum() * counts.sum())
        assert chi.pvalue > 1e-4 and counts[~keep].sum() == 0, (v, row, counts, p)


def test_one_factor_draws_with_more_topics_than_a_byte_counts():
    """The one-factor path counts cumulative sums below the threshold in a byte up to 256
    topics; past that it counts in int64: 300 topics against the softmax."""
    from scipy import stats

    g = torch.Generator().manual_seed(5)
    K, N = 300, 60000
    ta = (-torch.arange(K, dtype=torch.float64) / 40.0)[None]
    prior = torch.zeros(1, K, dtype=torch.float64)
    u = torch.rand(1, N, 1, dtype=torch.float64, generator=g)
    z = gibbs._draw_product([(ta, torch.zeros(1, N, dtype=torch.int64))], prior, u)[0]
    assert int(z.max()) > 255
    p = torch.softmax(ta[0], -1).numpy()
    counts = np.bincount(z.numpy(), minlength=K)
    assert stats.chisquare(counts, p * N).pvalue > 1e-4


def test_product_space_draws_in_float32_match_softmax():
    from scipy import stats

    g = torch.Generator().manual_seed(3)
    ta = torch.log(torch.tensor([[0.1, 0.6, 0.3]], dtype=torch.float64))
    prior = torch.log(torch.tensor([[0.5, 0.2, 0.3]], dtype=torch.float64))
    N = 30000
    u = torch.rand(1, N, 1, dtype=torch.float64, generator=g)
    z = gibbs._draw_product([(ta, torch.zeros(1, N, dtype=torch.int64))], prior, u,
                            torch.float32)[0]
    p = torch.softmax(ta[0] + prior[0], -1).numpy()
    counts = np.bincount(z.numpy(), minlength=3)
    assert stats.chisquare(counts, p * N).pvalue > 1e-4


def test_temporal_weights_hand_worked():
    """Exponents per pair: 20-frame clips at step 1 share 19 of 20 frames with the next clip,
    so under "clip_overlap" each pair counts 1/20 (a 101-clip video weighs like 5 clips)."""
    from wbtm.features.corpus import Corpus, Document
    from wbtm.models.params import make_batch, own_frame_share, temporal_weights

    starts = np.arange(101)
    doc = Document("v", np.zeros(101, np.int64), np.linspace(0.01, 0.99, 101),
                   frame_ranges=np.stack([starts, starts + 20], 1))
    assert own_frame_share(doc) == pytest.approx(1 / 20)
    # non-overlapping clips (step = length) and documents without ranges: 1
    wide = Document("w", np.zeros(5, np.int64), np.linspace(0.1, 0.9, 5),
                    frame_ranges=np.stack([np.arange(5) * 20, np.arange(5) * 20 + 20], 1))
    assert own_frame_share(wide) == 1.0
    assert own_frame_share(Document("n", np.zeros(5, np.int64), np.linspace(0.1, 0.9, 5))) == 1.0
    n = np.array([101, 11])
    np.testing.assert_allclose(temporal_weights(n, 2.0, "clip_overlap", np.array([0.05, 1.0])),
                               [0.1, 2.0])
    np.testing.assert_allclose(temporal_weights(n, 2.0, "inverse_other_clips"), [0.02, 0.2])
    np.testing.assert_allclose(temporal_weights(n, 2.0, "constant"), [2.0, 2.0])
    batch = make_batch(Corpus((doc, wide), 1, 0), False, 1.0, "clip_overlap")
    np.testing.assert_allclose(batch.temporal_weight.numpy(), [0.05, 1.0])


def test_word_weight_scale_hand_worked():
    """tau = scale x step / clip length, the median over documents, capped at 1; "none": 1."""
    from wbtm.features.corpus import Corpus, Document
    from wbtm.models.params import word_weight

    def doc(name, length):
        s = np.arange(11)
        return Document(name, np.zeros(11, np.int64), np.linspace(0.05, 0.95, 11),
                        frame_ranges=np.stack([s, s + length], 1))

    corpus = Corpus((doc("a", 20), doc("b", 20), doc("c", 4)), 1, 0)
    assert word_weight(corpus, "clip_overlap") == pytest.approx(1 / 20)
    assert word_weight(corpus, "clip_overlap", 4.0) == pytest.approx(4 / 20)
    assert word_weight(corpus, "clip_overlap", 40.0) == 1.0
    assert word_weight(corpus, "none", 4.0) == 1.0
