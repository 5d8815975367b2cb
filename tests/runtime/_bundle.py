"""A tiny skeleton-only bundle (videos, corpus, dictionary, fitted HMM) built in memory with the
project's own code, and written to disk like ``wbtm-features`` + ``wbtm-train`` would."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wbtm.data import Video, write_class_names, write_dataset_meta, write_split, write_video
from wbtm.data.camera import KinectCamera
from wbtm.detection.calibration import VideoTruth
from wbtm.detection.spec import DetectSpec
from wbtm.eval.spec import EvalSpec
from wbtm.features.corpus import Corpus, Document
from wbtm.features.dictionary import fit_dictionary
from wbtm.features.pipeline import extract_video
from wbtm.features.spec import FeaturesSpec, ObjectSpec
from wbtm.features.store import save_corpus
from wbtm.models.hmm import HMM, HMMSpec

from ..conftest import make_bodies

FSPEC = FeaturesSpec(clip_length=8, n_human_words=6, kmeans_iters=5, human_pca_dims=8,
                     objects=ObjectSpec(enabled=False))
SPEC = EvalSpec(methods=("hmm",), seeds=(0,), n_pictures=0, write_predictions=False)
DETECT = DetectSpec()
LENGTHS = (70, 90, 60, 80, 75)


def _labels(t: int) -> np.ndarray:
    lab = np.ones(t, np.int16)
    lab[t // 3: 2 * t // 3] = 2
    lab[2 * t // 3:] = 3
    return lab


def _videos():
    out = []
    for i, t in enumerate(LENGTHS):
        bodies, tracked, _ = make_bodies(t, seed=i, main_slot=i % 3, other_every=7)
        bodies[: t // 10] = np.nan  # nobody at the start: gap filling has to agree
        tracked[: t // 10] = False
        out.append(Video.from_arrays(f"data_00-00-{i:02d}", "office", bodies, tracked,
                                     labels=_labels(t)))
    return out


def tiny_bundle():
    videos = _videos()
    feats = [extract_video(v, FSPEC) for v in videos]
    dic = fit_dictionary(np.concatenate([f.human_features() for f in feats]), 6, seed=0,
                         iters=5, pca_dims=8)
    docs = tuple(Document(name=v.name, human_words=dic.assign(f.human_features()),
                          timestamps=f.clips.timestamps, frame_ranges=f.clips.frame_ranges,
                          frame_features=f.frame_features(), labels=v.labels)
                 for v, f in zip(videos, feats, strict=True))
    names = [v.name for v in videos]
    corpus = Corpus(docs, 6, 0, "office", {"train": names[:4], "test": names[4:]})
    hmm = HMM(HMMSpec(n_action_topics=6, n_object_topics=2, n_iter=10)).fit(
        corpus.training_part())
    truth = {names[1]: VideoTruth(2), names[3]: VideoTruth(3)}
    return videos, corpus, {"human": dic}, hmm, truth


def write_bundle(root: Path) -> dict[str, Path]:
    """Dataset (skeleton-only recordings, class table, split), corpus folder and checkpoint."""
    videos, corpus, dicts, hmm, _ = tiny_bundle()
    data = root / "data"
    paths = {v.name: write_video(data, v) for v in videos}
    names = [v.name for v in videos]
    write_class_names(data, "office", ["a", "b", "c"])
    write_split(data, "office", names[:4], names[4:])
    write_dataset_meta(data, KinectCamera(), {"generator": "tests"})
    folder = save_corpus(root / "corpus" / "office", corpus, dicts, FSPEC.to_dict())
    ckpt = hmm.save(root / "model.pt")
    return {"data": data, "corpus": folder, "checkpoint": ckpt, **paths}
