"""Forgotten-action detection, the model-agnostic steps of Algorithm 1 (steps 2-7 and 11).

Given a query document, its topic assignment and a fitted estimator: merge clips into segments
(runs of one action-topic), find the segmentation points T_s, claim "none" when every
action-topic is present, ask the estimator for the ranked (missing action-topic, object-topic,
segmentation point) tuples (Eq. 3, computed by the model itself), take the top three, gather
the training segments with those topics from a :class:`SegmentBank`, keep the one with the
highest :func:`forget_score`, and claim "none" when that is below a threshold chosen on training
videos (:func:`choose_threshold`).

This module reads no images and no files, and never looks inside a model: locating the object
in the current frame (steps 8-10) is :mod:`wbtm.inference.locate`, called by whoever holds the
frames.

Decisions the paper leaves open (docs/design.md, *Eq. 3 and the forgotten-action ranking*,
*Threshold and calibration*, *forget_score windows*), fixed here:

* Segment frames follow the clip-to-frame rule of the evaluation
  (:func:`wbtm.eval.metrics.frame_clip_index`, ``frame_rule`` "start" or "centre"; "majority"
  uses "start"): a run of clips ``c0..c1-1`` covers the frames that take their topic from
  those clips. Under "start" that is from the start of clip ``c0`` to the start of clip ``c1``
  (the last run: to the end of the last clip). A run that gets no frame is dropped.
* A segmentation point between segments ``i`` and ``i+1`` is at the mean of the timestamps of the
  last clip of ``i`` and the first clip of ``i+1``. With ``include_video_ends`` the start and
  end of the video are segmentation points too (for forgetting the first or last action);
  there :func:`forget_score` uses the one neighbouring segment that exists.
* A training segment's object-topic is the most frequent object-topic among its clips that have
  an object word (all its clips when none has); "segments with topics (k, p)" are the training
  segments of action-topic k whose object-topic is p. When no training segment has (k, p), the
  segments of action-topic k are used. A segment from the query's own video is never retrieved
  when ``exclude_video`` is given (leave-one-out on training videos).
* front / middle / tail windows are ``ceil(0.2 L)`` frames (at least one) at the start, centred
  on the middle frame, and at the end of a segment of L frames.
* The top three tuples are taken among missing action-topics that have at least one training
  segment (outside ``exclude_video``): a topic with nothing to retrieve cannot be shown as the
  forgotten action, and letting it take a place would hide the retrievable ones.
* The threshold: a video claims a forgotten action when its best score is >= the threshold.
* Optional, off by default (``min_run_clips=1``, the paper): runs of fewer than
  ``min_run_clips`` clips are merged into a neighbouring run before step 2
  (:func:`smooth_runs`), for the query and the bank alike. Per-clip topic assignments flicker;
  one stray clip of a topic makes it "present", hides it from the missing topics and adds
  segmentation points.

Shapes: C clips, T frames, F frame-feature dims, K action-topics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.spatial.distance import cdist

from wbtm.eval.metrics import frame_clip_index
from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.models.base import Assignment, Estimator

__all__ = [
    "TOP_TUPLES",
    "WINDOW_FRACTION",
    "QuerySegment",
    "Boundary",
    "BankSegment",
    "SegmentBank",
    "Detection",
    "smooth_runs",
    "clip_segments",
    "segmentation_points",
    "windows",
    "mean_distance",
    "forget_score",
    "query_object_box",
    "detect",
    "apply_threshold",
    "choose_threshold",
]

TOP_TUPLES = 3
"""Algorithm 1, step 5: the top three (action-topic, object-topic, point) tuples."""
WINDOW_FRACTION = 0.2
"""front / middle / tail are 20% of a segment's length (the paper's footnote)."""


@dataclass(frozen=True)
class QuerySegment:
    """A run of clips ``[clip_start, clip_end)`` with one action-topic, over frames
    ``[start, end)``."""

    action_topic: int
    clip_start: int
    clip_end: int
    start: int
    end: int


@dataclass(frozen=True)
class Boundary:
    """A segmentation point: normalised ``time`` and ``frame``, between segment ``before`` and
    segment ``after`` (indices into the query's segments; None at the video's start / end)."""

    time: float
    frame: int
    before: int | None
    after: int | None


@dataclass(frozen=True)
class BankSegment:
    """A training segment: ``video`` frames ``[start, end)``, its action-topic, object-topic
    (None for models without objects) and one object box ``(x0, y0, x1, y1)`` (the valid box of
    the clip nearest its middle; None when it has none), seen in frame ``box_frame`` (that
    clip's last frame)."""

    video: str
    action_topic: int
    object_topic: int | None
    start: int
    end: int
    box: tuple[float, float, float, float] | None
    box_frame: int | None = None


def _require_ranges(document: Document) -> np.ndarray:
    if document.frame_ranges is None:
        raise ValueError(f"document {document.name!r}: frame_ranges is None; patching needs them")
    return np.asarray(document.frame_ranges, dtype=np.int64)


def smooth_runs(topics: np.ndarray, min_run: int) -> np.ndarray:
    """Merge runs shorter than ``min_run`` clips into a neighbouring run, shortest first.

    A short run takes the topic of its longer neighbour (the earlier one on a tie); runs that
    become adjacent with the same topic merge. Stops when every run has ``min_run`` clips or
    one run is left. ``min_run <= 1`` returns a copy.
    """
    z = np.asarray(topics, dtype=np.int64).copy()
    if min_run <= 1 or z.size == 0:
        return z
    while True:
        change = np.flatnonzero(np.diff(z)) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [z.size]])
        if starts.size <= 1:
            return z
        lengths = ends - starts
        i = int(np.argmin(lengths))  # first shortest
        if lengths[i] >= min_run:
            return z
        left = lengths[i - 1] if i > 0 else -1
        right = lengths[i + 1] if i + 1 < lengths.size else -1
        j = i - 1 if left >= right else i + 1
        z[starts[i] : ends[i]] = z[starts[j]]


