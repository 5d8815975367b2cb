"""Metrics against hand-worked examples; every expected value is derived in the comments."""

import numpy as np
import pytest

from wbtm.eval.metrics import (
    Segment,
    average_precision,
    box_iou,
    clip_confidence,
    forgotten_correct,
    fraction_true,
    frame_accuracy,
    object_correct,
    run_count,
    segment_accuracy,
    segment_average_precision,
    segment_iou,
    segments,
)


def test_clip_confidence():
    probs = np.array([[0.7, 0.3], [0.2, 0.8], [0.6, 0.4]])
    np.testing.assert_allclose(clip_confidence(np.array([0, 1, 1]), probs), [0.7, 0.8, 0.4])


def test_segments_skip_background_and_negative():
    # [0,1,1,0,2,2,2,-1,1] -> runs (1,[1,3)), (2,[4,7)), (1,[8,9)); scores = mean confidence.
    v = np.array([0, 1, 1, 0, 2, 2, 2, -1, 1])
    conf = np.array([0, 0.2, 0.4, 0, 0.3, 0.6, 0.9, 0, 1.0])
    segs = segments(v, confidence=conf)
    assert [(s.label, s.start, s.end) for s in segs] == [(1, 1, 3), (2, 4, 7), (1, 8, 9)]
    np.testing.assert_allclose([s.score for s in segs], [0.3, 0.6, 1.0])


def test_segment_iou_with_and_without_mask():
    a, b = Segment(1, 0, 4), Segment(1, 2, 10)
    # Unmasked: intersection [2,4) = 2, union [0,10) = 10 -> 0.2.
    assert segment_iou(a, b) == pytest.approx(0.2)
    # Masked with frames 4..7 invalid: a counts 4, b counts frames 2,3,8,9 = 4, intersection 2,
    # union 4 + 4 - 2 = 6 -> 1/3.
    valid = np.array([1, 1, 1, 1, 0, 0, 0, 0, 1, 1], dtype=bool)
    assert segment_iou(a, b, valid) == pytest.approx(1 / 3)


def test_frame_accuracy_hand_worked():
    # Video 1: class 1 on frames 0-3 predicted 1,1,2,0 -> 2 of 4; frame 4 (label 0) ignored;
    # class 2 on frames 5-7 predicted 2,2,1 -> 2 of 3.
    y1 = np.array([1, 1, 1, 1, 0, 2, 2, 2])
    p1 = np.array([1, 1, 2, 0, 3, 2, 2, 1])
    s = frame_accuracy([y1], [p1])
    assert s.per_class == pytest.approx({1: 0.5, 2: 2 / 3})
    assert s.mean == pytest.approx((0.5 + 2 / 3) / 2)
    # Adding video 2 (class 2 twice, both right) pools frames: class 2 -> (2 + 2) / (3 + 2) = 0.8,
    # class 1 stays 0.5, mean 0.65.
    s = frame_accuracy([y1, np.array([2, 2])], [p1, np.array([2, 2])])
    assert s.mean == pytest.approx(0.65)


def test_segment_accuracy_hand_worked():
    # Video 1: GT (1,[0,10)), (2,[12,20)) with frames 10,11 labelled 0. Prediction
    # (1,[0,4)), (2,[4,20)). GT1 vs P1: IoU 4/10 = 0.4, not > 0.4 -> missed. GT2 vs P2: P2
    # counts non-background frames 4..9 and 12..19 = 14, intersection 8, union 8+14-8 = 14,
    # IoU 0.571 -> detected.
    y1 = np.array([1] * 10 + [0] * 2 + [2] * 8)
    p1 = np.array([1] * 4 + [2] * 16)
    s = segment_accuracy([y1], [p1])
    assert s.per_class == pytest.approx({1: 0.0, 2: 1.0})
    # Video 2: GT (1,[0,6)), prediction (1,[0,5)) and (3,[5,6)): IoU 5/6 -> detected. Class 1 is
    # then 1 of 2, class 2 1 of 1: mean 0.75.
    y2, p2 = np.array([1] * 6), np.array([1] * 5 + [3])
    assert segment_accuracy([y1, y2], [p1, p2]).mean == pytest.approx(0.75)


def test_segment_accuracy_ignores_background_frames_in_iou():
    # GT (1,[0,2)) then 6 background frames; prediction covers all 8 frames with class 1.
    # Counting only labelled frames the IoU is 2/2 = 1 (unmasked it would be 2/8 = 0.25).
    y = np.array([1, 1, 0, 0, 0, 0, 0, 0])
    assert segment_accuracy([y], [np.ones(8, dtype=int)]).mean == 1.0
    # A predicted class must match: the same span predicted as class 2 detects nothing.
    assert segment_accuracy([y], [np.full(8, 2)]).mean == 0.0


