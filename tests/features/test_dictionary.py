"""k-means dictionaries: determinism, k-means++ vs random, nearest-centre assignment."""

import numpy as np
import pytest
import torch

from wbtm.features.dictionary import Dictionary, fit_dictionary, kmeans, pairwise_sqdist_argmin


def planted(n_per=60, k=12, d=8, seed=0, spread=0.05):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-10, 10, (k, d))
    x = np.concatenate([c + rng.normal(0, spread, (n_per, d)) for c in centres])
    labels = np.repeat(np.arange(k), n_per)
    return x.astype(np.float32), labels, centres


def test_deterministic_for_a_seed_and_seed_matters():
    x, _, _ = planted(seed=1)
    a = fit_dictionary(x, 12, seed=7, standardize=False)
    b = fit_dictionary(x, 12, seed=7, standardize=False)
    np.testing.assert_array_equal(a.centers, b.centers)
    many = {fit_dictionary(x, 30, seed=s, iters=1, standardize=False).centers.tobytes()
            for s in range(3)}
    assert len(many) == 3


def test_recovers_planted_clusters():
    x, labels, centres = planted(seed=2)
    d = fit_dictionary(x, 12, seed=0, standardize=True)
    words = d.assign(x)
    # every planted cluster maps to exactly one word and vice versa
    pairs = set(zip(labels.tolist(), words.tolist(), strict=True))
    assert len(pairs) == 12 and len({w for _, w in pairs}) == 12


def test_kmeans_plusplus_beats_random_init():
    """Planted well-separated clusters: k-means++ finds (nearly) the optimum far more often."""
    x, _, _ = planted(n_per=40, k=20, d=4, seed=3, spread=0.1)
    t = torch.as_tensor(x)
    pp, rnd = [], []
    for s in range(10):
        g1 = torch.Generator().manual_seed(s)
        g2 = torch.Generator().manual_seed(s)
        pp.append(kmeans(t, 20, g1, iters=20, init="k-means++").inertia)
        rnd.append(kmeans(t, 20, g2, iters=20, init="random").inertia)
    optimum = 20 * 40 * 4 * 0.1 ** 2
    print("k-means++ inertia", np.round(pp, 1), "random", np.round(rnd, 1), "opt", optimum)
    assert np.mean(pp) < np.mean(rnd)
    assert np.median(pp) < 1.5 * optimum
    assert sum(r > 1.5 * optimum for r in rnd) > sum(p > 1.5 * optimum for p in pp)


def test_assign_is_the_nearest_centre_brute_force():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(300, 6)).astype(np.float32)
    d = fit_dictionary(x, 9, seed=1, standardize=True, pca_dims=4, iters=5)
    q = rng.normal(size=(50, 6)).astype(np.float32)
    z = ((q - d.mean) / d.scale) @ d.components
    brute = ((z[:, None, :] - d.centers[None]) ** 2).sum(-1).argmin(1)
    np.testing.assert_array_equal(d.assign(q, batch=7), brute)
    idx, dist = pairwise_sqdist_argmin(torch.as_tensor(z), torch.as_tensor(d.centers), batch=11)
    np.testing.assert_array_equal(idx.numpy(), brute)
    assert (dist >= 0).all()


def test_round_trip_and_errors():
    x, _, _ = planted(seed=5)
    d = fit_dictionary(x, 12, seed=0, pca_dims=3)
    e = Dictionary.from_arrays(d.to_arrays())
    np.testing.assert_array_equal(d.assign(x), e.assign(x))
    with pytest.raises(ValueError, match=r"\(N, 8\)"):
        d.assign(x[:, :5])
    bad = x.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        fit_dictionary(bad, 3)
    with pytest.warns(RuntimeWarning, match="only 5 feature rows"):
        few = fit_dictionary(x[:5], 8, seed=0)
    assert few.n_words == 8 and np.isfinite(few.centers).all()


@pytest.mark.gpu
def test_cuda_matches_cpu():
    x, _, _ = planted(seed=6)
    a = fit_dictionary(x, 12, seed=0, device="cpu")
    b = fit_dictionary(x, 12, seed=0, device="cuda")
    np.testing.assert_array_equal(a.assign(x), b.assign(x, device="cuda"))


def test_pca_projection_is_the_same_through_the_gram_matrix():
    """Few rows (N < D) use the Gram matrix; the subspace must equal the covariance one."""
    rng = np.random.default_rng(7)
    x = (rng.normal(size=(40, 5)) @ rng.normal(size=(5, 60))).astype(np.float32)
    x += rng.normal(0, 0.01, x.shape).astype(np.float32)
    few = fit_dictionary(x, 3, seed=0, pca_dims=5, standardize=False, iters=1)
    many = fit_dictionary(np.concatenate([x] * 2), 3, seed=0, pca_dims=5, standardize=False,
                          iters=1)
    assert few.components.shape == (60, 5)
    np.testing.assert_allclose(few.components.T @ few.components, np.eye(5), atol=1e-4)
    # same subspace: projecting one basis onto the other keeps its length
    np.testing.assert_allclose(np.linalg.norm(few.components.T @ many.components, axis=0),
                               1.0, atol=1e-3)
