"""Reading and writing one recording folder (``data_HH-MM-SS``) as a :class:`Video`.

Folder layout (real Watch-n-Patch): ``<root>/<scene folder>/<name>/{body.mat, rgbjpg/0001.jpg...,
depth/0001.mat...}`` with labels at ``<root>/<scene>_class/<name>/gnd.mat``, where the scene is
the folder name without trailing digits (``kitchen1`` -> ``kitchen``). wbtm's own ground truth
lives beside ``body.mat`` in ``wbtm_annotations.json`` (actions, forgotten action) and
``wbtm_objects.npz`` (per-frame object boxes); real recordings may carry the same files.
"""

from __future__ import annotations

import json
import re
import warnings
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from wbtm._atomic import atomic_write_bytes
from wbtm.data import matfile
from wbtm.data.camera import KinectCamera
from wbtm.data.errors import DataError, DataWarning
from wbtm.data.video import ActionSpan, Annotations, Forgotten, ObjectTrack, Video, main_body_slot

__all__ = ["load_video", "write_video", "scene_of_folder", "label_path", "read_dataset_meta",
           "META_FILE"]

META_FILE = "wbtm_dataset.json"
ANNOTATIONS_FILE = "wbtm_annotations.json"
OBJECTS_FILE = "wbtm_objects.npz"
_FRAME = re.compile(r"^(\d+)\.(jpg|mat)$")


def scene_of_folder(folder: str) -> str:
    """``kitchen2`` -> ``kitchen``: the scene whose class table and split a folder belongs to."""
    return folder.rstrip("0123456789") or folder


def read_dataset_meta(root: Path) -> tuple[dict, KinectCamera]:
    """wbtm's dataset metadata in ``root`` and the calibration it records (the published Kinect
    calibration when there is no metadata file)."""
    path = root / META_FILE
    if not path.is_file():
        return {}, KinectCamera()
    try:
        meta = json.loads(path.read_text())
        camera = KinectCamera.from_dict(meta["camera"]) if "camera" in meta else KinectCamera()
    except (ValueError, KeyError, TypeError) as exc:
        raise DataError(f"{path}: malformed metadata ({exc})") from None
    return meta, camera


def label_path(video_dir: Path) -> Path:
    """Where the ``gnd.mat`` of a recording folder lives."""
    root, folder = video_dir.parent.parent, video_dir.parent.name
    return root / f"{scene_of_folder(folder)}_class" / video_dir.name / "gnd.mat"


def _frame_files(folder: Path, ext: str) -> dict[int, Path]:
    files = {}
    for p in folder.iterdir():
        m = _FRAME.match(p.name)
        if m and m.group(2) == ext:
            files[int(m.group(1))] = p
    return files


def _frame_numbers(video_dir: Path, t: int) -> tuple[np.ndarray, bool]:
    """Frame numbers shared by ``rgbjpg/`` and ``depth/`` (1..T when there are no images)."""
    rgb_dir, depth_dir = video_dir / "rgbjpg", video_dir / "depth"
    if not rgb_dir.is_dir() and not depth_dir.is_dir():
        return np.arange(1, t + 1, dtype=np.int32), False
    if not (rgb_dir.is_dir() and depth_dir.is_dir()):
        missing = depth_dir if rgb_dir.is_dir() else rgb_dir
        raise DataError(f"{missing}: folder missing (a recording has both rgbjpg/ and depth/ "
                        "or neither)")
    rgb, depth = _frame_files(rgb_dir, "jpg"), _frame_files(depth_dir, "mat")
    if set(rgb) != set(depth):
        only = sorted(set(rgb) ^ set(depth))[:5]
        raise DataError(f"{video_dir}: rgbjpg/ and depth/ hold different frame numbers "
                        f"(e.g. {only})")
    if len(rgb) != t:
        raise DataError(f"{video_dir}: body.mat has {t} frames but rgbjpg/ holds {len(rgb)}")
    numbers = np.array(sorted(rgb), dtype=np.int32)
    expected = np.arange(numbers[0], numbers[0] + t) if t else numbers
    if t and not np.array_equal(numbers, expected):
        gaps = int((np.diff(numbers) > 1).sum())
        warnings.warn(f"{video_dir}: frame numbering has {gaps} gap(s) (from {numbers[0]} to "
                      f"{numbers[-1]}); frame i is the i-th file in order", DataWarning,
                      stacklevel=3)
    return numbers, True


