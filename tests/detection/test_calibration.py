"""Calibration without labels: cutting a run out of a video, the pseudo-forgotten queries, the
weighted threshold choice, the whole rule on a hand-made split; expected values worked out in
the comments."""

import math

import numpy as np
import pytest

from wbtm.detection.bank import SegmentBank
from wbtm.detection.calibration import (
    Calibration,
    VideoTruth,
    choose_threshold,
    cut_run,
    held_out_structures,
    labelled_accuracy,
    pseudo_calibration,
    pseudo_queries,
    weighted_accuracy,
)
from wbtm.detection.detect import detect
from wbtm.detection.detector import Detector
from wbtm.detection.ranking import learn_structure
from wbtm.detection.segments import label_assignment
from wbtm.detection.spec import DetectSpec
from wbtm.features.corpus import Corpus, Document


def doc(name, classes, length=4):
    """``length`` frames per class, 2-frame clips at step 1, class-coded frame features."""
    labels = np.repeat(np.asarray(classes, dtype=np.int16), length)
    t = labels.size
    starts = np.arange(t - 1)
    ranges = np.stack([starts, starts + 2], 1)
    feats = (10.0 * np.eye(5)[labels]).astype(np.float32)
    return Document(name, np.zeros(starts.size, np.int64), (starts + 1.0) / t,
                    frame_ranges=ranges, frame_features=feats, labels=labels)


def test_cut_run_removes_the_clips_and_their_frames():
    d = doc("v", [1, 2, 3])  # 12 frames, clips [i, i + 2), i = 0..10; centres i + 1
    # centre rule: frame f (centre f + 0.5) takes clip f - 1 (ties: the earlier clip), frame 0
    # clip 0; clips 3..6 give frames 4..7 their topic, exactly class 2
    c = cut_run(d, 3, 7)
    assert c.num_frames == 8 and c.num_clips == 7
    np.testing.assert_array_equal(c.labels, [1, 1, 1, 1, 3, 3, 3, 3])
    np.testing.assert_array_equal(c.frame_features, d.frame_features[[0, 1, 2, 3, 8, 9, 10, 11]])
    # kept clips 0, 1, 2 unchanged; clip 7 [7, 9) held frame 7 (cut) and 8 (now 4) -> [4, 5);
    # clips 8, 9, 10 move up by 4
    np.testing.assert_array_equal(c.frame_ranges, [[0, 2], [1, 3], [2, 4], [4, 5], [4, 6],
                                                   [5, 7], [6, 8]])
    np.testing.assert_allclose(c.timestamps, [1 / 8, 2 / 8, 3 / 8, 4.5 / 8, 5 / 8, 6 / 8,
                                              7 / 8])
    assert np.all(np.diff(c.timestamps) >= 0) and c.timestamps.max() < 1
    assert c.name == "v"


def test_weighted_threshold_takes_the_middle_of_the_last_best_run():
    # scores: positives right at 3 and 5, a negative at 1. Thresholds 1, 2, 4, inf give
    # 0.5 (all claimed), 1.0 (both positives, no negative), 0.75, 0.5: -> 2
    t = choose_threshold([3.0, 5.0, 1.0], [True, True, False], [True, True, False], 0.5)
    assert t == pytest.approx(2.0)
    # a wrong claim at 3.5 among positives right at 4 and 5, negatives at 1 and 2: thresholds
    # 2.75 and 3.75 (midpoints) both claim the two right ones and no negative (weighted
    # 0.5 * 2/3 + 0.5): the middle of that run, 3.25
    t = choose_threshold([3.5, 4.0, 5.0, 1.0, 2.0], [False, True, True, False, False],
                         [True, True, True, False, False], 0.5)
    assert t == pytest.approx(3.25)
    # the negative scores highest: claiming everything (0.5) ties claiming nothing (0.5), and
    # on a tie the fewer claims win: +inf
    t = choose_threshold([3.0, 5.0, 6.0], [True, True, False], [True, True, False], 0.5)
    assert math.isinf(t)
    # plain accuracy keeps the paper's rule: the largest of the best thresholds
    assert choose_threshold([1.0, 2.0], [True, True], [True, True]) == 1.0
    assert math.isinf(choose_threshold([None, float("nan")], [True, True], [True, True]))


def test_weighted_accuracy_corrects_false_alarms_for_forgetful_training_videos():
    # 4 forgotten queries: 3 claim (2 rightly); 4 untouched: 2 claim. recall 2/4, claim rates
    # R = 3/4 and c = 2/4
    claim = [True, True, True, False, True, True, False, False]
    ok = [True, False, True, False, False, False, False, False]
    forgot = [True] * 4 + [False] * 4
    # no contamination: false alarms c = 0.5, accuracy 0.5 * 0.5 + 0.5 * 0.5
    assert weighted_accuracy(claim, ok, forgot, 0.5) == pytest.approx((0.5, 0.5, 0.5))
    # pi = 0.2: false alarms (0.5 - 0.2 * 0.75) / 0.8 = 0.4375; accuracy 0.25 + 0.5 * 0.5625
    assert weighted_accuracy(claim, ok, forgot, 0.5, 0.2) == pytest.approx((0.53125, 0.5,
                                                                           0.4375))
    # pi = 0.9: (0.5 - 0.675) / 0.1 < 0, clipped to no false alarm
    assert weighted_accuracy(claim, ok, forgot, 0.5, 0.9)[2] == 0.0


