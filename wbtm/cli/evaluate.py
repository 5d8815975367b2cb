"""``wbtm-eval``: the paper's protocol. Per scene: features (cached), train HMM, LDA, CaTM and
WBTM over seeds on the training split, score segmentation and forgotten action / object
detection on the test split, write ``results.json``, ``table.md``, predictions and pictures.

With no ``data.root`` it first simulates the ``sim`` preset (cached by its settings), so
``wbtm-eval experiment=demo`` runs the whole job out of the box.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir, write_summary

__all__ = ["main", "EvalApp", "make_factory"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-eval: the paper's evaluation protocol. Per scene: features (cached), train HMM, LDA, CaTM
and WBTM on the training split over seeds, score segmentation (Seg-Acc, Seg-AP, Frame-Acc) and
forgotten action / object detection (FA-Acc, FO-Acc) on the test split, print Table I.

Options that matter:
  data.root=DIR               a dataset (Watch-n-Patch layout); without it the `sim` preset is
                              simulated first (bench: about 20 minutes on 2 cores, cached)
  experiment=demo             the small preset with one seed (about 5 minutes cold)
  sim=small|bench|paper       the simulated preset when there is no data.root
  eval.methods=[catm,wbtm]    the methods; eval.seeds=[0,1,2] the seeds
  data.scenes=[office]        only these scenes
  n_action_topics=K           K for every method; models.wbtm.temporal_weight=3 one setting
  train=quick                 short sampler runs

Examples:
  wbtm-eval experiment=demo
  wbtm-eval data.root=/data/watch-n-patch
  wbtm-eval -m experiment=sweep_k hydra/launcher=joblib_local

Writes results.json, table.md, runs.jsonl, detections.jsonl, predictions and pictures in the
run directory (docs/results.md defines every metric)."""


@dataclass
class EvalApp:
    """``models``: one model config per method (``conf/model``); ``n_action_topics`` /
    ``n_object_topics``: when set, override every method's (for sweeps)."""

    data: Any = None
    sim: Any = None
    features: Any = None
    models: Any = None
    train: Any = None
    eval: Any = None
    detect: Any = None
    cache_dir: str = ""
    n_action_topics: int | None = None
    n_object_topics: int | None = None


def make_factory(model_specs: dict[str, Any], train: Any, n_object_topics: int | None = None):
    """The protocol's estimator factory ``(method, seed, K, scene) -> Estimator | None``."""
    from wbtm.models.registry import build_estimator

    def factory(method: str, seed: int, k: int | None, scene: Any):
        spec = model_specs[method]
        has_objects = scene.train.has_objects
        if not has_objects and spec.name == "wbtm":
            return None  # WBTM without object-words is CaTM: reported as such, not twice
        changes: dict[str, Any] = {}
        if k is not None:
            changes["n_action_topics"] = k
        if n_object_topics is not None:
            changes["n_object_topics"] = n_object_topics
        if not has_objects and hasattr(spec, "use_objects") and spec.use_objects:
            changes["use_objects"] = False
        if hasattr(spec, "seed"):
            changes["seed"] = seed
        return build_estimator(dataclasses.replace(spec, **changes),
                               dataclasses.replace(train, seed=seed))

    return factory


