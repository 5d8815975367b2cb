"""Cluster-to-class mapping against a hand-counted contingency table."""

import numpy as np
import pytest

from wbtm.eval.mapping import apply_mapping, fit_mapping, map_topics, topic_class_counts


def test_mapping_hand_counted():
    # Video 1: topic 0 covers classes 1,1,2 -> {1: 2, 2: 1}; topic 1 covers 2,2 -> {2: 2};
    # topic 2 covers only background frames (ignored); the uncovered frame (-1, class 3) ignored.
    # Video 2: topic 2 covers class 3 once and class 1 once -> a tie, broken to class 1.
    # Topic 3 never occurs -> class 0.
    z = [np.array([0, 0, 0, 1, 1, 2, 2, -1]), np.array([2, 2])]
    y = [np.array([1, 1, 2, 2, 2, 0, 0, 3]), np.array([3, 1])]
    counts = topic_class_counts(z, y, n_topics=4)
    expected = np.array([[0, 2, 1, 0], [0, 0, 2, 0], [0, 1, 0, 1], [0, 0, 0, 0]])
    np.testing.assert_array_equal(counts, expected)
    np.testing.assert_array_equal(map_topics(counts), [1, 2, 1, 0])
    np.testing.assert_array_equal(fit_mapping(z, y, 4), [1, 2, 1, 0])


def test_apply_mapping():
    np.testing.assert_array_equal(apply_mapping(np.array([0, 3, -1, 2]), np.array([1, 2, 1, 0])),
                                  [1, 0, 0, 1])


def test_mapping_validates():
    with pytest.raises(ValueError, match="n_topics"):
        topic_class_counts([np.array([5])], [np.array([1])], n_topics=3)
    with pytest.raises(ValueError, match="video 0"):
        topic_class_counts([np.array([0, 1])], [np.array([1])], n_topics=3)
