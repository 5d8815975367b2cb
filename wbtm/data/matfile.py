"""The one module that knows the Watch-n-Patch file layout: ``.mat`` nesting, jpg and depth files.

Readers return plain numpy arrays and raise :class:`~wbtm.data.errors.DataError` naming the file
on anything missing, corrupt or of the wrong shape; writers produce files with the same MATLAB
nesting and variable names as the official download (``docs/data-format.md``), so MATLAB tools
and wbtm read both.

Layout of ``body.mat``: variable ``body``, a T x 6 cell; each cell a struct with
``isBodyTracked``; tracked slots also carry ``joints``, a 1 x 25 cell of structs with
``trackingState``, ``camera`` (3 x 1, metres), ``color`` (2 x 1 px), ``depth`` (2 x 1 px),
``rotation`` (4 x 1) and ``pcloud`` (1 x 3, mm, x and y sign-flipped). Untracked slots have no
``joints`` field. This module does not build :class:`~wbtm.data.video.Video` objects.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from wbtm._atomic import atomic_write_bytes
from wbtm.data.camera import KinectCamera
from wbtm.data.errors import DataError
from wbtm.data.skeleton import NUM_BODIES, NUM_JOINTS

__all__ = [
    "read_body", "write_body", "read_labels", "write_labels", "read_depth", "write_depth",
    "read_rgb", "write_rgb", "read_class_names", "write_class_names", "read_split",
    "write_split",
]

# A fixed header text keeps written files byte-identical run to run (scipy stamps the time).
_HEADER = b"MATLAB 5.0 MAT-file, written by wbtm".ljust(116, b" ")


def _loadmat(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise DataError(f"{path}: file not found")
    try:
        return scipy.io.loadmat(str(path), squeeze_me=False, struct_as_record=False,
                                chars_as_strings=True)
    except Exception as exc:  # scipy raises many types on corrupt or truncated files
        raise DataError(f"{path}: not a readable MATLAB file "
                        f"({type(exc).__name__}: {exc})") from exc


def _savemat(path: Path, variables: dict[str, Any], compress: bool = False) -> None:
    buf = io.BytesIO()
    scipy.io.savemat(buf, variables, do_compression=compress, oned_as="column")
    data = bytearray(buf.getvalue())
    data[:116] = _HEADER
    atomic_write_bytes(path, bytes(data))



def _variable(path: Path, contents: dict[str, Any], name: str) -> Any:
    if name not in contents:
        found = sorted(k for k in contents if not k.startswith("__"))
        raise DataError(f"{path}: expected a variable {name!r}, found {found or 'none'}")
    return contents[name]


def _scalar(x: Any) -> Any:
    """Unwrap the 1 x 1 arrays that loadmat(squeeze_me=False) puts around every value."""
    while isinstance(x, np.ndarray) and x.size == 1 and x.dtype == object:
        x = x.reshape(-1)[0]
    return x


def _vector(x: Any, n: int) -> np.ndarray:
    v = np.asarray(_scalar(x)).astype(np.float64).reshape(-1)  # cast first: uint8 etc. wrap
    if v.size != n:
        raise ValueError(f"expected {n} values, found {v.size}")
    return v


# ---------------------------------------------------------------------------------- body.mat

def read_body(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read ``body.mat``.

    Returns
    -------
    bodies : (T, 6, 25, 3) float32
        Camera-space metres, NaN for untracked slots and untracked joints.
    body_tracked : (T, 6) bool
    body_states : (T, 6, 25) int8
        ``trackingState`` per joint (0 for untracked slots).
    """
    path = Path(path)
    cell = _variable(path, _loadmat(path), "body")
    if not isinstance(cell, np.ndarray) or cell.dtype != object or cell.ndim != 2:
        raise DataError(f"{path}: 'body' must be a T x 6 cell array, found "
                        f"{type(cell).__name__} {getattr(cell, 'shape', '')}")
    if cell.shape[1] != NUM_BODIES:
        hint = " (transposed?)" if cell.shape[0] == NUM_BODIES else ""
        raise DataError(f"{path}: 'body' must be T x 6, found {cell.shape[0]} x "
                        f"{cell.shape[1]}{hint}")
    t = cell.shape[0]
    bodies = np.full((t, NUM_BODIES, NUM_JOINTS, 3), np.nan, dtype=np.float32)
    tracked = np.zeros((t, NUM_BODIES), dtype=bool)
    states = np.zeros((t, NUM_BODIES, NUM_JOINTS), dtype=np.int8)
    for i in range(t):
        for s in range(NUM_BODIES):
            st = _scalar(cell[i, s])
            where = f"{path}: body{{{i + 1},{s + 1}}}"
            if not hasattr(st, "isBodyTracked"):
                raise DataError(f"{where} is not a struct with an 'isBodyTracked' field")
            if not int(np.asarray(_scalar(st.isBodyTracked)).astype(np.int64).reshape(-1)[0]):
                continue
            joints = getattr(st, "joints", None)
            if joints is None:
                raise DataError(f"{where} is tracked but has no 'joints' field")
            joints = np.asarray(joints, dtype=object).reshape(-1)
            if joints.size != NUM_JOINTS:
                raise DataError(f"{where}.joints has {joints.size} entries, expected 25")
            tracked[i, s] = True
            for j in range(NUM_JOINTS):
                jt = _scalar(joints[j])
                try:
                    state = int(np.asarray(_scalar(jt.trackingState))
                                .astype(np.int64).reshape(-1)[0])
                    xyz = _vector(jt.camera, 3)
                except (AttributeError, ValueError, IndexError) as exc:
                    raise DataError(f"{where}.joints{{{j + 1}}}: malformed joint ({exc})") from None
                states[i, s, j] = state
                if state > 0 and np.isfinite(xyz).all():
                    bodies[i, s, j] = xyz
    return bodies, tracked, states


