"""Document.num_frames: labels, else frame features, else the end of the last clip."""

from __future__ import annotations

import numpy as np

from wbtm.features.corpus import Document


def test_num_frames_sources_in_order():
    words, ts = np.zeros(3, np.int64), np.array([0.2, 0.5, 0.8])
    ranges = np.array([[0, 20], [1, 21], [2, 22]])
    assert Document("a", words, ts, frame_ranges=ranges).num_frames == 22
    assert Document("b", words, ts, frame_ranges=ranges,
                    frame_features=np.zeros((30, 4))).num_frames == 30
    assert Document("c", words, ts, frame_ranges=ranges, frame_features=np.zeros((30, 4)),
                    labels=np.zeros(25, np.int16)).num_frames == 25
    assert Document("d", words[:0], ts[:0]).num_frames == 0
