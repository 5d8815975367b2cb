"""Cutting a video into overlapping fixed-length clips (the paper's "words").

Pure functions of frame counts; no video, no I/O.

A video of T frames gives clips ``[s, s + L)`` for ``s = 0, step, 2 step, ...`` while
``s + L <= T``. The clip's timestamp is its centre, ``(s + L / 2) / T``, which lies strictly
inside (0, 1). A video shorter than one clip (``1 <= T < L``) gives a single clip ``[0, T)`` with
timestamp 0.5; its features are computed on the frames edge-padded to L (the last frame
repeated), so every clip has the same feature size. A video with no frames is an error.

Shapes: C clips, L clip length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Clips", "make_clips", "clip_frame_index"]


@dataclass(frozen=True, eq=False)
class Clips:
    """Clips of one video.

    Attributes
    ----------
    frame_ranges : (C, 2) int64
        Frames ``[start, end)``; ``end - start == length`` except for a short video.
    timestamps : (C,) float64
        Normalised clip centres in (0, 1), non-decreasing.
    length : int
        The nominal clip length L.
    num_frames : int
        Frames in the video.
    """

    frame_ranges: np.ndarray
    timestamps: np.ndarray
    length: int
    num_frames: int

    def __len__(self) -> int:
        return int(self.frame_ranges.shape[0])


def make_clips(num_frames: int, length: int = 20, step: int = 1) -> Clips:
    """Clips of a video of ``num_frames`` frames (see the module docstring for short videos)."""
    t, length, step = int(num_frames), int(length), int(step)
    if length < 1 or step < 1:
        raise ValueError(f"clip length and step must be >= 1, found {length} and {step}")
    if t < 1:
        raise ValueError("a video needs at least one frame to be cut into clips, found 0")
    if t < length:
        return Clips(np.array([[0, t]], dtype=np.int64), np.array([0.5]), length, t)
    starts = np.arange(0, t - length + 1, step, dtype=np.int64)
    ranges = np.stack([starts, starts + length], axis=1)
    stamps = (starts + length / 2.0) / t
    return Clips(ranges, stamps.astype(np.float64), length, t)


def clip_frame_index(clips: Clips) -> np.ndarray:
    """(C, L) int64 frame index of every clip position, edge-padded for a short video."""
    idx = clips.frame_ranges[:, :1] + np.arange(clips.length, dtype=np.int64)[None, :]
    return np.minimum(idx, clips.num_frames - 1)
