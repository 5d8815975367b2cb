"""Document.num_frames: labels, else frame features, else the end of the last clip; the training
part of a corpus that records its split."""

from __future__ import annotations

import numpy as np

from wbtm.features.corpus import Corpus, Document


def test_num_frames_sources_in_order():
    words, ts = np.zeros(3, np.int64), np.array([0.2, 0.5, 0.8])
    ranges = np.array([[0, 20], [1, 21], [2, 22]])
    assert Document("a", words, ts, frame_ranges=ranges).num_frames == 22
    assert Document("b", words, ts, frame_ranges=ranges,
                    frame_features=np.zeros((30, 4))).num_frames == 30
    assert Document("c", words, ts, frame_ranges=ranges, frame_features=np.zeros((30, 4)),
                    labels=np.zeros(25, np.int16)).num_frames == 25
    assert Document("d", words[:0], ts[:0]).num_frames == 0


def test_training_part_keeps_the_recorded_training_videos_in_corpus_order():
    words, ts = np.zeros(2, np.int64), np.array([0.25, 0.75])
    docs = tuple(Document(n, words, ts) for n in ("v0", "v1", "v2", "v3"))
    split = Corpus(docs, 5, scene="office", meta={"train": ["v3", "v1"], "test": ["v0", "v2"]})
    part = split.training_part()
    assert [d.name for d in part.documents] == ["v1", "v3"]
    assert (part.scene, part.n_human_words, part.meta) == ("office", 5, split.meta)
    unsplit = Corpus(docs, 5)
    assert unsplit.training_part() is unsplit
