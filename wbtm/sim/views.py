"""Camera placement: a Kinect pose in the scene's world frame from one of the scene's views.

Pure functions; knows nothing of bodies, images or files. Camera space is Kinect camera space:
z out of the sensor, y up, x to the sensor's left (``x = y x z``), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CameraPose", "camera_pose"]


@dataclass(frozen=True)
class CameraPose:
    """World-to-camera transform: ``p_cam = rotation @ (p_world - position)``."""

    position: np.ndarray   # (3,)
    rotation: np.ndarray   # (3, 3), rows: camera x, y, z axes in world coordinates

    def to_camera(self, p: np.ndarray) -> np.ndarray:
        return (np.asarray(p, dtype=np.float64) - self.position) @ self.rotation.T

    def to_world(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=np.float64) @ self.rotation + self.position


def camera_pose(view: dict, rng: np.random.Generator | None = None,
                jitter: float = 0.0) -> CameraPose:
    """The camera of a scene view ``{pos, look}``; ``jitter`` (0..1) perturbs position, aim
    and roll (about 0.12 m, 0.12 m and 2 degrees at 1)."""
    pos = np.array(view["pos"], dtype=np.float64)
    look = np.array(view["look"], dtype=np.float64)
    roll = 0.0
    if rng is not None and jitter > 0:
        pos = pos + rng.normal(0, 0.12 * jitter, 3) * np.array([1.0, 0.5, 1.0])
        look = look + rng.normal(0, 0.12 * jitter, 3) * np.array([1.0, 0.4, 1.0])
        roll = float(rng.normal(0, np.deg2rad(2.0) * jitter))
    z = look - pos
    z /= np.linalg.norm(z)
    up = np.array([0.0, 1.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    return CameraPose(position=pos, rotation=np.stack([x, y, z]))
