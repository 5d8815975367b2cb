"""The ranking learned from normal videos, on hand-made presence patterns and orders: which
absent topic is expected, where it belongs, which object goes with it; the oracle's label
assignment. Expected values are worked out in the comments."""

import math

import numpy as np
import pytest

from wbtm.detection.ranking import (
    expectation,
    learn_structure,
    presence_probability,
    present_topics,
    rank_candidates,
)
from wbtm.detection.segments import (
    Boundary,
    clip_segments,
    label_assignment,
    segmentation_points,
)
from wbtm.features.corpus import Document
from wbtm.models.base import Assignment


def video(name, topics, objects=None, n_topics=5):
    """A document of one clip per frame (1-frame clips) with the given topic sequence."""
    z = np.asarray(topics, dtype=np.int64)
    c = z.size
    ranges = np.stack([np.arange(c), np.arange(c) + 1], 1)
    doc = Document(name, np.zeros(c, np.int64), (np.arange(c) + 0.5) / c, frame_ranges=ranges,
                   frame_features=np.zeros((c, 1), np.float32), labels=z.astype(np.int16))
    ot = None if objects is None else np.asarray(objects, dtype=np.int64)
    return doc, Assignment(name, z, np.eye(n_topics)[z], object_topics=ot)


# Topics: 0 fetch, 1 pour, 2 put back (always after 0 and 1), 3 and 4 another activity.
# Training: fetch/pour/put-back in 6 videos, with 3/4 in half of them; 3/4 alone in 4.
TRAIN = ([[0, 0, 1, 1, 2, 2]] * 3 + [[0, 0, 1, 1, 2, 2, 3, 3, 4, 4]] * 3
         + [[3, 3, 4, 4]] * 4)


def structure(**kw):
    docs, assigns = zip(*(video(f"v{i}", z) for i, z in enumerate(TRAIN)), strict=True)
    return learn_structure(docs, assigns, 5, **kw)


def test_presence_predicts_the_companion_of_present_topics():
    s = structure()
    np.testing.assert_allclose(s.base_rate, [0.6, 0.6, 0.6, 0.7, 0.7])
    fetched_poured = present_topics(np.array([0, 0, 1, 1]), 5)
    p = presence_probability(s, fetched_poured)
    # put-back always comes with fetch and pour; 3 and 4 come in half of those videos
    assert p[2] > 0.8 and p[2] > max(p[3], p[4]) + 0.2
    # a full video: nothing absent is expected
    full = presence_probability(s, present_topics(np.array([0, 1, 2]), 5))
    assert full[3] < 0.7 and full[4] < 0.7


def test_order_puts_the_missing_topic_at_its_place():
    s = structure()
    # log P(0 before 2): 6 videos with both, 0 first in all: (6 + 1) / (6 + 2)
    assert math.exp(s.log_before[0, 2]) == pytest.approx(7 / 8)
    assert math.exp(s.log_before[2, 0]) == pytest.approx(1 / 8)
    doc, a = video("q", [0, 0, 0, 1, 1, 1, 3, 3, 3])  # put-back (2) forgotten before 3
    segs = clip_segments(doc, a)
    points = segmentation_points(doc, segs)
    ranked = rank_candidates(s, a, segs, points)
    best = ranked[0]
    assert best.action_topic == 2 and best.object_topic is None
    # between 1 and 3: after 0 and 1 (as in training), before 3 (3 after 2 in all 3 videos)
    assert points[best.boundary].before == 1
    assert {c.action_topic for c in ranked} == {2, 4}
    assert [c.log_score for c in ranked] == sorted((c.log_score for c in ranked), reverse=True)
    # time weight 0: only presence counts, every point of topic 2 ties
    flat = [c for c in rank_candidates(s, a, segs, points, time_weight=0.0)
            if c.action_topic == 2]
    assert len({round(c.log_score, 12) for c in flat}) == 1
    assert rank_candidates(s, a, segs, points, allowed={4})[0].action_topic == 4


def test_object_association_and_run_smoothing():
    docs, assigns = zip(*(video(f"v{i}", z, objects=np.where(np.asarray(z) == 2, 3, 0))
                          for i, z in enumerate(TRAIN)), strict=True)
    s = learn_structure(docs, assigns, 5, n_object_topics=4)
    # put-back's 6 segments all have object-topic 3: (6 + 1) / (6 + 4)
    assert math.exp(s.log_object[2, 3]) == pytest.approx(7 / 10)
    doc, a = video("q", [0, 0, 1, 1, 3, 3])
    ranked = rank_candidates(s, a, clip_segments(doc, a),
                             segmentation_points(doc, clip_segments(doc, a)))
    assert (ranked[0].action_topic, ranked[0].object_topic) == (2, 3)
    # a one-clip run of topic 2 hides it unless runs are smoothed first
    z = np.array([0, 0, 0, 1, 1, 2, 1, 3, 3])
    assert present_topics(z, 5)[2] and not present_topics(z, 5, min_run_clips=2)[2]


def test_label_assignment_takes_the_class_of_each_clip_centre():
    labels = np.array([0, 1, 1, 1, 2, 2, 2, 0], np.int16)
    ranges = np.stack([np.arange(6), np.arange(6) + 3], 1)  # 3-frame clips [i, i + 3)
    doc = Document("g", np.zeros(6, np.int64), (np.arange(6) + 1.5) / 8, frame_ranges=ranges,
                   labels=labels)
    a = label_assignment(doc, 3)
    # clip i takes frame (2 i + 3) // 2 = i + 1: labels 1, 1, 1, 2, 2, 2
    np.testing.assert_array_equal(a.action_topics, [1, 1, 1, 2, 2, 2])
    np.testing.assert_array_equal(a.action_probs.argmax(1), a.action_topics)
    with pytest.raises(ValueError, match="n_topics"):
        label_assignment(doc, 2)
    with pytest.raises(ValueError, match="labels"):
        label_assignment(Document("x", np.zeros(6, np.int64), doc.timestamps,
                                  frame_ranges=ranges), 3)


def test_no_candidate_without_a_missing_topic_or_a_point():
    s = structure()
    doc, a = video("q", [0, 1, 2, 3, 4])
    assert rank_candidates(s, a, clip_segments(doc, a), [Boundary(0.5, 2, 1, 2)]) == []
    doc, a = video("q", [0, 0])
    assert rank_candidates(s, a, clip_segments(doc, a), []) == []


def test_evidence_ranks_the_companion_above_a_merely_common_topic():
    """Topic 5 ends 90% of the videos whatever else happens; 2 follows 0 and 1 in 4 of 5. In a
    query with 0 and 1 but neither 2 nor 5, 5 is the more probable absent topic, 2 the one
    the present topics point to: evidence ranks 2 first, probability 5."""
    train = ([[0, 1, 2, 5]] * 4 + [[0, 1, 5]] + [[3, 4, 5]] * 4 + [[3, 4]])
    docs, assigns = zip(*(video(f"v{i}", z, n_topics=6) for i, z in enumerate(train)),
                        strict=True)
    s = learn_structure(docs, assigns, 6)
    present = present_topics(np.array([0, 1]), 6)
    prob, evid = expectation(s, present, "probability"), expectation(s, present, "evidence")
    assert prob[5] > prob[2] and evid[2] > evid[5]
