"""Ranking the forgotten-action candidates by what normal videos showed (docs/design.md, *Eq. 3
and the forgotten-action ranking*).

A :class:`Structure` is learned from the training videos' own segmentations (any method's
topics, or the ground-truth classes for oracle segments), never from labels of what was
forgotten:

* **presence**: for each topic k, a logistic regression of "k is present in a video" on which
  other topics are present (L2-penalised, one per topic). For a query, the probability that an
  absent topic should be there given the topics that are: an action whose companions are all
  present (the milk fetched and poured) but which is itself absent (never put back) is
  expected; an action of an activity the person did not do is not.
* **order**: P(k's segment starts before j's), counted over the training videos holding both,
  with one pseudo-count each way; the candidate inserted at a segmentation point scores the log
  probability of its order against every topic before and after the point, each topic once.
* **position**: the normalised time of k's segments (mean, standard deviation) in training.
* **objects**: P(p | k), the share of k's training segments whose object-topic is p.

The candidate tuple (k, p, point) scores ``E(k | query) + time_weight * (order +
log N(t_point | position of k)) + log P(p | k)``, where the expectation E is, by default, the
*evidence* the present topics give for k: logit P(k present | query) - logit P(k present), the
log-odds they add over k's base rate. Ranked by log P(k present | query) instead, topics that are
merely common (leaving the room at the end, in 80% of the videos) outrank the companion of what
was done (the book put back after it was fetched), and a full video that lacks a common topic
looks as forgetful as one that lacks an expected one (measured on oracle segments, see
docs/design.md). The paper's Eq. 3 (the estimator's own
:meth:`~wbtm.models.base.Estimator.forgotten_candidates`) stays available in
:func:`wbtm.detection.detect.detect`.

A topic is *present* in a video when it appears in the run-smoothed topic sequence
(:func:`wbtm.detection.segments.smooth_runs` with ``min_run_clips``): one stray clip of a topic
should not hide it from the missing ones.

Pure numpy and scipy; no model, no file. Shapes: K action-topics, P object-topics, V videos.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from wbtm.detection.segments import Boundary, QuerySegment, smooth_runs
from wbtm.features.corpus import MISSING_WORD, Document
from wbtm.models.base import Assignment, Candidate

__all__ = ["Structure", "present_topics", "learn_structure", "rank_candidates",
           "presence_probability", "expectation"]

_MIN_SD = 0.05  # normalised time: a topic seen at one place still has some spread


@dataclass(frozen=True, eq=False)
class Structure:
    """What the training videos say about topics.

    Attributes
    ----------
    presence_coef : (K, K) float64
        Row k: the logistic regression of k's presence on the other topics' presence (the
        diagonal is 0).
    presence_bias : (K,) float64
    base_rate : (K,) float64
        Share of training videos in which each topic is present.
    log_before : (K, K) float64
        log P(k starts before j) (row k, column j), from the videos holding both.
    position : (K, 2) float64
        Mean and standard deviation of the normalised time of k's segments (mean 0.5 and sd
        0.5 for a topic never seen).
    log_object : (K, P) float64 or None
        log P(p | k) over k's training segments with an object-topic (add-one smoothed).
    min_run_clips : int
        The run smoothing that defined presence (the query's must be the same).
    n_videos : int
    """

    presence_coef: np.ndarray
    presence_bias: np.ndarray
    base_rate: np.ndarray
    log_before: np.ndarray
    position: np.ndarray
    log_object: np.ndarray | None
    min_run_clips: int
    n_videos: int

    @property
    def n_topics(self) -> int:
        return int(self.base_rate.shape[0])


def present_topics(topics: np.ndarray, n_topics: int, min_run_clips: int = 1) -> np.ndarray:
    """(K,) bool: the topics of the run-smoothed sequence."""
    z = smooth_runs(np.asarray(topics, dtype=np.int64), min_run_clips)
    out = np.zeros(n_topics, dtype=bool)
    out[np.unique(z)] = True
    return out


def _runs(topics: np.ndarray) -> list[tuple[int, int, int]]:
    """(topic, first clip, end clip) of each run."""
    z = np.asarray(topics)
    change = np.flatnonzero(np.diff(z)) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [z.size]])
    return [(int(z[a]), int(a), int(b)) for a, b in zip(starts, ends, strict=True)]


def _logistic(x: np.ndarray, y: np.ndarray, l2: float) -> tuple[np.ndarray, float]:
    """L2-penalised logistic regression (weights penalised, bias not) by L-BFGS."""
    n, d = x.shape

    def f(w):
        logit = x @ w[:d] + w[d]
        ll = np.sum(y * logit - np.logaddexp(0.0, logit))
        p = 1.0 / (1.0 + np.exp(-logit))
        g = np.concatenate([x.T @ (y - p), [np.sum(y - p)]])
        g[:d] -= l2 * w[:d]
        return -(ll - 0.5 * l2 * w[:d] @ w[:d]), -g

    res = minimize(f, np.zeros(d + 1), jac=True, method="L-BFGS-B")
    return res.x[:d], float(res.x[d])


def learn_structure(documents: Sequence[Document], assignments: Sequence[Assignment],
                    n_topics: int, n_object_topics: int = 0, min_run_clips: int = 1,
                    l2: float = 1.0) -> Structure:
    """Learn a :class:`Structure` from training documents and their assignments (matched by
    name); ``n_object_topics`` 0: no object association."""
    K = n_topics
    by_name = {a.name: a for a in assignments}
    pres, first, seg_times = [], [], [[] for _ in range(K)]
    obj_counts = np.ones((K, max(1, n_object_topics)))
    for doc in documents:
        a = by_name[doc.name]
        z = smooth_runs(np.asarray(a.action_topics, dtype=np.int64), min_run_clips)
        t = np.asarray(doc.timestamps, dtype=np.float64)
        x = np.zeros(K, dtype=bool)
        start = np.full(K, np.inf)
        has_obj = (np.ones(doc.num_clips, bool) if doc.object_words is None
                   else np.asarray(doc.object_words) != MISSING_WORD)
        for k, c0, c1 in _runs(z):
            x[k] = True
            start[k] = min(start[k], t[c0])
            seg_times[k].append(float(np.mean(t[c0:c1])))
            if n_object_topics and a.object_topics is not None:
                ot = np.asarray(a.object_topics)[c0:c1][has_obj[c0:c1]]
                if ot.size:
                    obj_counts[k, int(np.bincount(ot).argmax())] += 1
        pres.append(x)
        first.append(start)
    X = np.array(pres, dtype=np.float64).reshape(-1, K)
    S = np.array(first).reshape(-1, K)
    coef = np.zeros((K, K))
    bias = np.zeros(K)
    for k in range(K):
        others = [j for j in range(K) if j != k]
        w, b = _logistic(X[:, others], X[:, k], l2)
        coef[k, others] = w
        bias[k] = b
    both = X[:, :, None] * X[:, None, :]
    earlier = (S[:, :, None] < S[:, None, :]) & (both > 0)
    n_before = earlier.sum(0) + 1.0
    n_both = both.sum(0) + 2.0
    log_before = np.log(n_before / n_both)
    position = np.array([[np.mean(s), max(_MIN_SD, float(np.std(s)))] if s else [0.5, 0.5]
                         for s in seg_times])
    log_object = None
    if n_object_topics:
        log_object = np.log(obj_counts / obj_counts.sum(-1, keepdims=True))
    return Structure(coef, bias, X.mean(0) if len(X) else np.zeros(K), log_before, position,
                     log_object, int(min_run_clips), len(X))


def presence_probability(structure: Structure, present: np.ndarray) -> np.ndarray:
    """(K,) P(k present | the query's present topics) for every k (its own presence left
    out of its regression)."""
    x = np.asarray(present, dtype=np.float64)
    logit = structure.presence_coef @ x + structure.presence_bias
    return 1.0 / (1.0 + np.exp(-logit))


def expectation(structure: Structure, present: np.ndarray, term: str = "evidence") -> np.ndarray:
    """(K,) how much each topic is expected in a query with these present topics:
    ``"evidence"``, the log-odds the present topics add to k's presence over its base rate in
    training (logit P(k | present) - logit P(k)): an action expected *because of* what the
    person did, not merely common; ``"probability"``, log P(k | present)."""
    p = np.clip(presence_probability(structure, present), 1e-12, 1 - 1e-12)
    if term == "probability":
        return np.log(p)
    base = np.clip(structure.base_rate, 1e-3, 1 - 1e-3)
    return np.log(p / (1 - p)) - np.log(base / (1 - base))


def _log_normal(t: float, mean: float, sd: float) -> float:
    return -0.5 * ((t - mean) / sd) ** 2 - math.log(sd) - 0.5 * math.log(2 * math.pi)


def rank_candidates(structure: Structure, assignment: Assignment,
                    segments: Sequence[QuerySegment], points: Sequence[Boundary],
                    time_weight: float = 1.0, allowed: set[int] | None = None,
                    term: str = "evidence") -> list[Candidate]:
    """Every (missing action-topic, object-topic, point) tuple scored as in the module
    docstring (the presence term per ``term``, :func:`expectation`), best first (``allowed``:
    the action-topics that may be candidates; default every missing one). Without object
    association ``object_topic`` is None."""
    K = structure.n_topics
    present = present_topics(assignment.action_topics, K, structure.min_run_clips)
    missing = [k for k in range(K) if not present[k] and (allowed is None or k in allowed)]
    if not missing or not points:
        return []
    log_p = expectation(structure, present, term)
    seg_topics = [s.action_topic for s in segments]
    out = []
    for k in missing:
        for b, point in enumerate(points):
            before = set(seg_topics[: point.before + 1]) if point.before is not None else set()
            after = set(seg_topics[point.after:]) if point.after is not None else set()
            order = (sum(structure.log_before[j, k] for j in before)
                     + sum(structure.log_before[k, j] for j in after))
            mean, sd = structure.position[k]
            lt = order + _log_normal(point.time, mean, sd)
            base = float(log_p[k] + time_weight * lt)
            if structure.log_object is None:
                out.append(Candidate(k, None, b, base))
            else:
                for p, lo in enumerate(structure.log_object[k]):
                    out.append(Candidate(k, p, b, base + float(lo)))
    out.sort(key=lambda c: -c.log_score)
    return out
