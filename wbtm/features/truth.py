"""How well the interactive-object tracks find the held object, against annotated true boxes.

The annotations are a dataset's per-frame object boxes (``Video.annotations.objects``: the
simulator writes them; real recordings have none). A clip is *carrying* when a hand holds an
object in its first and last frames; its box (read in its last frame, as in the corpus) is right
when its IoU with the held object's true box exceeds 0.4 (the paper's FO-Acc criterion). The
frame-level count asks whether *some* track is on the held object (a clip rate far below it
means the clip chose the wrong track; a low frame rate means the object was not found or was
boxed wrongly).

True boxes are the whole object's also where the hand or the body hides it. Where the
annotations record how much of the object the camera sees (``ObjectTrack.visible``), the same
counts are also kept over the clips and frames whose held object is at least half visible
(*seen*): what a tracker of what the camera shows can be asked to find.

This module reads nothing from disk itself (videos come in loaded) and writes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from wbtm.data import Video
from wbtm.features.objects import box_iou
from wbtm.features.spec import FeaturesSpec

__all__ = ["TrackingCounts", "tracking_counts", "IOU", "SEEN"]

IOU = 0.4
"""A box is on the object when its IoU with the true box exceeds this."""
SEEN = 0.5
"""A held object is *seen* when at least this share of its pixels is visible."""


@dataclass(frozen=True)
class TrackingCounts:
    """Counts over one or more videos (add them with ``+``).

    Attributes
    ----------
    clips, clips_with_object, clips_on_object : carrying clips; of those, with an object
        track; with its box on the held object.
    frames, frames_on_object : frames in which an object is held; in which some track's box is
        on it.
    seen_clips, seen_clips_on_object, seen_frames, seen_frames_on_object : the same for clips
        whose held object is seen in their last frame, and for frames in which it is seen.
    """

    clips: int = 0
    clips_with_object: int = 0
    clips_on_object: int = 0
    frames: int = 0
    frames_on_object: int = 0
    seen_clips: int = 0
    seen_clips_on_object: int = 0
    seen_frames: int = 0
    seen_frames_on_object: int = 0

    def __add__(self, other: TrackingCounts) -> TrackingCounts:
        return TrackingCounts(*(getattr(self, f.name) + getattr(other, f.name)
                                for f in fields(self)))

    @staticmethod
    def rate(hits: int, total: int) -> float:
        """``hits / total``, NaN when there is nothing to count."""
        return hits / total if total else float("nan")


def _held(video: Video) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, K, 4) true colour boxes of the held objects (NaN where not held), (T, K) bool held,
    and (T, K) bool held and seen (False where visibility is not recorded)."""
    objs, t = video.annotations.objects, video.num_frames
    boxes = np.stack([np.where(o.held[:, None], o.color_boxes, np.nan) for o in objs], axis=1)
    seen = np.stack([o.held & (o.visible >= SEEN) if o.visible is not None
                     else np.zeros(t, bool) for o in objs], axis=1)
    held = np.isfinite(boxes).all(axis=2)
    return boxes, held, seen & held


def _on(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(n,) whether boxes ``pred`` (n, 4) are on one of ``truth`` (n, K, 4) (NaN: none)."""
    return box_iou(pred[:, None, :], truth).max(axis=1) > IOU


def tracking_counts(video: Video, spec: FeaturesSpec | None = None) -> TrackingCounts:
    """Run the feature extraction's own tracker and clip choice on ``video`` and count.

    Raises ValueError when the video has no object annotations to compare with.
    """
    from wbtm.features.pipeline import extract_video

    if video.annotations is None or not video.annotations.objects:
        raise ValueError(f"{video.path or video.name}: no object annotations to compare the "
                         "tracks with")
    spec = spec or FeaturesSpec()
    vf = extract_video(video, spec)
    truth, held, seen = _held(video)
    first, last = vf.clips.frame_ranges[:, 0], vf.clips.frame_ranges[:, 1] - 1
    carried = held[first] & held[last]                        # (C, K)
    carrying = carried.any(axis=1)
    seen_end = carried & seen[last]
    clip_seen = seen_end.any(axis=1)
    _, has, boxes = vf.object_features(spec)
    on = _on(boxes, np.where(carried[:, :, None], truth[last], np.nan))
    on_seen = _on(boxes, np.where(seen_end[:, :, None], truth[last], np.nan))
    tr = vf.objects
    frame_on = np.zeros(video.num_frames, bool)
    frame_on_seen = np.zeros(video.num_frames, bool)
    seen_truth = np.where(seen[:, :, None], truth, np.nan)
    for i in range(tr.num_tracks):
        b = tr.track_boxes(i)
        frame_on |= _on(b, truth)
        frame_on_seen |= _on(b, seen_truth)
    any_held, any_seen = held.any(axis=1), seen.any(axis=1)
    n = lambda m: int(np.count_nonzero(m))  # noqa: E731
    return TrackingCounts(n(carrying), n(has & carrying), n(on & carrying), n(any_held),
                          n(frame_on & any_held), n(clip_seen), n(on_seen & clip_seen),
                          n(any_seen), n(frame_on_seen & any_seen))
