"""The paper's evaluation protocol: per scene, train every method over seeds on the training
split, then score segmentation and forgotten action / object detection on the test split.

Models are reached only through :class:`wbtm.models.base.Estimator`, built by a factory the
caller supplies, so this module does not import any model or extract any feature. Its inputs
are corpora (with per-frame ``labels`` and ``frame_features``), the forgotten-action ground
truth per video and, optionally, a reader of colour frames; :func:`scene_data` gathers them
from a :class:`wbtm.data.Dataset` and the corpus ``wbtm.features`` built for it (the only
place this module reads recordings, through ``wbtm.data``).

One run (:func:`evaluate_run`), for a fitted estimator:

1. ``infer`` the training and test corpora; clip topics become frame topics
   (:func:`wbtm.features.frames.frame_predictions`, rule ``spec.frame_rule``);
2. map topics to classes on the training split (:mod:`wbtm.eval.mapping`);
3. Frame-Acc, Seg-Acc and Seg-AP on the test split;
4. build the :class:`~wbtm.detection.bank.SegmentBank` from the training split, run
   Algorithm 1 on the training videos chosen by ``spec.threshold_videos`` (never retrieving from
   the query's own video) and choose the threshold maximising their FA-Acc (-inf, with a
   warning, when there is no such video);
5. run Algorithm 1 on every test video (full and forgotten): FA-Acc;
6. for methods with object-topics and test videos with a ground-truth box: locate the object in
   the query's last colour frame (:func:`wbtm.detection.locate.locate_forgotten`: what appeared
   in depth since the video's first frames, else superpixels matching crops of the object from
   the query and the retrieved segment); without colour frames the returned box is the object
   box extracted in the query (``box_source="query_box"``). FO-Acc over forgotten test videos
   with a ground-truth box; null for methods without objects or corpora without object words.

:func:`run_protocol` loops over scenes, methods and seeds (and the K sweep) and writes the run
directory:

``results.json``
    see :mod:`wbtm.eval.report`.
``table.md``
    Table I with the paper's figures beside.
``runs.jsonl``
    one line per run: method, scene, seed, n_action_topics (null: the method's default),
    metrics, ``train_frame_acc`` (Frame-Acc of the training split under its own mapping: the
    figure to choose settings on), threshold, calibration and its ``labelled_check``, mapping,
    ``segments_per_video`` (runs of the predicted frame topics, mean over test videos; on
    oracle and supervised segments the no-action frames are left out, as for the truth) beside
    ``true_segments_per_video`` (runs of the action labels), seconds to fit and to evaluate.
``detections.jsonl``
    one line per (method, seed, test video) at the default K: the
    :class:`~wbtm.detection.detect.Detection` fields plus ``method``, ``seed``, ``scene``,
    ``truth_forgotten_class``, ``truth_box``, ``truth_class_topics`` (how many action-topics the
    training mapping gives the forgotten class: with none, Algorithm 1 has no topic to find
    missing), ``class_name``, ``fa_correct``, ``fo_correct``.
``predictions/<scene>/<video>.npz``
    per test video, at the default K: ``methods`` (M,) str, ``seeds`` (S,) int64, ``topic``
    (M, S, T) int64 per-frame action-topic (-1 where no clip covers the frame), ``class``
    (M, S, T) int64 mapped class id (0: no class), ``confidence`` (M, S, T) float64 probability
    of the frame's topic, ``topic_classes`` (M, S, Kmax) int64 the mapping (-1 padded),
    ``labels`` (T,) int64 ground truth, and ``frame_rule`` (the clip-to-frame rule). Enough to
    score the segmentation with another protocol (e.g. per-video Hungarian matching).
``sweep.json`` and ``plots/<scene>_segmentation.png``, ``plots/<scene>_forgotten.png``
    when ``spec.n_action_topics_sweep`` is set.
``pictures/<scene>/<method>_<video>.png``
    a few detections: the query's last frame with the box beside frames of the retrieved segment.

Shapes: T frames, K action-topics.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from wbtm.detection.calibration import Calibration, VideoTruth, retrieved_labels
from wbtm.detection.detect import Detection
from wbtm.detection.detector import Detector
from wbtm.detection.locate import (
    LocateSpec,
    appeared_regions,
    background_depth,
    locate_forgotten,
)
from wbtm.detection.segments import label_assignment
from wbtm.detection.spec import DetectSpec
from wbtm.eval.attribution import (
    attribution_table,
    position_control,
    position_labels,
    position_prior,
    stage_shares,
)
from wbtm.eval.mapping import apply_mapping, fit_mapping
from wbtm.eval.metrics import (
    clip_confidence,
    forgotten_correct,
    fraction_true,
    frame_accuracy,
    object_correct,
    run_count,
    segment_accuracy,
    segment_average_precision,
)
from wbtm.eval.report import (
    aggregate,
    detection_picture,
    markdown_table,
    sweep_plots,
    sweep_summary,
    to_jsonable,
    write_json,
    write_png,
)
from wbtm.eval.spec import EvalSpec
from wbtm.eval.supervised import SupervisedHMM
from wbtm.features.corpus import Corpus, Document
from wbtm.features.frames import frame_predictions
from wbtm.models.base import Assignment, Estimator
from wbtm.models.params import word_weight

__all__ = [
    "SceneData",
    "FrameReader",
    "EstimatorFactory",
    "RunResult",
    "truth_from_annotations",
    "scene_data",
    "evaluate_run",
    "run_protocol",
]

FrameReader = Callable[[str, int], "np.ndarray | None"]
"""``(video name, 0-based frame) -> (H, W, 3) uint8 RGB`` or None when there are no frames."""

EstimatorFactory = Callable[[str, int, "int | None", "SceneData"], "Estimator | None"]
"""``(method, seed, n_action_topics or None for the method's default, scene) -> Estimator``
(unfitted), or None when the method does not apply to the scene (WBTM on a skeleton-only
dataset): the method is then left out of that scene's results, with a log line."""


def truth_from_annotations(annotations: Any) -> VideoTruth:
    """:class:`VideoTruth` from a :class:`wbtm.data.video.Annotations` (or None: a full video)."""
    f = getattr(annotations, "forgotten", None)
    if f is None:
        return VideoTruth()
    box = tuple(float(v) for v in f.last_frame_box)
    ok = len(box) == 4 and all(math.isfinite(v) for v in box)
    return VideoTruth(int(f.class_id), box if ok else None)  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class SceneData:
    """One scene's evaluation inputs.

    Attributes
    ----------
    name : str
        Scene name (``office``, ``kitchen``...), used in outputs.
    train, test : Corpus
        Every document needs ``labels``, ``frame_ranges`` and ``frame_features``.
    truth : mapping of video name -> VideoTruth
        Forgotten-action ground truth; a video missing here is a full video.
    class_names : tuple of str
        Index i is class id i + 1 (for readable detections), may be empty.
    frames : FrameReader or None
        Colour frames of train and test videos; None for skeleton-only data.
    appeared : callable or None
        ``(video, LocateSpec) ->`` :func:`wbtm.detection.locate.appeared_regions` of the video's
        last frame against its first frames; None without depth frames.
    """

    name: str
    train: Corpus
    test: Corpus
    truth: Mapping[str, VideoTruth] = field(default_factory=dict)
    class_names: tuple[str, ...] = ()
    frames: FrameReader | None = None
    appeared: Callable[[str, LocateSpec], list] | None = None

    def truth_of(self, video: str) -> VideoTruth:
        return self.truth.get(video, VideoTruth())


@dataclass(frozen=True, eq=False)
class RunResult:
    """One (method, scene, seed, K) run: metrics (fractions, None where not applicable), the
    topic-to-class mapping (K,), the calibration (threshold, time weight, what it was chosen
    on), per test video frame predictions ``{video: (topic (T,), class (T,), confidence
    (T,))}``, detections with outcomes, the Frame-Acc of the training split under its own
    mapping (for choosing settings without looking at the test split) and the calibration's
    check on labelled forgotten training videos."""

    method: str
    scene: str
    seed: int
    n_action_topics: int
    metrics: dict[str, float | None]
    topic_classes: np.ndarray
    calibration: Calibration
    predictions: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    detections: list[dict[str, Any]]
    pictures: dict[str, np.ndarray] = field(default_factory=dict)
    train_frame_acc: float | None = None
    labelled_check: float | None = None

    @property
    def threshold(self) -> float:
        return self.calibration.threshold


def with_corpus(scene: SceneData, corpus: Corpus) -> SceneData:
    """``scene`` with its training and test documents taken from ``corpus`` (by name): the same
    videos, truth and frames read through other words, such as another seed's dictionaries."""
    docs = {d.name: d for d in corpus.documents}
    missing = [d.name for d in scene.train.documents + scene.test.documents if d.name not in docs]
    if missing:
        raise ValueError(f"scene {scene.name!r}: the corpus lacks {len(missing)} of its videos "
                         f"({missing[:3]})")

    def part(c: Corpus) -> Corpus:
        return replace(corpus, documents=tuple(docs[d.name] for d in c.documents))

    return replace(scene, train=part(scene.train), test=part(scene.test))


def scene_data(dataset: Any, scene: str, corpus: Corpus, cache_videos: int = 8) -> SceneData:
    """Evaluation inputs of ``scene`` from a dataset and the scene's corpus.

    The corpus is split by its ``meta["train"]`` / ``meta["test"]`` name lists (as
    ``wbtm.features.pipeline.build_corpus`` writes them), falling back to the dataset's split.
    The forgotten-action truth comes from each recording's annotations (every video is loaded
    once for that); colour frames are read lazily, keeping the last ``cache_videos`` recordings
    loaded. Recordings without frames make the reader return None (skeleton-only data).
    """
    from functools import lru_cache

    if scene not in dataset.scenes:
        raise ValueError(f"{dataset.root}: no scene {scene!r} (found {sorted(dataset.scenes)})")
    sc = dataset.scenes[scene]
    train_names = set(corpus.meta.get("train", sc.train))
    test_names = set(corpus.meta.get("test", sc.test)) - train_names
    train = tuple(d for d in corpus.documents if d.name in train_names)
    test = tuple(d for d in corpus.documents if d.name in test_names)
    if not train or not test:
        raise ValueError(f"scene {scene!r}: corpus has {len(train)} training and {len(test)} "
                         "test documents; both splits need at least one")

    @lru_cache(maxsize=max(1, cache_videos))
    def load(name: str) -> Any:
        return dataset.load(scene, name)

    truth = {d.name: truth_from_annotations(load(d.name).annotations) for d in train + test}

    def frames(video: str, index: int) -> np.ndarray | None:
        v = load(video)
        if not getattr(v, "has_frames", False) or not 0 <= index < v.num_frames:
            return None
        return v.rgb(index)

    def appeared(video: str, spec: LocateSpec) -> list:
        v = load(video)
        if not getattr(v, "has_frames", False):
            return []
        background = background_depth([v.depth(i) for i in
                                       range(min(spec.background_frames, v.num_frames))])
        people = v.bodies[-1][v.body_tracked[-1]].reshape(-1, 3)
        try:
            return appeared_regions(background, v.depth(v.num_frames - 1), dataset.camera,
                                    people, spec)
        except ValueError as e:  # depth frames of another size than the dataset's calibration
            raise ValueError(f"{v.path}: {e}") from None

    has_frames = any(getattr(load(d.name), "has_frames", False) for d in test[:1])
    return SceneData(scene, replace(corpus, documents=train), replace(corpus, documents=test),
                     truth, tuple(sc.class_names), frames if has_frames else None,
                     appeared if has_frames else None)


def _check_corpus(corpus: Corpus, scene: str, split: str) -> None:
    for doc in corpus.documents:
        for attr in ("labels", "frame_ranges", "frame_features"):
            if getattr(doc, attr) is None:
                raise ValueError(
                    f"scene {scene!r}, {split} video {doc.name!r}: {attr} is None; the "
                    "evaluation needs per-frame labels, clip frame ranges and frame features"
                )


def _frames_of(
    docs: Sequence[Document], assigns: Sequence[Assignment], rule: str
) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for doc, a in zip(docs, assigns, strict=True):
        conf = clip_confidence(a.action_topics, a.action_probs)
        out.append(frame_predictions(a.action_topics, doc.frame_ranges, doc.num_frames,
                                     conf, rule))
    return out


def _by_name(corpus: Corpus, assigns: Sequence[Assignment], split: str) -> list[Assignment]:
    found = {a.name: a for a in assigns}
    missing = [d.name for d in corpus.documents if d.name not in found]
    if missing:
        raise ValueError(f"estimator.infer: no assignment for {split} videos {missing[:3]}")
    return [found[d.name] for d in corpus.documents]


def _crop(image: np.ndarray | None, box: Sequence[float] | None) -> np.ndarray | None:
    if image is None or box is None:
        return None
    h, w = image.shape[:2]
    x0, y0 = max(0, int(math.floor(box[0]))), max(0, int(math.floor(box[1])))
    x1, y1 = min(w, int(math.ceil(box[2]))), min(h, int(math.ceil(box[3])))
    return image[y0:y1, x0:x1] if x1 > x0 and y1 > y0 else None


def _read(scene: SceneData, video: str, frame: int | None) -> np.ndarray | None:
    if scene.frames is None or frame is None:
        return None
    return scene.frames(video, int(frame))


def _locate(scene: SceneData, doc: Document, det: Detection, spec: LocateSpec) -> Detection:
    current = _read(scene, doc.name, doc.num_frames - 1)
    if current is None:
        return replace(det, object_box=det.query_box,
                       box_source=None if det.query_box is None else "query_box")
    ref_img = _read(scene, det.video or "", det.reference_box_frame)
    query_img = _read(scene, doc.name, det.query_box_frame)
    appeared = scene.appeared(doc.name, spec) if scene.appeared and spec.change else []
    box, source = locate_forgotten(current, det.query_box, det.reference_box,
                                   reference_patch=_crop(ref_img, det.reference_box),
                                   query_patch=_crop(query_img, det.query_box),
                                   appeared=appeared, spec=spec)
    return replace(det, object_box=box, box_source=source)


def _picture(scene: SceneData, doc: Document, det: Detection) -> np.ndarray | None:
    current = _read(scene, doc.name, doc.num_frames - 1)
    if current is None or det.video is None or det.start is None or det.end is None:
        return None
    idx = sorted({det.start, (det.start + det.end - 1) // 2, det.end - 1})
    frames = [f for f in (_read(scene, det.video, i) for i in idx) if f is not None]
    return detection_picture(current, det.object_box, frames,
                             caption=f"{doc.name}: class {det.action_class}")


ORACLE_METHODS = {"labels": "oracle", "supervised": "supervised"}
"""The method name of the runs of each ``eval.oracle`` that trains no model."""


def _label_topics(scene: SceneData) -> int:
    """Topics of oracle segments: every class id of the scene's labels, 0 included."""
    top = max(int(np.max(d.labels)) for d in scene.train.documents + scene.test.documents)
    return max(top, len(scene.class_names)) + 1


def evaluate_run(
    estimator: Estimator | None,
    scene: SceneData,
    spec: EvalSpec,
    detect_spec: DetectSpec,
    method: str = "",
    seed: int = 0,
    n_pictures: int = 0,
) -> RunResult:
    """Score a fitted ``estimator`` on ``scene`` (steps 1-6 of the module docstring); with
    ``estimator`` None, on the segments ``spec.oracle`` names (topics = classes): the ground
    truth's (``labels``) or a supervised HMM's decode (``supervised``)."""
    _check_corpus(scene.train, scene.name, "train")
    _check_corpus(scene.test, scene.name, "test")
    train_docs, test_docs = scene.train.documents, scene.test.documents
    if estimator is None:
        k = _label_topics(scene)
        if spec.oracle == "supervised":
            hmm = SupervisedHMM.fit(train_docs, k, scene.train.n_human_words,
                                    scene.train.n_object_words if scene.train.has_objects else 0,
                                    word_weight(scene.train, "clip_overlap"))

            def infer(docs):
                return [hmm.assignment(d) for d in docs]
        else:
            def infer(docs):
                return [label_assignment(d, k) for d in docs]

        train_a, test_a = infer(train_docs), infer(test_docs)
    else:
        k = int(estimator.n_action_topics)
        train_a = _by_name(scene.train, estimator.infer(scene.train), "train")
        test_a = _by_name(scene.test, estimator.infer(scene.test), "test")

    rule = detect_spec.frame_rule
    train_frames = _frames_of(train_docs, train_a, rule)
    mapping = (np.arange(k) if estimator is None else
               fit_mapping([z for z, _ in train_frames], [d.labels for d in train_docs], k))
    train_frame_acc = frame_accuracy([np.asarray(d.labels, dtype=np.int64) for d in train_docs],
                                     [apply_mapping(z, mapping) for z, _ in train_frames]).mean
    test_frames = _frames_of(test_docs, test_a, rule)
    labels = [np.asarray(d.labels, dtype=np.int64) for d in test_docs]
    classes = [apply_mapping(z, mapping) for z, _ in test_frames]
    confs = [c for _, c in test_frames]
    metrics: dict[str, float | None] = {
        "seg_acc": segment_accuracy(labels, classes).mean,
        "seg_ap": segment_average_precision(labels, classes, confs).mean,
        "frame_acc": frame_accuracy(labels, classes).mean,
    }

    with_objects = scene.test.has_objects and all(a.object_topics is not None for a in test_a)
    if estimator is None:
        detector = Detector.from_training(scene.train, train_a, detect_spec, infer, k,
                                          truth_of=scene.truth_of, mapping=mapping,
                                          background_topics=(0,))
    else:
        detector = Detector.for_estimator(estimator, scene.train, detect_spec, train_a,
                                          scene.truth_of, mapping)
    fa, fo, detections, pictures = [], [], [], {}
    names = scene.class_names
    for doc, a in zip(test_docs, test_a, strict=True):
        truth = scene.truth_of(doc.name)
        det = detector.detect(doc, a, mapping)
        seg_labels = retrieved_labels(detector.bank, det)
        fa_ok = forgotten_correct(truth.forgotten_class, det.forgotten,
                                  seg_labels if det.forgotten else None)
        fa.append(fa_ok)
        fo_ok = None
        if with_objects and det.forgotten:
            det = _locate(scene, doc, det, detect_spec.locate)
        if with_objects and truth.forgotten_class and truth.object_box is not None:
            fo_ok = object_correct(truth.object_box, det.object_box if det.forgotten else None)
            fo.append(fo_ok)
        cls = det.action_class
        record = det.to_dict()
        record.update(
            method=method, seed=seed, scene=scene.name,
            truth_forgotten_class=truth.forgotten_class, truth_box=truth.object_box,
            truth_class_topics=(int(np.sum(mapping == truth.forgotten_class))
                                if truth.forgotten_class else None),
            class_name=names[cls - 1] if cls and 0 < cls <= len(names) else None,
            missing_classes=[int(mapping[t]) for t in det.missing_topics],
            top_classes=[int(mapping[t]) for t in det.top_topics],
            retrieved_correct=(forgotten_correct(truth.forgotten_class, True, seg_labels)
                               if truth.forgotten_class else None),
            fa_correct=fa_ok, fo_correct=fo_ok,
        )
        detections.append(record)
        if det.forgotten and len(pictures) < n_pictures:
            pic = _picture(scene, doc, det)
            if pic is not None:
                pictures[doc.name] = pic
    metrics["fa_acc"] = fraction_true(fa)
    metrics["fo_acc"] = fraction_true(fo) if with_objects and fo else None
    predictions = {d.name: (z, c, f) for d, (z, f), c in zip(test_docs, test_frames, classes,
                                                             strict=True)}
    return RunResult(method, scene.name, seed, k, metrics, mapping, detector.calibration,
                     predictions, detections, pictures, train_frame_acc,
                     detector.labelled_check)


def _write_predictions(out: Path, scene: SceneData, runs: Sequence[RunResult],
                       all_methods: Sequence[str], seeds: Sequence[int], frame_rule: str) -> None:
    methods = [m for m in all_methods if any(r.method == m for r in runs)]
    seeds = list(seeds)
    kmax = max((len(r.topic_classes) for r in runs), default=0)
    for doc in scene.test.documents:
        t = doc.num_frames
        topic = np.full((len(methods), len(seeds), t), -1, np.int64)
        cls = np.zeros((len(methods), len(seeds), t), np.int64)
        conf = np.zeros((len(methods), len(seeds), t), np.float64)
        mapping = np.full((len(methods), len(seeds), kmax), -1, np.int64)
        for r in runs:
            i, j = methods.index(r.method), seeds.index(r.seed)
            z, c, f = r.predictions[doc.name]
            topic[i, j], cls[i, j], conf[i, j] = z, c, f
            mapping[i, j, : len(r.topic_classes)] = r.topic_classes
        path = out / "predictions" / scene.name / f"{doc.name}.npz"
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, methods=np.array(methods), seeds=np.array(seeds, np.int64),
                            topic=topic, **{"class": cls}, confidence=conf,
                            topic_classes=mapping, labels=np.asarray(doc.labels, np.int64),
                            frame_rule=np.array(frame_rule))


def _controls(scene: SceneData) -> dict[str, dict[str, float | None]]:
    """The attribution's controls on one scene: always "none", and the position-only prior
    (its entry also holds the Seg-Acc, Seg-AP and Frame-Acc of the prior's frame labels)."""
    n_classes = _label_topics(scene)
    prior = position_prior([d.labels for d in scene.train.documents], n_classes)
    labels = [np.asarray(d.labels, dtype=np.int64) for d in scene.test.documents]
    frames = [position_labels(y.size, prior) for y in labels]
    segmentation = {
        "seg_acc": segment_accuracy(labels, [z for z, _ in frames]).mean,
        "seg_ap": segment_average_precision(labels, [z for z, _ in frames],
                                            [c for _, c in frames]).mean,
        "frame_acc": frame_accuracy(labels, [z for z, _ in frames]).mean,
    }
    none, position = [], []
    for doc in scene.test.documents:
        truth = scene.truth_of(doc.name).forgotten_class
        c = position_control(doc.labels, prior)
        base = {"truth_forgotten_class": truth}
        none.append({**base, "fa_correct": not truth, "score": None})
        right = bool(truth) and c == truth
        position.append({**base, "missing_classes": [] if c is None else [c],
                         "top_classes": [] if c is None else [c], "retrieved_correct": right,
                         "fa_correct": right if truth else c is None,
                         "score": None if c is None else 0.0})
    return {"none": stage_shares(none), "position": {**stage_shares(position), **segmentation}}


def run_protocol(
    scenes: Sequence[SceneData],
    factory: EstimatorFactory,
    spec: EvalSpec,
    detect_spec: DetectSpec,
    out_dir: str | Path | None = None,
    log: Callable[[str], None] | None = None,
    reseed: Callable[[SceneData, int], SceneData] | None = None,
) -> dict[str, Any]:
    """Train and score every method of ``spec`` on every scene over ``spec.seeds`` (with
    ``spec.oracle`` other than "none": detection on oracle or supervised segments, no model, one
    run per scene).

    ``reseed(scene, seed)``, when given, returns the scene that seed trains and scores on (the
    same videos and truth, the words of that seed's dictionaries: ``spec.redraw_dictionaries``).

    Returns ``results.json``'s dict (:func:`wbtm.eval.report.aggregate`); with ``out_dir`` also
    writes the files listed in the module docstring.
    """
    out = None if out_dir is None else Path(out_dir)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        for name in ("runs.jsonl", "detections.jsonl"):
            (out / name).write_text("")
    records: list[dict[str, Any]] = []
    sweep_records: list[dict[str, Any]] = []
    oracle = spec.oracle != "none"
    methods = (ORACLE_METHODS[spec.oracle],) if oracle else spec.methods
    seeds = spec.seeds[:1] if oracle else spec.seeds
    attribution: dict[str, dict[str, dict[str, float | None]]] = {}

    def one(scene: SceneData, method: str, seed: int, n_topics: int | None,
            main: bool) -> tuple[RunResult, dict[str, Any]] | None:
        t0 = time.perf_counter()
        est = None
        if not oracle:
            est = factory(method, seed, n_topics, scene)
            if est is None:
                if log is not None and seed == seeds[0] and main:
                    log(f"{scene.name} {method}: not applicable to this scene, skipped")
                return None
            est.fit(scene.train)
        t1 = time.perf_counter()
        res = evaluate_run(est, scene, spec, detect_spec, method, seed,
                           spec.n_pictures if main else 0)
        t2 = time.perf_counter()
        rec = {"method": method, "scene": scene.name, "seed": seed,
               "dictionary_seed": scene.train.meta.get("spec", {}).get("seed"),
               "n_action_topics": n_topics, "fitted_n_action_topics": res.n_action_topics,
               "metrics": res.metrics, "train_frame_acc": res.train_frame_acc,
               "threshold": res.threshold, "calibration": res.calibration.to_dict(),
               "labelled_check": res.labelled_check, "topic_classes": res.topic_classes,
               "segments_per_video": float(np.mean([run_count(t, drop=0 if oracle else None)
                                                    for t, _, _ in res.predictions.values()])),
               "true_segments_per_video": float(np.mean([run_count(d.labels, drop=0) for d in
                                                         scene.test.documents])),
               "fit_s": t1 - t0, "eval_s": t2 - t1}
        if log is not None:
            shown = ", ".join(f"{k} {'-' if v is None else f'{100 * v:.1f}'}"
                              for k, v in res.metrics.items())
            log(f"{scene.name} {method} seed {seed} K {res.n_action_topics}: {shown}, "
                f"segments per video {rec['segments_per_video']:.1f} (true "
                f"{rec['true_segments_per_video']:.1f}) (fit {t1 - t0:.1f} s, eval "
                f"{t2 - t1:.1f} s)")
        if out is not None:
            with open(out / "runs.jsonl", "a") as fh:
                fh.write(json.dumps(to_jsonable(rec)) + "\n")
            if main:
                with open(out / "detections.jsonl", "a") as fh:
                    for d in res.detections:
                        fh.write(json.dumps(to_jsonable(d)) + "\n")
                named = {d["query"]: d.get("class_name") or f"topic {d['action_topic']}"
                         for d in res.detections}
                for video, pic in res.pictures.items():
                    path = out / "pictures" / scene.name / f"{method}_{video}.png"
                    write_png(path, pic)
                    if log is not None:
                        log(f"{scene.name} {method} seed {seed}: {video} reminded of "
                            f"{named[video]}: {path}")
        return res, rec

    def seeded(scene: SceneData, seed: int) -> SceneData:
        return scene if reseed is None or oracle else reseed(scene, seed)

    for scene in scenes:
        scene_runs = []
        attribution[scene.name] = {}
        for method in methods:
            dets = []
            for seed in seeds:
                done = one(seeded(scene, seed), method, seed, None, True)
                if done is None:
                    break
                res, rec = done
                records.append(rec)
                dets.extend(res.detections)
                scene_runs.append(replace(res, pictures={}, detections=[]))
            else:
                for k in spec.n_action_topics_sweep if not oracle else ():
                    for seed in seeds:
                        done = one(seeded(scene, seed), method, seed, k, False)
                        if done is not None:
                            sweep_records.append(done[1])
            if dets:
                attribution[scene.name][method] = stage_shares(dets)
        attribution[scene.name].update(_controls(scene))
        if out is not None and spec.write_predictions and scene_runs:
            _write_predictions(out, scene, scene_runs, methods, seeds, detect_spec.frame_rule)
        del scene_runs

    results = aggregate(records)
    if out is not None:
        write_json(out / "results.json", results)
        none = {scene: a["none"]["fa_acc"] for scene, a in attribution.items()}
        position = {scene: a["position"] for scene, a in attribution.items()}
        (out / "table.md").write_text(markdown_table(results, none=none, position=position)
                                      + "\n")
        write_json(out / "attribution.json", attribution)
        (out / "attribution.md").write_text(attribution_table(attribution) + "\n")
        if sweep_records:
            sweep = sweep_summary(sweep_records)
            write_json(out / "sweep.json", sweep)
            for name, img in sweep_plots(sweep).items():
                write_png(out / "plots" / f"{name}.png", img)
    return results
