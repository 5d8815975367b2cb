"""Choosing the claim threshold of Algorithm 1 (step 7) and the ranking's time weight on
training videos (docs/design.md, *Threshold and calibration*).

Two rules:

* **pseudo-forgotten** (:func:`pseudo_calibration`, the default; no forgotten-action labels,
  so it works on any training split, skeleton-only and unannotated ones included): from every
  training video, each topic that forms one run (after run smoothing) and is present in
  ``presence_range`` of the training videos (the actions a person can forget) is cut out,
  frames and clips, and the times renormalised (:func:`cut_run`); the cut videos are inferred
  again with the learned globals fixed (the caller's ``infer``), and Algorithm 1 runs on them
  without retrieving from their source video. Each untouched video, and every pseudo query cut
  from it, is ranked with a structure learned without that video's fold
  (``spec.calibration_folds``, :func:`held_out_structures`), so that the presence evidence is
  what a new video gets and not what the video itself taught the structure. A pseudo query
  succeeds when the claimed segment has the cut topic; an untouched training video succeeds
  when it claims "none". The threshold (and the time weight, among ``time_weights``) maximises
  the accuracy weighted by ``forgotten_share``. The proxy is optimistic (the videos' topics are
  the model's in-sample inference; the clips at the seam were computed on the frames that were
  cut): :func:`labelled_accuracy` measures how much where a dataset has labelled forgotten
  videos.
* **labelled** (:func:`labelled_threshold`, the paper): FA-Acc of Algorithm 1 on the training
  videos with a forgotten action.

Reads no file; the caller supplies documents, assignments and the ground truth it has.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from wbtm.detection.bank import SegmentBank
from wbtm.detection.detect import Detection, apply_threshold, detect
from wbtm.detection.ranking import Structure, learn_structure
from wbtm.detection.segments import smooth_runs
from wbtm.detection.spec import DetectSpec
from wbtm.features.corpus import Document
from wbtm.features.frames import frame_clip_index
from wbtm.models.base import Assignment, Estimator

__all__ = ["FORGOTTEN_FRACTION", "VideoTruth", "Calibration", "threshold_for_json",
           "forgotten_correct",
           "retrieved_labels", "weighted_accuracy", "choose_threshold", "labelled_threshold",
           "cut_run",
           "pseudo_queries", "held_out_structures", "pseudo_calibration",
           "labelled_accuracy"]

FORGOTTEN_FRACTION = 0.5
"""A returned forgotten segment is correct when more than 50% of it is the forgotten action."""

Infer = Callable[[Sequence[Document]], Sequence[Assignment]]
"""Topics of new documents with the learned globals fixed (``estimator.infer`` on a corpus)."""


@dataclass(frozen=True)
class VideoTruth:
    """Forgotten-action ground truth of one video: the forgotten class id (None: a full video)
    and the related object's box ``(x0, y0, x1, y1)`` in the last colour frame, if known."""

    forgotten_class: int | None = None
    object_box: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class Calibration:
    """The chosen claim threshold and time weight, and what they were chosen on.

    ``rule``: ``"pseudo"``, ``"labelled"``, ``"given"`` (set by the user) or ``"none"`` (nothing
    to choose on: -inf, claim whenever there is a candidate). ``n_positive`` / ``n_negative``:
    pseudo-forgotten queries and untouched videos (labelled: forgotten and full videos);
    ``accuracy``: the weighted accuracy reached on them; ``recall`` / ``false_alarms``: the
    share of positives claimed correctly and of negatives claimed at the threshold (pseudo:
    the false alarms corrected for the share of training videos that have a forgotten action
    themselves, :func:`weighted_accuracy`).
    """

    threshold: float
    time_weight: float
    rule: str
    n_positive: int = 0
    n_negative: int = 0
    accuracy: float | None = None
    recall: float | None = None
    false_alarms: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready (an infinite threshold as ``"inf"`` / ``"-inf"``)."""
        return {**asdict(self), "threshold": threshold_for_json(self.threshold)}

    @classmethod
    def from_dict(cls, d: dict) -> Calibration:
        return cls(**{**d, "threshold": float(d["threshold"])})


def threshold_for_json(threshold: float | None) -> float | str | None:
    """A threshold as JSON shows it: infinities as ``"inf"`` / ``"-inf"`` (JSON has no
    infinity), None as null."""
    if threshold is None or math.isfinite(threshold):
        return threshold
    return "inf" if threshold > 0 else "-inf"


def forgotten_correct(
    forgotten_class: int | None, claimed: bool, segment_labels: np.ndarray | None = None
) -> bool:
    """FA-Acc outcome of one query video.

    Parameters
    ----------
    forgotten_class : int or None
        Ground-truth forgotten class id; None (or 0) for a full video.
    claimed : bool
        Whether the method returned a forgotten segment (False: it claimed "none").
    segment_labels : (L,) int, optional
        Ground-truth labels of the returned segment's frames (in the video it came from).
    """
    if not forgotten_class:
        return not claimed
    if not claimed or segment_labels is None or len(segment_labels) == 0:
        return False
    return bool(np.mean(np.asarray(segment_labels) == forgotten_class) > FORGOTTEN_FRACTION)


def retrieved_labels(bank: SegmentBank, det: Detection) -> np.ndarray | None:
    """Ground-truth frame labels of the training segment a detection retrieved."""
    if det.video is None or det.start is None or det.end is None:
        return None
    return bank.frame_labels(det.video, det.start, det.end)


def weighted_accuracy(claim: np.ndarray, ok: np.ndarray, forgot: np.ndarray, weight: float,
                      contamination: float = 0.0) -> tuple[float, float, float]:
    """(accuracy, recall, false alarms) of claims on forgotten and untouched queries.

    ``recall``: the share of forgotten queries claimed rightly (``claim`` and ``ok``).
    ``false alarms``: the share of untouched queries that are truly full and claim, estimated
    as ``(c - pi R) / (1 - pi)`` clipped to [0, 1]: c is the share of untouched queries that
    claim wrongly (``claim`` and not ``ok``), R the share of forgotten queries that claim
    (rightly or not), pi = ``contamination`` the share of untouched queries that in truth have
    a forgotten action (a training video can be one; it claims as the forgotten queries do,
    and that claim is no false alarm). pi = 0 gives c. ``accuracy = weight * recall + (1 -
    weight) * (1 - false alarms)``; an empty group counts 0.
    """
    claim, ok, forgot = (np.asarray(x, dtype=bool) for x in (claim, ok, forgot))
    recall = float(np.mean(claim[forgot] & ok[forgot])) if forgot.any() else 0.0
    c = float(np.mean(claim[~forgot] & ~ok[~forgot])) if (~forgot).any() else 0.0
    r = float(np.mean(claim[forgot])) if forgot.any() else 0.0
    false = min(1.0, max(0.0, (c - contamination * r) / (1.0 - contamination)))
    return weight * recall + (1.0 - weight) * (1.0 - false), recall, false


def choose_threshold(
    scores: Sequence[float | None],
    correct_if_claimed: Sequence[bool],
    is_forgotten: Sequence[bool],
    forgotten_weight: float | None = None,
    contamination: float = 0.0,
) -> float:
    """The threshold maximising the accuracy of claiming on the given (training) queries.

    A query claims a forgotten action when its score is >= the threshold (a query with no
    candidate, score None or NaN, always claims none). Claiming is correct when
    ``correct_if_claimed``; claiming none is correct for a query without one (``is_forgotten``
    False). The accuracy is the plain share of correct queries, or, with ``forgotten_weight``
    w, w times the share on forgotten queries plus (1 - w) times the share on the others, the
    latter corrected for ``contamination`` (:func:`weighted_accuracy`).
    Thresholds tried: the lowest score (claim every query with a score), the midpoints between
    consecutive distinct scores, and +inf (claim none). Among equally good thresholds: the
    largest (plain accuracy: on forgotten videos only, the paper's choice, this is the most
    conservative one that keeps every correct detection, rather than -inf); with the weighted
    accuracy, the middle of the last run of best thresholds (fewer claims on a tie, and the
    largest margin on both sides), +inf when that run reaches "claim none".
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
    accs = []
    for t in cands:
        claim = finite & (s >= t)
        if forgotten_weight is None:
            accs.append(float(np.mean(np.where(claim, ok, ~forgot))))
        else:
            accs.append(weighted_accuracy(claim, ok, forgot, forgotten_weight, contamination)[0])
    accs = np.array(accs)
    best = np.flatnonzero(accs >= accs.max() - 1e-12)
    if forgotten_weight is None:
        return float(cands[best[-1]])
    gaps = np.flatnonzero(np.diff(best) > 1)
    run = best[gaps[-1] + 1:] if gaps.size else best  # the last run: fewer claims on a tie
    lo, hi = cands[run[0]], cands[run[-1]]
    if not math.isfinite(hi):  # claiming nothing is as good: claim nothing
        return math.inf
    return float((lo + hi) / 2)


