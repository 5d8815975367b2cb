"""The clip-to-frame rules against hand-worked examples; every expected value is derived in the
comments."""

import numpy as np
import pytest

from wbtm.features.frames import frame_clip_index, frame_predictions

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