def _smoothed(assignment: Assignment, min_run: int) -> Assignment:
    if min_run <= 1:
        return assignment
    return replace(assignment, action_topics=smooth_runs(assignment.action_topics, min_run))


def clip_segments(
    document: Document, assignment: Assignment, frame_rule: str = "centre"
) -> list[QuerySegment]:
    """Algorithm 1, step 2: runs of equal action-topic, with their frames (see the module
    docstring for ``frame_rule``)."""
    topics = np.asarray(assignment.action_topics, dtype=np.int64)
    ranges = _require_ranges(document)
    if topics.shape[0] != document.num_clips or ranges.shape[0] != document.num_clips:
        raise ValueError(
            f"document {document.name!r}: {document.num_clips} clips but the assignment has "
            f"{topics.shape[0]} and frame_ranges {ranges.shape[0]}"
        )
    if topics.size == 0:
        return []
    rule = "centre" if frame_rule == "centre" else "start"
    idx = frame_clip_index(ranges, document.num_frames, rule)
    covered = np.flatnonzero(idx >= 0)
    clip_of = idx[covered]  # non-decreasing
    change = np.flatnonzero(np.diff(topics)) + 1
    bounds = np.concatenate([[0], change, [topics.size]])
    out = []
    for c0, c1 in zip(bounds[:-1], bounds[1:], strict=True):
        lo = np.searchsorted(clip_of, c0, side="left")
        hi = np.searchsorted(clip_of, c1, side="left")
        if hi > lo:
            out.append(QuerySegment(int(topics[c0]), int(c0), int(c1), int(covered[lo]),
                                    int(covered[hi - 1]) + 1))
    return out


def segmentation_points(
    document: Document, segs: Sequence[QuerySegment], include_video_ends: bool = False
) -> list[Boundary]:
    """The segmentation points T_s of a query (see the module docstring)."""
    t = np.asarray(document.timestamps, dtype=np.float64)
    out = []
    if include_video_ends and segs:
        out.append(Boundary(float(t[0]) / 2, segs[0].start, None, 0))
    for i in range(len(segs) - 1):
        last, first = segs[i].clip_end - 1, segs[i + 1].clip_start
        out.append(Boundary(float(t[last] + t[first]) / 2, segs[i + 1].start, i, i + 1))
    if include_video_ends and segs:
        out.append(Boundary((float(t[-1]) + 1.0) / 2, segs[-1].end, len(segs) - 1, None))
    return out