def labelled_threshold(docs: Sequence[Document], assignments: Sequence[Assignment],
                       bank: SegmentBank, truth_of: Callable[[str], VideoTruth],
                       spec: DetectSpec, structure: Structure | None = None,
                       estimator: Estimator | None = None,
                       mapping: np.ndarray | None = None) -> float | None:
    """The paper's rule: the threshold maximising FA-Acc of Algorithm 1 on the training videos
    with a forgotten action (``spec.threshold_videos="forgotten"``) or on all of them
    (``"all"``), never retrieving from the query's own video; None when no video qualifies."""
    scores, oks, forgot = [], [], []
    for doc, a in zip(docs, assignments, strict=True):
        truth = truth_of(doc.name)
        if spec.threshold_videos == "forgotten" and not truth.forgotten_class:
            continue
        det = detect(doc, a, bank, spec, structure, estimator, -math.inf, mapping,
                     exclude_video=doc.name)
        scores.append(det.score)
        oks.append(det.video is not None
                   and forgotten_correct(truth.forgotten_class, True, retrieved_labels(bank, det)))
        forgot.append(bool(truth.forgotten_class))
    return choose_threshold(scores, oks, forgot) if scores else None


def labelled_accuracy(detections: Sequence[Detection], bank: SegmentBank,
                      truth_of: Callable[[str], VideoTruth], threshold: float) -> float | None:
    """FA-Acc of the given training-video detections (made without retrieving from their own
    video) at ``threshold``, over the videos with a forgotten action; None when there is none.
    The check of a pseudo calibration against labelled forgotten videos."""
    outcomes = []
    for det in detections:
        truth = truth_of(det.query)
        if not truth.forgotten_class:
            continue
        d = apply_threshold(det, threshold)
        labels = retrieved_labels(bank, d) if d.forgotten else None
        outcomes.append(forgotten_correct(truth.forgotten_class, d.forgotten, labels))
    return float(np.mean(outcomes)) if outcomes else None