def _dataset_root(cfg: Any, data: Any, cache: Path | None) -> Path:
    """``data.root``, else the ``sim`` preset simulated into the cache (once per settings)."""
    if data.root:
        return Path(data.root).expanduser()
    from wbtm.config import to_spec
    from wbtm.sim.generate import simulate
    from wbtm.sim.spec import SimSpec

    spec = to_spec(cfg.sim, SimSpec, "sim")
    key = hashlib.sha256(json.dumps(dataclasses.asdict(spec), sort_keys=True,
                                    default=str).encode()).hexdigest()[:16]
    root = (cache or output_dir()) / "sim" / f"{spec.preset}-{key}"
    done = root / ".complete"
    if not done.is_file():
        # simulate beside the final folder and rename it into place: parallel sweep jobs may
        # race here, and an interrupted run must not leave a half dataset that looks complete
        log.info("simulating the %r preset into %s", spec.preset, root)
        tmp = root.with_name(f"{root.name}.tmp-{os.getpid()}")
        simulate(spec, tmp)
        (tmp / ".complete").write_text("ok\n")
        if root.exists() and not done.is_file():
            shutil.rmtree(root, ignore_errors=True)
        try:
            tmp.rename(root)
        except OSError:  # another job won the race
            shutil.rmtree(tmp, ignore_errors=True)
            if not done.is_file():
                raise
    return root


@hydra_app("eval", EvalApp, HELP)
def main(cfg) -> int:
    from wbtm.cli.features import cache_path
    from wbtm.config import ConfigError, to_spec
    from wbtm.data import open_dataset
    from wbtm.data.spec import DataSpec
    from wbtm.detection.spec import DetectSpec
    from wbtm.eval.protocol import run_protocol, scene_data, with_corpus
    from wbtm.eval.spec import EvalSpec
    from wbtm.features.pipeline import build_corpus
    from wbtm.features.spec import FeaturesSpec
    from wbtm.models.registry import model_spec, train_spec

    spec = to_spec(cfg.eval, EvalSpec, "eval")
    detect_spec = to_spec(cfg.detect, DetectSpec, "detect")
    data = to_spec(cfg.data, DataSpec, "data")
    features = to_spec(cfg.features, FeaturesSpec, "features")
    train = train_spec(cfg.train)
    models = {}
    for method in spec.methods:
        if method not in (cfg.models or {}):
            raise ConfigError(f"eval.methods: {method!r} has no entry under models "
                              f"(found {sorted(cfg.models or {})})")
        models[method] = model_spec(cfg.models[method])
        if cfg.n_action_topics is not None:
            models[method] = dataclasses.replace(models[method],
                                                 n_action_topics=int(cfg.n_action_topics))
    cache = cache_path(cfg.cache_dir)
    root = _dataset_root(cfg, data, cache)
    dataset = open_dataset(root)
    wanted = data.scenes or list(dataset.scenes)
    scenes = []
    for name in wanted:
        if name not in dataset.scenes:
            raise ConfigError(f"data.scenes: {name!r} not in the dataset "
                              f"({sorted(dataset.scenes)})")
        corpus, _ = build_corpus(dataset, name, features, cache_dir=cache)
        scenes.append(scene_data(dataset, name, corpus))
    reseed = None
    if spec.redraw_dictionaries:
        drawn = {}  # (scene, seed) -> corpus, kept for the scene being run only

        def reseed(scene, seed):
            if seed == 0:  # features.seed itself: the scene as built above
                return scene
            key = (scene.name, seed)
            if key not in drawn:
                for old in [k for k in drawn if k[0] != scene.name]:
                    del drawn[old]
                f = dataclasses.replace(features, seed=features.seed + seed)
                drawn[key] = build_corpus(dataset, scene.name, f, cache_dir=cache)[0]
            return with_corpus(scene, drawn[key])
    run = output_dir()
    results = run_protocol(scenes, make_factory(models, train, cfg.n_object_topics), spec,
                           detect_spec, run, log.info, reseed)
    print((run / "table.md").read_text())
    headline = {method: {scene: {key: r[key] for key in ("frame_acc", "fa_acc", "fo_acc")}
                         for scene, r in per_scene.items()}
                for method, per_scene in results.items()}
    write_summary(status="ok" if results else "no_results", data_root=str(root.resolve()),
                  simulated=not data.root, seeds=list(spec.seeds),
                  results=headline, outputs={name: str(run / name) for name in (
                      "results.json", "table.md", "runs.jsonl", "detections.jsonl",
                      "attribution.md")})
    return 0 if results else 1