def write_body(path: str | os.PathLike, bodies: np.ndarray, body_tracked: np.ndarray,
               body_states: np.ndarray, camera: KinectCamera | None = None) -> None:
    """Write ``body.mat`` with the real nesting; pixel fields are projected with ``camera``."""
    path = Path(path)
    camera = camera or KinectCamera()
    bodies = np.asarray(bodies, dtype=np.float64)
    t = bodies.shape[0]
    color = camera.to_color_pixels(np.nan_to_num(bodies))
    depth = camera.to_depth_pixels(np.nan_to_num(bodies))
    cell = np.empty((t, NUM_BODIES), dtype=object)
    for i in range(t):
        for s in range(NUM_BODIES):
            if not body_tracked[i, s]:
                cell[i, s] = {"isBodyTracked": np.uint8(0)}
                continue
            joints = np.empty((1, NUM_JOINTS), dtype=object)
            for j in range(NUM_JOINTS):
                xyz = np.nan_to_num(bodies[i, s, j])
                joints[0, j] = {
                    "trackingState": np.uint8(body_states[i, s, j]),
                    "camera": xyz.reshape(3, 1),
                    "color": np.nan_to_num(color[i, s, j]).reshape(2, 1),
                    "depth": np.nan_to_num(depth[i, s, j]).reshape(2, 1),
                    "rotation": np.zeros((4, 1)),
                    "pcloud": (xyz * 1000.0 * np.array([-1.0, -1.0, 1.0])).reshape(1, 3),
                }
            cell[i, s] = {"isBodyTracked": np.uint8(1), "joints": joints}
    _savemat(path, {"body": cell}, compress=True)


# ----------------------------------------------------------------------------------- gnd.mat

def read_labels(path: str | os.PathLike) -> np.ndarray:
    """Read ``gnd.mat``: (T,) int16 class ids (0 = no action)."""
    path = Path(path)
    gnd = np.asarray(_variable(path, _loadmat(path), "gnd"))
    if gnd.dtype == object or gnd.ndim != 2 or min(gnd.shape) > 1:
        raise DataError(f"{path}: 'gnd' must be a T x 1 numeric vector, found {gnd.shape}")
    labels = gnd.astype(np.int64).reshape(-1)
    if (labels < 0).any() or (labels > np.iinfo(np.int16).max).any():
        raise DataError(f"{path}: 'gnd' holds negative or huge class ids")
    return labels.astype(np.int16)


def write_labels(path: str | os.PathLike, labels: np.ndarray) -> None:
    _savemat(Path(path), {"gnd": np.asarray(labels, dtype=np.uint8).reshape(-1, 1)})


# ------------------------------------------------------------------------------ depth and rgb

def read_depth(path: str | os.PathLike) -> np.ndarray:
    """Read ``depth/NNNN.mat``: (H, W) uint16 millimetres."""
    path = Path(path)
    d = np.asarray(_variable(path, _loadmat(path), "depth"))
    if d.ndim != 2 or d.dtype == object:
        raise DataError(f"{path}: 'depth' must be a 2-D image, found shape {d.shape}")
    return d.astype(np.uint16, copy=False)


