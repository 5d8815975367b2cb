"""The bank of training segments that Algorithm 1 retrieves from (step 5): every run of one
action-topic in the training videos, with its object-topic, one object box and the frame
features forget_score needs.

Decisions the paper leaves open, fixed here:

* A training segment's object-topic is the most frequent object-topic among its clips that have
  an object word (all its clips when none has); "segments with topics (k, p)" are the training
  segments of action-topic k whose object-topic is p. When no training segment has (k, p), the
  segments of action-topic k are used.
* A segment from the query's own video is never retrieved when ``exclude_video`` is given
  (leave-one-out on training videos).

Reads no file and no image; keeps references to the documents' arrays (no copies).
Shapes: C clips, T frames, F frame-feature dims.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np

from wbtm.detection.segments import _require_ranges, clip_segments, smoothed
from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.models.base import Assignment

__all__ = ["BankSegment", "SegmentBank", "finite_box", "object_clips"]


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


def finite_box(box: np.ndarray) -> tuple[float, float, float, float] | None:
    return tuple(float(v) for v in box) if np.all(np.isfinite(box)) else None  # type: ignore


def object_clips(document: Document) -> np.ndarray:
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
        skip_topics: Collection[int] = (),
    ) -> SegmentBank:
        """Segments of every training document under its assignment (matched by name), after
        :func:`smooth_runs` with ``min_run_clips``, except those of ``skip_topics`` (topics that
        are no action, such as class 0 of ground-truth segments: never a reminder)."""
        by_name = {a.name: smoothed(a, min_run_clips) for a in assignments}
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
            has_obj = object_clips(doc)
            boxes = None if doc.object_boxes is None else np.asarray(doc.object_boxes)
            ranges = _require_ranges(doc)
            for q in clip_segments(doc, a, frame_rule):
                if q.action_topic in skip_topics:
                    continue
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
                        box, box_frame = finite_box(boxes[best]), int(ranges[best, 1]) - 1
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
