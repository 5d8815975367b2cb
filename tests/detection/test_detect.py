"""Algorithm 1's model-agnostic steps on hand-made documents; expected values worked out below.

``ScriptedEstimator`` is a test double: it returns a fixed, hand-written candidate list instead
of computing Eq. 3, so that the detection steps can be checked on their own.
"""

import math

import numpy as np
import pytest

from wbtm.detection.bank import BankSegment, SegmentBank
from wbtm.detection.calibration import choose_threshold
from wbtm.detection.detect import apply_threshold, detect, query_object_box
from wbtm.detection.score import forget_score, mean_distance, windows
from wbtm.detection.segments import Boundary, clip_segments, segmentation_points, smooth_runs
from wbtm.detection.spec import DetectSpec
from wbtm.features.corpus import Corpus, Document
from wbtm.models.base import Assignment, Candidate

# Six 3-frame clips at step 1 over T = 8 frames: clip i covers [i, i+3).
RANGES = np.array([[i, i + 3] for i in range(6)])
TIMES = (np.arange(6) + 0.5) / 6  # 1/12, 3/12, ..., 11/12
TOPICS = np.array([0, 0, 2, 2, 2, 1])


def make_doc(name="query", features=None, **kw):
    if features is None:
        # Query segments (see test_clip_segments): [0,2) -> 0, [2,5) -> 1, [5,8) -> 2.
        features = np.array([0, 0, 1, 1, 1, 2, 2, 2], dtype=np.float32)[:, None]
    return Document(name, np.zeros(6, np.int64), TIMES, frame_ranges=RANGES,
                    frame_features=features, **kw)


def make_assignment(name="query", topics=TOPICS, object_topics=None):
    k = int(max(topics)) + 1
    return Assignment(name, np.asarray(topics), np.eye(max(k, 4))[topics],
                      object_topics=object_topics)


class ScriptedEstimator:
    """Test double: fixed candidates; remembers the boundary times it was asked about."""

    def __init__(self, n_action_topics, candidates):
        self.n_action_topics = n_action_topics
        self._candidates = candidates
        self.seen_times = None

    def forgotten_candidates(self, document, assignment, boundary_times):
        self.seen_times = np.asarray(boundary_times)
        self.seen_topics = np.asarray(assignment.action_topics)
        return list(self._candidates)


def test_windows():
    x = np.arange(10)[:, None]
    # L = 10: 20% = 2 frames; the middle frame is 5, so the middle window is frames 4, 5.
    f, m, t = windows(x)
    assert f.ravel().tolist() == [0, 1] and m.ravel().tolist() == [4, 5]
    assert t.ravel().tolist() == [8, 9]
    # L = 3: ceil(0.6) = 1 frame each: 0, 1, 2.
    f, m, t = windows(np.arange(3)[:, None])
    assert (f.item(), m.item(), t.item()) == (0, 1, 2)
    # L = 1: every window is the one frame.
    assert [w.item() for w in windows(np.array([[7]]))] == [7, 7, 7]


def test_mean_distance():
    # (0,0) to (3,4) is 5 and to (0,1) is 1: mean 3.
    assert mean_distance(np.array([[0, 0]]), np.array([[3, 4], [0, 1]])) == pytest.approx(3.0)


def test_forget_score_hand_worked():
    before = np.zeros((5, 1))  # tail f_qt = [0]
    after = np.ones((5, 1))  # front f_qf = [1]
    # Candidate [0,0,10,1,1]: windows of 1 frame: front 0, middle 10, tail 1.
    # ave(D(pm,qf), D(pm,qt)) = ave(9, 10) = 9.5; max(D(pf,qt), D(pt,qf)) = max(0, 0) = 0.
    seg = np.array([0, 0, 10, 1, 1], dtype=float)[:, None]
    assert forget_score(seg, before, after) == pytest.approx(9.5)
    # Reversed ends [1,1,10,0,0]: max(D(pf,qt), D(pt,qf)) = max(1, 1) = 1 -> 8.5.
    seg2 = np.array([1, 1, 10, 0, 0], dtype=float)[:, None]
    assert forget_score(seg2, before, after) == pytest.approx(8.5)
    # At the video's end (nothing after): D(pm,qt) - D(pf,qt) = 10 - 0.
    assert forget_score(seg, before, None) == pytest.approx(10.0)
    with pytest.raises(ValueError):
        forget_score(seg, None, None)