def write_depth(path: str | os.PathLike, depth: np.ndarray) -> None:
    d = np.asarray(depth)
    if d.ndim != 2:
        raise ValueError(f"depth image must be 2-D, got {d.shape}")
    _savemat(Path(path), {"depth": d.astype(np.uint16)}, compress=True)


def read_rgb(path: str | os.PathLike, reduce: int = 1) -> np.ndarray:
    """Read ``rgbjpg/NNNN.jpg``: (H, W, 3) uint8 RGB, decoded at 1/``reduce`` size (1, 2, 4 or
    8: libjpeg's DCT scaling, several times faster than decoding full HD and resizing)."""
    import cv2

    flags = {1: cv2.IMREAD_COLOR, 2: cv2.IMREAD_REDUCED_COLOR_2, 4: cv2.IMREAD_REDUCED_COLOR_4,
             8: cv2.IMREAD_REDUCED_COLOR_8}
    if reduce not in flags:
        raise ValueError(f"reduce must be 1, 2, 4 or 8, got {reduce}")
    path = Path(path)
    img = cv2.imread(str(path), flags[reduce])
    if img is None:
        raise DataError(f"{path}: missing or not a readable image")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def write_rgb(path: str | os.PathLike, rgb: np.ndarray, quality: int = 90) -> None:
    import cv2

    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"colour frame must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
    ok, enc = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise DataError(f"{path}: JPEG encoding failed")
    atomic_write_bytes(Path(path), enc.tobytes())


# -------------------------------------------------------------------- class names and splits

def _strings(path: Path, cell: Any, name: str) -> list[str]:
    """A MATLAB cell of strings (empty entries kept as ''); a bare string is one entry."""
    if isinstance(cell, str):
        return [cell]
    arr = np.asarray(cell)
    if arr.dtype.kind in "US":
        return [str(x) for x in arr.reshape(-1)]
    if arr.dtype != object:
        raise DataError(f"{path}: {name!r} must be a cell array of strings, found {arr.dtype}")
    out = []
    for x in arr.reshape(-1, order="F"):
        x = _scalar(x)
        if isinstance(x, np.ndarray):
            out.append("" if x.size == 0 else str(x.reshape(-1)[0]))
        else:
            out.append(str(x))
    return out


def read_class_names(path: str | os.PathLike) -> tuple[str, ...]:
    """Read ``<scene>_classname.mat``: names in id order (entry i is class id i + 1).

    The released files hold one variable named like the file (``kitchen_classname``); earlier
    wbtm simulators named it ``classname``. Either, or a file's only variable, is read.
    """
    path = Path(path)
    contents = _loadmat(path)
    names = [k for k in contents if not k.startswith("__")]
    key = next((k for k in (path.stem, "classname") if k in names),
               names[0] if len(names) == 1 else None)
    if key is None:
        raise DataError(f"{path}: expected one variable {path.stem!r}, found {sorted(names)}")
    return tuple(_strings(path, contents[key], key))


def write_class_names(path: str | os.PathLike, names: list[str] | tuple[str, ...]) -> None:
    """Write ``<scene>_classname.mat`` as released: one variable named like the file (e.g.
    ``kitchen_classname``), a 1 x N cell of strings with empty entries at unused ids."""
    path = Path(path)
    cell = np.empty((1, len(names)), dtype=object)
    for i, n in enumerate(names):
        cell[0, i] = np.zeros((1, 0)) if n == "" else n
    _savemat(path, {path.stem: cell})


def read_split(path: str | os.PathLike) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Read ``<scene>_split.mat``: (train names, test names)."""
    path = Path(path)
    contents = _loadmat(path)
    return (tuple(_strings(path, _variable(path, contents, "train_name"), "train_name")),
            tuple(_strings(path, _variable(path, contents, "test_name"), "test_name")))


def write_split(path: str | os.PathLike, train: list[str] | tuple[str, ...],
                test: list[str] | tuple[str, ...]) -> None:
    def cell(names):
        c = np.empty((len(names), 1), dtype=object)
        for i, n in enumerate(names):
            c[i, 0] = n
        return c

    _savemat(Path(path), {"train_name": cell(train), "test_name": cell(test)})
