"""Property checks of the metrics (Hypothesis): identities every correct implementation obeys."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from wbtm.eval.mapping import apply_mapping, fit_mapping
from wbtm.eval.metrics import (
    box_iou,
    frame_accuracy,
    segment_accuracy,
    segment_average_precision,
)
from wbtm.features.frames import frame_predictions

label_arrays = st.lists(st.integers(0, 3), min_size=1, max_size=40).map(np.array)
boxes = st.tuples(*[st.floats(0, 50, allow_nan=False)] * 4).map(
    lambda b: (min(b[0], b[2]), min(b[1], b[3]), max(b[0], b[2]), max(b[1], b[3])))


@settings(max_examples=60, deadline=None)
@given(st.lists(label_arrays, min_size=1, max_size=4), st.integers(0, 10**6))
def test_perfect_prediction_scores_one(labels, seed):
    if not any((y > 0).any() for y in labels):
        return
    conf = [np.random.default_rng(seed).uniform(size=y.size) for y in labels]
    assert frame_accuracy(labels, labels).mean == 1.0
    assert segment_accuracy(labels, labels).mean == 1.0
    assert segment_average_precision(labels, labels, conf).mean == 1.0


@settings(max_examples=60, deadline=None)
@given(st.lists(label_arrays, min_size=1, max_size=4), st.permutations(range(4)))
def test_scores_do_not_depend_on_topic_names(labels, perm):
    # Topics = labels under a permutation; the mapping undoes it, so the scores equal the
    # scores of the labels themselves (1 wherever there is a labelled frame).
    topics = [np.array(perm)[y] for y in labels]
    mapping = fit_mapping(topics, labels, 4)
    mapped = [apply_mapping(z, mapping) for z in topics]
    for y, m in zip(labels, mapped, strict=True):
        np.testing.assert_array_equal(m[y > 0], y[y > 0])


@settings(max_examples=100, deadline=None)
@given(boxes, boxes)
def test_box_iou_properties(a, b):
    iou = box_iou(a, b)
    assert 0.0 <= iou <= 1.0 + 1e-12
    assert iou == box_iou(b, a)
    if (a[2] - a[0]) * (a[3] - a[1]) > 0:
        assert abs(box_iou(a, a) - 1.0) < 1e-12


@settings(max_examples=50, deadline=None)
@given(st.lists(st.integers(0, 5), min_size=1, max_size=30).map(np.array))
def test_one_frame_clips_map_to_themselves(topics):
    ranges = np.stack([np.arange(topics.size), np.arange(topics.size) + 1], 1)
    for rule in ("start", "centre", "majority"):
        z, _ = frame_predictions(topics, ranges, topics.size, rule=rule)
        np.testing.assert_array_equal(z, topics)
