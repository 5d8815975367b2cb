"""From clips to frames: which clip gives each frame its topic (docs/design.md, *Clip to
frame*). Used by the evaluation's frame-level scores and by detection's segments alike, so both
see the same frames.

Rule ``"centre"`` (the default): a frame takes the topic of the clip whose centre is nearest
to the frame's centre (ties: the earlier clip); with 20-frame clips at step 1, the clip starting
10 frames earlier, clip 0 for the first frames and the last clip for the last ones
(``wbtm.features`` timestamps clips at their centres, so this puts each topic where the model
saw it). Rule ``"start"``: a frame takes the topic of the last clip that starts at or before
it, provided that clip still covers it; with 20-frame clips at step 1 the clip starting at that
frame, and the last 19 frames take the last clip's topic. Rule ``"majority"``: a frame takes the
most frequent topic among all clips covering it (ties: the smallest topic id). A frame that no
clip covers gets topic ``-1`` (it never belongs to a predicted segment). The frame's confidence
is the probability of the assigned topic in the clip that gave it (``"centre"``, ``"start"``),
or the mean of those probabilities over the covering clips that voted for the winning topic
(``"majority"``).

Pure functions of arrays. Shapes: C clips, T frames.
"""

from __future__ import annotations

import numpy as np

__all__ = ["FRAME_RULES", "frame_clip_index", "frame_predictions"]

FRAME_RULES = ("start", "centre", "majority")


def _check_ranges(frame_ranges: np.ndarray, n_clips: int) -> np.ndarray:
    ranges = np.asarray(frame_ranges, dtype=np.int64)
    if ranges.shape != (n_clips, 2):
        raise ValueError(f"frame_ranges: expected shape ({n_clips}, 2), found {ranges.shape}")
    if n_clips and np.any(np.diff(ranges[:, 0]) < 0):
        raise ValueError("frame_ranges: clip starts must be non-decreasing")
    return ranges


def frame_clip_index(
    frame_ranges: np.ndarray, num_frames: int, rule: str = "centre"
) -> np.ndarray:
    """The clip that gives each frame its topic under rule ``"start"`` or ``"centre"``.

    Returns (T,) int64, non-decreasing where defined, ``-1`` where no clip covers the frame.
    """
    if rule not in ("start", "centre"):
        raise ValueError(f"rule: expected 'start' or 'centre' (one clip per frame), found {rule!r}")
    ranges = _check_ranges(frame_ranges, np.shape(frame_ranges)[0])
    out = np.full(num_frames, -1, dtype=np.int64)
    if ranges.shape[0] == 0 or num_frames == 0:
        return out
    frames = np.arange(num_frames)
    if rule == "start":
        idx = np.searchsorted(ranges[:, 0], frames, side="right") - 1
    else:
        centres = ranges.sum(axis=1) / 2.0
        order = np.argsort(centres, kind="stable")
        c = centres[order]
        pos = np.clip(np.searchsorted(c, frames + 0.5, side="left"), 1, max(1, c.size - 1))
        if c.size == 1:
            idx = np.zeros(num_frames, dtype=np.int64)
        else:
            left, right = pos - 1, pos
            take_left = (frames + 0.5 - c[left]) <= (c[right] - (frames + 0.5))
            idx = order[np.where(take_left, left, right)]
    ok = idx >= 0
    ok[ok] &= (frames[ok] >= ranges[idx[ok], 0]) & (frames[ok] < ranges[idx[ok], 1])
    out[ok] = idx[ok]
    return out


def frame_predictions(
    clip_topics: np.ndarray,
    frame_ranges: np.ndarray,
    num_frames: int,
    confidence: np.ndarray | None = None,
    rule: str = "centre",
) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame topics and confidences from per-clip topics (see the module docstring).

    Parameters
    ----------
    clip_topics : (C,) int
        Topic of each clip (>= 0).
    frame_ranges : (C, 2) int
        Frames ``[start, end)`` of each clip, starts non-decreasing.
    num_frames : int
        T, the number of frames of the video.
    confidence : (C,) float, optional
        Probability of each clip's topic (:func:`clip_confidence`); ones when omitted.
    rule : {"start", "centre", "majority"}

    Returns
    -------
    topics : (T,) int64
        ``-1`` where no clip covers the frame.
    frame_confidence : (T,) float64
        0 where no clip covers the frame.
    """
    topics = np.asarray(clip_topics, dtype=np.int64)
    n_clips = topics.shape[0]
    ranges = _check_ranges(frame_ranges, n_clips)
    if rule not in FRAME_RULES:
        raise ValueError(f"rule: expected one of {FRAME_RULES}, found {rule!r}")
    conf = (
        np.ones(n_clips) if confidence is None else np.asarray(confidence, dtype=np.float64)
    )
    out_topics = np.full(num_frames, -1, dtype=np.int64)
    out_conf = np.zeros(num_frames, dtype=np.float64)
    if n_clips == 0 or num_frames == 0:
        return out_topics, out_conf
    starts = ranges[:, 0]
    frames = np.arange(num_frames)
    if rule != "majority":
        idx = frame_clip_index(ranges, num_frames, rule)
        ok = idx >= 0
        out_topics[ok] = topics[idx[ok]]
        out_conf[ok] = conf[idx[ok]]
        return out_topics, out_conf
    n_topics = int(topics.max()) + 1
    lo = np.clip(starts, 0, num_frames)
    hi = np.clip(ranges[:, 1], 0, num_frames)
    votes = np.zeros((num_frames + 1, n_topics))
    sums = np.zeros((num_frames + 1, n_topics))
    np.add.at(votes, (lo, topics), 1.0)
    np.add.at(votes, (hi, topics), -1.0)
    np.add.at(sums, (lo, topics), conf)
    np.add.at(sums, (hi, topics), -conf)
    votes = np.rint(np.cumsum(votes, axis=0)[:num_frames])
    sums = np.cumsum(sums, axis=0)[:num_frames]
    covered = votes.sum(axis=1) > 0
    best = np.argmax(votes, axis=1)  # first maximum: ties go to the smallest topic id
    out_topics[covered] = best[covered]
    rows = frames[covered]
    out_conf[covered] = sums[rows, best[covered]] / votes[rows, best[covered]]
    return out_topics, out_conf
