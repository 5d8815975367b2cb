"""Small kernels of the topic models: log-space Dirichlet draws, stick-breaking, moments."""

from __future__ import annotations

import numpy as np
import torch

from wbtm.inference import moments
from wbtm.inference.stickbreak import inverse_stick_breaking, log_stick_breaking, stick_loglik


def test_log_dirichlet_matches_dirichlet_moments_even_for_tiny_concentrations():
    g = torch.Generator().manual_seed(0)
    a = torch.tensor([0.01, 0.5, 2.0, 5.0], dtype=torch.float64)
    lp = moments.log_dirichlet(a.expand(200000, 4), g)
    assert torch.isfinite(lp).all()
    p = lp.exp().numpy()
    np.testing.assert_allclose(p.sum(1), 1.0, atol=1e-12)
    mean = (a / a.sum()).numpy()
    var = mean * (1 - mean) / (a.sum().item() + 1)
    assert np.all(np.abs(p.mean(0) - mean) < 5 * np.sqrt(var / 200000))
    np.testing.assert_allclose(p.var(0), var, rtol=0.05)


def test_stick_breaking_roundtrip_and_likelihood():
    g = torch.Generator().manual_seed(1)
    v = torch.randn(50, 6, dtype=torch.float64, generator=g) * 2
    lp = log_stick_breaking(v)
    np.testing.assert_allclose(torch.logsumexp(lp, -1).numpy(), 0.0, atol=1e-12)
    np.testing.assert_allclose(inverse_stick_breaking(lp.exp()).numpy(), v.numpy(), atol=1e-6)
    # hand-worked: v = (0, 0): pi = (1/2, 1/4, 1/4)
    np.testing.assert_allclose(log_stick_breaking(torch.zeros(2, dtype=torch.float64)).exp(),
                               [0.5, 0.25, 0.25])
    counts = torch.tensor([3.0, 1.0, 2.0], dtype=torch.float64)
    want = 3 * np.log(0.5) + np.log(0.25) + 2 * np.log(0.25)
    assert abs(float(stick_loglik(torch.zeros(2, dtype=torch.float64), counts)) - want) < 1e-12


def test_gaussian_moments_are_positive_definite_with_few_videos():
    v = torch.tensor([[0.0, 1.0, 2.0]], dtype=torch.float64)
    mu, sigma = moments.gaussian_moments(v, 0.01)
    assert torch.equal(mu, v[0])
    torch.linalg.cholesky(sigma)  # raises if not positive definite
    w = torch.randn(100, 3, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    mu, sigma = moments.gaussian_moments(w, 0.0)
    np.testing.assert_allclose(sigma.numpy(), np.cov(w.numpy().T), atol=1e-12)


def test_word_counts_skip_padding_and_missing_objects():
    human = torch.tensor([[0, 1, 1], [2, 0, 0]])
    objects = torch.tensor([[1, 0, 1], [0, 0, 0]])
    mask = torch.tensor([[True, True, True], [True, False, False]])
    has_obj = torch.tensor([[True, False, True], [True, False, False]])
    z1 = torch.tensor([[0, 1, 1], [1, 0, 0]])
    z2 = torch.tensor([[1, -1, 0], [0, -1, -1]])
    n1, n12 = moments.word_counts(human, objects, mask, has_obj, z1, z2, 2, 2, 3, 2)
    assert n1.tolist() == [[1, 0, 0], [0, 2, 1]]
    want = np.zeros((2, 2, 2))
    want[0, 1, 1] = 1
    want[1, 0, 1] = 1
    want[1, 0, 0] = 1
    assert np.array_equal(n12.numpy(), want)


def test_topic_counts_hand_worked_with_padding_and_all_kept():
    """Per-video topic counts of the valid clips: a padded clip and an object-less clip
    (z2 = -1 there) are not counted; with every clip valid, every clip is."""
    z = torch.tensor([[0, 2, 2, 1], [1, 1, -1, 0]])
    valid = torch.tensor([[True, True, True, False], [True, True, False, True]])
    assert moments.topic_counts(z, valid, 3).tolist() == [[1, 0, 2], [1, 2, 0]]
    full = torch.tensor([[0, 2, 2, 1], [1, 1, 0, 0]])
    assert moments.topic_counts(full, torch.ones(2, 4, dtype=torch.bool), 3).tolist() == [
        [1, 1, 2], [2, 2, 0]]