def test_clip_segments_and_points():
    doc, a = make_doc(), make_assignment()
    segs = clip_segments(doc, a, frame_rule="start")
    # Runs: topic 0 clips [0,2) frames [0,2); topic 2 clips [2,5) frames [2,5); topic 1 clip
    # [5,6) frames [5,8) (the last run ends with the last clip).
    assert [(s.action_topic, s.clip_start, s.clip_end, s.start, s.end) for s in segs] == [
        (0, 0, 2, 0, 2), (2, 2, 5, 2, 5), (1, 5, 6, 5, 8)]
    # Points: (t1 + t2)/2 = (3/12 + 5/12)/2 = 1/3 at frame 2; (t4 + t5)/2 = 10/12 at frame 5.
    pts = segmentation_points(doc, segs)
    assert pts == [Boundary(pytest.approx(1 / 3), 2, 0, 1),
                   Boundary(pytest.approx(10 / 12), 5, 1, 2)]
    # With the video's ends: t0/2 = 1/24 at frame 0 and (11/12 + 1)/2 = 23/24 at frame 8.
    ends = segmentation_points(doc, segs, include_video_ends=True)
    assert ends[0] == Boundary(pytest.approx(1 / 24), 0, None, 0)
    assert ends[-1] == Boundary(pytest.approx(23 / 24), 8, 2, None)


def test_clip_segments_centre_rule():
    # Clip centres 1.5..6.5: frames 0..7 take clips [0,0,1,2,3,4,5,5]. Runs of clips [0,2),
    # [2,5), [5,6) then cover frames [0,3), [3,6), [6,8).
    segs = clip_segments(make_doc(), make_assignment(), frame_rule="centre")
    assert [(s.start, s.end) for s in segs] == [(0, 3), (3, 6), (6, 8)]
    assert [b.frame for b in segmentation_points(make_doc(), segs)] == [3, 6]


def five(values):
    return np.array(values, dtype=np.float32)[:, None]


def make_bank():
    # All bank segments are 5 frames: windows are frames 0 (front), 2 (middle), 4 (tail).
    segs = [
        BankSegment("t1", 3, 0, 0, 5, (0, 0, 1, 1)),   # features [0,0,5,1,1]
        BankSegment("t2", 3, 1, 0, 5, (2, 2, 3, 3)),   # features [1,1,9,2,2]
        BankSegment("query", 3, 1, 0, 5, None),        # its own video: [1,1,20,2,2]
        BankSegment("t4", 3, 2, 0, 5, None),           # object-topic 2, never asked: [1,1,50,2,2]
        BankSegment("t5", 1, 1, 0, 5, None),           # a present topic: never a candidate
    ]
    feats = {"t1": five([0, 0, 5, 1, 1]), "t2": five([1, 1, 9, 2, 2]),
             "query": five([1, 1, 20, 2, 2]), "t4": five([1, 1, 50, 2, 2]),
             "t5": five([0, 0, 99, 0, 0])}
    labels = {"t2": np.array([0, 4, 4, 4, 1])}
    return SegmentBank(segs, feats, labels)


def paper_detect(doc, assignment, estimator, bank, threshold=-math.inf, topic_classes=None,
                 exclude_video=None, **settings):
    """Algorithm 1 as the paper has it: the estimator's Eq. 3 and forget_score."""
    spec = DetectSpec(ranking="paper", claim_score="forget_score", **settings)
    return detect(doc, assignment, bank, spec, estimator=estimator, threshold=threshold,
                  topic_classes=topic_classes, exclude_video=exclude_video)