def test_contamination_lowers_the_threshold_to_the_forgetful_training_videos():
    # positives right at 1.5, 2.5, 3; untouched videos at 0, 0 and two (forgetful) at 2.
    # pi = 0: thresholds 0.75 / 1.75 / 2.25 / 2.75 / inf give 0.75, 0.583, 0.833, 0.667, 0.5
    # -> 2.25. pi = 0.5: at 0.75 c = 0.5, R = 1 -> no false alarm, accuracy 1.0; at 1.75
    # (0.5 - 0.5 * 2/3) / 0.5 = 1/3 -> 0.667; at 2.25 0.833 -> 0.75
    scores = [1.5, 2.5, 3.0, 0.0, 0.0, 2.0, 2.0]
    ok = [True, True, True, False, False, False, False]
    forgot = [True, True, True, False, False, False, False]
    assert choose_threshold(scores, ok, forgot, 0.5) == pytest.approx(2.25)
    assert choose_threshold(scores, ok, forgot, 0.5, 0.5) == pytest.approx(0.75)


SPLIT = [doc(f"full{i}", [1, 2, 3]) for i in range(3)] + [doc(f"other{i}", [1, 4, 3])
                                                         for i in range(2)]


def oracle(docs):
    return [label_assignment(d, 5) for d in docs]


def test_pseudo_queries_cut_each_forgettable_topic_once():
    a = oracle(SPLIT)
    s = learn_structure(SPLIT, a, 5)
    # presence: 0 never (no background), 1 and 3 always, 2 in 3/5, 4 in 2/5: only 2 and 4 are
    # in [0.2, 0.8]
    queries = pseudo_queries(SPLIT, a, s, DetectSpec())
    assert sorted((src, k) for _, src, k in queries) == sorted(
        [(f"full{i}", 2) for i in range(3)] + [(f"other{i}", 4) for i in range(2)])
    for q, _, k in queries:
        assert k not in set(q.labels.tolist()) and q.num_frames == 8


def test_a_topic_left_out_of_the_bank_is_never_cut_nor_reminded():
    """Topic 2 as a background topic (no action): without its segments in the bank, no pseudo
    query cuts it, and a query missing it gets no reminder of it (4, the other missing
    candidate, has segments in other*; with 2 skipped it is the only one left)."""
    a = oracle(SPLIT)
    s = learn_structure(SPLIT, a, 5)
    bank = SegmentBank.from_corpus(Corpus(tuple(SPLIT), 1), a, skip_topics=(2,))
    assert bank.candidates(2) == [] and len(bank.candidates(4)) == 2
    assert len(bank.segments) == 5 * 3 - 3
    queries = pseudo_queries(SPLIT, a, s, DetectSpec(), bank)
    assert sorted((src, k) for _, src, k in queries) == [("other0", 4), ("other1", 4)]
    query = doc("q", [1, 3])
    det = Detector.from_training(Corpus(tuple(SPLIT), 1), a, DetectSpec(calibration_folds=0),
                                 oracle, 5, background_topics=(2,))
    assert det.bank.candidates(2) == []
    found = det.detect(query, label_assignment(query, 5))
    assert found.action_topic == 4 and found.top_topics == (4,)


def test_pseudo_calibration_and_the_labelled_check():
    """Every pseudo query (2 or 4 cut) misses a topic its companions predict; the untouched
    videos miss 2 or 4 too (the other activity), so they score alike: presence 0.6 / 0.4 both.
    The weighted accuracy must then trade them off; whatever it chooses, the claims it makes
    on the pseudo queries retrieve the cut topic (the bank holds 2 in full*, 4 in other*)."""
    a = oracle(SPLIT)
    spec = DetectSpec(time_weights=(1.0,))
    bank = SegmentBank.from_corpus(Corpus(tuple(SPLIT), 1), a)
    s = learn_structure(SPLIT, a, 5)
    cal, negatives = pseudo_calibration(SPLIT, a, bank, spec, oracle, s)
    assert (cal.rule, cal.n_positive, cal.n_negative, cal.time_weight) == ("pseudo", 5, 5, 1.0)
    assert 0.5 <= cal.accuracy <= 1.0
    assert cal.accuracy == pytest.approx(0.5 * cal.recall + 0.5 * (1 - cal.false_alarms))
    assert [d.query for d in negatives] == [d.name for d in SPLIT]
    # labelled check: call other0 a video where class 2 was forgotten; its detection (made
    # without retrieving from itself) names 2 or 4
    truth = {"other0": VideoTruth(2)}
    check = labelled_accuracy(negatives, bank, lambda n: truth.get(n, VideoTruth()), -math.inf)
    assert check in (0.0, 1.0)
    assert labelled_accuracy(negatives, bank, lambda n: VideoTruth(), 0.0) is None


