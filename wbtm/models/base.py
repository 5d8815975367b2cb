"""What every estimator (WBTM, CaTM, LDA, HMM) gives the rest of the pipeline.

The evaluation protocol, the forgotten-action detector and the watcher see models only through
:class:`Estimator`; they never reach into a model's tensors. Types here are plain data.

Shapes: C clips, K action-topics (or action states), P object-topics (or object states).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from wbtm.features.corpus import Corpus, Document

__all__ = ["Assignment", "Candidate", "CorpusMismatchError", "Estimator"]


class CorpusMismatchError(ValueError):
    """A corpus that does not fit a fitted model (another vocabulary size or feature layout):
    the model and the corpus come from different runs."""


@dataclass(frozen=True, eq=False)
class Assignment:
    """Topic (state) assignments of one document.

    Attributes
    ----------
    name : str
        The document's name.
    action_topics : (C,) int64
        Most probable action-topic of each clip (argmax of ``action_probs``).
    action_probs : (C, K) float64
        Marginal probability of each action-topic per clip (averaged over post-burn-in samples
        for the samplers, posterior marginals for the HMM); rows sum to 1.
    object_topics : (C,) int64 or None
        Most probable object-topic per clip; None for models without objects.
    object_probs : (C, P) float64 or None
    action_prior : (K,) float64 or None
        The document's action-topic proportions (pi1_d), where the model has them.
    object_prior : (P,) float64 or None
        The document's object-topic proportions (pi2_d), where the model has them.
    """

    name: str
    action_topics: np.ndarray
    action_probs: np.ndarray
    object_topics: np.ndarray | None = None
    object_probs: np.ndarray | None = None
    action_prior: np.ndarray | None = None
    object_prior: np.ndarray | None = None


@dataclass(frozen=True)
class Candidate:
    """A possible forgotten action: action-topic ``k`` (missing from the query), object-topic
    ``p`` (None for models without objects), inserted at segmentation point ``boundary`` (an index
    into the boundary times given to :meth:`Estimator.forgotten_candidates`) with ``log_score``
    (Eq. 3 of the paper for the topic models, up to a constant)."""

    action_topic: int
    object_topic: int | None
    boundary: int
    log_score: float


@runtime_checkable
class Estimator(Protocol):
    """An unsupervised model of activity videos, fitted on a :class:`Corpus`."""

    n_action_topics: int

    def fit(self, corpus: Corpus) -> Estimator:
        """Learn from ``corpus``; returns self."""

    def infer(self, corpus: Corpus) -> list[Assignment]:
        """Assign topics to every document of ``corpus`` with the learned globals fixed."""

    def score(self, corpus: Corpus) -> float:
        """Mean log-likelihood per word (higher is better)."""

    def forgotten_candidates(self, document: Document, assignment: Assignment,
                             boundary_times: np.ndarray) -> list[Candidate]:
        """Score every (missing action-topic, object-topic, boundary) tuple, best first."""

    def save(self, path: str | Path) -> Path:
        """Write a checkpoint (``wbtm.models.checkpoint`` format)."""
