"""From recordings to corpora: per-video extraction, dictionaries, words, caching.

``extract_video`` turns one :class:`~wbtm.data.Video` into :class:`VideoFeatures` (clips, the
normalised skeleton and the object tracks: everything per video, computed once); clip features
are derived from it on demand. ``build_corpus`` extracts a scene's videos (in parallel, through
the per-video cache), fits the human and object dictionaries on the scene's *training* clips
only, and maps every clip of train and test videos to words. ``run_features`` is what the
``wbtm-features`` command calls: one corpus folder per scene, served from the cache when
nothing changed.

This module does not parse files itself (``wbtm.data`` does) and trains no topic model.

Shapes: T frames, C clips, D human clip dims, Do object clip dims, F frame-feature dims.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import shutil
import warnings
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from wbtm._atomic import replace_dir
from wbtm.data import DataError, Dataset, Video, load_video, open_dataset
from wbtm.data.recording import label_path
from wbtm.features.clips import Clips, make_clips
from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.features.dictionary import Dictionary, fit_dictionary
from wbtm.features.objects import ObjectTracks, clip_object_features, track_objects
from wbtm.features.skeleton import (
    NormalizedSkeleton,
    clip_features,
    frame_features,
    normalize_skeleton,
)
from wbtm.features.spec import FeaturesSpec, spec_hash
from wbtm.features.store import (
    atomic_savez,
    files_signature,
    hash_strings,
    load_corpus,
    load_npz,
    save_corpus,
)

__all__ = ["VideoFeatures", "extract_video", "iter_frames", "extract_scene", "build_corpus",
           "run_features", "corpus_key"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class VideoFeatures:
    """Everything extracted from one video (clip features are derived on demand).

    Attributes
    ----------
    name, scene : str
    clips : Clips
    skeleton : NormalizedSkeleton
        (``filled`` may be empty when loaded from the cache.)
    objects : ObjectTracks or None
        None for a skeleton-only video or when objects are disabled.
    labels : (T,) int16 or None
    """

    name: str
    scene: str
    clips: Clips
    skeleton: NormalizedSkeleton
    objects: ObjectTracks | None
    labels: np.ndarray | None

    def human_features(self) -> np.ndarray:
        """(C, D) float32 human-skeleton-trajectory features."""
        return clip_features(self.skeleton, self.clips)

    def object_features(self, spec: FeaturesSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C, Do) features, (C,) has-object mask, (C, 4) colour boxes (requires objects)."""
        if self.objects is None:
            raise ValueError(f"video {self.name!r} has no object tracks (skeleton-only)")
        return clip_object_features(self.objects, self.clips, spec.objects)

    def frame_features(self) -> np.ndarray:
        """(T, F) float32 per-frame features (normalised joints + joint-angle cosines)."""
        return frame_features(self.skeleton)

    def to_arrays(self) -> dict[str, np.ndarray]:
        sk = self.skeleton
        a = {"name": np.array(self.name), "scene": np.array(self.scene),
             "clip_ranges": self.clips.frame_ranges, "clip_stamps": self.clips.timestamps,
             "clip_length": np.array(self.clips.length), "num_frames": np.array(
                 self.clips.num_frames), "sk.joints": sk.joints, "sk.cosines": sk.cosines,
             "sk.observed": sk.observed, "sk.scale": np.array(sk.scale),
             "sk.valid": np.array(sk.valid)}
        if self.labels is not None:
            a["labels"] = self.labels
        if self.objects is not None:
            a.update({f"ob.{k}": v for k, v in self.objects.to_arrays().items()})
        return a

    @classmethod
    def from_arrays(cls, a: dict[str, np.ndarray]) -> VideoFeatures:
        clips = Clips(a["clip_ranges"], a["clip_stamps"], int(a["clip_length"]),
                      int(a["num_frames"]))
        sk = NormalizedSkeleton(a["sk.joints"], a["sk.cosines"], a["sk.observed"],
                                np.zeros((0, 25, 3)), float(a["sk.scale"]), bool(a["sk.valid"]))
        ob = None
        if "ob.starts" in a:
            ob = ObjectTracks.from_arrays({k[3:]: v for k, v in a.items() if k.startswith("ob.")})
        return cls(str(a["name"]), str(a["scene"]), clips, sk, ob, a.get("labels"))


