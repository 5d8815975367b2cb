"""Forward-backward, Viterbi and Baum-Welch statistics against brute-force enumeration."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch

from wbtm.inference.forward_backward import (
    backward,
    baum_welch_stats,
    forward,
    length_mask,
    posteriors,
    viterbi,
)

SEED = 20160516


def _random_problem(rng: np.random.Generator, K: int, lengths: list[int]):
    start = rng.dirichlet(np.ones(K))
    trans = rng.dirichlet(np.ones(K), size=K)
    L = max(lengths)
    log_obs = rng.normal(scale=2.0, size=(len(lengths), L, K))
    for b, n in enumerate(lengths):
        log_obs[b, n:] = rng.normal(size=(L - n, K)) * 50.0  # padding garbage must not matter
    return start, trans, log_obs


def _brute(start, trans, log_obs_seq):
    """All state paths of one sequence: log-joint per path."""
    n, K = log_obs_seq.shape
    paths = np.array(list(itertools.product(range(K), repeat=n)))
    lj = np.log(start[paths[:, 0]]) + log_obs_seq[0, paths[:, 0]]
    for t in range(1, n):
        lj = lj + np.log(trans[paths[:, t - 1], paths[:, t]]) + log_obs_seq[t, paths[:, t]]
    return paths, lj


def _t(x):
    return torch.as_tensor(x, dtype=torch.float64)


@pytest.mark.parametrize("K,lengths", [(2, [1]), (3, [4, 1, 6, 2]), (4, [5, 3]), (1, [3, 2])])
def test_forward_posteriors_viterbi_equal_brute_force(K, lengths):
    rng = np.random.default_rng(SEED + K)
    start, trans, log_obs = _random_problem(rng, K, lengths)
    ls, lt, lo = _t(np.log(start)), _t(np.log(trans)), _t(log_obs)
    lens = torch.tensor(lengths)
    _, log_lik = forward(ls, lt, lo, lens)
    gamma, log_lik2 = posteriors(ls, lt, lo, lens)
    stats = baum_welch_stats(ls, lt, lo, lens)
    vpaths, vlogp = viterbi(ls, lt, lo, lens)
    start_acc = np.zeros(K)
    trans_acc = np.zeros((K, K))
    end_acc = np.zeros(K)
    for b, n in enumerate(lengths):
        paths, lj = _brute(start, trans, log_obs[b, :n])
        ll = np.logaddexp.reduce(lj)
        post = np.exp(lj - ll)
        np.testing.assert_allclose(log_lik[b].item(), ll, rtol=0, atol=1e-10)
        np.testing.assert_allclose(log_lik2[b].item(), ll, rtol=0, atol=1e-10)
        marg = np.zeros((n, K))
        for t in range(n):
            np.add.at(marg[t], paths[:, t], post)
        np.testing.assert_allclose(gamma[b, :n].numpy(), marg, atol=1e-10)
        np.testing.assert_array_equal(gamma[b, n:].numpy(), 0.0)
        start_acc += marg[0]
        end_acc += marg[n - 1]
        for t in range(n - 1):
            np.add.at(trans_acc, (paths[:, t], paths[:, t + 1]), post)
        best = int(np.argmax(lj))
        np.testing.assert_array_equal(vpaths[b, :n].numpy(), paths[best])
        np.testing.assert_array_equal(vpaths[b, n:].numpy(), -1)
        np.testing.assert_allclose(vlogp[b].item(), lj[best], atol=1e-10)
    np.testing.assert_allclose(stats.start.numpy(), start_acc, atol=1e-10)
    np.testing.assert_allclose(stats.trans.numpy(), trans_acc, atol=1e-10)
    np.testing.assert_allclose(stats.end.numpy(), end_acc, atol=1e-10)
    np.testing.assert_allclose(stats.log_lik.numpy(), log_lik.numpy(), atol=1e-12)


def test_batch_equals_one_at_a_time():
    rng = np.random.default_rng(SEED)
    lengths = [7, 2, 5, 1, 9]
    start, trans, log_obs = _random_problem(rng, 3, lengths)
    ls, lt, lo = _t(np.log(start)), _t(np.log(trans)), _t(log_obs)
    gamma, ll = posteriors(ls, lt, lo, torch.tensor(lengths))
    la, _ = forward(ls, lt, lo, torch.tensor(lengths))
    lb = backward(lt, lo, torch.tensor(lengths))
    for b, n in enumerate(lengths):
        g1, l1 = posteriors(ls, lt, lo[b:b + 1, :n], torch.tensor([n]))
        torch.testing.assert_close(gamma[b:b + 1, :n], g1, atol=1e-12, rtol=0)
        torch.testing.assert_close(ll[b:b + 1], l1, atol=1e-12, rtol=0)
        la1, _ = forward(ls, lt, lo[b:b + 1, :n], torch.tensor([n]))
        torch.testing.assert_close(la[b:b + 1, :n], la1, atol=1e-12, rtol=0)
        lb1 = backward(lt, lo[b:b + 1, :n], torch.tensor([n]))
        torch.testing.assert_close(lb[b:b + 1, :n], lb1, atol=1e-12, rtol=0)


def test_zero_probabilities_and_long_sequence_give_no_nan():
    # A left-to-right chain with structural zeros, extreme emissions, 5000 steps (the exact
    # path): log-likelihood must be finite and equal to the sum of the per-step terms of the
    # only possible path.
    K, n = 3, 5000
    trans = torch.tensor([[0.9, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]],
                         dtype=torch.float64)
    start = torch.tensor([1.0, 0.0, 0.0], dtype=torch.float64)
    log_obs = torch.full((1, n, K), -800.0, dtype=torch.float64)
    # one state per position is "possible" (finite but tiny), forcing state 0 then 1 then 2
    seg = torch.tensor([0] * 5 + [1] * 5 + [2] * (n - 10))
    log_obs[0, torch.arange(n), seg] = -700.0
    log_obs[0, :, :] = torch.where(log_obs[0] == -800.0, torch.tensor(float("-inf"),
                                   dtype=torch.float64), log_obs[0])
    lens = torch.tensor([n])
    gamma, ll = posteriors(start.log(), trans.log(), log_obs, lens)
    expected = (-700.0 * n + 4 * np.log(0.9) + np.log(0.1) + 4 * np.log(0.9) + np.log(0.1))
    assert torch.isfinite(ll).all()
    np.testing.assert_allclose(ll.item(), expected, rtol=1e-12)
    assert not torch.isnan(gamma).any()
    np.testing.assert_array_equal(gamma[0].argmax(-1).numpy(), seg.numpy())
    stats = baum_welch_stats(start.log(), trans.log(), log_obs, lens)
    assert not torch.isnan(stats.trans).any()
    np.testing.assert_allclose(stats.trans.sum().item(), n - 1, rtol=1e-12)
    paths, _ = viterbi(start.log(), trans.log(), log_obs, lens)
    np.testing.assert_array_equal(paths[0].numpy(), seg.numpy())


def test_long_sequence_fast_path_matches_exact_path():
    # 4000 steps with ordinary parameters: the fast recursion must agree with the full
    # log-sum-exp recursion (and hence with hmmlearn's log implementation) to rounding.
    from wbtm.inference.forward_backward import _forward_tm, _time_major

    rng = np.random.default_rng(SEED + 1)
    start, trans, log_obs = _random_problem(rng, 4, [4000, 2500])
    log_obs *= 20.0  # sharp emissions
    ls, lt, lo = _t(np.log(start)), _t(np.log(trans)), _t(log_obs)
    lens = torch.tensor([4000, 2500])
    la, ll = forward(ls, lt, lo, lens)
    la_ex, ll_ex, _ = _forward_tm(ls, lt, _time_major(lo), lens, mode="exact")
    torch.testing.assert_close(ll, ll_ex, rtol=1e-12, atol=0)
    torch.testing.assert_close(la[0], la_ex[:, 0], rtol=1e-11, atol=1e-9)


def test_length_mask():
    m = length_mask(torch.tensor([2, 0, 3]), 3)
    assert m.tolist() == [[True, True, False], [False, False, False], [True, True, True]]


def test_opposed_evidence_underflow_falls_back_to_exact_log_space():
    # Forward evidence says state 0, backward evidence says state 1, and 0 -> 1 is impossible:
    # the max-shifted sums drop the state that matters (its weight is below 1e-308 of the
    # best) and the sequence must be redone exactly in log space.
    trans = np.array([[1.0, 0.0], [0.3, 0.7]])
    start = np.array([0.5, 0.5])
    lengths = [3, 4]
    log_obs = np.zeros((2, 4, 2))
    log_obs[0, :3] = [[0.0, -800.0], [-800.0, 0.0], [-800.0, 0.0]]
    rng = np.random.default_rng(SEED)
    log_obs[1] = rng.normal(size=(4, 2))
    with np.errstate(divide="ignore"):
        ls, lt = _t(np.log(start)), _t(np.log(trans))
    stats = baum_welch_stats(ls, lt, _t(log_obs), torch.tensor(lengths))
    gamma, _ = posteriors(ls, lt, _t(log_obs), torch.tensor(lengths))
    trans_acc = np.zeros((2, 2))
    for b, n in enumerate(lengths):
        with np.errstate(divide="ignore"):
            paths, lj = _brute(start, trans, log_obs[b, :n])
        ll = np.logaddexp.reduce(lj)
        post = np.exp(lj - ll)
        marg = np.zeros((n, 2))
        for t in range(n):
            np.add.at(marg[t], paths[:, t], post)
            if t < n - 1:
                np.add.at(trans_acc, (paths[:, t], paths[:, t + 1]), post)
        np.testing.assert_allclose(stats.log_lik[b].item(), ll, rtol=1e-12)
        np.testing.assert_allclose(stats.gamma[b, :n].numpy(), marg, atol=1e-12)
        np.testing.assert_allclose(gamma[b, :n].numpy(), marg, atol=1e-12)
        # (without the exact redo the first sequence gives -1600.69 instead of -801.41)
        np.testing.assert_allclose(forward(ls, lt, _t(log_obs), torch.tensor(lengths))[1][b],
                                   ll, rtol=1e-12)
    np.testing.assert_allclose(stats.trans.numpy(), trans_acc, atol=1e-12)
