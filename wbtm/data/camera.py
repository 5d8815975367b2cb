"""Kinect v2 camera geometry: camera-space points to depth and colour pixels and back.

Pure functions of arrays on a frozen :class:`KinectCamera`; no I/O. Kinect images are mirrored
relative to camera space (docs/data-format.md, *Camera calibration*): a point (x, y, z) in metres
lands at depth pixel ``u = cx - fx x / z, v = cy - fy y / z``. For colour, the point is first moved
into the colour camera's frame by the depth-to-colour rotation and translation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

__all__ = ["Intrinsics", "KinectCamera"]


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels for an image of ``width`` x ``height``."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def scaled(self, width: int, height: int) -> Intrinsics:
        """The same lens for an image resized to ``width`` x ``height``."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                          (self.cy + 0.5) * sy - 0.5, width, height)

    def project(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) camera-space metres -> (..., 2) mirrored pixels (u, v); NaN where z <= 0."""
        p = np.asarray(points, dtype=np.float64)
        z = p[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.cx - self.fx * p[..., 0] / z
            v = self.cy - self.fy * p[..., 1] / z
        uv = np.stack([u, v], axis=-1)
        uv[~(z > 0)] = np.nan
        return uv

    def unproject(self, u: np.ndarray, v: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Pixels (u, v) at depth z metres -> (..., 3) camera-space points (inverse of project)."""
        z = np.asarray(z, dtype=np.float64)
        x = (self.cx - np.asarray(u, dtype=np.float64)) * z / self.fx
        y = (self.cy - np.asarray(v, dtype=np.float64)) * z / self.fy
        return np.stack([x, y, z], axis=-1)


# Calibration published with the Watch-n-Patch data (docs/data-format.md, *Camera calibration*).
_DEPTH = Intrinsics(365.196, 365.618, 266.845, 199.142, 512, 424)
_COLOR = Intrinsics(1050.607, 1052.771, 983.721, 530.460, 1920, 1080)


@dataclass(frozen=True)
class KinectCamera:
    """A Kinect v2: depth and colour intrinsics and the depth-to-colour rigid transform.

    ``rotation`` is a row-major 3 x 3 tuple, ``translation`` metres.
    """

    depth: Intrinsics = _DEPTH
    color: Intrinsics = _COLOR
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    translation: tuple[float, float, float] = (-0.0567, -0.00073, -0.00388)

    def resized(self, depth_size: tuple[int, int] | None = None,
                color_size: tuple[int, int] | None = None) -> KinectCamera:
        """The camera for images resized to ``(width, height)``; None keeps a stream's size."""
        cam = self
        if depth_size is not None:
            cam = replace(cam, depth=cam.depth.scaled(*depth_size))
        if color_size is not None:
            cam = replace(cam, color=cam.color.scaled(*color_size))
        return cam

    def to_depth_pixels(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) camera-space metres -> (..., 2) depth pixels."""
        return self.depth.project(points)

    def to_color_pixels(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) camera-space metres -> (..., 2) colour pixels."""
        r = np.asarray(self.rotation, dtype=np.float64).reshape(3, 3)
        p = np.asarray(points, dtype=np.float64) @ r.T + np.asarray(self.translation)
        return self.color.project(p)

    def point_cloud(self, depth_mm: np.ndarray) -> np.ndarray:
        """(H, W) uint16 depth in millimetres -> (H, W, 3) camera-space metres (NaN where 0)."""
        d = np.asarray(depth_mm)
        if d.shape != (self.depth.height, self.depth.width):
            raise ValueError(f"depth image is {d.shape[1]}x{d.shape[0]}, the camera expects "
                             f"{self.depth.width}x{self.depth.height}")
        v, u = np.mgrid[0:d.shape[0], 0:d.shape[1]]
        z = d.astype(np.float64) / 1000.0
        pts = self.depth.unproject(u, v, z)
        pts[d == 0] = np.nan
        return pts

    def to_dict(self) -> dict:
        return {"depth": vars(self.depth).copy(), "color": vars(self.color).copy(),
                "rotation": list(self.rotation), "translation": list(self.translation)}

    @classmethod
    def from_dict(cls, d: dict) -> KinectCamera:
        return cls(depth=Intrinsics(**d["depth"]), color=Intrinsics(**d["color"]),
                   rotation=tuple(float(x) for x in d["rotation"]),
                   translation=tuple(float(x) for x in d["translation"]))