def _color_reduce(video: Video, requested: int, work_width: int) -> int:
    width = video.camera.color.width
    r = 1
    for f in (2, 4, 8):
        if f <= requested and width / f >= 1.5 * work_width:
            r = f
    return r


def iter_frames(video: Video, color_reduce: int = 1) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Yield ``(rgb, depth)`` of every frame, colour decoded at 1/``color_reduce`` size."""
    for i in range(video.num_frames):
        rgb, depth = video.rgb(i, color_reduce), video.depth(i)
        if rgb is None or depth is None:
            raise DataError(f"{video.path}: frame {i + 1} has no colour or depth image")
        yield rgb, depth


def extract_video(video: Video, spec: FeaturesSpec | None = None,
                  frames: Iterable[tuple[np.ndarray, np.ndarray]] | None = None) -> VideoFeatures:
    """Extract clips, the normalised skeleton and (with frames) the object tracks of a video.

    Parameters
    ----------
    video : the recording (its ``joints``/``joint_state`` are the main person's).
    spec : feature settings (defaults if None).
    frames : optional ``(rgb, depth)`` frames to use instead of the video's files (in-memory
        videos, live streams). Without them and without frames on disk the video is
        skeleton-only and ``objects`` is None.
    """
    spec = spec or FeaturesSpec()
    skel = normalize_skeleton(video.joints, video.joint_state, spec.skeleton)
    if not skel.valid:
        warnings.warn(f"video {video.name!r}: the main body has no tracked joint; its skeleton "
                      "features are all zero", RuntimeWarning, stacklevel=2)
    clips = make_clips(video.num_frames, spec.clip_length, spec.clip_step)
    objects = None
    if spec.objects.enabled and (frames is not None or video.has_frames):
        if frames is None:
            r = _color_reduce(video, spec.objects.color_reduce, spec.objects.work_width)
            frames = iter_frames(video, r)
        objects = track_objects(frames, skel.filled, video.camera, spec.objects)
    return VideoFeatures(video.name, video.scene, clips, skel, objects, video.labels)


# --------------------------------------------------------------------------- scene level


def _video_key(path: Path, spec: FeaturesSpec) -> str:
    path = Path(path)
    return hash_strings(spec_hash(spec, "video"), files_signature(path, (label_path(path),)))


def _worker_init() -> None:
    torch.set_num_threads(1)
    cv2.setNumThreads(1)


def _extract_one(args) -> tuple[str, VideoFeatures | None, str | None]:
    path, scene, name, camera, class_names, spec, cache_file = args
    if cache_file is not None and Path(cache_file).is_file():
        try:
            return name, VideoFeatures.from_arrays(load_npz(Path(cache_file))), None
        except Exception as exc:  # a corrupt cache entry is recomputed
            log.warning("recomputing %s: bad cache file %s (%s)", name, cache_file, exc)
    try:
        video = load_video(path, scene=scene, camera=camera, class_names=class_names)
    except DataError as exc:
        return name, None, str(exc)
    vf = extract_video(video, spec)
    if cache_file is not None:
        atomic_savez(Path(cache_file), vf.to_arrays())
    return name, vf, None


def extract_scene(dataset: Dataset, scene: str, names: Iterable[str], spec: FeaturesSpec,
                  cache_dir: Path | None = None, progress: bool = True
                  ) -> tuple[dict[str, VideoFeatures], dict[str, str], dict[str, str]]:
    """Extract (or read from the cache) the features of ``names`` in ``scene``.

    Returns (features by name, per-video cache keys, skipped name -> reason). Runs in
    ``spec.n_jobs`` worker processes with a progress bar.
    """
    from tqdm.auto import tqdm

    sc = dataset.scenes[scene]
    names = list(dict.fromkeys(names))
    keys = {n: _video_key(sc.videos[n], spec) for n in names if n in sc.videos}
    skipped = {n: "not in the dataset" for n in names if n not in sc.videos}
    jobs = []
    for n in keys:
        cf = (None if cache_dir is None
              else Path(cache_dir) / "videos" / scene / f"{n}-{keys[n]}.npz")
        jobs.append((sc.videos[n], scene, n, dataset.camera, sc.class_names or None, spec, cf))
    out: dict[str, VideoFeatures] = {}
    bar = tqdm(total=len(jobs), desc=f"features {scene}", disable=not progress, unit="video")
    if spec.n_jobs > 1 and len(jobs) > 1:
        # spawn, not fork: a forked child of a process that already ran torch/OpenMP or
        # OpenCV threads can deadlock on their locks
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(spec.n_jobs, len(jobs)), mp_context=ctx,
                                 initializer=_worker_init) as ex:
            for name, vf, err in ex.map(_extract_one, jobs):
                bar.update(1)
                if vf is None:
                    skipped[name] = err or "unknown error"
                else:
                    out[name] = vf
    else:
        for job in jobs:
            name, vf, err = _extract_one(job)
            bar.update(1)
            if vf is None:
                skipped[name] = err or "unknown error"
            else:
                out[name] = vf
    bar.close()
    for n, why in skipped.items():
        warnings.warn(f"scene {scene!r}: skipping video {n!r}: {why}", RuntimeWarning,
                      stacklevel=2)
    return out, {n: k for n, k in keys.items() if n in out}, skipped


def _sample_rows(blocks: list[np.ndarray], max_rows: int, gen: np.random.Generator) -> np.ndarray:
    total = sum(b.shape[0] for b in blocks)
    if total == 0:
        return np.zeros((0, blocks[0].shape[1] if blocks else 0), np.float32)
    if max_rows <= 0 or total <= max_rows:
        return np.concatenate(blocks)
    pick = np.sort(gen.choice(total, size=max_rows, replace=False))
    allr = np.concatenate(blocks)
    return allr[pick]


def build_corpus(dataset: Dataset, scene: str, spec: FeaturesSpec | None = None,
                 cache_dir: Path | None = None, progress: bool = True
                 ) -> tuple[Corpus, dict[str, Dictionary]]:
    """Build the corpus of one scene: dictionaries fitted on its training clips only.

    Returns the corpus (documents of train videos first, then test, in split order; ``meta``
    holds ``train``/``test`` name lists, ``skipped``, the spec and cache keys) and the
    dictionaries ``{"human": ..., "object": ...}`` (no ``object`` entry when no training video
    has object features; the corpus then has ``n_object_words == 0`` and ``object_words``
    None).
    """
    spec = spec or FeaturesSpec()
    if scene not in dataset.scenes:
        raise DataError(f"{dataset.root}: no scene {scene!r} (found {sorted(dataset.scenes)})")
    sc = dataset.scenes[scene]
    train_names = [n for n in sc.train]
    test_names = [n for n in sc.test if n not in set(train_names)]
    if not train_names:
        raise DataError(f"{dataset.root}: scene {scene!r} has no training videos in its split")
    feats, keys, skipped = extract_scene(dataset, scene, train_names + test_names, spec,
                                         cache_dir, progress)
    train = [n for n in train_names if n in feats]
    test = [n for n in test_names if n in feats]
    if not train:
        raise DataError(f"{dataset.root}: no usable training video in scene {scene!r}")
    gen = np.random.default_rng(spec.seed)
    human_cache = {n: feats[n].human_features() for n in train}
    hx = _sample_rows([human_cache[n] for n in train], spec.kmeans_max_samples, gen)
    dictionaries = {"human": fit_dictionary(
        hx, spec.n_human_words, seed=spec.seed, iters=spec.kmeans_iters, tol=spec.kmeans_tol,
        batch=spec.kmeans_batch, device=spec.device, standardize=spec.standardize,
        pca_dims=spec.human_pca_dims)}
    obj_cache = {n: feats[n].object_features(spec) for n in train + test
                 if feats[n].objects is not None}
    ox_blocks = [obj_cache[n][0][obj_cache[n][1]] for n in train if n in obj_cache]
    if ox_blocks and sum(b.shape[0] for b in ox_blocks) > 0:
        ox = _sample_rows(ox_blocks, spec.kmeans_max_samples, gen)
        dictionaries["object"] = fit_dictionary(
            ox, spec.n_object_words, seed=spec.seed + 1, iters=spec.kmeans_iters,
            tol=spec.kmeans_tol, batch=spec.kmeans_batch, device=spec.device,
            standardize=spec.standardize, pca_dims=spec.object_pca_dims)
    has_obj = "object" in dictionaries
    docs = [document_from_features(feats[n], dictionaries, spec, human=human_cache.pop(n, None),
                                   objects=obj_cache.pop(n, None) if has_obj else None)
            for n in train + test]
    meta = {"train": train, "test": test, "skipped": skipped, "spec_hash": spec_hash(spec),
            "video_keys": keys, "spec": spec.to_dict()}
    corpus = Corpus(tuple(docs), spec.n_human_words,
                    spec.n_object_words if has_obj else 0, scene, meta)
    return corpus, dictionaries


def document_from_features(vf: VideoFeatures, dictionaries: dict[str, Dictionary],
                           spec: FeaturesSpec, name: str | None = None,
                           human: np.ndarray | None = None,
                           objects: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                           ) -> Document:
    """One video's features as a document: each clip's word is its nearest dictionary centre.

    ``human`` / ``objects`` are ``vf.human_features()`` / ``vf.object_features(spec)`` when the
    caller has them already. Object words are ``MISSING_WORD`` for clips without an object, and
    None when there is no object dictionary or the video has no object tracks.
    """
    hf = vf.human_features() if human is None else human
    hw = dictionaries["human"].assign(hf, spec.device, spec.kmeans_batch)
    ow = boxes = None
    if "object" in dictionaries and (objects is not None or vf.objects is not None):
        of, has, boxes = vf.object_features(spec) if objects is None else objects
        ow = np.full(len(vf.clips), MISSING_WORD, np.int64)
        if has.any():
            ow[has] = dictionaries["object"].assign(of[has], spec.device, spec.kmeans_batch)
    return Document(name=name or vf.name, human_words=hw, timestamps=vf.clips.timestamps.copy(),
                    object_words=ow, frame_ranges=vf.clips.frame_ranges.copy(),
                    object_boxes=boxes, frame_features=vf.frame_features(), labels=vf.labels)


def corpus_key(dataset: Dataset, scene: str, spec: FeaturesSpec) -> str:
    """Cache key of a scene's corpus: the whole spec, the split, and every video's files."""
    sc = dataset.scenes[scene]
    names = list(dict.fromkeys(list(sc.train) + list(sc.test)))
    parts = [spec_hash(spec), "train:" + ",".join(sc.train), "test:" + ",".join(sc.test)]
    parts += [f"{n}={_video_key(sc.videos[n], spec)}" for n in names if n in sc.videos]
    return hash_strings(*parts)


def _copy_tree(src: Path, dst: Path) -> None:
    tmp = dst.with_name(dst.name + f".tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for f in src.iterdir():
        try:
            os.link(f, tmp / f.name)
        except OSError:
            shutil.copy2(f, tmp / f.name)
    replace_dir(tmp, dst)


def run_features(dataset_root: Path, spec: FeaturesSpec, out_dir: Path,
                 cache_dir: Path | None = None, scenes: Iterable[str] | None = None,
                 progress: bool = True) -> dict[str, Path]:
    """Build (or fetch from the cache) the corpus of every scene; the ``wbtm-features`` entry.

    Writes ``out_dir/<scene>/{corpus.json, corpus.npz, dictionaries.npz}`` and returns
    ``{scene: folder}``. With ``cache_dir``, a scene whose key (:func:`corpus_key`) is cached
    is copied (hard-linked) from ``cache_dir/corpus/<scene>-<key>`` without touching a frame,
    and per-video features are cached under ``cache_dir/videos``.
    """
    ds = open_dataset(dataset_root)
    chosen = list(scenes) if scenes is not None else sorted(ds.scenes)
    for s in chosen:
        if s not in ds.scenes:
            raise DataError(f"{dataset_root}: no scene {s!r} (found {sorted(ds.scenes)})")
    out_dir = Path(out_dir)
    result = {}
    for s in chosen:
        dst = out_dir / s
        cached = None
        if cache_dir is not None:
            cached = Path(cache_dir) / "corpus" / f"{s}-{corpus_key(ds, s, spec)}"
            if (cached / "corpus.json").is_file():
                try:
                    load_corpus(cached)
                    log.info("scene %s: corpus served from the cache %s", s, cached)
                    _copy_tree(cached, dst)
                    result[s] = dst
                    continue
                except Exception as exc:
                    log.warning("scene %s: cached corpus unreadable (%s); rebuilding", s, exc)
        corpus, dicts = build_corpus(ds, s, spec, cache_dir, progress)
        if cached is not None:
            save_corpus(cached, corpus, dicts, spec.to_dict())
            _copy_tree(cached, dst)
        else:
            save_corpus(dst, corpus, dicts, spec.to_dict())
        result[s] = dst
    return result