CANDIDATES = [
    Candidate(3, 0, 0, -1.0),
    Candidate(3, 1, 1, -2.0),
    Candidate(0, 1, 1, -0.5),  # topic 0 is present in the query: dropped
    Candidate(3, 0, 1, -3.0),
    Candidate(3, 2, 0, -9.0),  # fourth: outside the top three
]


def test_detect_hand_worked():
    # Query points: b0 between [0,2) and [2,5): f_qt = [0], f_qf = [1]; b1 between [2,5) and
    # [5,8): f_qt = [1], f_qf = [2]. Top three: (3,0,b0), (3,1,b1), (3,0,b1).
    # t1 at b0: ave(|5-1|, |5-0|) - max(|0-0|, |1-1|) = 4.5; at b1: ave(3, 4) - max(1, 1) = 2.5.
    # t2 at b1: ave(|9-2|, |9-1|) - max(|1-1|, |2-2|) = 7.5  <- best.
    # "query" at b1 would give ave(18, 19) = 18.5 but is excluded (the query's own video).
    est = ScriptedEstimator(4, CANDIDATES)
    det = paper_detect(make_doc(), make_assignment(), est, make_bank(),
                 topic_classes=np.array([5, 6, 7, 8]), exclude_video="query", frame_rule="start")
    np.testing.assert_allclose(est.seen_times, [1 / 3, 10 / 12])
    assert det.forgotten and det.reason == "detected"
    assert (det.action_topic, det.object_topic, det.action_class) == (3, 1, 8)
    assert (det.video, det.start, det.end, det.boundary, det.boundary_frame) == ("t2", 0, 5, 1, 5)
    assert det.score == pytest.approx(7.5) and det.boundary_time == pytest.approx(10 / 12)
    assert det.reference_box == (2, 2, 3, 3)
    # Without excluding the query's own video, its segment wins with 18.5.
    det2 = paper_detect(make_doc(), make_assignment(), est, make_bank(), frame_rule="start")
    assert det2.video == "query" and det2.score == pytest.approx(18.5)
    # A threshold above 7.5 turns the claim into "none" but keeps the candidate.
    det3 = paper_detect(make_doc(), make_assignment(), est, make_bank(), threshold=8.0,
                  exclude_video="query", frame_rule="start")
    assert not det3.forgotten and det3.reason == "below_threshold" and det3.video == "t2"
    assert apply_threshold(det3, 7.0).forgotten
    assert not apply_threshold(det, 7.6).forgotten
    d = det.to_dict()
    assert d["reference_box"] == [2.0, 2.0, 3.0, 3.0] and d["threshold"] is None  # -inf -> None


def test_detect_top_topics_are_distinct_topics_of_the_whole_ranking():
    # K = 5, topic 4 missing and retrievable but ranked fifth: outside the three tuples
    # forget_score looks at (all topic 3), inside the three distinct topics the ranking names.
    bank = make_bank()
    bank = SegmentBank([*bank.segments, BankSegment("t6", 4, 0, 0, 5, None)],
                       {**{s.video: bank.features(s) for s in bank.segments},
                        "t6": five([0, 0, 7, 0, 0])})
    est = ScriptedEstimator(5, [*CANDIDATES, Candidate(4, 0, 0, -10.0)])
    det = paper_detect(make_doc(), make_assignment(), est, bank, exclude_video="query",
                       frame_rule="start")
    assert det.missing_topics == (3, 4)
    assert det.top_topics == (3, 4)
    assert (det.action_topic, det.video) == (3, "t2") and det.score == pytest.approx(7.5)