def cut_run(document: Document, clip_start: int, clip_end: int,
            frame_rule: str = "centre") -> Document:
    """``document`` without clips ``[clip_start, clip_end)`` and the frames they cover (under
    ``frame_rule``; "majority" uses "start"): later frames move up, the kept clips' frame
    ranges lose the cut frames (a clip that held some keeps the rest), the timestamps are the
    new ranges' centres over the new length, per-frame features and labels are cut alike."""
    if document.frame_ranges is None:
        raise ValueError(f"document {document.name!r}: cutting a run needs frame_ranges")
    ranges = np.asarray(document.frame_ranges, dtype=np.int64)
    T = document.num_frames
    idx = frame_clip_index(ranges, T, "centre" if frame_rule == "centre" else "start")
    cut = np.flatnonzero((idx >= clip_start) & (idx < clip_end))
    f0, f1 = (int(cut[0]), int(cut[-1]) + 1) if cut.size else (0, 0)
    keep = np.ones(document.num_clips, dtype=bool)
    keep[clip_start:clip_end] = False
    n_cut, t_new = f1 - f0, T - (f1 - f0)
    r = ranges[keep]
    # frame f moves to f (before the cut), f0 (inside it) or f - n_cut (after it)
    start = np.where(r[:, 0] < f0, r[:, 0], np.maximum(r[:, 0] - n_cut, f0))
    end = np.where(r[:, 1] <= f0, r[:, 1], np.maximum(r[:, 1] - n_cut, f0))
    start = np.minimum(start, max(t_new - 1, 0))
    end = np.clip(end, start + 1, max(t_new, 1))
    r = np.stack([start, end], 1)
    t = np.clip((start + end) / 2.0 / max(t_new, 1), 1e-6, 1 - 1e-6)
    t = np.maximum.accumulate(t)
    frames = np.r_[0:f0, f1:T]

    def per_frame(x):
        return None if x is None else np.asarray(x)[frames]

    def per_clip(x):
        return None if x is None else np.asarray(x)[keep]

    return replace(document, human_words=np.asarray(document.human_words)[keep], timestamps=t,
                   object_words=per_clip(document.object_words), frame_ranges=r,
                   object_boxes=per_clip(document.object_boxes),
                   frame_features=per_frame(document.frame_features),
                   labels=per_frame(document.labels))


