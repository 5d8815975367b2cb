"""wbtm: Watch-Bot, unsupervised learning of actions and their relations from RGB-D videos.

The public API, imported lazily (``import wbtm`` loads no torch; a name is imported on first
use)::

    from wbtm import TopicModel, TrainSpec, corpus_from_words
    corpus = corpus_from_words(words_per_video, object_words_per_video)
    model = TopicModel.wbtm(TrainSpec(n_sweeps=200), n_action_topics=20).fit(corpus)
    topics = model.predict(corpus)            # per video: the action-topic of each clip

- estimators: :class:`TopicModel` (``.wbtm()``, ``.catm()``, ``.lda()``), :class:`HMM`, their
  :class:`TrainSpec`, :func:`load_estimator` (any ``model.pt``);
- data: :func:`load_video` (one recording folder), :func:`open_dataset` (a dataset in the
  Watch-n-Patch layout);
- corpora: :class:`Corpus`, :class:`Document`, :func:`corpus_from_words` (from one's own word
  arrays);
- detection: :class:`ModelDetector` (a trained bundle that watches frames and returns
  reminders).

The package folders are the pipeline, in the order data flows: ``data`` (recordings in and out),
``sim`` (the activity simulator), ``features`` (clips, words, corpus), ``inference`` (sampler
kernels), ``models`` (specs, parameters, estimators, checkpoints), ``detection`` (Algorithm 1:
forgotten actions and their objects), ``eval`` (mapping, metrics, protocol), ``runtime``
(devices, pointing, watching) and ``cli`` (Hydra apps).
Nothing is imported eagerly: ``import wbtm`` is cheap.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wbtm._lazy import lazy_attributes

__version__ = "0.1.0"
__all__ = ["__version__", "TopicModel", "HMM", "TrainSpec", "load_estimator", "Corpus",
           "Document", "corpus_from_words", "load_video", "open_dataset", "ModelDetector"]

_WHERE = {
    "TopicModel": "wbtm.models.topic_model", "HMM": "wbtm.models.hmm",
    "TrainSpec": "wbtm.models.spec", "load_estimator": "wbtm.models.registry",
    "Corpus": "wbtm.features.corpus", "Document": "wbtm.features.corpus",
    "corpus_from_words": "wbtm.features.corpus", "load_video": "wbtm.data.recording",
    "open_dataset": "wbtm.data.dataset", "ModelDetector": "wbtm.runtime.detector",
}

if TYPE_CHECKING:  # pragma: no cover
    from wbtm.data.dataset import open_dataset
    from wbtm.data.recording import load_video
    from wbtm.features.corpus import Corpus, Document, corpus_from_words
    from wbtm.models.hmm import HMM
    from wbtm.models.registry import load_estimator
    from wbtm.models.spec import TrainSpec
    from wbtm.models.topic_model import TopicModel
    from wbtm.runtime.detector import ModelDetector


__getattr__ = lazy_attributes(__name__, _WHERE)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