def test_held_out_structures_leave_each_video_s_fold_out():
    a = oracle(SPLIT)
    s = learn_structure(SPLIT, a, 5)
    assert all(h is s for h in held_out_structures(SPLIT, a, s, 0, 1.0))
    # two folds: videos 0, 2, 4 (full0, full2, other1) learn from full1 and other0, where
    # topic 4 is in one video of two; 1, 3 from full0, full2, other1 (one of three)
    two = held_out_structures(SPLIT, a, s, 2, 1.0)
    assert two[0] is two[2] is two[4] and two[1] is two[3]
    assert two[0].n_videos == 2 and two[0].base_rate[4] == pytest.approx(1 / 2)
    assert two[1].n_videos == 3 and two[1].base_rate[4] == pytest.approx(1 / 3)
    # more folds than videos: leave one out
    loo = held_out_structures(SPLIT, a, s, 50, 1.0)
    for i, h in enumerate(loo):
        ref = learn_structure(SPLIT[:i] + SPLIT[i + 1:], a[:i] + a[i + 1:], 5)
        np.testing.assert_array_equal(h.presence_coef, ref.presence_coef)
        np.testing.assert_array_equal(h.log_before, ref.log_before)
        assert h.n_videos == 4


def test_pseudo_calibration_ranks_each_video_without_its_fold():
    """With folds, every untouched video is ranked with the structure learned without it:
    other0 then sees topic 4 in one video of four instead of two of five, so its evidence for
    the missing topic 2, and its score, change."""
    a = oracle(SPLIT)
    spec = DetectSpec(time_weights=(1.0,), calibration_folds=5)
    bank = SegmentBank.from_corpus(Corpus(tuple(SPLIT), 1), a)
    s = learn_structure(SPLIT, a, 5)
    _, negatives = pseudo_calibration(SPLIT, a, bank, spec, oracle, s)
    _, in_sample = pseudo_calibration(SPLIT, a, bank, DetectSpec(time_weights=(1.0,),
                                                                 calibration_folds=0),
                                      oracle, s)
    held = held_out_structures(SPLIT, a, s, 5, 1.0)
    for d, x, h, neg in zip(SPLIT, a, held, negatives, strict=True):
        assert neg.score == pytest.approx(detect(d, x, bank, spec, h,
                                                 exclude_video=d.name).score)
    assert negatives[3].score != pytest.approx(in_sample[3].score)


def test_the_labelled_check_of_a_stored_calibration_ranks_as_the_calibration_did():
    """other0 (called forgetful: class 2) scores -0.541 under the structure of all five videos
    and -0.470 under the one learned without it, and its claim of 2 is right (retrieved from
    full*). At a stored threshold of -0.5 the check claims only with the held-out structure."""
    a = oracle(SPLIT)
    corpus = Corpus(tuple(SPLIT), 1)
    truth = {"other0": VideoTruth(2)}
    stored = Calibration(-0.5, 1.0, "pseudo")
    for folds, check in ((10, 1.0), (0, 0.0)):
        det = Detector.from_training(corpus, a, DetectSpec(calibration_folds=folds), oracle, 5,
                                     truth_of=lambda n: truth.get(n, VideoTruth()),
                                     calibration=stored)
        assert det.labelled_check == check


def test_detector_from_training_with_labels_only_where_there_are_any():
    a = oracle(SPLIT)
    corpus = Corpus(tuple(SPLIT), 1)
    det = Detector.from_training(corpus, a, DetectSpec(), oracle, 5)
    assert det.calibration.rule == "pseudo" and det.labelled_check is None
    # the paper's rule with no labelled video: -inf and a warning
    with pytest.warns(RuntimeWarning, match="no training video with a labelled"):
        paper = Detector.from_training(corpus, a, DetectSpec(calibration="labelled"), oracle, 5)
    assert paper.calibration.threshold == -math.inf and paper.calibration.rule == "none"
    # the labelled rule with one: FA-Acc on it (other1: 2 forgotten, retrieved from full*)
    truth = {"other1": VideoTruth(2)}
    lab = Detector.from_training(corpus, a, DetectSpec(calibration="labelled"), oracle, 5,
                                 truth_of=lambda n: truth.get(n, VideoTruth()))
    assert lab.calibration.rule == "labelled"
    q = doc("q", [1, 3])
    d = lab.detect(q, label_assignment(q, 5))
    assert d.action_topic in (2, 4)
