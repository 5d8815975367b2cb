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
    frame_clip_index,
    frame_predictions,
    object_correct,
    segment_accuracy,
    segment_average_precision,
    segment_iou,
    segments,
)

# Four 3-frame clips at step 1 over T = 6 frames: [0,3) [1,4) [2,5) [3,6).
RANGES = np.array([[0, 3], [1, 4], [2, 5], [3, 6]])
TOPICS = np.array([0, 0, 1, 1])
CONF = np.array([0.9, 0.8, 0.6, 0.4])


def test_frame_predictions_start_rule():
    # Frame f takes the clip starting at f: f0..f3 -> clips 0..3 -> topics 0,0,1,1; frames 4 and
    # 5 start no clip, so they take the last clip starting before them (clip 3, which covers
    # [3,6)) -> topic 1, confidence 0.4.
    z, c = frame_predictions(TOPICS, RANGES, 6, CONF, rule="start")
    np.testing.assert_array_equal(z, [0, 0, 1, 1, 1, 1])
    np.testing.assert_allclose(c, [0.9, 0.8, 0.6, 0.4, 0.4, 0.4])


def test_frame_predictions_centre_rule():
    # Clip centres 1.5, 2.5, 3.5, 4.5; frame centres 0.5 .. 5.5. Nearest: f0 -> clip 0 (1.5),
    # f1 -> 0, f2 -> 1, f3 -> 2, f4 -> 3, f5 -> 3 (4.5, and clip 3 covers frame 5).
    np.testing.assert_array_equal(frame_clip_index(RANGES, 6, "centre"), [0, 0, 1, 2, 3, 3])
    z, c = frame_predictions(TOPICS, RANGES, 6, CONF, rule="centre")
    np.testing.assert_array_equal(z, [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(c, [0.9, 0.9, 0.8, 0.6, 0.4, 0.4])


def test_frame_clip_index_centre_ties_and_step_one_clips():
    # 2-frame clips [0,2) [1,3) [2,4): centres 1, 2, 3. Frame 1 (centre 1.5) is halfway between
    # clips 0 and 1 -> the earlier, 0; frame 2 (2.5) -> 1.
    np.testing.assert_array_equal(
        frame_clip_index(np.array([[0, 2], [1, 3], [2, 4]]), 4, "centre"), [0, 0, 1, 2])
    # 20-frame clips at step 1 over 60 frames (41 clips): frame f takes the clip starting at
    # f - 10 inside the video, clip 0 for the first frames and clip 40 for the last.
    starts = np.arange(41)
    idx = frame_clip_index(np.stack([starts, starts + 20], 1), 60, "centre")
    assert (idx[30], idx[5], idx[59]) == (20, 0, 40)
    np.testing.assert_array_equal(idx[10:50], np.arange(0, 40))
    # The start rule on the same clips: frame f -> clip f, the last 19 frames -> clip 40.
    idx = frame_clip_index(np.stack([starts, starts + 20], 1), 60, "start")
    np.testing.assert_array_equal(idx, np.minimum(np.arange(60), 40))
    with pytest.raises(ValueError, match="one clip per frame"):
        frame_clip_index(RANGES, 6, "majority")


def test_frame_predictions_majority_rule():
    # Covering clips: f0 {0}: 0; f1 {0,1}: 0,0; f2 {0,1,2}: 0,0,1 -> 0; f3 {1,2,3}: 0,1,1 -> 1;
    # f4 {2,3}: 1; f5 {3}: 1. Confidence = mean over the voting clips of the winner:
    # f0 .9; f1 (.9+.8)/2 = .85; f2 (.9+.8)/2 = .85; f3 (.6+.4)/2 = .5; f4 .5; f5 .4.
    z, c = frame_predictions(TOPICS, RANGES, 6, CONF, rule="majority")
    np.testing.assert_array_equal(z, [0, 0, 0, 1, 1, 1])
    np.testing.assert_allclose(c, [0.9, 0.85, 0.85, 0.5, 0.5, 0.4])


def test_frame_predictions_majority_tie_goes_to_smallest_topic():
    # Frame 1 is covered by clip 0 (topic 2) and clip 1 (topic 1): one vote each -> topic 1.
    z, _ = frame_predictions(np.array([2, 1]), np.array([[0, 2], [1, 3]]), 3, rule="majority")
    np.testing.assert_array_equal(z, [2, 1, 1])


def test_frame_predictions_uncovered_frames():
    # One clip covering [2,4) in 6 frames: frames 0,1,4,5 are covered by nothing -> -1.
    for rule in ("start", "centre", "majority"):
        z, c = frame_predictions(np.array([3]), np.array([[2, 4]]), 6, rule=rule)
        np.testing.assert_array_equal(z, [-1, -1, 3, 3, -1, -1])
        np.testing.assert_array_equal(c, [0, 0, 1, 1, 0, 0])


def test_frame_predictions_rejects_bad_input():
    with pytest.raises(ValueError, match="rule"):
        frame_predictions(TOPICS, RANGES, 6, rule="middle")
    with pytest.raises(ValueError, match="frame_ranges"):
        frame_predictions(TOPICS, RANGES[:3], 6)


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
