"""Visual dictionaries: k-means in torch (k-means++ initialisation, batched, device-optional).

A :class:`Dictionary` maps clip features to word ids by the nearest cluster centre, after an
optional per-dimension standardisation and PCA projection fitted on the same training features.
Pure computation on arrays; no I/O (saving lives in ``wbtm.features.store``), no global seeding:
every random choice comes from a ``torch.Generator`` seeded by the caller.

Shapes: N feature rows, D feature dims, R reduced dims, Nw words.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch

__all__ = ["Dictionary", "KMeansResult", "kmeans", "kmeans_plusplus", "fit_dictionary",
           "pairwise_sqdist_argmin"]


def pairwise_sqdist_argmin(x: torch.Tensor, centers: torch.Tensor,
                           batch: int = 8192) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest centre of every row of ``x`` (N, D) among ``centers`` (K, D), in row batches.

    Returns (N,) int64 indices and (N,) squared distances (clamped at 0).
    """
    c2 = (centers * centers).sum(1)
    idx = torch.empty(x.shape[0], dtype=torch.int64, device=x.device)
    dist = torch.empty(x.shape[0], dtype=x.dtype, device=x.device)
    for s in range(0, x.shape[0], batch):
        xb = x[s:s + batch]
        d = (xb * xb).sum(1, keepdim=True) - 2.0 * (xb @ centers.T) + c2[None, :]
        m, i = d.min(1)
        idx[s:s + batch] = i
        dist[s:s + batch] = m.clamp_min(0.0)
    return idx, dist


def kmeans_plusplus(x: torch.Tensor, k: int, generator: torch.Generator) -> torch.Tensor:
    """k-means++ seeding (Arthur & Vassilvitskii 2007): (k, D) centres chosen among the rows.

    When all remaining squared distances are zero (fewer distinct rows than k) the rest are
    drawn uniformly, which leaves duplicate centres.
    """
    n = x.shape[0]
    first = int(torch.randint(n, (1,), generator=generator, device="cpu"))
    chosen = [first]
    d2 = ((x - x[first]) ** 2).sum(1)
    for _ in range(1, k):
        total = float(d2.sum())
        if total > 0:
            u = torch.rand(1, generator=generator, device="cpu").item() * total
            cum = torch.cumsum(d2.double(), 0)
            j = int(torch.searchsorted(cum, torch.tensor([u], dtype=cum.dtype,
                                                          device=cum.device)).clamp_max(n - 1))
        else:
            j = int(torch.randint(n, (1,), generator=generator, device="cpu"))
        chosen.append(j)
        d2 = torch.minimum(d2, ((x - x[j]) ** 2).sum(1))
    return x[torch.tensor(chosen, device=x.device)].clone()


@dataclass(frozen=True)
class KMeansResult:
    centers: torch.Tensor
    labels: torch.Tensor
    inertia: float
    n_iter: int


def kmeans(x: torch.Tensor, k: int, generator: torch.Generator, iters: int = 50,
           tol: float = 1e-4, batch: int = 8192, init: str = "k-means++") -> KMeansResult:
    """Lloyd's k-means on the rows of ``x`` (N, D).

    ``init`` ``"k-means++"`` or ``"random"`` (k distinct random rows). An empty cluster is
    re-seeded with the row farthest from its centre. Stops after ``iters`` iterations or when
    the relative inertia drop is below ``tol``.
    """
    n = x.shape[0]
    if n < 1:
        raise ValueError("k-means needs at least one feature row, found 0")
    if init == "k-means++":
        centers = kmeans_plusplus(x, k, generator)
    elif init == "random":
        perm = torch.randperm(n, generator=generator, device="cpu")
        pick = perm[:k] if n >= k else torch.cat([perm, perm[torch.randint(
            n, (k - n,), generator=generator, device="cpu")]])
        centers = x[pick.to(x.device)].clone()
    else:
        raise ValueError(f"k-means init must be 'k-means++' or 'random', found {init!r}")
    prev = float("inf")
    labels, dist = pairwise_sqdist_argmin(x, centers, batch)
    n_iter = 0
    for it in range(1, iters + 1):
        n_iter = it
        sums = torch.zeros_like(centers).index_add_(0, labels, x)
        counts = torch.bincount(labels, minlength=k).to(x.dtype)
        nonempty = counts > 0
        centers = torch.where(nonempty[:, None], sums / counts.clamp_min(1)[:, None], centers)
        empty = torch.nonzero(~nonempty).flatten()
        if empty.numel() and n >= k:
            far = torch.argsort(dist, descending=True)[:empty.numel()]
            centers[empty] = x[far]
        labels, dist = pairwise_sqdist_argmin(x, centers, batch)
        inertia = float(dist.sum())
        if prev < float("inf") and prev - inertia <= tol * max(prev, 1e-30):
            prev = inertia
            break
        prev = inertia
    return KMeansResult(centers, labels, float(dist.sum()), n_iter)