def test_detect_skips_topics_without_training_segments():
    # K = 5: topic 4 is missing from the query too, but no training segment has it. Its three
    # tuples rank first; were they kept they would fill the top three and nothing could be
    # retrieved. Skipped, the top three are the hand-worked ones above: t2 at b1 with 7.5.
    unretrievable = [Candidate(4, 0, 0, -0.1), Candidate(4, 1, 1, -0.2), Candidate(4, 0, 1, -0.3)]
    est = ScriptedEstimator(5, unretrievable + CANDIDATES)
    det = paper_detect(make_doc(), make_assignment(), est, make_bank(), exclude_video="query",
                       frame_rule="start")
    assert det.forgotten and (det.action_topic, det.video) == (3, "t2")
    assert det.score == pytest.approx(7.5)
    # Topic 3's only segments all in the excluded video: nothing is retrievable at all.
    only_own = SegmentBank([BankSegment("query", 3, 1, 0, 5, None)],
                           {"query": five([1, 1, 20, 2, 2])})
    det2 = paper_detect(make_doc(), make_assignment(), ScriptedEstimator(4, CANDIDATES), only_own,
                  exclude_video="query", frame_rule="start")
    assert det2.reason == "no_candidates" and det2.score is None


def test_smooth_runs():
    # Runs 0x3, 1x1, 0x2, 2x3: the 1-clip run joins its longer neighbour (0x3) -> 0x6, 2x3.
    np.testing.assert_array_equal(smooth_runs([0, 0, 0, 1, 0, 0, 2, 2, 2], 2),
                                  [0, 0, 0, 0, 0, 0, 2, 2, 2])
    # Equal neighbours: the earlier one wins.
    np.testing.assert_array_equal(smooth_runs([1, 1, 0, 2, 2], 2), [1, 1, 1, 2, 2])
    # Everything short: [0,1,2] -> the first run (no left neighbour) joins the right: [1,1,2];
    # then the 2 joins the 1s -> one run left, stop.
    np.testing.assert_array_equal(smooth_runs([0, 1, 2], 5), [1, 1, 1])
    np.testing.assert_array_equal(smooth_runs([0, 1, 0], 1), [0, 1, 0])


def test_detect_min_run_clips_unhides_a_flickering_topic():
    # Query topics [0,0,0,3,2,2]: one stray clip of topic 3 makes it "present", so the only
    # candidate (topic 3) is dropped. Merging runs under 2 clips turns the stray clip into 0:
    # runs 0x4, 2x2, one point, topic 3 missing -> the bank's (3, 0) segment t1 is retrieved.
    a = make_assignment(topics=np.array([0, 0, 0, 3, 2, 2]))
    est = ScriptedEstimator(4, [Candidate(3, 0, 0, -1.0)])
    assert paper_detect(make_doc(), a, est, make_bank()).reason == "no_candidates"
    det = paper_detect(make_doc(), a, est, make_bank(), min_run_clips=2)
    assert det.forgotten and det.video == "t1"
    np.testing.assert_array_equal(est.seen_topics, [0, 0, 0, 0, 2, 2])


def test_detect_all_topics_present_claims_none():
    class Refuses(ScriptedEstimator):
        def forgotten_candidates(self, *a):
            raise AssertionError("must not be asked when every topic is present")

    det = paper_detect(make_doc(), make_assignment(), Refuses(3, []), make_bank())
    assert not det.forgotten and det.reason == "all_topics_present" and det.score is None


def test_detect_no_candidates():
    det = paper_detect(make_doc(), make_assignment(), ScriptedEstimator(4, []), make_bank())
    assert not det.forgotten and det.reason == "no_candidates"


def test_bank_candidates_fallback():
    bank = make_bank()
    assert [s.video for s in bank.candidates(3, 2)] == ["t4"]
    # No segment of (3, 7): every segment of topic 3.
    assert [s.video for s in bank.candidates(3, 7)] == ["t1", "t2", "query", "t4"]
    assert [s.video for s in bank.candidates(3, None, exclude_video="t1")] == ["t2", "query", "t4"]
    assert bank.labels(bank.segments[1]).tolist() == [0, 4, 4, 4, 1]
    assert bank.labels(bank.segments[0]) is None


NAN4 = [np.nan] * 4
BOXES = np.array([[0, 0, 1, 1], NAN4, NAN4, [3, 3, 4, 4], [5, 5, 6, 6], NAN4], dtype=np.float32)
OBJ_WORDS = np.array([5, -1, 4, 3, 3, -1])
OBJ_TOPICS = np.array([0, 1, 1, 1, 1, 0])