def pseudo_queries(documents: Sequence[Document], assignments: Sequence[Assignment],
                   structure: Structure, spec: DetectSpec,
                   bank: SegmentBank | None = None) -> list[tuple[Document, str, int]]:
    """(cut document, source video, cut topic) for every topic that forms one run of a training
    video's smoothed topics and is present in ``spec.presence_range`` of the training videos
    (and, with ``bank``, has segments in it: a topic left out of the bank is never a reminder);
    the cut document keeps its source's name (detections never retrieve from it)."""
    lo, hi = spec.presence_range
    out = []
    for doc, a in zip(documents, assignments, strict=True):
        z = smooth_runs(np.asarray(a.action_topics, dtype=np.int64), spec.min_run_clips)
        change = np.flatnonzero(np.diff(z)) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [z.size]])
        topics = z[starts]
        if starts.size < 2:
            continue
        for k in np.unique(topics):
            where = np.flatnonzero(topics == k)
            if where.size != 1 or not lo <= structure.base_rate[k] <= hi:
                continue
            if bank is not None and not bank.candidates(int(k)):
                continue
            i = int(where[0])
            out.append((cut_run(doc, int(starts[i]), int(ends[i]), spec.frame_rule), doc.name,
                        int(k)))
    return out


def held_out_structures(documents: Sequence[Document], assignments: Sequence[Assignment],
                        structure: Structure, folds: int, l2: float) -> list[Structure]:
    """Per training video, the structure its calibration ranks with: learned, like
    ``structure``, from the videos outside its fold (video i is in fold i mod ``folds``; one
    fold per video when there are fewer videos); ``folds`` 0 (or fewer than two videos):
    ``structure`` itself for all."""
    n = len(documents)
    folds = min(folds, n)
    if folds < 2:
        return [structure] * n
    n_obj = 0 if structure.log_object is None else int(structure.log_object.shape[1])
    fold_of = np.arange(n) % folds
    learned = [learn_structure([d for d, f in zip(documents, fold_of, strict=True) if f != i],
                               [a for a, f in zip(assignments, fold_of, strict=True) if f != i],
                               structure.n_topics, n_obj, structure.min_run_clips, l2)
               for i in range(folds)]
    return [learned[f] for f in fold_of]


def pseudo_calibration(documents: Sequence[Document], assignments: Sequence[Assignment],
                       bank: SegmentBank, spec: DetectSpec, infer: Infer,
                       structure: Structure | None = None,
                       estimator: Estimator | None = None) -> tuple[Calibration, list[Detection]]:
    """The pseudo-forgotten rule (module docstring). Returns the calibration and the untouched
    training videos' detections at -inf (for :func:`labelled_accuracy`)."""
    if structure is None:
        raise ValueError("pseudo_calibration: the pseudo-forgotten queries need the training "
                         "videos' Structure (which topics a person can forget)")
    queries = pseudo_queries(documents, assignments, structure, spec, bank)
    cut_assign = list(infer([q for q, _, _ in queries])) if queries else []
    held_out = held_out_structures(documents, assignments, structure, spec.calibration_folds,
                                   spec.presence_l2)
    of_video = dict(zip((d.name for d in documents), held_out, strict=True))
    weights = spec.time_weights if spec.ranking == "structure" and spec.time_weights \
        else (spec.time_weight,)
    best = None
    for w in weights:
        s = replace(spec, time_weight=w)
        pos = [detect(q, a, bank, s, of_video[src], estimator, exclude_video=src)
               for (q, src, _), a in zip(queries, cut_assign, strict=True)]
        neg = [detect(d, a, bank, s, of_video[d.name], estimator, exclude_video=d.name)
               for d, a in zip(documents, assignments, strict=True)]
        scores = [d.score for d in pos + neg]
        ok = [d.action_topic == k for d, (_, _, k) in zip(pos, queries, strict=True)] \
            + [False] * len(neg)
        forgot = [True] * len(pos) + [False] * len(neg)
        t = choose_threshold(scores, ok, forgot, spec.forgotten_share,
                             spec.train_forgotten_share)
        claim = [d.score is not None and d.score >= t for d in pos + neg]
        acc, recall, false = weighted_accuracy(claim, ok, forgot, spec.forgotten_share,
                                               spec.train_forgotten_share)
        if best is None or acc > best[0] + 1e-12:
            best = (acc, Calibration(t, w, "pseudo", len(pos), len(neg), acc, recall, false), neg)
    return best[1], best[2]
