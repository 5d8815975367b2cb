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

__all__ = ["Video", "Annotations", "ObjectTrack", "Forgotten", "ActionSpan", "main_body_slot"]


@dataclass(frozen=True)
class ActionSpan:
    """One action of the activity: class id (1-based, as in the class table) and frames
    ``[start, end)``."""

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
    pixels, NaN where the object is not in view; ``held`` (T,) bool where a hand holds it;
    ``visible`` (T,) float32 share of its pixels in the depth image that are not hidden (by the
    person, furniture or another object), or None where not annotated. The boxes are the whole
    object's, also where it is partly hidden."""

    name: str
    color_boxes: np.ndarray
    depth_boxes: np.ndarray
    held: np.ndarray
    visible: np.ndarray | None = None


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
        Folder name (``data_HH-MM-SS``) and scene (``office``, ``kitchen``: the environment that
        owns the class table and split; the folder may be ``kitchen1``, ``kitchen2``...).
    bodies : (T, 6, 25, 3) float32
        Camera-space joint positions in metres, NaN where a slot or joint is not tracked.
    body_tracked : (T, 6) bool
    body_states : (T, 6, 25) int8
        Kinect tracking state per slot and joint: 0 not tracked, 1 inferred, 2 tracked.
    main_body : int
        The slot of the main person: the slot tracked in most frames.
    labels : (T,) int16 or None
        Per-frame class ids from ``gnd.mat`` (0 = no action), None when there is no label file.
    frame_numbers : (T,) int32
        The number in each frame's file name (``0001.jpg`` -> 1).
    path : Path or None
        The recording's folder; None for a video built in memory.
    camera : KinectCamera
        Intrinsics and depth-to-colour extrinsics for this recording.
    annotations : Annotations or None
        wbtm ground truth if present beside the standard files.
    has_frames : bool
        Whether colour and depth frames exist on disk (False: skeleton-only).
    """

    name: str
    scene: str
    bodies: np.ndarray
    body_tracked: np.ndarray
    body_states: np.ndarray
    main_body: int
    labels: np.ndarray | None
    frame_numbers: np.ndarray
    path: Path | None = None
    camera: KinectCamera = field(default_factory=KinectCamera)
    annotations: Annotations | None = None
    has_frames: bool = False

    @classmethod
    def from_arrays(cls, name: str, scene: str, bodies: np.ndarray, body_tracked: np.ndarray,
                    body_states: np.ndarray | None = None, labels: np.ndarray | None = None,
                    camera: KinectCamera | None = None,
                    annotations: Annotations | None = None) -> Video:
        """Build an in-memory video (no files), checking shapes and choosing the main body.

        ``body_states`` defaults to 2 (tracked) where a joint is finite, else 0.
        """
        bodies = np.asarray(bodies, dtype=np.float32)
        tracked = np.asarray(body_tracked, dtype=bool)
        if bodies.ndim != 4 or bodies.shape[1:] != (6, 25, 3):
            raise ValueError(f"bodies must be (T, 6, 25, 3), got {bodies.shape}")
        t = bodies.shape[0]
        if tracked.shape != (t, 6):
            raise ValueError(f"body_tracked must be ({t}, 6), got {tracked.shape}")
        bodies = np.where(tracked[:, :, None, None], bodies, np.nan).astype(np.float32)
        if body_states is None:
            states = np.where(np.isfinite(bodies).all(-1), 2, 0).astype(np.int8)
        else:
            states = np.asarray(body_states, dtype=np.int8)
            if states.shape != (t, 6, 25):
                raise ValueError(f"body_states must be ({t}, 6, 25), got {states.shape}")
        if labels is not None:
            labels = np.asarray(labels, dtype=np.int16).reshape(-1)
            if labels.shape != (t,):
                raise ValueError(f"labels must have {t} entries, got {labels.shape[0]}")
        return cls(name=name, scene=scene, bodies=bodies, body_tracked=tracked,
                   body_states=states, main_body=main_body_slot(tracked), labels=labels,
                   frame_numbers=np.arange(1, t + 1, dtype=np.int32),
                   camera=camera or KinectCamera(), annotations=annotations)

    @property
    def num_frames(self) -> int:
        return int(self.bodies.shape[0])

    @property
    def joints(self) -> np.ndarray:
        """(T, 25, 3) float32 joints of the main person, NaN where untracked."""
        return self.bodies[:, self.main_body]

    @property
    def joint_state(self) -> np.ndarray:
        """(T, 25) int8 tracking state of the main person's joints."""
        return self.body_states[:, self.main_body]

    def rgb(self, i: int, reduce: int = 1) -> np.ndarray | None:
        """Colour frame ``i`` (0-based) as (H, W, 3) uint8 RGB, decoded at 1/``reduce`` size
        (1, 2, 4 or 8), or None for skeleton-only videos."""
        if not self.has_frames or self.path is None:
            return None
        from wbtm.data.matfile import read_rgb

        return read_rgb(self.path / "rgbjpg" / f"{int(self.frame_numbers[i]):04d}.jpg", reduce)

    def depth(self, i: int) -> np.ndarray | None:
        """Depth frame ``i`` (0-based) as (H, W) uint16 millimetres, or None when skeleton-only."""
        if not self.has_frames or self.path is None:
            return None
        from wbtm.data.matfile import read_depth

        return read_depth(self.path / "depth" / f"{int(self.frame_numbers[i]):04d}.mat")


def main_body_slot(body_tracked: np.ndarray) -> int:
    """The slot tracked in most frames (the lowest such slot on ties)."""
    return int(np.argmax(np.asarray(body_tracked, dtype=np.int64).sum(axis=0)))