@dataclass(frozen=True, eq=False)
class Dictionary:
    """A fitted visual dictionary.

    Attributes
    ----------
    centers : (Nw, R) float32
        Cluster centres in the transformed space.
    mean, scale : (D,) float32
        Standardisation (identity when not standardising: zeros and ones).
    components : (D, R) float32
        PCA projection (identity-free: ``R == D`` and the identity when no PCA).
    inertia : float
        Sum of squared distances of the fitting rows to their centres.
    """

    centers: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    components: np.ndarray
    inertia: float = 0.0

    @property
    def n_words(self) -> int:
        return int(self.centers.shape[0])

    @property
    def feature_dim(self) -> int:
        return int(self.mean.shape[0])

    def transform(self, features: np.ndarray, device: str = "cpu") -> torch.Tensor:
        x = torch.as_tensor(np.asarray(features, dtype=np.float32), device=device)
        mean = torch.as_tensor(self.mean, device=device)
        scale = torch.as_tensor(self.scale, device=device)
        comp = torch.as_tensor(self.components, device=device)
        return ((x - mean) / scale) @ comp

    def assign(self, features: np.ndarray, device: str = "cpu", batch: int = 8192) -> np.ndarray:
        """(N,) int64 nearest-word ids of ``features`` (N, D)."""
        f = np.asarray(features)
        if f.ndim != 2 or f.shape[1] != self.feature_dim:
            raise ValueError(f"features must be (N, {self.feature_dim}), found {f.shape}")
        if f.shape[0] == 0:
            return np.zeros(0, dtype=np.int64)
        x = self.transform(f, device)
        idx, _ = pairwise_sqdist_argmin(x, torch.as_tensor(self.centers, device=device), batch)
        return idx.cpu().numpy().astype(np.int64)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"centers": self.centers, "mean": self.mean, "scale": self.scale,
                "components": self.components, "inertia": np.array(self.inertia)}

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> Dictionary:
        return cls(np.asarray(a["centers"], np.float32), np.asarray(a["mean"], np.float32),
                   np.asarray(a["scale"], np.float32), np.asarray(a["components"], np.float32),
                   float(a["inertia"]))


def fit_dictionary(features: np.ndarray, n_words: int, seed: int = 0, iters: int = 50,
                   tol: float = 1e-4, batch: int = 8192, device: str = "cpu",
                   standardize: bool = True, pca_dims: int = 0,
                   init: str = "k-means++") -> Dictionary:
    """Fit a dictionary of ``n_words`` centres on ``features`` (N, D) float.

    Parameters
    ----------
    seed : seeds the ``torch.Generator`` of the initialisation (same seed, same dictionary).
    standardize : z-score each dimension (std floored at 1e-6 of the largest std).
    pca_dims : project onto this many principal components first (0 = keep all D).
    device : torch device for the computation (results come back as numpy).
    """
    f = np.asarray(features, dtype=np.float32)
    if f.ndim != 2 or f.shape[0] == 0:
        raise ValueError(f"dictionary features must be a non-empty (N, D) array, found {f.shape}")
    if not np.isfinite(f).all():
        raise ValueError("dictionary features contain NaN or inf")
    n, d = f.shape
    if n < n_words:
        warnings.warn(f"fitting {n_words} words on only {n} feature rows: some words will be "
                      "duplicates and never used", RuntimeWarning, stacklevel=2)
    x = torch.as_tensor(f, device=device)
    x64 = x.double()
    mean = x64.mean(0)
    if standardize:
        std = x64.std(0, unbiased=False)
        std = torch.where(std > 1e-6 * float(std.max().clamp_min(1e-30)), std,
                          torch.ones_like(std))
    else:
        mean = torch.zeros_like(mean)
        std = torch.ones_like(mean)
    z = (x64 - mean) / std
    if 0 < pca_dims < d:
        zc = z - z.mean(0)
        if n < d:  # the n x n Gram matrix has the same non-zero spectrum, and is cheaper
            evals, u = torch.linalg.eigh(zc @ zc.T)
            top = torch.argsort(evals, descending=True)[:pca_dims]
            comp = zc.T @ u[:, top]
            comp = comp / comp.norm(dim=0).clamp_min(1e-12)
        else:
            evals, evecs = torch.linalg.eigh(zc.T @ zc)
            comp = evecs[:, torch.argsort(evals, descending=True)[:pca_dims]]
        # a deterministic sign for each component
        signs = torch.sign(comp[torch.argmax(comp.abs(), 0), torch.arange(comp.shape[1])])
        comp = comp * torch.where(signs == 0, torch.ones_like(signs), signs)
    else:
        comp = torch.eye(d, dtype=torch.float64, device=x.device)
    zr = (z @ comp).float()
    gen = torch.Generator(device="cpu").manual_seed(int(seed))
    res = kmeans(zr, int(n_words), gen, iters=iters, tol=tol, batch=batch, init=init)
    return Dictionary(res.centers.cpu().numpy().astype(np.float32),
                      mean.float().cpu().numpy(), std.float().cpu().numpy(),
                      comp.float().cpu().numpy(), res.inertia)
