"""A Watch-n-Patch dataset on disk: scenes, class tables, splits and the recordings in them.

``open_dataset(root)`` scans the folder layout only (cheap); videos are loaded on demand with
:meth:`Dataset.load` or :meth:`Dataset.videos`, which report bad recordings and go on with the good
ones. wbtm's own metadata (``wbtm_dataset.json``: camera calibration at the dataset's image
resolution, generator information) is read when present.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from wbtm._atomic import atomic_write_bytes
from wbtm.data import matfile
from wbtm.data.camera import KinectCamera
from wbtm.data.errors import DataError, DataWarning
from wbtm.data.recording import META_FILE, load_video, read_dataset_meta, scene_of_folder
from wbtm.data.video import Video

__all__ = ["Scene", "Dataset", "open_dataset", "write_dataset_meta", "write_class_names",
           "write_split", "META_FILE"]

_KNOWN_FOLDERS = ("office", "kitchen1", "kitchen2")


@dataclass(frozen=True)
class Scene:
    """One environment (``office``, ``kitchen``): its class table, split and recordings.

    ``class_names[i]`` is the name of class id ``i + 1`` (empty entries kept as ``''``).
    """

    name: str
    class_names: tuple[str, ...]
    train: tuple[str, ...]
    test: tuple[str, ...]
    videos: dict[str, Path]

    def class_name(self, class_id: int) -> str:
        if not 1 <= class_id <= len(self.class_names):
            raise KeyError(f"scene {self.name!r} has no class id {class_id}")
        return self.class_names[class_id - 1]


@dataclass
class Dataset:
    """The scenes found under ``root``; ``bad`` collects (path, reason) of unusable recordings."""

    root: Path
    scenes: dict[str, Scene]
    camera: KinectCamera = field(default_factory=KinectCamera)
    meta: dict = field(default_factory=dict)
    bad: list[tuple[Path, str]] = field(default_factory=list)

    def load(self, scene: str, name: str) -> Video:
        """Load one recording of ``scene`` (raises DataError if it is bad)."""
        if scene not in self.scenes:
            raise DataError(f"{self.root}: no scene {scene!r} (found {sorted(self.scenes)})")
        sc = self.scenes[scene]
        if name not in sc.videos:
            raise DataError(f"{self.root}: scene {scene!r} has no recording {name!r}")
        return load_video(sc.videos[name], scene=scene, camera=self.camera,
                          class_names=sc.class_names or None)

    def videos(self, scene: str, split: str = "all") -> Iterator[Video]:
        """Yield the good recordings of ``scene`` in ``split`` (``train``, ``test`` or ``all``);
        a bad one is recorded in :attr:`bad`, warned about, and skipped."""
        sc = self.scenes[scene]
        names = {"train": sc.train, "test": sc.test, "all": tuple(sc.videos)}[split]
        for name in names:
            if name not in sc.videos:
                continue  # reported at scan time
            try:
                yield self.load(scene, name)
            except DataError as exc:
                self.bad.append((sc.videos[name], str(exc)))
                warnings.warn(f"skipping bad recording: {exc}", DataWarning, stacklevel=2)


def write_dataset_meta(root: str | Path, camera: KinectCamera, extra: dict | None = None) -> Path:
    """Write wbtm's dataset metadata (calibration at the dataset's resolution, extras)."""
    path = Path(root) / META_FILE
    doc = {"camera": camera.to_dict(), **(extra or {})}
    atomic_write_bytes(path, json.dumps(doc, indent=1, sort_keys=True).encode())
    return path


def write_class_names(root: str | Path, scene: str, names: list[str] | tuple[str, ...]) -> Path:
    """Write ``<root>/<scene>_classname.mat``; entry i names class id i + 1 ('' for unused ids)."""
    path = Path(root) / f"{scene}_classname.mat"
    matfile.write_class_names(path, names)
    return path


def write_split(root: str | Path, scene: str, train: list[str] | tuple[str, ...],
                test: list[str] | tuple[str, ...]) -> Path:
    """Write ``<root>/<scene>_split.mat`` with ``train_name`` and ``test_name`` cells."""
    path = Path(root) / f"{scene}_split.mat"
    matfile.write_split(path, train, test)
    return path


def open_dataset(root: str | Path) -> Dataset:
    """Scan a dataset folder in the Watch-n-Patch layout (docs/data-format.md, *Layout*).

    Scene folders are ``office``, ``kitchen1``, ``kitchen2`` and any folder ``X`` with a label
    folder ``<scene of X>_class``. Recordings are the sub-folders holding a ``body.mat``.
    Problems that make one recording unusable go to ``dataset.bad``; problems with the dataset
    itself (no scenes, unreadable class table or split) raise :class:`DataError`.
    """
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: dataset folder not found")
    meta, camera = read_dataset_meta(root)
    dirs = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    label_scenes = {p.name[: -len("_class")] for p in dirs if p.name.endswith("_class")}
    folders = [p for p in dirs if not p.name.endswith("_class")
               and (p.name in _KNOWN_FOLDERS or scene_of_folder(p.name) in label_scenes)]
    if not folders:
        raise DataError(f"{root}: no scene folders (expected office/, kitchen1/, kitchen2/ or a "
                        "folder X with a <X>_class/ label folder)")
    bad: list[tuple[Path, str]] = []
    by_scene: dict[str, dict[str, Path]] = {}
    for folder in folders:
        videos = by_scene.setdefault(scene_of_folder(folder.name), {})
        for v in sorted(p for p in folder.iterdir() if p.is_dir()):
            if not (v / "body.mat").is_file():
                bad.append((v, f"{v}: no body.mat"))
            elif v.name in videos:
                bad.append((v, f"{v}: name also used by {videos[v.name]}"))
            else:
                videos[v.name] = v
    scenes = {}
    for name, videos in by_scene.items():
        names_file, split_file = root / f"{name}_classname.mat", root / f"{name}_split.mat"
        class_names = matfile.read_class_names(names_file) if names_file.is_file() else ()
        if split_file.is_file():
            train, test = matfile.read_split(split_file)
            for n in (*train, *test):
                if n not in videos:
                    bad.append((split_file, f"{split_file}: lists {n!r}, which is not on disk"))
        else:
            warnings.warn(f"{split_file}: not found; every recording of {name!r} counts as "
                          "training", DataWarning, stacklevel=2)
            train, test = tuple(videos), ()
        scenes[name] = Scene(name, class_names, tuple(train), tuple(test), videos)
    for _, reason in bad:
        warnings.warn(reason, DataWarning, stacklevel=2)
    return Dataset(root=root, scenes=scenes, camera=camera, meta=meta, bad=bad)