def test_average_precision_hand_worked():
    # Ranks: TP, FP, TP, FP with 3 positives: precision at TPs 1/1 and 2/3 -> (1 + 2/3)/3 = 5/9.
    assert average_precision([True, False, True, False], 3) == pytest.approx(5 / 9)
    assert average_precision([], 2) == 0.0
    with pytest.raises(ValueError):
        average_precision([True], 0)


def test_segment_average_precision_hand_worked():
    # A: class-1 video fully predicted 1 at confidence .9 -> TP.
    # B: class-2 video predicted 1 at .8 -> FP for class 1; class 2 has a GT and no prediction.
    # C: class-1 video predicted 1 at .7 -> TP.   D: class-1 video predicted 3 -> class-1 GT missed.
    # Class 1: 3 GT, ranking A(TP) B(FP) C(TP): AP = (1/1 + 2/3) / 3 = 5/9.
    # Class 2: AP 0. Class 3 has no GT and is not averaged. Mean = 5/18.
    ten = np.ones(10, dtype=int)
    labels = [ten, 2 * ten, ten, ten]
    preds = [ten, ten, ten, 3 * ten]
    conf = [0.9 * ten, 0.8 * ten, 0.7 * ten, 0.5 * ten]
    s = segment_average_precision(labels, preds, conf)
    assert s.per_class == pytest.approx({1: 5 / 9, 2: 0.0})
    assert s.mean == pytest.approx(5 / 18)


def test_segment_average_precision_counts_a_duplicate_as_false_positive():
    # GT (1,[0,9)); predictions (1,[0,4)) at .6 and (1,[5,9)) at .9, split by an unmapped frame.
    # Both have IoU 4/9 > 0.4. Ranked: [5,9) TP (precision 1), then [0,4) finds the GT taken ->
    # FP. AP = 1/1 = 1.0 (counting the duplicate as a TP would give 2.0).
    y = np.ones(9, dtype=int)
    p = np.array([1, 1, 1, 1, 0, 1, 1, 1, 1])
    c = np.array([0.6] * 4 + [0] + [0.9] * 4)
    assert segment_average_precision([y], [p], [c]).mean == pytest.approx(1.0)


def test_forgotten_correct():
    # 3 of 5 frames are class 5: 0.6 > 0.5 -> correct; 2 of 4: 0.5 is not > 0.5 -> wrong.
    assert forgotten_correct(5, True, np.array([5, 5, 5, 0, 1]))
    assert not forgotten_correct(5, True, np.array([5, 5, 0, 0]))
    assert not forgotten_correct(5, False)  # claimed none on a forgotten video
    assert forgotten_correct(None, False)  # none on a full video
    assert not forgotten_correct(None, True, np.array([1, 1]))  # false alarm
    assert forgotten_correct(0, False)


def test_box_iou_and_object_correct():
    # Half-overlapping 10x10 boxes: intersection 50, union 150 -> 1/3.
    assert box_iou((0, 0, 10, 10), (5, 0, 15, 10)) == pytest.approx(1 / 3)
    # 4x4 boxes offset by (1,1): intersection 3x3 = 9, union 16 + 16 - 9 = 23.
    assert box_iou((0, 0, 4, 4), (1, 1, 5, 5)) == pytest.approx(9 / 23)
    assert box_iou((0, 0, 1, 1), (2, 2, 3, 3)) == 0.0
    assert box_iou((0, 0, np.nan, 1), (0, 0, 1, 1)) == 0.0
    # (0,0,10,6) inside (0,0,10,10): IoU 60/100 = 0.6 > 0.4; (0,0,10,4): 0.4 is not > 0.4.
    assert object_correct((0, 0, 10, 10), (0, 0, 10, 6))
    assert not object_correct((0, 0, 10, 10), (0, 0, 10, 4))
    assert not object_correct((0, 0, 10, 10), None)


def test_fraction_true():
    assert fraction_true([True, False, True, True]) == 0.75
    assert np.isnan(fraction_true([]))


def test_run_count():
    assert run_count([3, 3, 1, 1, 1, 3]) == 3
    assert run_count([]) == 0 and run_count([5]) == 1
    # ground truth: no-action frames dropped, so an action split by a gap is one segment
    assert run_count([0, 2, 2, 0, 2, 4, 0], drop=0) == 2
    assert run_count([0, 0], drop=0) == 0