def windows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """front, middle and tail of a segment's frames ``x`` (L, F): ``ceil(0.2 L)`` frames each."""
    n_frames = x.shape[0]
    if n_frames == 0:
        raise ValueError("windows: empty segment")
    n = max(1, math.ceil(round(WINDOW_FRACTION * n_frames, 9)))
    mid = n_frames // 2
    s = min(max(0, mid - n // 2), n_frames - n)
    return x[:n], x[s : s + n], x[n_frames - n :]


def mean_distance(a: np.ndarray, b: np.ndarray) -> float:
    """D(a, b): mean Euclidean distance over all pairs of a row of ``a`` and a row of ``b``."""
    return float(np.mean(cdist(np.asarray(a, np.float64), np.asarray(b, np.float64))))


def forget_score(
    segment: np.ndarray, before: np.ndarray | None, after: np.ndarray | None
) -> float:
    """The paper's forget_score of a candidate segment inserted at a segmentation point.

    ``ave(D(f_pm, f_qf), D(f_pm, f_qt)) - max(D(f_pf, f_qt), D(f_pt, f_qf))``, where f_pf, f_pm,
    f_pt are the front, middle and tail of the candidate, f_qt the tail of the query segment
    before the point and f_qf the front of the one after it. At a video end only the existing
    neighbour's terms enter the average and the maximum.

    Parameters
    ----------
    segment : (L, F)
        Frame features of the candidate (training) segment.
    before, after : (Lb, F) and (La, F) or None
        Frame features of the query segments before and after the point.
    """
    if before is None and after is None:
        raise ValueError("forget_score: a segmentation point needs a segment on one side")
    pf, pm, pt = windows(segment)
    differ, similar = [], []
    if before is not None:
        qt = windows(before)[2]
        differ.append(mean_distance(pm, qt))
        similar.append(mean_distance(pf, qt))
    if after is not None:
        qf = windows(after)[0]
        differ.append(mean_distance(pm, qf))
        similar.append(mean_distance(pt, qf))
    return float(np.mean(differ) - max(similar))


def _finite_box(box: np.ndarray) -> tuple[float, float, float, float] | None:
    return tuple(float(v) for v in box) if np.all(np.isfinite(box)) else None  # type: ignore


def _object_clips(document: Document) -> np.ndarray:
    if document.object_words is None:
        return np.ones(document.num_clips, dtype=bool)
    return np.asarray(document.object_words) != MISSING_WORD


class SegmentBank:
    """The training segments with what forget_score and the reminder need (Algorithm 1, step 5).

    Build it with :meth:`from_corpus`; it keeps references to the documents' frame features and
    labels (no copies).
    """

    def __init__(
        self,
        segments: Sequence[BankSegment],
        features: dict[str, np.ndarray],
        labels: dict[str, np.ndarray | None] | None = None,
    ) -> None:
        self.segments = tuple(segments)
        self._features = features
        self._labels = labels or {}
        self._by_topic: dict[int, list[BankSegment]] = {}
        for s in self.segments:
            self._by_topic.setdefault(s.action_topic, []).append(s)

    @classmethod
    def from_corpus(
        cls,
        corpus: Corpus,
        assignments: Sequence[Assignment],
        frame_rule: str = "centre",
        min_run_clips: int = 1,
    ) -> SegmentBank:
        """Segments of every training document under its assignment (matched by name), after
        :func:`smooth_runs` with ``min_run_clips``."""
        by_name = {a.name: _smoothed(a, min_run_clips) for a in assignments}
        segs: list[BankSegment] = []
        features: dict[str, np.ndarray] = {}
        labels: dict[str, np.ndarray | None] = {}
        for doc in corpus.documents:
            if doc.name not in by_name:
                raise ValueError(f"SegmentBank: no assignment for training document {doc.name!r}")
            if doc.frame_features is None:
                raise ValueError(
                    f"SegmentBank: document {doc.name!r} has no frame_features; forget_score "
                    "needs per-frame features"
                )
            a = by_name[doc.name]
            features[doc.name] = doc.frame_features
            labels[doc.name] = doc.labels
            has_obj = _object_clips(doc)
            boxes = None if doc.object_boxes is None else np.asarray(doc.object_boxes)
            ranges = _require_ranges(doc)
            for q in clip_segments(doc, a, frame_rule):
                obj = None
                if a.object_topics is not None:
                    clips = np.arange(q.clip_start, q.clip_end)
                    chosen = clips[has_obj[clips]] if has_obj[clips].any() else clips
                    obj = int(np.bincount(np.asarray(a.object_topics)[chosen]).argmax())
                box, box_frame = None, None
                if boxes is not None:
                    valid = [
                        c for c in range(q.clip_start, q.clip_end) if np.all(np.isfinite(boxes[c]))
                    ]
                    if valid:
                        mid = (q.clip_start + q.clip_end - 1) / 2
                        best = min(valid, key=lambda c: abs(c - mid))
                        box, box_frame = _finite_box(boxes[best]), int(ranges[best, 1]) - 1
                segs.append(
                    BankSegment(doc.name, q.action_topic, obj, q.start, q.end, box, box_frame)
                )
        return cls(segs, features, labels)

    def candidates(
        self, action_topic: int, object_topic: int | None = None, exclude_video: str | None = None
    ) -> list[BankSegment]:
        """Segments of ``action_topic`` (and ``object_topic`` unless None); when none has that
        object-topic, all segments of ``action_topic``."""
        pool = [s for s in self._by_topic.get(action_topic, []) if s.video != exclude_video]
        if object_topic is None:
            return pool
        matched = [s for s in pool if s.object_topic == object_topic]
        return matched or pool

    def features(self, segment: BankSegment) -> np.ndarray:
        """Frame features of ``segment``, (L, F)."""
        return self._features[segment.video][segment.start : segment.end]

    def labels(self, segment: BankSegment) -> np.ndarray | None:
        """Ground-truth labels of ``segment``'s frames (evaluation only), or None."""
        return self.frame_labels(segment.video, segment.start, segment.end)

    def frame_labels(self, video: str, start: int, end: int) -> np.ndarray | None:
        """Ground-truth labels of frames ``[start, end)`` of training ``video``, or None."""
        y = self._labels.get(video)
        return None if y is None else np.asarray(y)[start:end]


@dataclass(frozen=True)
class Detection:
    """What Algorithm 1 returns for one query.

    ``forgotten`` says whether a forgotten action is claimed; ``reason`` is ``"detected"``,
    ``"all_topics_present"``, ``"no_segmentation_point"``, ``"no_candidates"`` or
    ``"below_threshold"``. The candidate fields (topics, class, retrieved segment, point, score,
    boxes) describe the best candidate whenever there was one, claimed or not, so that a
    threshold can be chosen afterwards (:func:`apply_threshold`). ``object_box`` is filled by the
    caller from :func:`wbtm.inference.locate.locate_forgotten` (``box_source`` says how:
    ``"depth_change"``, ``"superpixels"``, or ``"query_box"`` when no colour frame was
    available).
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
    valid = np.all(np.isfinite(boxes), axis=1) & _object_clips(document)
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
    return _finite_box(boxes[chosen]), frame


def detect(
    document: Document,
    assignment: Assignment,
    estimator: Estimator,
    bank: SegmentBank,
    threshold: float = -math.inf,
    topic_classes: np.ndarray | None = None,
    include_video_ends: bool = False,
    exclude_video: str | None = None,
    frame_rule: str = "centre",
    min_run_clips: int = 1,
) -> Detection:
    """Algorithm 1, steps 2-7 and 11, for one query document.

    Parameters
    ----------
    document, assignment
        The query and its topics (step 1, done by the caller with ``estimator.infer``).
    estimator
        Supplies ``n_action_topics`` and the ranked candidates (Eq. 3).
    bank
        Training segments.
    threshold
        Claim "none" when the best forget_score is below it (-inf: never).
    topic_classes : (K,) int, optional
        Cluster-to-class mapping, for ``action_class``.
    include_video_ends
        Also consider inserting before the first and after the last segment.
    exclude_video
        Never retrieve segments of this video (pass the query's name for training queries).
    frame_rule
        Which frames a run of clips covers (as the bank was built with).
    min_run_clips
        Merge runs shorter than this before anything else (:func:`smooth_runs`; 1: never). The
        estimator then sees the smoothed assignment.
    """
    if document.frame_features is None:
        raise ValueError(
            f"detect: document {document.name!r} has no frame_features; forget_score needs them"
        )
    assignment = _smoothed(assignment, min_run_clips)
    segs = clip_segments(document, assignment, frame_rule)
    n_topics = int(estimator.n_action_topics)
    present = {int(k) for k in np.unique(assignment.action_topics)}
    if present >= set(range(n_topics)):
        return Detection(document.name, False, "all_topics_present", threshold=threshold)
    points = segmentation_points(document, segs, include_video_ends)
    if not points:
        return Detection(document.name, False, "no_segmentation_point", threshold=threshold)
    times = np.array([b.time for b in points])
    # a topic with no training segment has nothing to retrieve (step 5): it cannot be the
    # forgotten action, so it must not take one of the top three places
    retrievable = {
        k for k in range(n_topics) if k not in present and bank.candidates(k, None, exclude_video)
    }
    ranked = [
        c
        for c in estimator.forgotten_candidates(document, assignment, times)
        if c.action_topic in retrievable and 0 <= c.boundary < len(points)
    ]
    ranked.sort(key=lambda c: -c.log_score)  # stable: the estimator's order breaks ties
    top, seen = [], set()
    for c in ranked:
        key = (c.action_topic, c.object_topic, c.boundary)
        if key not in seen:
            seen.add(key)
            top.append(c)
        if len(top) == TOP_TUPLES:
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
            score = forget_score(seg_feats, before, after)
            if best is None or score > best[0]:
                best = (score, c, s)
    if best is None:
        return Detection(document.name, False, "no_candidates", threshold=threshold)
    score, c, s = best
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


def choose_threshold(
    scores: Sequence[float | None],
    correct_if_claimed: Sequence[bool],
    is_forgotten: Sequence[bool],
) -> float:
    """The threshold maximising FA-Acc on the given (training) videos.

    A video claims a forgotten action when its best score is >= the threshold (a video with no
    candidate, score None or NaN, always claims none). Claiming is correct when
    ``correct_if_claimed``; claiming none is correct for a full video (``is_forgotten`` False).
    Thresholds tried: the lowest score (claim every video with a score), the midpoints between
    consecutive distinct scores, and +inf (claim none). Among equally good thresholds the largest is
    returned: on forgotten videos only (the paper's choice; docs/design.md,
    *Threshold and calibration*) this is the most conservative one that keeps every correct
    detection, rather than -inf.
    """
    n = len(scores)
    if len(correct_if_claimed) != n or len(is_forgotten) != n:
        raise ValueError(
            f"choose_threshold: {n} scores, {len(correct_if_claimed)} outcomes, "
            f"{len(is_forgotten)} forgotten flags"
        )
    s = np.array([np.nan if x is None else float(x) for x in scores], dtype=np.float64)
    ok = np.asarray(correct_if_claimed, dtype=bool)
    forgot = np.asarray(is_forgotten, dtype=bool)
    finite = np.isfinite(s)
    u = np.unique(s[finite])
    if u.size == 0:
        return math.inf
    cands = np.concatenate([[u[0]], (u[:-1] + u[1:]) / 2, [math.inf]])
    best_t, best_acc = math.inf, -1.0
    for t in cands:
        claim = finite & (s >= t)
        acc = float(np.mean(np.where(claim, ok, ~forgot)))
        if acc >= best_acc:  # >= : ties go to the larger threshold (cands ascend)
            best_t, best_acc = float(t), acc
    return best_t
