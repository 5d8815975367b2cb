"""``wbtm-train``: fit one model (``model=wbtm|catm|lda|hmm``) per scene, with TensorBoard logs
and atomic checkpoints in the run directory; re-running in the same directory resumes.

Beside each ``model.pt`` it writes ``calibration.json``: the claim threshold of forgotten-action
detection calibrated on the training split without labels (``detect.*``, as ``wbtm-eval``),
which ``wbtm-watch`` uses. A corpus without clip frame ranges and frame features (a generated
one) gets none.

The corpus comes from, in order: ``corpus=DIR`` (a scene folder written by ``wbtm-features``),
``data.root=DIR`` (features extracted or taken from the cache), or else a corpus drawn from the
model's own generative process (``generate.*``), which needs no data at all.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir, write_summary

__all__ = ["main", "TrainApp", "GenerateSpec", "load_corpora"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-train: fit one model per scene on the training split (TensorBoard logs, atomic
checkpoints; re-running in the same run directory resumes) and save <run>/<scene>/model.pt,
with the detection calibration beside it (calibration.json, no labels needed).

Options that matter:
  model=wbtm|catm|lda|hmm     the model (WBTM, its baselines)
  data.root=DIR               a dataset: features extracted (or taken from the cache) first
  corpus=DIR                  or a corpus folder written by wbtm-features (corpus/<scene>)
  model.n_action_topics=K     action-topics K (model.n_object_topics=P: object-topics)
  train.n_sweeps=N train.seed=S train.device=cuda
  train=quick                 a short run
With neither data.root nor corpus, it trains on a corpus drawn from the model (generate.*).

Example:
  wbtm-train model=wbtm data.root=data/small hydra.run.dir=runs/office"""


@dataclass
class GenerateSpec:
    """A corpus drawn from the topic model's generative process (planted topics)."""

    n_docs: int = 60
    n_clips: int = 120
    n_human_words: int = 50
    n_object_words: int = 30
    seed: int = 0


@dataclass
class TrainApp:
    data: Any = None
    features: Any = None
    model: Any = None
    train: Any = None
    detect: Any = None
    corpus: str = ""
    cache_dir: str = ""
    resume: bool = True
    generate: GenerateSpec = field(default_factory=GenerateSpec)


def load_corpora(cfg: Any, model_spec: Any) -> dict[str, Any]:
    """``{scene: training Corpus}`` from the app's corpus source (see the module docstring)."""
    from wbtm.cli.features import cache_path
    from wbtm.config import to_spec
    from wbtm.data.spec import DataSpec

    if cfg.corpus:
        from wbtm.features.store import load_corpus

        corpus, _, _ = load_corpus(Path(cfg.corpus).expanduser())
        return {corpus.scene or "corpus": corpus.training_part()}
    data = to_spec(cfg.data, DataSpec, "data")
    if data.root:
        from wbtm.features.pipeline import run_features
        from wbtm.features.spec import FeaturesSpec
        from wbtm.features.store import load_corpus

        spec = to_spec(cfg.features, FeaturesSpec, "features")
        folders = run_features(Path(data.root).expanduser(), spec, output_dir() / "corpus",
                               cache_dir=cache_path(cfg.cache_dir), scenes=data.scenes or None)
        return {scene: load_corpus(folder)[0].training_part()
                for scene, folder in folders.items()}
    from wbtm.models.generate import sample_corpus
    from wbtm.models.spec import TopicModelSpec

    g = cfg.generate
    planted = model_spec if isinstance(model_spec, TopicModelSpec) else TopicModelSpec(
        n_action_topics=model_spec.n_action_topics, n_object_topics=model_spec.n_object_topics)
    corpus, _ = sample_corpus(planted, g.n_docs, g.n_clips, g.seed,
                              n_human_words=g.n_human_words, n_object_words=g.n_object_words)
    return {"generated": corpus}


def _share(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f}%"


def _calibrate(model: Any, corpus: Any, spec: Any, path: Path) -> dict[str, Any]:
    """Calibrate detection on the training corpus and write ``calibration.json``; the summary's
    fields (nothing for a corpus detection cannot run on)."""
    from wbtm.detection.calibration import threshold_for_json
    from wbtm.detection.detector import Detector
    from wbtm.detection.store import save_calibration

    if not all(d.frame_ranges is not None and d.frame_features is not None
               for d in corpus.documents):
        log.info("%s: the corpus has no frame features; no detection calibration", path.parent)
        return {}
    cal = Detector.for_estimator(model, corpus, spec).calibration
    save_calibration(path, cal, spec)
    log.info("%s: claim threshold %s, time weight %s (%d pseudo-forgotten, %d untouched "
             "training videos; claimed rightly on %s of the first, wrongly on %s of the second)",
             path, cal.threshold, cal.time_weight, cal.n_positive, cal.n_negative,
             _share(cal.recall), _share(cal.false_alarms))
    if cal.threshold == math.inf:
        log.warning("%s: on the training videos no claim threshold beats answering \"none\", "
                    "so wbtm-watch with this model never reminds (its threshold=<value> forces "
                    "one)", path)
    return {"calibration": str(path), "threshold": threshold_for_json(cal.threshold)}


@hydra_app("train", TrainApp, HELP)
def main(cfg) -> int:
    from wbtm.config import to_spec
    from wbtm.detection.spec import DetectSpec
    from wbtm.detection.store import CALIBRATION_FILE
    from wbtm.models.monitor import TrainingMonitor
    from wbtm.models.registry import build_estimator, model_spec, train_spec

    spec, train = model_spec(cfg.model), train_spec(cfg.train)
    detect = to_spec(cfg.detect, DetectSpec, "detect")
    run = output_dir()
    models = {}
    for scene, corpus in load_corpora(cfg, spec).items():
        model = build_estimator(spec, train)
        total = getattr(spec, "n_iter", None) or train.n_sweeps
        checkpoints = run / scene / "checkpoints"
        resume_step = getattr(model, "resume_step", None)
        start = resume_step(checkpoints) if cfg.resume and resume_step else 0
        monitor = TrainingMonitor(run / "tensorboard" / scene, total=total,
                                  desc=f"{spec.name} {scene}", start=start)
        try:
            model.fit(corpus, monitor=monitor, checkpoint_dir=checkpoints,
                      resume=bool(cfg.resume))
        finally:
            monitor.close()
        path = model.save(run / scene / "model.pt")
        score = model.score(corpus)
        log.info("%s: %d videos, log-likelihood per word %.4f; model saved to %s", scene,
                 len(corpus), score, path)
        print(model.summary())
        models[scene] = {"model": str(path), "videos": len(corpus),
                         "loglik_per_word": round(score, 6),
                         **_calibrate(model, corpus, detect, path.with_name(CALIBRATION_FILE))}
    write_summary(status="ok", model=spec.name, data_root=_data_root(cfg),
                  corpus=cfg.corpus or None, scenes=models)
    return 0


def _data_root(cfg: Any) -> str | None:
    root = (cfg.data or {}).get("root")
    return str(Path(root).expanduser().resolve()) if root and not cfg.corpus else None