def load_video(path: str | Path, scene: str | None = None, camera: KinectCamera | None = None,
               class_names: tuple[str, ...] | None = None) -> Video:
    """Load the recording in folder ``path``.

    Parameters
    ----------
    path : folder ``<root>/<scene folder>/<name>`` holding ``body.mat``.
    scene : the scene name; default: the parent folder's name without trailing digits.
    camera : calibration; default: the dataset's (``wbtm_dataset.json`` two levels up), else
        the published Kinect v2 calibration.
    class_names : if given, label ids are checked against this table (id i = entry i - 1).

    Raises
    ------
    DataError
        Missing or corrupt files, a body that is not T x 6, fewer than two frames, no tracked
        body in any frame, frame-count mismatches, label ids outside the class table.
    """
    video_dir = Path(path)
    if not video_dir.is_dir():
        raise DataError(f"{video_dir}: recording folder not found")
    bodies, tracked, states = matfile.read_body(video_dir / "body.mat")
    t = bodies.shape[0]
    if t < 2:
        raise DataError(f"{video_dir / 'body.mat'}: {t} frame(s); a recording needs at least 2")
    if not tracked.any():
        raise DataError(f"{video_dir / 'body.mat'}: no body is tracked in any frame")
    numbers, has_frames = _frame_numbers(video_dir, t)
    if camera is None:
        camera = read_dataset_meta(video_dir.parent.parent)[1]
    labels = None
    gnd = label_path(video_dir)
    if gnd.is_file():
        labels = matfile.read_labels(gnd)
        if labels.shape[0] != t:
            raise DataError(f"{gnd}: {labels.shape[0]} labels for {t} frames in body.mat")
        if class_names is not None:
            bad = sorted({int(x) for x in np.unique(labels)
                          if x > len(class_names) or (x > 0 and not class_names[x - 1])})
            if bad:
                raise DataError(f"{gnd}: label ids {bad} are not in the class table "
                                f"({len(class_names)} entries)")
    return Video(name=video_dir.name, scene=scene or scene_of_folder(video_dir.parent.name),
                 bodies=bodies, body_tracked=tracked, body_states=states,
                 main_body=main_body_slot(tracked), labels=labels, frame_numbers=numbers,
                 path=video_dir, camera=camera,
                 annotations=_read_annotations(video_dir, t), has_frames=has_frames)


def write_video(root: str | Path, video: Video,
                frames: Iterable[tuple[np.ndarray, np.ndarray]] | None = None,
                scene_folder: str | None = None, jpeg_quality: int = 90) -> Path:
    """Write ``video`` into dataset ``root`` in the real layout; returns the recording folder.

    ``frames`` yields ``(rgb (H, W, 3) uint8, depth (H, W) uint16 mm)`` pairs, one per frame,
    written as ``rgbjpg/NNNN.jpg`` and ``depth/NNNN.mat`` numbered from 0001. The scene folder
    defaults to the video's scene name.
    """
    root = Path(root)
    video_dir = root / (scene_folder or video.scene) / video.name
    video_dir.mkdir(parents=True, exist_ok=True)
    matfile.write_body(video_dir / "body.mat", video.bodies, video.body_tracked,
                       video.body_states, video.camera)
    if video.labels is not None:
        matfile.write_labels(label_path(video_dir), video.labels)
    if video.annotations is not None:
        _write_annotations(video_dir, video.annotations)
    if frames is not None:
        n = 0
        for n, (rgb, depth) in enumerate(frames, start=1):
            matfile.write_rgb(video_dir / "rgbjpg" / f"{n:04d}.jpg", rgb, jpeg_quality)
            matfile.write_depth(video_dir / "depth" / f"{n:04d}.mat", depth)
        if n != video.num_frames:
            raise DataError(f"{video_dir}: {n} frames written for a video of "
                            f"{video.num_frames} frames")
    return video_dir


def _write_annotations(video_dir: Path, ann: Annotations) -> None:
    doc = {
        "actions": [[a.class_id, a.start, a.end] for a in ann.actions],
        "forgotten": None if ann.forgotten is None else {
            "class_id": ann.forgotten.class_id, "position": ann.forgotten.position,
            "object_name": ann.forgotten.object_name,
            "last_frame_box": [float(x) for x in ann.forgotten.last_frame_box]},
        "objects": [o.name for o in ann.objects],
    }
    atomic_write_bytes(video_dir / ANNOTATIONS_FILE,
                          json.dumps(doc, indent=1, sort_keys=True).encode())
    if ann.objects:
        arrays = {}
        for i, o in enumerate(ann.objects):
            arrays[f"color_{i}"] = np.asarray(o.color_boxes, np.float32)
            arrays[f"depth_{i}"] = np.asarray(o.depth_boxes, np.float32)
            arrays[f"held_{i}"] = np.asarray(o.held, bool)
            if o.visible is not None:
                arrays[f"visible_{i}"] = np.asarray(o.visible, np.float32)
        import io

        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(video_dir / OBJECTS_FILE, buf.getvalue())


def _read_annotations(video_dir: Path, t: int) -> Annotations | None:
    path = video_dir / ANNOTATIONS_FILE
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
        actions = tuple(ActionSpan(int(c), int(s), int(e)) for c, s, e in doc.get("actions", []))
        f = doc.get("forgotten")
        forgotten = None if f is None else Forgotten(
            int(f["class_id"]), int(f["position"]), str(f["object_name"]),
            tuple(float(x) for x in f["last_frame_box"]))
        names = [str(n) for n in doc.get("objects", [])]
    except (ValueError, KeyError, TypeError) as exc:
        raise DataError(f"{path}: malformed annotations ({exc})") from None
    objects: list[ObjectTrack] = []
    if names:
        npz = video_dir / OBJECTS_FILE
        try:
            with np.load(npz, allow_pickle=False) as z:
                for i, n in enumerate(names):
                    seen = z[f"visible_{i}"] if f"visible_{i}" in z.files else None
                    track = ObjectTrack(n, z[f"color_{i}"], z[f"depth_{i}"], z[f"held_{i}"],
                                        seen)
                    if track.color_boxes.shape != (t, 4) or track.held.shape != (t,) \
                            or (seen is not None and seen.shape != (t,)):
                        raise DataError(f"{npz}: boxes of {n!r} do not cover the {t} frames")
                    objects.append(track)
        except (OSError, KeyError, ValueError) as exc:
            raise DataError(f"{npz}: missing or malformed object boxes ({exc})") from None
    return Annotations(actions=actions, forgotten=forgotten, objects=tuple(objects))
