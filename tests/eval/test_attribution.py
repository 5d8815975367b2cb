"""The attribution's pure parts against hand-worked records: stage shares, the AUC, the
position-only control."""

import numpy as np
import pytest

from wbtm.eval.attribution import (
    auc,
    position_control,
    position_labels,
    position_prior,
    stage_shares,
)


def rec(truth, **kw):
    return {"truth_forgotten_class": truth, **kw}


def test_stage_shares_hand_worked():
    records = [
        # class 5 forgotten: has a topic, missing, ranked second, retrieved wrong, no claim
        rec(5, truth_class_topics=1, missing_classes=[3, 5], top_classes=[3, 5],
            retrieved_correct=False, fa_correct=False, fo_correct=False, score=-2.0),
        # class 4: ranked first, retrieved right, claimed right, box on it
        rec(4, truth_class_topics=2, missing_classes=[4], top_classes=[4],
            retrieved_correct=True, fa_correct=True, fo_correct=True, score=-0.1),
        # class 6: no topic of its own
        rec(6, truth_class_topics=0, missing_classes=[], top_classes=[],
            retrieved_correct=False, fa_correct=False, score=None),
        # full videos: one claims nothing (right), one claims (wrong)
        rec(None, fa_correct=True, score=None), rec(None, fa_correct=False, score=-1.0),
    ]
    s = stage_shares(records)
    assert s == pytest.approx({
        "class_has_topic": 2 / 3, "topic_missing": 2 / 3, "ranked_first": 1 / 3,
        "ranked_top3": 2 / 3, "retrieved_right": 1 / 3, "recall": 1 / 3,
        "object_found": 1 / 2, "full_no_claim": 1 / 2, "fa_acc": 2 / 5,
        # forgotten scores -2, -0.1, -inf against full -inf, -1: pairs won 1 (-2 > -inf) + 2
        # (-0.1) + 0.5 (tie -inf, -inf) of 6
        "auc": 3.5 / 6})


def test_auc_edges():
    assert auc([1.0], [0.0]) == 1.0 and auc([0.0], [1.0]) == 0.0 and auc([1.0], [1.0]) == 0.5
    assert auc([], [1.0]) is None and auc([None], [None]) == 0.5


def test_position_control_names_the_absent_class_seen_at_the_gap():
    # training: class 1 in the first half, class 2 in the second, class 3 everywhere else
    train = [np.repeat([1, 2], 10), np.repeat([1, 3], 10), np.repeat([3, 2], 10)]
    prior = position_prior(train, 4, n_bins=2)
    np.testing.assert_allclose(prior, [[0, 2 / 3, 0, 1 / 3], [0, 0, 2 / 3, 1 / 3]])
    # query [1 ... 3 ...]: absent classes 2; its one point is at 0.5 (bin 1) -> class 2
    assert position_control(np.repeat([1, 3], 10), prior) == 2
    # nothing absent or no point: None
    assert position_control(np.repeat([1, 2, 3], 5), prior) is None
    assert position_control(np.ones(8, np.int64), prior) is None


def test_position_labels_take_the_commonest_class_at_each_relative_time():
    prior = np.array([[0, 2 / 3, 0, 1 / 3], [0, 0, 2 / 3, 1 / 3], [0.5, 0.5, 0, 0]])
    # 6 frames, 3 bins: frame centres at 1/12, 3/12, ... -> bins 0 0 1 1 2 2; a tie (bin 2)
    # goes to the lowest class
    z, conf = position_labels(6, prior)
    np.testing.assert_array_equal(z, [1, 1, 2, 2, 0, 0])
    np.testing.assert_allclose(conf, [2 / 3, 2 / 3, 2 / 3, 2 / 3, 0.5, 0.5])
    # 4 frames: centres at 1/8, 3/8, 5/8, 7/8 -> bins 0 1 1 2
    np.testing.assert_array_equal(position_labels(4, prior)[0], [1, 2, 2, 0])
