"""Planted corpora: documents drawn from WBTM's generative story, with the truth, for recovery
tests and benchmarks (no video, no features).

Per video: v_d ~ N(mu, Sigma) (action and object parts correlated), pi1_d, pi2_d by
stick-breaking; the video's actions are its ``actions_per_video`` most probable action-topics,
performed in a fixed canonical order (so relative time carries information) with durations
proportional to pi1_d (with noise); the clips are evenly spaced in (0, 1); each clip's human-word
~ phi1[z1] and, with probability ``1 - missing_rate``, its object-word ~ phi12[z1, z2] with
z2 ~ Mult(pi2_d). The human-word distributions come in look-alike pairs (topics 2j and 2j + 1
share most of their mass, like fetch-book / put-back-book), and the canonical order puts the
two members of each pair half the sequence apart, so words alone confuse them and time
separates them.

WBTM's pairwise time term is not a generative model of timestamps (the N_d^2 relative times
are not independent), so no generator can draw timestamps from it exactly; this one plants an
ordering that the time tables can learn, which is what the recovery test needs.

This module must not touch files or global random state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.models.spec import TopicModelSpec

__all__ = ["PlantedTruth", "sample_corpus", "matched_accuracy"]


@dataclass(frozen=True, eq=False)
class PlantedTruth:
    """What generated a planted corpus.

    Attributes
    ----------
    z1, z2 : list of (C,) int64 arrays per document (z2 -1 where the object-word is missing)
    phi1 : (K, Nw), phi12 : (K, P, No), pi1 : (V, K), pi2 : (V, P), order : (K,) canonical
        order of the action-topics.
    """

    z1: list
    z2: list
    phi1: np.ndarray
    phi12: np.ndarray
    pi1: np.ndarray
    pi2: np.ndarray
    order: np.ndarray


def _stick(v: np.ndarray) -> np.ndarray:
    s = 1.0 / (1.0 + np.exp(-v))
    rest = np.cumprod(1.0 - s, axis=-1)
    prev = np.concatenate([np.ones_like(rest[..., :1]), rest[..., :-1]], -1)
    return np.concatenate([s * prev, rest[..., -1:]], -1)


def sample_corpus(spec: TopicModelSpec, n_docs: int, n_clips: int, seed: int,
                  n_human_words: int = 50, n_object_words: int = 30,
                  actions_per_video: int = 3, own_word_share: float = 0.35,
                  missing_rate: float = 0.1, clip_jitter: int = 0
                  ) -> tuple[Corpus, PlantedTruth]:
    """Draw a corpus of ``n_docs`` documents of ``n_clips`` clips (+- ``clip_jitter``).

    Parameters
    ----------
    spec : TopicModelSpec
        K, P and ``use_objects`` are taken from it.
    own_word_share : float
        Fraction of each action-topic's human-word mass on its own words; the rest is shared
        with its look-alike partner (1 = no ambiguity).
    """
    rng = np.random.default_rng(seed)
    K = spec.n_action_topics
    P = spec.n_object_topics if spec.use_objects else 1
    Nw, No = n_human_words, n_object_words
    # look-alike pairs of human-word distributions
    base = rng.dirichlet(np.full(Nw, 0.05), size=(K + 1) // 2)
    own = rng.dirichlet(np.full(Nw, 0.05), size=K)
    phi1 = np.stack([own_word_share * own[k] + (1 - own_word_share) * base[k // 2]
                     for k in range(K)])
    phi12 = rng.dirichlet(np.full(No, 0.05), size=(K, P))
    # canonical order: the members of each look-alike pair half the sequence apart
    # (K = 4: 0, 2, 1, 3)
    order = np.concatenate([np.arange(0, K, 2), np.arange(1, K, 2)]).astype(np.int64)
    rank = np.argsort(order)
    D = (K - 1) + (P - 1)
    a = rng.normal(size=(D, D)) * 0.6
    sigma = a @ a.T / D + 0.5 * np.eye(D)
    mu = rng.normal(scale=0.3, size=D)
    docs, z1s, z2s, pi1s, pi2s = [], [], [], [], []
    m = min(actions_per_video, K)
    for d in range(n_docs):
        v = rng.multivariate_normal(mu, sigma)
        pi1 = _stick(v[:K - 1])
        pi2 = _stick(v[K - 1:]) if P > 1 else np.ones(1)
        acts = np.argsort(-pi1)[:m]
        acts = acts[np.argsort(rank[acts])]
        c = int(n_clips + (rng.integers(-clip_jitter, clip_jitter + 1) if clip_jitter else 0))
        c = max(c, m)
        w = pi1[acts] * rng.uniform(0.7, 1.3, size=m)
        lens = np.maximum(1, np.round(w / w.sum() * c).astype(int))
        lens[-1] = max(1, c - lens[:-1].sum())
        z1 = np.repeat(acts, lens)[:c]
        if z1.size < c:
            z1 = np.concatenate([z1, np.full(c - z1.size, acts[-1])])
        t = (np.arange(c) + 0.5) / c
        wh = np.array([rng.choice(Nw, p=phi1[k]) for k in z1], np.int64)
        z2 = rng.choice(P, size=c, p=pi2)
        wo = np.array([rng.choice(No, p=phi12[k, p]) for k, p in zip(z1, z2, strict=True)],
                      np.int64)
        miss = rng.uniform(size=c) < missing_rate
        wo[miss] = MISSING_WORD
        z2 = np.where(miss, -1, z2)
        docs.append(Document(name=f"planted_{d:04d}", human_words=wh, timestamps=t,
                             object_words=wo if spec.use_objects else None))
        z1s.append(z1.astype(np.int64))
        z2s.append(z2.astype(np.int64))
        pi1s.append(pi1)
        pi2s.append(pi2)
    corpus = Corpus(documents=tuple(docs), n_human_words=Nw,
                    n_object_words=No if spec.use_objects else 0, scene="planted",
                    meta={"generator": "wbtm.models.generate.sample_corpus", "seed": seed})
    return corpus, PlantedTruth(z1=z1s, z2=z2s, phi1=phi1, phi12=phi12, pi1=np.array(pi1s),
                                pi2=np.array(pi2s), order=order)


def matched_accuracy(truth: list, predicted: list, n_true: int, n_pred: int) -> float:
    """Fraction of clips whose predicted topic maps to the true one under the best one-to-one
    matching of topics (Hungarian on the contingency table)."""
    from scipy.optimize import linear_sum_assignment

    t = np.concatenate([np.asarray(x) for x in truth])
    p = np.concatenate([np.asarray(x) for x in predicted])
    ok = t >= 0
    t, p = t[ok], p[ok]
    table = np.zeros((n_pred, n_true))
    np.add.at(table, (p, t), 1)
    r, c = linear_sum_assignment(-table)
    return float(table[r, c].sum() / max(1, t.size))
