"""Building and loading estimators by name: the one place that maps ``model.name`` (the
``conf/model`` option) to a spec class and an estimator class."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from wbtm.config import ConfigError, check_device, to_spec
from wbtm.models.base import Estimator

__all__ = ["MODEL_NAMES", "build_estimator", "load_estimator", "model_spec", "train_spec"]

MODEL_NAMES = ("wbtm", "catm", "lda", "hmm")


def model_spec(node: Any) -> Any:
    """Validate a ``model`` config node against the spec of the model it names, value ranges
    included (what ``fit`` would reject, reported before any work)."""
    name = (node or {}).get("name")
    if name == "hmm":
        from wbtm.models.hmm import HMMSpec

        return _in_range(to_spec(node, HMMSpec, "model"), HMMSpec.validate)
    if name in ("wbtm", "catm", "lda"):
        from wbtm.models.spec import TopicModelSpec, validate_spec

        return _in_range(to_spec(node, TopicModelSpec, "model"), validate_spec)
    raise ConfigError(f"model.name: expected one of {list(MODEL_NAMES)}, found {name!r}")


def train_spec(node: Any) -> Any:
    """Validate a ``train`` config node, value ranges included, and that torch can use
    ``train.device`` here."""
    from wbtm.models.spec import TrainSpec, validate_train_spec

    spec = _in_range(to_spec(node, TrainSpec, "train"), validate_train_spec)
    check_device(spec.device, "train.device")
    return spec


def _in_range(spec: Any, validate: Any) -> Any:
    """``spec`` after ``validate(spec)``, whose ValueError (naming the key) becomes a
    :class:`ConfigError`."""
    try:
        validate(spec)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return spec


def build_estimator(spec: Any, train: Any) -> Estimator:
    """An unfitted estimator for a validated model spec and train spec."""
    if spec.name == "hmm":
        from wbtm.models.hmm import HMM

        return HMM(spec, train)
    from wbtm.models.topic_model import TopicModel

    return TopicModel(spec, train)


def load_estimator(path: str | Path, device: str | None = None) -> Estimator:
    """Load a fitted estimator of any kind from its checkpoint."""
    from wbtm.models.checkpoint import CheckpointError, load_checkpoint
    from wbtm.models.hmm import HMM
    from wbtm.models.topic_model import MODEL_KIND, TRAIN_KIND, TopicModel

    _, meta = load_checkpoint(path)
    if meta.get("model") == "hmm":
        return HMM.load(path, device=device)
    if meta.get("kind") == MODEL_KIND:
        return TopicModel.load(path, device=device)
    if meta.get("kind") == TRAIN_KIND:
        raise CheckpointError(f"{path}: this is a training checkpoint (the sampler's state, for "
                              "resuming), not a fitted model; pass <run>/<scene>/model.pt")
    raise CheckpointError(f"{path}: a wbtm checkpoint of no known model kind (found "
                          f"{meta.get('kind') or meta.get('model')!r}); pass a model.pt written "
                          "by wbtm-train")
