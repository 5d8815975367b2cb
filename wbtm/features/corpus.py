"""The corpus: the documents the topic models and the HMM learn from.

One :class:`Document` per video: a word per clip for the human side and (optionally) the object
side, the clip timestamps, and what later stages need to go back from clips to frames and boxes.
This module defines the in-memory types only; it reads no video and runs no model.

Shapes: C clips, T frames, F frame-feature dims.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Document", "Corpus", "MISSING_WORD"]

MISSING_WORD = -1
"""Object-word id of a clip whose object could not be found (no object near the hands)."""


@dataclass(frozen=True, eq=False)
class Document:
    """One video as a document.

    Attributes
    ----------
    name : str
        The video's name (folder name).
    human_words : (C,) int64
        Human-word id of each clip, in ``[0, n_human_words)``.
    timestamps : (C,) float64
        Normalised time of each clip, strictly inside (0, 1), non-decreasing.
    object_words : (C,) int64 or None
        Object-word id of each clip in ``[0, n_object_words)``, ``MISSING_WORD`` where the clip
        has no object; None when the video has no object features at all (skeleton-only).
    frame_ranges : (C, 2) int64
        Frames ``[start, end)`` of each clip.
    object_boxes : (C, 4) float32 or None
        Colour-image box ``(x0, y0, x1, y1)`` of the clip's tracked object in its last frame,
        NaN where there is none.
    frame_features : (T, F) float32 or None
        Per-frame features used by the forgotten-action score (distances between frames).
    labels : (T,) int16 or None
        Ground-truth class ids per frame, for evaluation only; models never read them.
    """

    name: str
    human_words: np.ndarray
    timestamps: np.ndarray
    object_words: np.ndarray | None = None
    frame_ranges: np.ndarray | None = None
    object_boxes: np.ndarray | None = None
    frame_features: np.ndarray | None = None
    labels: np.ndarray | None = None

    @property
    def num_clips(self) -> int:
        return int(self.human_words.shape[0])

    @property
    def num_frames(self) -> int:
        """T: from the per-frame labels or features, else the end of the last clip."""
        if self.labels is not None:
            return int(len(self.labels))
        if self.frame_features is not None:
            return int(np.shape(self.frame_features)[0])
        if self.frame_ranges is None or not self.num_clips:
            return 0
        return int(np.asarray(self.frame_ranges)[:, 1].max())


@dataclass(frozen=True, eq=False)
class Corpus:
    """Documents of one scene with their vocabulary sizes (``n_object_words`` 0 when none)."""

    documents: tuple[Document, ...]
    n_human_words: int
    n_object_words: int = 0
    scene: str = ""
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.documents)

    @property
    def has_objects(self) -> bool:
        return self.n_object_words > 0 and any(d.object_words is not None for d in self.documents)
