"""Forgotten-action detection, the model-agnostic steps of Algorithm 1 (steps 2-7 and 11).

Given a query document and its topic assignment: merge clips into segments
(:mod:`wbtm.detection.segments`), find the segmentation points T_s, claim "none" when every
action-topic is present, rank the (missing action-topic, object-topic, segmentation point)
tuples (by what the training videos showed, :mod:`wbtm.detection.ranking`, or by the
estimator's Eq. 3, the paper), take the best ``top_tuples``, gather the training segments with
those topics from a :class:`~wbtm.detection.bank.SegmentBank`, keep the one with the highest
:func:`~wbtm.detection.score.forget_score`, and claim "none" when the claim score is below a
threshold chosen on training videos (:mod:`wbtm.detection.calibration`).

Decisions the paper leaves open, fixed here (docs/design.md, *Eq. 3 and the forgotten-action
ranking*):

* The best tuples are taken among missing action-topics that have at least one training
  segment (outside ``exclude_video``): a topic with nothing to retrieve cannot be shown as the
  forgotten action, and letting it take a place would hide the retrievable ones.
* The threshold: a video claims a forgotten action when its claim score is >= the threshold.

This module reads no images and no files, and never looks inside a model: locating the object
in the current frame (steps 8-10) is :mod:`wbtm.detection.locate`, called by whoever holds the
frames.

Shapes: C clips, T frames, F frame-feature dims, K action-topics.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import numpy as np

from wbtm.detection.bank import SegmentBank, finite_box, object_clips
from wbtm.detection.ranking import Structure, expectation, present_topics, rank_candidates
from wbtm.detection.score import forget_score
from wbtm.detection.segments import clip_segments, segmentation_points, smoothed
from wbtm.detection.spec import DetectSpec
from wbtm.features.corpus import Document
from wbtm.models.base import Assignment, Estimator

TOP_TOPICS = 3  # distinct action-topics of the ranking kept in a Detection (attribution: top 3)

__all__ = ["Detection", "query_object_box", "detect", "apply_threshold"]

@dataclass(frozen=True)
class Detection:
    """What Algorithm 1 returns for one query.

    ``forgotten`` says whether a forgotten action is claimed; ``reason`` is ``"detected"``,
    ``"all_topics_present"``, ``"no_segmentation_point"``, ``"no_candidates"`` or
    ``"below_threshold"``. The candidate fields (topics, class, retrieved segment, point, score,
    boxes) describe the best candidate whenever there was one, claimed or not, so that a
    threshold can be chosen afterwards (:func:`apply_threshold`). ``score`` is the claim score
    (``DetectSpec.claim_score``: ``expectation``, how much the chosen topic is expected given
    the present ones, :func:`wbtm.detection.ranking.expectation`, or ``forget_score``);
    ``missing_topics`` and ``top_topics`` (the first ``TOP_TOPICS`` distinct action-topics of
    the ranking, best first) say what the ranking saw.
    ``object_box`` is filled by the caller from :func:`wbtm.detection.locate.locate_forgotten`
    (``box_source`` says how: ``"depth_change"``, ``"superpixels"``, or ``"query_box"`` when no
    colour frame was available).
    """

    query: str
    forgotten: bool
    reason: str
    action_topic: int | None = None
    object_topic: int | None = None
    action_class: int | None = None
    video: str | None = None
    start: int | None = None
    end: int | None = None
    boundary: int | None = None
    boundary_time: float | None = None
    boundary_frame: int | None = None
    score: float | None = None
    threshold: float | None = None
    forget_score: float | None = None
    expectation: float | None = None
    missing_topics: tuple[int, ...] = ()
    top_topics: tuple[int, ...] = ()
    query_box: tuple[float, float, float, float] | None = None
    query_box_frame: int | None = None
    reference_box: tuple[float, float, float, float] | None = None
    reference_box_frame: int | None = None
    object_box: tuple[float, float, float, float] | None = None
    box_source: str | None = None

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (non-finite floats become None)."""
        d = asdict(self)
        for key, value in d.items():
            if isinstance(value, float) and not math.isfinite(value):
                d[key] = None
            elif isinstance(value, tuple) and key.endswith("_topics"):
                d[key] = [int(v) for v in value]
            elif isinstance(value, tuple):
                d[key] = [float(v) for v in value]
        return d


def query_object_box(
    document: Document, assignment: Assignment, object_topic: int | None
) -> tuple[float, float, float, float] | None:
    """The object box extracted in the query: the last clip's valid box among clips of
    ``object_topic`` (with an object word), else the last valid box; None when there is none."""
    return _query_object(document, assignment, object_topic)[0]


def _query_object(
    document: Document, assignment: Assignment, object_topic: int | None
) -> tuple[tuple[float, float, float, float] | None, int | None]:
    if document.object_boxes is None:
        return None, None
    boxes = np.asarray(document.object_boxes)
    valid = np.all(np.isfinite(boxes), axis=1) & object_clips(document)
    chosen = None
    if object_topic is not None and assignment.object_topics is not None:
        same = valid & (np.asarray(assignment.object_topics) == object_topic)
        if same.any():
            chosen = int(np.flatnonzero(same)[-1])
    if chosen is None and valid.any():
        chosen = int(np.flatnonzero(valid)[-1])
    if chosen is None:
        return None, None
    frame = None if document.frame_ranges is None else int(document.frame_ranges[chosen][1]) - 1
    return finite_box(boxes[chosen]), frame


