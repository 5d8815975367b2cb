"""``wbtm-features``: turn a dataset's recordings into per-scene corpora (cached)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir

__all__ = ["main", "FeaturesApp", "default_cache_dir"]


def default_cache_dir() -> str:
    import os

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "wbtm")


@dataclass
class FeaturesApp:
    """``cache_dir``: where per-video features and corpora are cached ('' = ~/.cache/wbtm;
    'none' = no cache)."""

    data: Any = None
    features: Any = None
    cache_dir: str = ""


def cache_path(value: str) -> Path | None:
    if value.lower() == "none":
        return None
    return Path(value or default_cache_dir()).expanduser()


@hydra_app("features", FeaturesApp)
def main(cfg) -> int:
    from wbtm.config import ConfigError, to_spec
    from wbtm.data.spec import DataSpec
    from wbtm.features.pipeline import run_features
    from wbtm.features.spec import FeaturesSpec

    data = to_spec(cfg.data, DataSpec, "data")
    spec = to_spec(cfg.features, FeaturesSpec, "features")
    if not data.root:
        raise ConfigError("data.root: the dataset folder is required (e.g. data.root=DIR)")
    out = run_features(Path(data.root).expanduser(), spec, output_dir() / "corpus",
                       cache_dir=cache_path(cfg.cache_dir), scenes=data.scenes or None)
    for scene, folder in out.items():
        print(f"{scene}: corpus in {folder}")
    return 0
