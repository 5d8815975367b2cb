"""Segments of a query: runs of one action-topic with their frames, and the segmentation
points between them (Algorithm 1, step 2).

Decisions the paper leaves open, fixed here (docs/design.md, *Clip to frame*):

* Segment frames follow the corpus's clip-to-frame rule
  (:func:`wbtm.features.frames.frame_clip_index`, ``frame_rule`` "start" or "centre";
  "majority" uses "start"): a run of clips ``c0..c1-1`` covers the frames that take their topic
  from those clips. A run that gets no frame is dropped.
* A segmentation point between segments ``i`` and ``i+1`` is at the mean of the timestamps of the
  last clip of ``i`` and the first clip of ``i+1``. With ``include_video_ends`` the start and
  end of the video are segmentation points too (for forgetting the first or last action).
* Optional (``min_run_clips``): runs of fewer clips are merged into a neighbouring run first
  (:func:`smooth_runs`).

Pure functions of arrays and documents: no model, no image, no file.
Shapes: C clips, T frames.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from wbtm.features.corpus import Document
from wbtm.features.frames import frame_clip_index
from wbtm.models.base import Assignment

__all__ = ["QuerySegment", "Boundary", "smooth_runs", "smoothed", "clip_segments",
           "segmentation_points", "label_assignment"]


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


def _require_ranges(document: Document) -> np.ndarray:
    if document.frame_ranges is None:
        raise ValueError(f"document {document.name!r}: frame_ranges is None; detection needs them")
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


def smoothed(assignment: Assignment, min_run: int) -> Assignment:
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


def label_assignment(document: Document, n_topics: int) -> Assignment:
    """Oracle segments: the assignment whose topic of each clip is the ground-truth class of
    frame ``(start + end) // 2``, the frame the clip gives its topic to under the centre rule
    (:func:`wbtm.features.frames.frame_clip_index`) at step 1 (class 0, no action, is a topic
    too), one-hot probabilities and no object-topics; ``n_topics`` must exceed every class
    id."""
    if document.labels is None:
        raise ValueError(f"document {document.name!r}: oracle segments need per-frame labels")
    ranges = _require_ranges(document)
    labels = np.asarray(document.labels, dtype=np.int64)
    centre = np.clip((ranges[:, 0] + ranges[:, 1]) // 2, 0, labels.size - 1)
    topics = labels[centre]
    if topics.size and (topics.min() < 0 or topics.max() >= n_topics):
        raise ValueError(f"document {document.name!r}: class ids up to {int(topics.max())} but "
                         f"n_topics {n_topics}")
    return Assignment(name=document.name, action_topics=topics,
                      action_probs=np.eye(n_topics)[topics])
