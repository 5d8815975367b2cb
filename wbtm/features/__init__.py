"""Video representation: clips, human-skeleton and interactive-object trajectory features,
k-means dictionaries, and the corpus the topic models learn from (paper, "Video Representation"
and "Visual Features").

Main entry points: :func:`run_features` ``(dataset_root, spec, out_dir, cache_dir) -> {scene:
folder}`` (the ``wbtm-features`` command), :func:`build_corpus`, :func:`extract_video`,
:func:`load_corpus`. Nothing heavy is imported eagerly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wbtm._lazy import lazy_attributes

__all__ = ["Corpus", "Document", "MISSING_WORD", "corpus_from_words", "FeaturesSpec",
           "SkeletonSpec", "ObjectSpec", "run_features", "build_corpus", "extract_video",
           "VideoFeatures", "Dictionary", "fit_dictionary", "save_corpus", "load_corpus",
           "make_clips", "ObjectTracker"]

_WHERE = {
    "Corpus": "wbtm.features.corpus", "Document": "wbtm.features.corpus",
    "MISSING_WORD": "wbtm.features.corpus", "corpus_from_words": "wbtm.features.corpus",
    "FeaturesSpec": "wbtm.features.spec",
    "SkeletonSpec": "wbtm.features.spec", "ObjectSpec": "wbtm.features.spec",
    "run_features": "wbtm.features.pipeline", "build_corpus": "wbtm.features.pipeline",
    "extract_video": "wbtm.features.pipeline", "VideoFeatures": "wbtm.features.pipeline",
    "Dictionary": "wbtm.features.dictionary", "fit_dictionary": "wbtm.features.dictionary",
    "save_corpus": "wbtm.features.store", "load_corpus": "wbtm.features.store",
    "make_clips": "wbtm.features.clips", "ObjectTracker": "wbtm.features.objects",
}

if TYPE_CHECKING:  # pragma: no cover
    from wbtm.features.clips import make_clips
    from wbtm.features.corpus import MISSING_WORD, Corpus, Document, corpus_from_words
    from wbtm.features.dictionary import Dictionary, fit_dictionary
    from wbtm.features.objects import ObjectTracker
    from wbtm.features.pipeline import VideoFeatures, build_corpus, extract_video, run_features
    from wbtm.features.spec import FeaturesSpec, ObjectSpec, SkeletonSpec
    from wbtm.features.store import load_corpus, save_corpus


__getattr__ = lazy_attributes(__name__, _WHERE)