def test_bank_from_corpus():
    labels = np.arange(8, dtype=np.int16)
    doc = make_doc("train", object_words=OBJ_WORDS, object_boxes=BOXES, labels=labels)
    a = make_assignment("train", object_topics=OBJ_TOPICS)
    bank = SegmentBank.from_corpus(Corpus((doc,), 1, 6), [a], frame_rule="start")
    # seg0 clips 0,1: only clip 0 has an object word -> object-topic 0; box of clip 0.
    # seg1 clips 2,3,4: topics 1,1,1 -> 1; valid boxes at clips 3, 4, middle clip 3 -> (3,3,4,4).
    # seg2 clip 5: no object word -> all its clips: topic 0; no valid box.
    # box_frame is the last frame of the box's clip: clip 0 -> 2, clip 3 -> 5.
    got = [(s.action_topic, s.object_topic, s.start, s.end, s.box, s.box_frame)
           for s in bank.segments]
    assert got == [(0, 0, 0, 2, (0, 0, 1, 1), 2), (2, 1, 2, 5, (3, 3, 4, 4), 5),
                   (1, 0, 5, 8, None, None)]
    assert bank.labels(bank.segments[1]).tolist() == [2, 3, 4]
    assert bank.features(bank.segments[2]).ravel().tolist() == [2, 2, 2]
    with pytest.raises(ValueError, match="no assignment"):
        SegmentBank.from_corpus(Corpus((doc,), 1, 6), [])


def test_query_object_box():
    doc = make_doc(object_words=OBJ_WORDS, object_boxes=BOXES)
    a = make_assignment(object_topics=OBJ_TOPICS)
    # Valid boxes at clips 0 (topic 0), 3 and 4 (topic 1).
    assert query_object_box(doc, a, 1) == (5, 5, 6, 6)  # last valid clip of topic 1: clip 4
    assert query_object_box(doc, a, 0) == (0, 0, 1, 1)  # clip 0
    assert query_object_box(doc, a, 9) == (5, 5, 6, 6)  # no clip of topic 9: last valid box
    assert query_object_box(make_doc(), a, 1) is None


def test_choose_threshold_forgotten_only():
    # Claim iff score >= t. Candidates: 1 (claim all), 1.5, 2.5, inf.
    # t=1: claims v0,v1,v2 -> v0, v2 right (v1 wrong segment, v3 no candidate) = 2/4.
    # t=1.5: claims v0, v2 -> 2/4.  t=2.5: 1/4.  inf: 0.  Tie 2/4 -> the larger, 1.5.
    t = choose_threshold([3.0, 1.0, 2.0, None], [True, False, True, False], [True] * 4)
    assert t == 1.5


def test_choose_threshold_with_a_full_video():
    # v2 is a full video (claiming it is wrong). Candidates 2, 2.25, 2.75, inf:
    # t=2: v0 ok, v1 ok, v2 wrong = 2/3. t=2.25: only v0 ok = 1/3. t=2.75: v0 ok, v1 missed,
    # v2 ok = 2/3. inf: v2 ok = 1/3. Tie at 2/3 -> 2.75.
    assert choose_threshold([3.0, 2.0, 2.5], [True, True, False], [True, True, False]) == 2.75
    # Making v2's false alarm score lower than every correct one separates them: candidates
    # 1, (1+3)/2 = 2, (3+4)/2 = 3.5, inf -> t=2 claims v0, v1 and not v2 = 3/3 (t=3.5: 2/3).
    assert choose_threshold([3.0, 4.0, 1.0], [True, True, False], [True, True, False]) == 2.0


def test_choose_threshold_edge_cases():
    assert choose_threshold([], [], []) == math.inf
    assert choose_threshold([None], [False], [True]) == math.inf
    with pytest.raises(ValueError):
        choose_threshold([1.0], [True, False], [True])