def detect(
    document: Document,
    assignment: Assignment,
    bank: SegmentBank,
    spec: DetectSpec,
    structure: Structure | None = None,
    estimator: Estimator | None = None,
    threshold: float = -math.inf,
    topic_classes: np.ndarray | None = None,
    exclude_video: str | None = None,
) -> Detection:
    """Algorithm 1, steps 2-7 and 11, for one query document.

    Parameters
    ----------
    document, assignment
        The query and its topics (step 1, done by the caller with ``estimator.infer``, or the
        oracle's :func:`~wbtm.detection.segments.label_assignment`).
    bank
        Training segments.
    spec
        Ranking, claim score, run smoothing, frame rule, video ends.
    structure
        What the training videos showed (``spec.ranking="structure"``, and the presence
        probabilities of every detection when given).
    estimator
        Supplies the paper's Eq. 3 candidates (``spec.ranking="paper"``).
    threshold
        Claim "none" when the claim score is below it (-inf: never).
    topic_classes : (K,) int, optional
        Cluster-to-class mapping, for ``action_class``.
    exclude_video
        Never retrieve segments of this video (pass the query's name for training queries).
    """
    if document.frame_features is None:
        raise ValueError(
            f"detect: document {document.name!r} has no frame_features; forget_score needs them"
        )
    if spec.ranking == "structure" and structure is None:
        raise ValueError("detect: ranking 'structure' needs a Structure (learn_structure)")
    if spec.ranking == "paper" and estimator is None:
        raise ValueError("detect: ranking 'paper' needs the estimator (its Eq. 3)")
    assignment = smoothed(assignment, spec.min_run_clips)
    segs = clip_segments(document, assignment, spec.frame_rule)
    n_topics = int(structure.n_topics if structure is not None else estimator.n_action_topics)
    present = {int(k) for k in np.unique(assignment.action_topics)}
    missing = tuple(k for k in range(n_topics) if k not in present)
    if not missing:
        return Detection(document.name, False, "all_topics_present", threshold=threshold)
    points = segmentation_points(document, segs, spec.include_video_ends)
    if not points:
        return Detection(document.name, False, "no_segmentation_point", threshold=threshold,
                         missing_topics=missing)
    # a topic with no training segment has nothing to retrieve (step 5): it cannot be the
    # forgotten action, so it must not take one of the top places
    retrievable = {k for k in missing if bank.candidates(k, None, exclude_video)}
    if spec.ranking == "structure":
        ranked = rank_candidates(structure, assignment, segs, points, spec.time_weight,
                                 allowed=retrievable, term=spec.presence)
    else:
        times = np.array([b.time for b in points])
        ranked = [c for c in estimator.forgotten_candidates(document, assignment, times)
                  if c.action_topic in retrievable and 0 <= c.boundary < len(points)]
        ranked.sort(key=lambda c: -c.log_score)  # stable: the estimator's order breaks ties
    top, seen = [], set()
    for c in ranked:
        key = (c.action_topic, c.object_topic, c.boundary)
        if key not in seen:
            seen.add(key)
            top.append(c)
        if len(top) == spec.top_tuples:
            break
    feats = np.asarray(document.frame_features)
    best = None
    for c in top:
        b = points[c.boundary]
        before = None if b.before is None else feats[segs[b.before].start : segs[b.before].end]
        after = None if b.after is None else feats[segs[b.after].start : segs[b.after].end]
        for s in bank.candidates(c.action_topic, c.object_topic, exclude_video):
            seg_feats = bank.features(s)
            if seg_feats.shape[0] == 0:
                continue
            fs = forget_score(seg_feats, before, after)
            if best is None or fs > best[0]:
                best = (fs, c, s)
    top_topics = tuple(dict.fromkeys(c.action_topic for c in ranked))[:TOP_TOPICS]
    if best is None:
        return Detection(document.name, False, "no_candidates", threshold=threshold,
                         missing_topics=missing, top_topics=top_topics)
    fs, c, s = best
    expected = None
    if structure is not None:
        e = expectation(structure, present_topics(assignment.action_topics, n_topics, 1),
                        spec.presence)
        expected = float(e[c.action_topic])
    score = fs if spec.claim_score == "forget_score" else expected
    b = points[c.boundary]
    claimed = score >= threshold
    qbox, qframe = _query_object(document, assignment, c.object_topic)
    return Detection(
        query=document.name,
        forgotten=claimed,
        reason="detected" if claimed else "below_threshold",
        action_topic=c.action_topic,
        object_topic=c.object_topic,
        action_class=None if topic_classes is None else int(topic_classes[c.action_topic]),
        video=s.video,
        start=s.start,
        end=s.end,
        boundary=c.boundary,
        boundary_time=b.time,
        boundary_frame=b.frame,
        score=score,
        threshold=threshold,
        forget_score=fs,
        expectation=expected,
        missing_topics=missing,
        top_topics=top_topics,
        query_box=qbox,
        query_box_frame=qframe,
        reference_box=s.box,
        reference_box_frame=s.box_frame,
    )


def apply_threshold(detection: Detection, threshold: float) -> Detection:
    """The same detection under another threshold (claims only when a candidate exists)."""
    if detection.score is None:
        return replace(detection, threshold=threshold)
    claimed = detection.score >= threshold
    return replace(
        detection,
        forgotten=claimed,
        reason="detected" if claimed else "below_threshold",
        threshold=threshold,
    )
