"""Turning composed Hydra configs into the package's frozen spec dataclasses, with clear errors.

Every config group (``conf/data``, ``conf/model``...) has a spec dataclass in the package that
owns it; the CLI converts each group with :func:`to_spec` before any work starts, so a misspelt
key or a wrong type is reported with its full path, the expected and the found value.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

__all__ = ["ConfigError", "to_spec", "spec_to_dict", "check_device"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is missing, misspelt, of the wrong type or out of range."""


def to_spec(node: Any, cls: type[T], where: str) -> T:
    """Validate config ``node`` against dataclass ``cls``; ``where`` names it (e.g. ``model``).

    Unknown keys, wrong types and missing mandatory values (``???``) raise :class:`ConfigError`.
    The dataclass's ``__post_init__`` may raise ``ValueError`` for out-of-range values; that is
    reported the same way.
    """
    if node is None:
        node = {}
    if not isinstance(node, (dict, DictConfig)):
        raise ConfigError(f"{where}: expected a mapping of settings, found {node!r}")
    try:
        merged = OmegaConf.merge(_writable(OmegaConf.structured(cls)), node)
        return OmegaConf.to_object(merged)  # type: ignore[return-value]
    except OmegaConfBaseException as exc:
        msg = str(exc).split("\n")[0]
        key = getattr(exc, "full_key", None)
        raise ConfigError(f"{where}{'.' + key if key else ''}: {msg}") from None
    except ValueError as exc:  # range checks in __post_init__
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(f"{where}.") else f"{where}: {msg}") from None


def _writable(node: DictConfig) -> DictConfig:
    """Frozen dataclasses make their config nodes read-only, nested ones included; merging the
    user's values in needs them writable (the dataclass built at the end is frozen again)."""
    OmegaConf.set_readonly(node, False)
    for key in node:
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            _writable(child)
    return node


def spec_to_dict(spec: Any) -> dict[str, Any]:
    """A spec dataclass as a plain JSON-serialisable dict (for checkpoints and caches)."""
    return dataclasses.asdict(spec)


def check_device(device: str, where: str) -> str:
    """``device`` if torch can compute on it here, else :class:`ConfigError` naming ``where``
    (the key, e.g. ``train.device``) and the fix."""
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError):
        raise ConfigError(f"{where}: expected a torch device (cpu, cuda, cuda:N), found "
                          f"{device!r}") from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise ConfigError(f"{where}: {device!r} requested, but this torch "
                              f"({torch.__version__}) sees no CUDA device; install a CUDA "
                              f"build of torch (README, Install) or pass {where}=cpu")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise ConfigError(f"{where}: {device!r} requested, but only "
                              f"{torch.cuda.device_count()} CUDA device(s) are visible")
    return device
