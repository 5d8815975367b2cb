"""Pan/tilt rig geometry in the Kinect colour camera's frame: camera pose and laser beam.

Frame (``W``): the Kinect colour camera, Kinect conventions (x to the image's left, y up, z
forward; a point projects to ``u = cx - fx x / z, v = cy - fy y / z``). The pan/tilt camera's own
frame uses the same conventions. Pan + turns the view toward the image's right, tilt + up.

Pure functions of a frozen :class:`RigGeometry`; used by the simulator (the true rig) and the
safety interlock (the configured rig). Must not import devices or images.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["RigGeometry", "rot_y", "rot_x"]


def rot_y(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(deg: float) -> np.ndarray:
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass(frozen=True)
class RigGeometry:
    """Where the pan/tilt head sits relative to the Kinect colour camera (metres, degrees).

    ``mount``: the pan/tilt axes' intersection in ``W``; ``base_yaw_deg``/``base_pitch_deg``:
    how the head's zero pose is turned relative to the Kinect; ``lens_offset``: camera centre
    relative to the axes, in the camera frame; ``laser_offset``: laser aperture relative to the
    camera centre, camera frame; ``laser_yaw_deg``/``laser_pitch_deg``: beam direction relative
    to the optical axis (same sign conventions as pan/tilt).
    """

    mount: tuple[float, float, float] = (-0.08, 0.10, 0.0)
    base_yaw_deg: float = 2.0
    base_pitch_deg: float = -3.0
    lens_offset: tuple[float, float, float] = (0.0, 0.0, 0.03)
    laser_offset: tuple[float, float, float] = (0.0, -0.03, 0.0)
    laser_yaw_deg: float = 1.0
    laser_pitch_deg: float = 0.8

    def __post_init__(self) -> None:
        for name in ("mount", "lens_offset", "laser_offset"):
            v = tuple(float(x) for x in getattr(self, name))
            if len(v) != 3:
                raise ValueError(f"runtime geometry.{name}: expected 3 numbers (metres), "
                                 f"found {v}")
            object.__setattr__(self, name, v)  # Hydra hands lists; keep the spec hashable

    def rotation(self, pan_deg: float, tilt_deg: float) -> np.ndarray:
        """(3, 3) camera-frame vectors -> ``W`` vectors for this pan/tilt."""
        return rot_y(-(pan_deg + self.base_yaw_deg)) @ rot_x(-(tilt_deg + self.base_pitch_deg))

    def camera_pose(self, pan_deg: float, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
        """``(R (3, 3), centre (3,))`` of the pan/tilt camera in ``W``."""
        r = self.rotation(pan_deg, tilt_deg)
        return r, np.asarray(self.mount, dtype=np.float64) + r @ np.asarray(self.lens_offset)

    def beam(self, pan_deg: float, tilt_deg: float) -> tuple[np.ndarray, np.ndarray]:
        """``(origin (3,), unit direction (3,))`` of the laser beam in ``W``."""
        r, c = self.camera_pose(pan_deg, tilt_deg)
        origin = c + r @ np.asarray(self.laser_offset, dtype=np.float64)
        d = rot_y(-self.laser_yaw_deg) @ rot_x(-self.laser_pitch_deg) @ np.array([0.0, 0.0, 1.0])
        d = r @ d
        return origin, d / np.linalg.norm(d)

    def angles_towards(self, point: np.ndarray) -> tuple[float, float]:
        """Approximate pan/tilt that aims the optical axis at ``point`` (3,) in ``W``."""
        p = np.asarray(point, dtype=np.float64) - np.asarray(self.mount)
        yaw = math.degrees(math.atan2(-p[0], p[2]))
        pitch = math.degrees(math.atan2(p[1], math.hypot(p[0], p[2])))
        return yaw - self.base_yaw_deg, pitch - self.base_pitch_deg
