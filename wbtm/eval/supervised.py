"""A supervised HMM over classes, trained on a labelled corpus's clip words: what the words can
say about the actions when the labels are known.

Each clip's class is its oracle topic (:func:`wbtm.detection.segments.label_assignment`, class 0
"no action" included). The HMM counts, over the training documents, the first clips' classes,
the class transitions between neighbouring clips and, per class, the human words and the object
words (a clip with none counts as one more object symbol), each count plus
:data:`PSEUDO_COUNT`; :meth:`SupervisedHMM.decode` is Viterbi over a document's clips, the word
log-likelihoods weighted by ``word_weight`` (tau: overlapping clips share their frames, and the
topic models temper their words by step / clip length for the same reason,
:func:`wbtm.models.params.word_weight`; 1 counts every clip as independent). It bounds
the unsupervised models from above on the same words: their segments are measured against it in
``wbtm-eval eval.oracle=supervised`` (detection on its segments) and
``scripts/word_bound.py`` (its Frame-Acc, leave-one-video-out).

Pure functions of in-memory corpora; nothing is read or written here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from wbtm.detection.segments import label_assignment
from wbtm.features.corpus import MISSING_WORD, Document
from wbtm.inference.forward_backward import viterbi
from wbtm.models.base import Assignment

__all__ = ["SupervisedHMM", "PSEUDO_COUNT"]

PSEUDO_COUNT = 0.1
"""Added to every count of the HMM's tables."""


def _log_rows(counts: np.ndarray) -> np.ndarray:
    c = counts + PSEUDO_COUNT
    return np.log(c / c.sum(-1, keepdims=True))


@dataclass(frozen=True)
class SupervisedHMM:
    """Log start (C,), transition (C, C), human-word (C, Nw) and object-word (C, No + 1; the last
    column: no object word) tables; ``log_object`` None: the object words are not used;
    ``word_weight``: the exponent of the word likelihoods in :meth:`decode`."""

    log_start: np.ndarray
    log_trans: np.ndarray
    log_human: np.ndarray
    log_object: np.ndarray | None
    word_weight: float = 1.0

    @property
    def n_classes(self) -> int:
        return int(self.log_start.shape[0])

    @classmethod
    def fit(cls, documents: Sequence[Document], n_classes: int, n_human_words: int,
            n_object_words: int = 0, word_weight: float = 1.0) -> SupervisedHMM:
        """Count the tables over labelled ``documents`` (class ids below ``n_classes``); object
        words are used when ``n_object_words`` > 0 and every document has them."""
        if not documents:
            raise ValueError("supervised HMM: no training documents")
        if not 0 < word_weight <= 1:
            raise ValueError(f"supervised HMM: word_weight must be in (0, 1], found {word_weight}")
        objects = n_object_words > 0 and all(d.object_words is not None for d in documents)
        start = np.zeros(n_classes)
        trans = np.zeros((n_classes, n_classes))
        human = np.zeros((n_classes, n_human_words))
        obj = np.zeros((n_classes, n_object_words + 1))
        for d in documents:
            y = label_assignment(d, n_classes).action_topics
            if y.size == 0:
                continue
            hw = _human(d, n_human_words)
            start[y[0]] += 1
            np.add.at(trans, (y[:-1], y[1:]), 1)
            np.add.at(human, (y, hw), 1)
            if objects:
                np.add.at(obj, (y, _objects(d, n_object_words)), 1)
        return cls(_log_rows(start), _log_rows(trans), _log_rows(human),
                   _log_rows(obj) if objects else None, float(word_weight))

    def decode(self, document: Document) -> np.ndarray:
        """(C,) int64: the Viterbi classes of ``document``'s clips."""
        hw = _human(document, self.log_human.shape[1])
        if hw.size == 0:
            return np.zeros(0, np.int64)
        obs = self.log_human.T[hw]
        if self.log_object is not None:
            if document.object_words is None:
                raise ValueError(f"document {document.name!r}: the supervised HMM was trained "
                                 "with object words and this document has none")
            obs = obs + self.log_object.T[_objects(document, self.log_object.shape[1] - 1)]
        obs = self.word_weight * obs
        path, _ = viterbi(torch.from_numpy(self.log_start), torch.from_numpy(self.log_trans),
                          torch.from_numpy(obs)[None], torch.tensor([hw.size]))
        return path[0].numpy().astype(np.int64)

    def assignment(self, document: Document) -> Assignment:
        """The decode as an assignment with one-hot probabilities (topic = class)."""
        z = self.decode(document)
        return Assignment(name=document.name, action_topics=z,
                          action_probs=np.eye(self.n_classes)[z])


def _human(document: Document, n_words: int) -> np.ndarray:
    hw = np.asarray(document.human_words, dtype=np.int64)
    if hw.size and (hw.min() < 0 or hw.max() >= n_words):
        raise ValueError(f"document {document.name!r}: human words outside 0..{n_words - 1}")
    return hw


def _objects(document: Document, n_words: int) -> np.ndarray:
    ow = np.asarray(document.object_words, dtype=np.int64)
    ow = np.where(ow == MISSING_WORD, n_words, ow)
    if ow.size and (ow.min() < 0 or ow.max() > n_words):
        raise ValueError(f"document {document.name!r}: object words outside 0..{n_words - 1}")
    return ow
