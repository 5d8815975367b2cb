"""The model side of the watcher: :class:`ModelDetector`, a trained bundle behind the runtime's
:class:`~wbtm.runtime.watch.Detector` protocol.

A bundle is a fitted estimator (any ``wbtm.models`` checkpoint), the scene's corpus folder
written by ``wbtm-features`` (training documents, the human and object dictionaries, the
features spec) and, optionally, the dataset the corpus came from (forgotten-action ground truth
of the training videos for the threshold, readable class names, colour frames of the training
videos for the object's appearance).

What happens when (Algorithm 1 of the paper, online):

``feed(frame)`` (every frame, as it arrives)
    the bodies are buffered (a few KB per frame); with colour and depth, the streaming
    interactive-object tracker (:class:`wbtm.features.objects.ObjectTracker`, the heavy
    per-frame part of the features: registration, background subtraction, superpixels around
    the hands, ORB tracking) runs on the frame; the frame is kept JPEG-encoded at reduced size
    (for the query's object crop), the activity's first ``locate.background_frames`` depth
    frames (its background) and the last colour/depth frame in full.
``detect()`` (at the end of the activity)
    the skeleton features are normalised over the whole activity (they need the activity's mean
    spine direction and median body size, as in training, so they cannot be finished earlier),
    clips are cut, words are the dictionaries' nearest centres, then ``estimator.infer``,
    :func:`wbtm.detection.detect.detect` with the training :class:`SegmentBank` and the
    threshold, and :func:`wbtm.detection.locate.locate_forgotten` on the last colour and depth
    frames.

Detection is :class:`wbtm.detection.detector.Detector`, built from the training split exactly
as ``wbtm-eval`` builds it, with the same settings (:class:`wbtm.detection.spec.DetectSpec`,
``conf/detect``); the calibration ``wbtm-train`` stored beside the checkpoint is used when it was
made with those settings, else the training split is calibrated again (no labels needed). The
topic-to-class mapping, for naming reminders, comes from the training labels where the corpus
has them.

Differences from offline extraction, by construction: the object tracker sees joints gap-filled
causally (last observation held) instead of interpolated with future frames; frames arrive
full size and are resized (``INTER_AREA``) to the size offline extraction decodes JPEGs at
(libjpeg DCT scaling); the main person is the slot tracked most so far (offline: over the whole
video) for the tracker and over the whole activity for the skeleton; the runtime's frames carry
no per-joint tracking states, so inferred joints count as observed (``use_inferred`` True, the
default; with False a warning is given).

This module must not open devices, write files or train models.

Shapes: T frames, C clips, K action-topics.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from wbtm.data.camera import KinectCamera
from wbtm.data.skeleton import BONES
from wbtm.detection.calibration import Calibration, VideoTruth
from wbtm.detection.detect import Detection
from wbtm.detection.detector import Detector
from wbtm.detection.locate import appeared_regions, background_depth, locate_forgotten
from wbtm.detection.spec import DetectSpec
from wbtm.eval.mapping import fit_mapping
from wbtm.features.corpus import Corpus, Document
from wbtm.features.dictionary import Dictionary
from wbtm.features.frames import frame_predictions
from wbtm.features.objects import ObjectTracker
from wbtm.features.pipeline import VideoFeatures, document_from_features
from wbtm.features.spec import FeaturesSpec
from wbtm.models.base import Assignment, Estimator
from wbtm.runtime.sources import Frame
from wbtm.runtime.watch import Reminder

__all__ = ["ModelDetector", "topic_classes"]

FrameReader = Callable[[str, int], "np.ndarray | None"]
"""``(training video name, 0-based frame) -> (H, W, 3) uint8 RGB`` or None."""

_JPEG_QUALITY = 90


def topic_classes(estimator: Estimator, train: Corpus, assignments: Sequence[Assignment],
                  frame_rule: str) -> np.ndarray | None:
    """The cluster-to-class mapping on the training labels (for naming reminders), or None when
    the training corpus has no labels."""
    if not all(d.labels is not None and d.frame_ranges is not None for d in train.documents):
        return None
    by_name = {a.name: a for a in assignments}
    frames = [frame_predictions(by_name[d.name].action_topics, d.frame_ranges, d.num_frames,
                                None, frame_rule)[0] for d in train.documents]
    return fit_mapping(frames, [d.labels for d in train.documents],
                       int(estimator.n_action_topics))


def _reduce_factor(width: int, requested: int, work_width: int) -> int:
    """The JPEG reduction offline extraction decodes at (``FeaturesSpec.objects.color_reduce``:
    1/2, 1/4 or 1/8, never below 1.5 x ``work_width`` columns)."""
    r = 1
    for f in (2, 4, 8):
        if f <= requested and width / f >= 1.5 * work_width:
            r = f
    return r


def _crop(image: np.ndarray | None, box: Sequence[float] | None,
          scale: float = 1.0) -> np.ndarray | None:
    if image is None or box is None:
        return None
    h, w = image.shape[:2]
    x0, y0 = max(0, math.floor(box[0] * scale)), max(0, math.floor(box[1] * scale))
    x1, y1 = min(w, math.ceil(box[2] * scale)), min(h, math.ceil(box[3] * scale))
    return image[y0:y1, x0:x1] if x1 > x0 and y1 > y0 else None


class ModelDetector:
    """A trained bundle as the watcher's :class:`~wbtm.runtime.watch.Detector`.

    Parameters
    ----------
    estimator : a fitted estimator (``wbtm.models.registry.load_estimator``)
    corpus : the scene's corpus (training documents are those of ``meta["train"]``)
    dictionaries : ``{"human": ..., "object": ...}`` of the corpus (no ``"object"``: skeleton only)
    features : the features spec the corpus was built with
    truth : forgotten-action ground truth of the training videos (for the threshold)
    class_names : index i names class id i + 1 (may be empty)
    frames : colour frames of the training videos (the retrieved segment's object crop), or None
    camera : the Kinect calibration of the frames that will be fed (default: the published one;
        set :attr:`camera` before the first frame, e.g. from the recording being replayed)
    spec : detection settings shared with the evaluation
    threshold : a fixed forget_score threshold instead of choosing one on ``truth``
    remind_without_box : also return a reminder (box all NaN) when no object box was found
    device : torch device for assigning words
    """

    def __init__(self, estimator: Estimator, corpus: Corpus, dictionaries: Mapping[str, Dictionary],
                 features: FeaturesSpec, truth: Mapping[str, VideoTruth] | None = None,
                 class_names: Sequence[str] = (), frames: FrameReader | None = None,
                 camera: KinectCamera | None = None, spec: DetectSpec | None = None,
                 threshold: float | None = None, remind_without_box: bool = False,
                 device: str = "cpu", calibration: Calibration | None = None) -> None:
        if "human" not in dictionaries:
            raise ValueError(f"ModelDetector: the dictionaries have no 'human' entry (found "
                             f"{sorted(dictionaries)})")
        self.estimator = estimator
        self.features = features
        self.dictionaries = dict(dictionaries)
        self.class_names = tuple(class_names)
        self.frames = frames
        self.camera = camera or KinectCamera()
        self.spec = spec or DetectSpec()
        self.remind_without_box = bool(remind_without_box)
        self.device = device
        self.train = corpus.training_part()
        if not self.train.documents:
            raise ValueError("ModelDetector: the corpus has no training document")
        hw = self.dictionaries["human"].n_words
        if hw != corpus.n_human_words:
            raise ValueError(f"ModelDetector: human dictionary has {hw} words, the corpus "
                             f"{corpus.n_human_words}")
        self.objects = "object" in self.dictionaries and corpus.n_object_words > 0 \
            and features.objects.enabled
        if not features.skeleton.use_inferred:
            warnings.warn("features.skeleton.use_inferred is False, but runtime frames carry no "
                          "joint states: inferred joints are used as observed", RuntimeWarning,
                          stacklevel=2)
        assigns = estimator.infer(self.train)
        self.mapping = topic_classes(estimator, self.train, assigns, self.spec.frame_rule)
        if threshold is not None:
            calibration = Calibration(float(threshold), self.spec.time_weight, "given")
        truth = dict(truth or {})
        self.detector = Detector.for_estimator(
            estimator, self.train, self.spec, assigns,
            (lambda name: truth.get(name, VideoTruth())) if truth else None,
            self.mapping, calibration)
        self.last_detection: Detection | None = None
        self.last_document: Document | None = None
        self.reset()

    @property
    def calibration(self) -> Calibration:
        """The claim threshold and time weight in use, and what they were chosen on."""
        return self.detector.calibration

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_paths(cls, checkpoint: str | Path, corpus_dir: str | Path,
                   data_root: str | Path | None = None, *, spec: DetectSpec | None = None,
                   threshold: float | None = None, camera: KinectCamera | None = None,
                   device: str | None = None, **kwargs: Any) -> ModelDetector:
        """Load a bundle: ``checkpoint`` (``wbtm-train``'s ``model.pt``; the calibration it
        stored beside it, ``calibration.json``, is used when it was made with the same
        detection settings), ``corpus_dir`` (a scene folder of ``wbtm-features``) and
        optionally ``data_root``, the dataset the corpus was built from (class names,
        training frames, labelled forgotten videos, and the camera when ``camera`` is not
        given)."""
        from wbtm.detection.store import CALIBRATION_FILE, load_calibration
        from wbtm.features.store import load_corpus
        from wbtm.models.registry import load_estimator

        corpus, dictionaries, fspec = load_corpus(Path(corpus_dir))
        if fspec is None:
            raise ValueError(f"{corpus_dir}: the corpus records no features spec "
                             "(corpus.json 'spec'); rebuild it with wbtm-features")
        features = FeaturesSpec.from_dict(fspec)
        estimator = load_estimator(checkpoint, device=device)
        spec = spec or DetectSpec()
        calibration = load_calibration(Path(checkpoint).with_name(CALIBRATION_FILE), spec)
        truth: dict[str, VideoTruth] = {}
        names: tuple[str, ...] = ()
        frames = None
        if data_root is not None and str(data_root):
            from wbtm.data import open_dataset
            from wbtm.eval.protocol import scene_data

            dataset = open_dataset(Path(data_root))
            sd = scene_data(dataset, corpus.scene, corpus)
            truth, names, frames = dict(sd.truth), sd.class_names, sd.frames
            camera = camera or dataset.camera
        return cls(estimator, corpus, dictionaries, features, truth, names, frames, camera,
                   spec, threshold, device=device or "cpu", calibration=calibration, **kwargs)

    # ------------------------------------------------------------------ Detector protocol
    def reset(self) -> None:
        """Forget the current activity (called by the watcher after each one)."""
        self._bodies: list[np.ndarray] = []
        self._tracked: list[np.ndarray] = []
        self._slot_counts = np.zeros(6, np.int64)
        self._held: np.ndarray | None = None
        self._tracker: ObjectTracker | None = None
        self._track_ok = self.objects
        self._reduce: int | None = None
        self._jpegs: list[bytes | None] = []
        self._store_scale = 1.0
        self._last_color: np.ndarray | None = None
        self._last_depth: np.ndarray | None = None
        self._background: list[np.ndarray] = []

    @property
    def n_frames(self) -> int:
        """Frames fed since the last reset."""
        return len(self._bodies)

    def feed(self, frame: Frame) -> None:
        """Buffer the bodies and run the per-frame object tracking on ``frame``."""
        bodies = np.asarray(frame.bodies, dtype=np.float32)
        tracked = np.asarray(frame.body_tracked, dtype=bool)
        if bodies.shape != (6, 25, 3) or tracked.shape != (6,):
            raise ValueError(f"frame {frame.index}: bodies must be (6, 25, 3) and body_tracked "
                             f"(6,), found {bodies.shape} and {tracked.shape}")
        self._bodies.append(bodies)
        self._tracked.append(tracked)
        self._slot_counts += tracked
        color, depth = frame.color, frame.depth
        if color is not None:
            self._last_color = color
        if depth is not None:
            self._last_depth = depth
            if len(self._background) < self.spec.locate.background_frames:
                self._background.append(np.array(depth, dtype=np.uint16))
        self._store(color)
        if not self._track_ok:
            return
        if color is None or depth is None:  # objects need every frame: give up on them
            self._track_ok, self._tracker = False, None
            return
        if self._tracker is None:
            o = self.features.objects
            self._reduce = _reduce_factor(color.shape[1], o.color_reduce, o.work_width)
            self._tracker = ObjectTracker(self.camera, o)
        if self._reduce > 1:
            h, w = color.shape[:2]
            color = cv2.resize(color, (w // self._reduce, h // self._reduce),
                               interpolation=cv2.INTER_AREA)
        self._tracker.update(color, depth, self._joints_now(bodies))

    def _joints_now(self, bodies: np.ndarray) -> np.ndarray:
        """Main person's joints, gap-filled causally (last observation held; a joint never seen
        takes its parent's position); all NaN before anyone was seen."""
        slot = int(np.argmax(self._slot_counts))
        cur = bodies[slot].astype(np.float64)
        ok = np.isfinite(cur).all(axis=1)
        if self._held is None:
            self._held = np.full((25, 3), np.nan)
        self._held[ok] = cur[ok]
        x = self._held.copy()
        seen = np.isfinite(x).all(axis=1)
        if not seen.any():
            return x
        if not seen[0]:
            x[0] = x[seen].mean(axis=0)
            seen[0] = True
        for p, c in BONES:  # parents first
            if not seen[c]:
                x[c] = x[p]
                seen[c] = True
        return x

    def _store(self, color: np.ndarray | None) -> None:
        if color is None:
            self._jpegs.append(None)
            return
        side = self.spec.locate.max_side or max(color.shape[:2])
        h, w = color.shape[:2]
        s = min(1.0, side / max(h, w))
        small = color if s == 1.0 else cv2.resize(
            color, (max(1, round(w * s)), max(1, round(h * s))), interpolation=cv2.INTER_AREA)
        self._store_scale = s
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(small, cv2.COLOR_RGB2BGR),
                               [cv2.IMWRITE_JPEG_QUALITY, _JPEG_QUALITY])
        self._jpegs.append(buf.tobytes() if ok else None)

    def _stored(self, i: int | None) -> np.ndarray | None:
        if i is None or not 0 <= i < len(self._jpegs) or self._jpegs[i] is None:
            return None
        bgr = cv2.imdecode(np.frombuffer(self._jpegs[i], np.uint8), cv2.IMREAD_COLOR)
        return None if bgr is None else cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def document(self, name: str = "query") -> Document:
        """The activity so far as a query document (words by the dictionaries' nearest
        centres, exactly as ``wbtm.features.pipeline.build_corpus`` maps clips to words)."""
        from wbtm.data.video import main_body_slot
        from wbtm.features.clips import make_clips
        from wbtm.features.skeleton import normalize_skeleton

        if not self._bodies:
            raise ValueError("ModelDetector: no frame fed since the last reset")
        fs = self.features
        bodies = np.stack(self._bodies)
        slot = main_body_slot(np.stack(self._tracked))
        skel = normalize_skeleton(bodies[:, slot], None, fs.skeleton)
        clips = make_clips(len(bodies), fs.clip_length, fs.clip_step)
        tracks = None
        if self._track_ok and self._tracker is not None:
            tracks = self._tracker.finish()
            self._tracker = None
            self._track_ok = False  # the tracker is spent; document() is final per activity
        vf = VideoFeatures(name, "", clips, skel, tracks, None)
        return document_from_features(vf, self.dictionaries, replace(fs, device=self.device))

    def detect(self) -> Reminder | None:
        """Algorithm 1 on the activity fed since the last reset: a :class:`Reminder` with the
        object's box in the last colour frame's pixels, or None (no forgotten action claimed,
        or no box to point at unless ``remind_without_box``). :attr:`last_detection` keeps
        the full :class:`~wbtm.detection.detect.Detection`."""
        self.last_detection = None
        if not self._bodies:
            return None
        doc = self.document()
        corpus = Corpus((doc,), self.train.n_human_words, self.train.n_object_words,
                        self.train.scene)
        a = self.estimator.infer(corpus)[0]
        det = self.detector.detect(doc, a, self.mapping)
        self.last_document = doc
        if det.forgotten:
            det = self._locate(det)
        self.last_detection = det
        if not det.forgotten:
            return None
        box = det.object_box
        if box is None and not self.remind_without_box:
            return None
        k, cls = int(det.action_topic), int(det.action_class or 0)
        name = self.class_names[cls - 1] if 0 < cls <= len(self.class_names) else ""
        return Reminder(
            class_id=cls, class_name=name or f"action-topic-{k}",
            object_name="" if det.object_topic is None else f"object-topic-{det.object_topic}",
            box=tuple(float(v) for v in box) if box is not None else (math.nan,) * 4,
            score=float(det.score))

    def _locate(self, det: Detection) -> Detection:
        current = self._last_color
        if current is None:
            return replace(det, object_box=det.query_box,
                           box_source=None if det.query_box is None else "query_box")
        ref = None
        if self.frames is not None and det.video is not None and \
                det.reference_box_frame is not None:
            ref = _crop(self.frames(det.video, int(det.reference_box_frame)), det.reference_box)
        query = _crop(self._stored(det.query_box_frame), det.query_box, self._store_scale)
        appeared = []
        if self.spec.locate.change and self._background and self._last_depth is not None:
            people = self._bodies[-1][self._tracked[-1]].reshape(-1, 3)
            appeared = appeared_regions(background_depth(self._background), self._last_depth,
                                        self.camera, people, self.spec.locate)
        box, source = locate_forgotten(current, det.query_box, det.reference_box,
                                       reference_patch=ref, query_patch=query,
                                       appeared=appeared, spec=self.spec.locate)
        return replace(det, object_box=box, box_source=source)
