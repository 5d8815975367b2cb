"""The in-memory recording: :class:`Video` and its optional wbtm ground truth.

A ``Video`` holds everything of one recording that fits in memory (skeletons, labels, the frame
numbers on disk) and reads colour and depth frames lazily from its folder. It does no parsing of
``.mat`` files itself (that is ``wbtm.data.matfile``) and no I/O at construction.

Shapes: T frames, 6 body slots, J = 25 joints (Kinect v2 JointType order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wbtm.data.camera import KinectCamera

__all__ = ["Video", "Annotations", "ObjectTrack", "Forgotten", "ActionSpan"]


@dataclass(frozen=True)
class ActionSpan:
    """One action of the activity: class id (1-based, as in the class table), frames [start, end)."""

    class_id: int
    start: int
    end: int


@dataclass(frozen=True)
class Forgotten:
    """The forgotten action of a video: class id, where in the action sequence it should have come
    (index into ``Annotations.actions`` before which it is missing), the related object and its
    colour-image box ``(x0, y0, x1, y1)`` in pixels in the last frame."""

    class_id: int
    position: int
    object_name: str
    last_frame_box: tuple[float, float, float, float]


@dataclass(frozen=True)
class ObjectTrack:
    """Per-frame boxes of one object, ``(T, 4)`` float32 ``(x0, y0, x1, y1)`` in colour and depth
    pixels, NaN where the object is not visible; ``held`` (T,) bool where a hand holds it."""

    name: str
    color_boxes: np.ndarray
    depth_boxes: np.ndarray
    held: np.ndarray


@dataclass(frozen=True)
class Annotations:
    """Ground truth beyond ``gnd.mat``: written by the simulator, or provided for real data."""

    actions: tuple[ActionSpan, ...] = ()
    forgotten: Forgotten | None = None
    objects: tuple[ObjectTrack, ...] = ()


@dataclass(frozen=True, eq=False)
class Video:
    """One recording.

    Attributes
    ----------
    name, scene : str
        Folder name (``data_HH-MM-SS``) and scene folder (``office``, ``kitchen1``...).
    bodies : (T, 6, 25, 3) float32
        Camera-space joint positions in metres, NaN where a slot or joint is not tracked.
    body_tracked : (T, 6) bool
    joints : (T, 25, 3) float32
        The main person: the slot tracked in most frames (NaN where it is not tracked).
    joint_state : (T, 25) int8
        Kinect tracking state of the main person's joints: 0 not tracked, 1 inferred, 2 tracked.
    labels : (T,) int16 or None
        Per-frame class ids from ``gnd.mat`` (0 = no action), None when there is no label file.
    frame_numbers : (T,) int32
        The number in each frame's file name (``0001.jpg`` -> 1); gaps are reported on load.
    path : Path or None
        The recording's folder; None for a video built in memory.
    camera : KinectCamera
        Intrinsics and depth-to-colour extrinsics for this recording.
    annotations : Annotations or None
        wbtm ground truth if present beside the standard files.
    """

    name: str
    scene: str
    bodies: np.ndarray
    body_tracked: np.ndarray
    joints: np.ndarray
    joint_state: np.ndarray
    labels: np.ndarray | None
    frame_numbers: np.ndarray
    path: Path | None = None
    camera: KinectCamera = field(default_factory=KinectCamera)
    annotations: Annotations | None = None
    has_frames: bool = False

    @property
    def num_frames(self) -> int:
        return int(self.bodies.shape[0])

    def rgb(self, i: int) -> np.ndarray | None:
        """Colour frame ``i`` (0-based) as (H, W, 3) uint8 RGB, or None for skeleton-only videos."""
        if not self.has_frames or self.path is None:
            return None
        from wbtm.data.matfile import read_rgb

        return read_rgb(self.path / "rgbjpg" / f"{int(self.frame_numbers[i]):04d}.jpg")

    def depth(self, i: int) -> np.ndarray | None:
        """Depth frame ``i`` (0-based) as (H, W) uint16 millimetres, or None when skeleton-only."""
        if not self.has_frames or self.path is None:
            return None
        from wbtm.data.matfile import read_depth

        return read_depth(self.path / "depth" / f"{int(self.frame_numbers[i]):04d}.mat")
