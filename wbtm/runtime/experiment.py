"""The paper's robotic experiment (Table II, Succ-Rate) in simulation, end to end.

Per scene (office and kitchen): a simulated dataset (or a given one), features
(``wbtm.features.pipeline.run_features``), a model trained on the training split (or a given
checkpoint), and :class:`~wbtm.runtime.detector.ModelDetector`. Every forgotten test recording is
a scenario performed by its own simulated subject; each trial replays it through the real watch
loop (:func:`wbtm.runtime.watch.watch`: activity end -> detection), and the reminder's box is
pointed at in the rig simulator over that recording's frame
(:func:`wbtm.runtime.trial.trial_from_video`; start pose drawn from the trial's seed). A trial
succeeds when the simulated laser spot ends on the forgotten action's object (the paper: "the
laser spot lying within the object"); a trial without a reminder fails. Recordings are reused
with new pointing seeds until ``min_trials`` is reached.

The detector runs once per recording with no threshold; the threshold calibrated on the
training split (as ``wbtm-eval`` chooses it) is applied afterwards, so the summary gives both
``succ_rate`` (a reminder only when the best forget_score reaches the threshold: the deployed
behaviour) and ``succ_rate_always_remind`` (the robot told a forgotten action happened, as in
the paper's trials, which are all forgotten scenarios). It also reports how often a reminder
came (``reminder_rate``), its class was the forgotten one (``class_acc``), its box hit the
object's true box (IoU > 0.4, ``fo_acc``), and, with ``oracle``, the success rate of pointing
alone at the true box (``oracle_succ_rate``: separates detection from pointing failures).

This module writes only under the ``out`` folder it is given.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wbtm.eval.metrics import box_iou

__all__ = ["ExperimentSpec", "experiment_sim_spec", "run_robot_experiment", "summarise"]


@dataclass(frozen=True)
class ExperimentSpec:
    """Settings of the robot experiment.

    Attributes
    ----------
    scenes : scenes to run (the paper: office and kitchen)
    min_trials : at least this many trials in all (the paper: 24); recordings are cycled over
        with new pointing seeds until it is reached
    seed : base seed of the pointing trials (trial i uses ``seed + i``)
    protocol : pan/tilt protocol spoken through ``ptsim://`` (``ascii`` or ``maestro``)
    oracle : also point at the ground-truth box in every trial (pointing alone)
    use_heads : the people in the frame feed the eye-safety interlock
    """

    scenes: tuple[str, ...] = ("office", "kitchen")
    min_trials: int = 24
    seed: int = 0
    protocol: str = "ascii"
    oracle: bool = True
    use_heads: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "scenes", tuple(self.scenes))
        if self.min_trials < 1 or not self.scenes:
            raise ValueError(f"experiment: expected min_trials >= 1 and scenes, found "
                             f"{self.min_trials} and {list(self.scenes)}")


def experiment_sim_spec(test_forgotten: int = 12, **overrides: Any):
    """The ``small`` simulator preset with every scene's test split made of ``test_forgotten``
    forgotten recordings (no full ones): 2 x 12 = 24 distinct subjects and scenarios."""
    from wbtm.sim.spec import SceneSplit, preset

    base = preset("small")
    splits = [SceneSplit(s.scene, s.train_full, s.train_forgotten, 0, test_forgotten)
              for s in base.splits]
    return preset("small", splits=[dataclasses.asdict(s) for s in splits], **overrides)


def summarise(trials: list[dict]) -> dict:
    """Table II style numbers of a list of trial records (fractions in [0, 1])."""
    n = len(trials)
    if n == 0:
        raise ValueError("summarise: no trials")

    def frac(key: str) -> float | None:
        vals = [t[key] for t in trials if t.get(key) is not None]
        return sum(bool(v) for v in vals) / len(vals) if vals else None

    return {"trials": n, "succ_rate": frac("success"), "reminder_rate": frac("reminded"),
            "succ_rate_always_remind": frac("success_always"),
            "candidate_rate": frac("candidate"),
            "class_acc": frac("class_correct"), "fo_acc": frac("box_correct"),
            "oracle_succ_rate": frac("oracle_success"),
            "recordings": len({(t["scene"], t["video"]) for t in trials})}


def _train(scene: str, folder: Path, model: Any, train: Any, out: Path,
           log: Callable[[str], None]) -> Path:
    from wbtm.features.store import load_corpus
    from wbtm.models.registry import build_estimator

    corpus = load_corpus(folder)[0].training_part()
    if not corpus.has_objects and getattr(model, "use_objects", False):
        model = dataclasses.replace(model, use_objects=False)
    t0 = time.perf_counter()
    est = build_estimator(model, train)
    est.fit(corpus)
    path = est.save(out / scene / "model.pt")
    log(f"{scene}: {model.name} fitted on {len(corpus)} training videos in "
        f"{time.perf_counter() - t0:.1f} s -> {path}")
    return path


def run_robot_experiment(out: str | Path, dataset_root: str | Path | None = None, *,
                         sim: Any = None, features: Any = None, model: Any = None,
                         train: Any = None, detect_spec: Any = None,
                         checkpoints: Mapping[str, str | Path] | None = None,
                         corpora: Mapping[str, str | Path] | None = None,
                         spec: ExperimentSpec = ExperimentSpec(),
                         log: Callable[[str], None] = print) -> dict:
    """Run the experiment; writes ``out/robot_experiment.json`` and ``out/trials.jsonl``.

    Parameters
    ----------
    out : output folder (dataset, corpora and models go here when they are made)
    dataset_root : a dataset with annotations and frames (default: simulate ``sim``, default
        :func:`experiment_sim_spec`, into ``out/dataset``)
    features : ``FeaturesSpec`` (default: the package defaults)
    model, train : ``TopicModelSpec``/``HMMSpec`` and ``TrainSpec`` of the model to train
        (default: ``wbtm`` preset, ``TrainSpec()``), unless ``checkpoints`` gives one per scene
    detect_spec : ``DetectSpec`` (detection settings; default: the package defaults)
    checkpoints, corpora : per scene, a trained ``model.pt`` / a ``wbtm-features`` scene folder
    spec : :class:`ExperimentSpec`

    Returns the summary written to ``robot_experiment.json``: ``{"overall": {...}, "scenes":
    {scene: {...}}, "settings": {...}, "seconds": {...}}`` (see :func:`summarise`).
    """
    from wbtm.data import open_dataset
    from wbtm.detection.spec import DetectSpec
    from wbtm.features.pipeline import run_features
    from wbtm.features.spec import FeaturesSpec
    from wbtm.models.spec import TrainSpec
    from wbtm.models.spec import preset as model_preset
    from wbtm.runtime.detector import ModelDetector
    from wbtm.runtime.sources import ReplaySource
    from wbtm.runtime.trial import trial_from_video
    from wbtm.runtime.watch import WatchSpec, watch

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    t0 = time.perf_counter()
    if dataset_root is None:
        from wbtm.sim.generate import simulate

        sim = sim or experiment_sim_spec(progress=False)
        dataset_root = out / "dataset"
        log(f"simulating {sum(s.total for s in sim.splits)} recordings into {dataset_root}")
        simulate(sim, dataset_root, overwrite=True)  # the experiment's own working copy
        seconds["simulate"] = time.perf_counter() - t0
    dataset = open_dataset(Path(dataset_root))
    scenes = [s for s in spec.scenes if s in dataset.scenes]
    if not scenes:
        raise ValueError(f"{dataset_root}: none of the scenes {list(spec.scenes)} (found "
                         f"{sorted(dataset.scenes)})")
    corpora = dict(corpora or {})
    missing = [s for s in scenes if s not in corpora]
    t1 = time.perf_counter()
    if missing:
        features = features or FeaturesSpec()
        corpora.update(run_features(Path(dataset_root), features, out / "corpus",
                                    cache_dir=out / "cache", scenes=missing, progress=False))
        seconds["features"] = time.perf_counter() - t1
    checkpoints = dict(checkpoints or {})
    t2 = time.perf_counter()
    for s in scenes:
        if s not in checkpoints:
            checkpoints[s] = _train(s, Path(corpora[s]), model or model_preset("wbtm"),
                                    train or TrainSpec(), out / "models", log)
    seconds["train"] = time.perf_counter() - t2
    detect_spec = detect_spec or DetectSpec()

    recordings = []  # (scene, name, video, detector outcome)
    thresholds: dict[str, float] = {}
    t3 = time.perf_counter()
    n_frames, feed_s, detect_s = 0, 0.0, []
    for s in scenes:
        det = ModelDetector.from_paths(checkpoints[s], corpora[s], dataset_root,
                                       spec=detect_spec)
        cal = det.calibration
        thresholds[s] = cal.threshold
        log(f"{s}: detector ready (threshold {cal.threshold:.4g}, {cal.rule} calibration on "
            f"{cal.n_positive} + {cal.n_negative} training queries)")
        # detect with no threshold, apply the calibrated one afterwards: both rates at once
        det.detector = dataclasses.replace(
            det.detector, calibration=dataclasses.replace(cal, threshold=-math.inf))
        sc = dataset.scenes[s]
        for name in sc.test:
            video = dataset.load(s, name)
            ann = video.annotations
            if ann is None or ann.forgotten is None or not video.has_frames:
                continue
            det.camera = video.camera
            det.reset()
            timed = _TimedDetector(det)
            report = watch(ReplaySource(video=video), timed, WatchSpec(), pointer=None,
                           out=io.StringIO())
            n_frames += report.n_frames
            feed_s += timed.feed_s
            detect_s.extend(timed.detect_s)
            rem = report.reminders[-1] if report.reminders else None
            last = det.last_detection
            diag = {} if last is None else {
                "reason": last.reason, "action_topic": last.action_topic,
                "object_topic": last.object_topic, "box_source": last.box_source,
                "query_box": last.query_box, "retrieved_video": last.video}
            recordings.append((s, name, video, rem, len(report.activities), diag))
    seconds["watch"] = time.perf_counter() - t3
    if not recordings:
        raise ValueError(f"{dataset_root}: no forgotten test recording with frames in "
                         f"{scenes}")

    trials: list[dict] = []
    t4 = time.perf_counter()
    i = 0
    while len(trials) < max(spec.min_trials, len(recordings)):
        s, name, video, rem, n_act, diag = recordings[i % len(recordings)]
        seed = spec.seed + i
        i += 1
        f = video.annotations.forgotten
        truth_box = tuple(float(v) for v in f.last_frame_box)
        claimed = rem is not None and rem.score >= thresholds[s]
        rec: dict[str, Any] = {"scene": s, "video": name, "seed": seed, "activities": n_act,
                               "truth_class": int(f.class_id), "truth_object": f.object_name,
                               "threshold": thresholds[s], "reminded": claimed,
                               "candidate": rem is not None, "detection": diag}
        if diag.get("query_box") is not None:
            diag["query_box_iou"] = box_iou(truth_box, diag["query_box"])
        frame = -1 if rem is None else int(rem.frame_index)
        if rem is not None:
            iou = box_iou(truth_box, rem.box)
            rec.update(class_id=rem.class_id, class_name=rem.class_name,
                       box=[round(v, 2) for v in rem.box], score=rem.score,
                       frame_index=frame, class_correct=rem.class_id == f.class_id,
                       box_iou=iou, box_correct=iou > 0.4)
            try:
                tr = trial_from_video(video, box=rem.box, target=f.object_name, seed=seed,
                                      frame=frame, use_heads=spec.use_heads,
                                      protocol=spec.protocol)
                rec.update(success_always=tr.success, status=tr.status, hit=tr.hit,
                           steps=tr.steps, pointing_s=tr.seconds)
            except ValueError as exc:  # the object is not visible in that frame
                rec.update(success_always=False, status="no_target", message=str(exc))
            rec["success"] = claimed and rec["success_always"]
        else:
            rec.update(success=False, success_always=False, status="no_candidate",
                       class_correct=False, box_correct=False)
        if spec.oracle:
            try:
                tr = trial_from_video(video, target=f.object_name, seed=seed, frame=frame,
                                      use_heads=spec.use_heads, protocol=spec.protocol)
                rec["oracle_success"] = tr.success
            except ValueError:
                rec["oracle_success"] = None
        trials.append(rec)
        log(f"trial {len(trials)}: {s} {name} seed {seed}: "
            f"{'candidate ' + rem.class_name if rem else 'no candidate'} "
            f"({'claimed' if claimed else 'below threshold'}) -> {rec['status']}"
            f"{' (hit ' + rec.get('hit', '') + ')' if rec.get('hit') else ''}"
            f", success {rec['success']} (always reminding: {rec['success_always']})")
    seconds["pointing"] = time.perf_counter() - t4
    seconds["total"] = time.perf_counter() - t0

    result = {
        "overall": summarise(trials),
        "scenes": {s: summarise([t for t in trials if t["scene"] == s]) for s in scenes
                   if any(t["scene"] == s for t in trials)},
        "thresholds": thresholds,
        "runtime": {"replay_fps": n_frames / feed_s if feed_s > 0 else math.inf,
                    "frames": n_frames,
                    "detect_s_median": float(np.median(detect_s)) if detect_s else None},
        "settings": {"dataset": str(dataset_root), "checkpoints": {k: str(v) for k, v in
                                                                   checkpoints.items()},
                     "corpora": {k: str(v) for k, v in corpora.items()},
                     "experiment": dataclasses.asdict(spec),
                     "model": None if model is None else dataclasses.asdict(model)},
        "seconds": seconds,
    }
    with open(out / "trials.jsonl", "w") as fh:
        for t in trials:
            fh.write(json.dumps(t, default=_json) + "\n")
    (out / "robot_experiment.json").write_text(json.dumps(result, indent=1, default=_json))
    return result


def _json(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, (Path, tuple)):
        return str(o) if isinstance(o, Path) else list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


@dataclass
class _TimedDetector:
    """Wraps a detector to time its per-frame and end-of-activity work."""

    inner: Any
    feed_s: float = 0.0
    detect_s: list[float] = field(default_factory=list)

    def feed(self, frame) -> None:
        t = time.perf_counter()
        self.inner.feed(frame)
        self.feed_s += time.perf_counter() - t

    def detect(self):
        t = time.perf_counter()
        try:
            return self.inner.detect()
        finally:
            self.detect_s.append(time.perf_counter() - t)

    def reset(self) -> None:
        self.inner.reset()
