"""Corpus building, the cache, saving without pickle, and full-resolution frames."""

import functools
import json

import numpy as np
import pytest

import wbtm.features.pipeline as pipeline
from wbtm.data import (
    KinectCamera,
    load_video,
    open_dataset,
    write_class_names,
    write_dataset_meta,
    write_split,
    write_video,
)
from wbtm.features import store
from wbtm.features.corpus import MISSING_WORD
from wbtm.features.objects import box_iou
from wbtm.features.pipeline import build_corpus, extract_video, run_features
from wbtm.features.spec import FeaturesSpec

from .features_synth import SMALL_CAMERA, interaction_scene, skeleton_video, standing_skeleton

_scene = functools.lru_cache(maxsize=4)(interaction_scene)

SPEC = FeaturesSpec(n_human_words=8, n_object_words=4, kmeans_iters=10, human_pca_dims=16,
                    object_pca_dims=8)


def _labels(t):
    lab = np.zeros(t, np.int16)
    lab[t // 4: t // 2] = 1
    lab[t // 2:] = 2
    return lab


def _write_dataset(root, seed=0):
    rng = np.random.default_rng(seed)
    train, test = [], []
    for i, t in enumerate([40, 55, 33]):
        v = skeleton_video(standing_skeleton(t, rng, walk=0.3 * i), name=f"data_00-00-0{i}",
                           labels=_labels(t), camera=SMALL_CAMERA)
        write_video(root, v)
        train.append(v.name)
    frames, joints, _, _ = _scene(36, seed=seed, start=6, stop=30)
    v = skeleton_video(joints, name="data_00-01-00", labels=_labels(36), camera=SMALL_CAMERA)
    write_video(root, v, frames=frames)
    train.append(v.name)
    for i, t in enumerate([30, 12]):
        v = skeleton_video(standing_skeleton(t, rng), name=f"data_00-02-0{i}", labels=_labels(t),
                           camera=SMALL_CAMERA)
        write_video(root, v)
        test.append(v.name)
    write_class_names(root, "office", ["reading", "walking"])
    write_split(root, "office", train, test)
    write_dataset_meta(root, SMALL_CAMERA, {"generator": "tests"})
    return train, test


@pytest.fixture(scope="module")
def dataset_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("ds")
    _write_dataset(root)
    return root


def test_build_corpus(dataset_root):
    ds = open_dataset(dataset_root)
    corpus, dicts = build_corpus(ds, "office", SPEC, progress=False)
    sc = ds.scenes["office"]
    assert [d.name for d in corpus.documents] == list(sc.train) + list(sc.test)
    assert corpus.meta["train"] == list(sc.train) and corpus.meta["test"] == list(sc.test)
    assert corpus.n_human_words == 8 and corpus.n_object_words == 4 and corpus.has_objects
    for d in corpus.documents:
        video = ds.load("office", d.name)
        t = video.num_frames
        c = max(1, t - 20 + 1)
        assert d.human_words.shape == (c,) and d.human_words.dtype == np.int64
        assert ((d.human_words >= 0) & (d.human_words < 8)).all()
        assert ((d.timestamps > 0) & (d.timestamps < 1)).all()
        assert d.frame_ranges.shape == (c, 2) and d.frame_features.shape == (t, 104)
        assert np.isfinite(d.frame_features).all()
        np.testing.assert_array_equal(d.labels, video.labels)
        if video.has_frames:
            assert d.object_words.shape == (c,) and d.object_boxes.shape == (c, 4)
            found = d.object_words != MISSING_WORD
            assert found.any()
            assert ((d.object_words[found] >= 0) & (d.object_words[found] < 4)).all()
            assert np.isnan(d.object_boxes[~found]).all()
            assert np.isfinite(d.object_boxes[found]).all()
        else:
            assert d.object_words is None and d.object_boxes is None
    assert len({w for d in corpus.documents for w in d.human_words.tolist()}) > 3
    assert set(dicts) == {"human", "object"}


def test_dictionaries_see_training_clips_only(tmp_path):
    train, test = _write_dataset(tmp_path)
    cache = tmp_path / "cache"
    a, da = build_corpus(open_dataset(tmp_path), "office", SPEC, cache, progress=False)
    rng = np.random.default_rng(9)
    v = skeleton_video(standing_skeleton(30, rng, walk=2.0) * 1.1, name=test[0],
                       labels=_labels(30), camera=SMALL_CAMERA)
    write_video(tmp_path, v)
    b, db = build_corpus(open_dataset(tmp_path), "office", SPEC, cache, progress=False)
    np.testing.assert_array_equal(da["human"].centers, db["human"].centers)
    np.testing.assert_array_equal(a.documents[0].human_words, b.documents[0].human_words)


def test_corpus_round_trip_without_pickle(dataset_root, tmp_path):
    ds = open_dataset(dataset_root)
    corpus, dicts = build_corpus(ds, "office", SPEC, progress=False)
    folder = store.save_corpus(tmp_path / "c", corpus, dicts, SPEC.to_dict())
    for f in ("corpus.npz", "dictionaries.npz"):
        with np.load(folder / f, allow_pickle=False) as z:
            assert all(z[k].dtype != object for k in z.files)
    back, bdicts, spec = store.load_corpus(folder)
    assert FeaturesSpec.from_dict(spec) == SPEC
    assert back.scene == "office" and back.n_object_words == 4 and back.meta == json.loads(
        json.dumps(corpus.meta))
    for d, e in zip(corpus.documents, back.documents, strict=True):
        assert d.name == e.name
        for f in ("human_words", "timestamps", "object_words", "frame_ranges", "object_boxes",
                  "frame_features", "labels"):
            x, y = getattr(d, f), getattr(e, f)
            assert (x is None) == (y is None), f
            if x is not None:
                np.testing.assert_array_equal(x, y)
                assert x.dtype == y.dtype
    x = np.random.default_rng(0).normal(size=(5, dicts["human"].feature_dim)).astype(np.float32)
    np.testing.assert_array_equal(dicts["human"].assign(x), bdicts["human"].assign(x))
    # saving again replaces the folder in place
    store.save_corpus(folder, corpus, dicts, SPEC.to_dict())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c"]
    (folder / "corpus.json").write_text('{"format": "other"}')
    with pytest.raises(store.CorpusFormatError, match="wbtm-corpus"):
        store.load_corpus(folder)


def test_cache_hit_and_recompute(tmp_path, monkeypatch):
    root = tmp_path / "ds"
    _write_dataset(root)
    calls = []
    real = pipeline.extract_video

    def counting(video, spec=None, frames=None):
        calls.append(video.name)
        return real(video, spec, frames)

    monkeypatch.setattr(pipeline, "extract_video", counting)
    out, cache = tmp_path / "out", tmp_path / "cache"
    first = run_features(root, SPEC, out, cache, progress=False)
    assert set(first) == {"office"} and len(calls) == 6
    c1, _, _ = store.load_corpus(first["office"])
    calls.clear()
    build = pipeline.build_corpus
    monkeypatch.setattr(pipeline, "build_corpus", lambda *a, **k: pytest.fail("not cached"))
    again = run_features(root, SPEC, tmp_path / "out2", cache, progress=False)
    c2, _, _ = store.load_corpus(again["office"])
    assert calls == []
    np.testing.assert_array_equal(c1.documents[3].object_words, c2.documents[3].object_words)
    monkeypatch.setattr(pipeline, "build_corpus", build)
    # a dictionary setting: corpus rebuilt, per-video features from the cache
    changed = FeaturesSpec(**{**SPEC.__dict__, "n_human_words": 6})
    c3, _, _ = store.load_corpus(run_features(root, changed, out, cache, progress=False)["office"])
    assert calls == [] and c3.n_human_words == 6
    assert max(d.human_words.max() for d in c3.documents) < 6
    # a clip setting: everything re-extracted
    clip10 = FeaturesSpec(**{**SPEC.__dict__, "clip_length": 10})
    run_features(root, clip10, out, cache, progress=False)
    assert len(calls) == 6
    # touching one recording re-extracts just that one
    calls.clear()
    body = root / "office" / "data_00-00-01" / "body.mat"
    body.write_bytes(body.read_bytes())
    run_features(root, clip10, out, cache, progress=False)
    assert calls == ["data_00-00-01"]


@pytest.mark.slow
def test_parallel_extraction_matches_serial(dataset_root):
    ds = open_dataset(dataset_root)
    spec2 = FeaturesSpec(**{**SPEC.__dict__, "n_jobs": 2,
                            "objects": FeaturesSpec().objects.__class__(enabled=False)})
    spec1 = FeaturesSpec(**{**spec2.__dict__, "n_jobs": 1})
    a, _ = build_corpus(ds, "office", spec1, progress=False)
    b, _ = build_corpus(ds, "office", spec2, progress=False)
    assert not a.has_objects and a.n_object_words == 0
    for d, e in zip(a.documents, b.documents, strict=True):
        np.testing.assert_array_equal(d.human_words, e.human_words)
        np.testing.assert_array_equal(d.frame_features, e.frame_features)


def test_full_resolution_recording(tmp_path):
    """Real Kinect v2 sizes: 1920 x 1080 colour, 512 x 424 depth, written and read back."""
    cam = KinectCamera()
    frames, joints, gt, held = interaction_scene(12, camera=cam, seed=3, start=2, stop=11)
    assert frames[0][0].shape == (1080, 1920, 3) and frames[0][1].shape == (424, 512)
    v = skeleton_video(joints, name="data_12-00-00", labels=_labels(12), camera=cam)
    path = write_video(tmp_path, v, frames=frames)
    video = load_video(path)
    assert video.has_frames and video.rgb(0).shape == (1080, 1920, 3)
    spec = FeaturesSpec(clip_length=4)
    vf = extract_video(video, spec)
    assert vf.objects is not None
    feats, has, boxes = vf.object_features(spec)
    last = vf.clips.frame_ranges[:, 1] - 1
    inside = held[vf.clips.frame_ranges[:, 0]] & held[last]
    iou = box_iou(boxes, gt[last])
    print("full-res clips with IoU > 0.4:", (iou[inside] > 0.4).mean(), np.round(iou, 2))
    assert has[inside].mean() >= 0.6 and (iou[inside] > 0.4).mean() >= 0.6
    assert np.nanmax(boxes[:, 2]) > 480  # boxes are in full-HD pixels
    assert np.isfinite(vf.human_features()).all() and np.isfinite(feats).all()
