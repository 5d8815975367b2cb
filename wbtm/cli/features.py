"""``wbtm-features``: turn a dataset's recordings into per-scene corpora (cached)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir, write_summary

__all__ = ["main", "FeaturesApp", "default_cache_dir"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-features: turn a dataset's recordings into per-scene corpora: 20-frame clips, skeleton and
object features, k-means dictionaries (fitted on the training split), one word per clip.
Cached by config and data, so a second run with the same settings reads no frame.

Options that matter:
  data.root=DIR               the dataset (Watch-n-Patch layout; required)
  data.scenes=[office]        only these scenes (default: all found)
  features=skeleton_only      no object words (recordings without colour/depth frames)
  features.n_jobs=N           worker processes
  cache_dir=DIR|none          the cache (default: ~/.cache/wbtm)

Example:
  wbtm-features data.root=data/small

Writes corpus/<scene>/ in the run directory (what wbtm-train corpus=... and wbtm-watch
corpus=... take)."""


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


@hydra_app("features", FeaturesApp, HELP)
def main(cfg) -> int:
    from wbtm.config import ConfigError, to_spec
    from wbtm.data.spec import DataSpec
    from wbtm.features.pipeline import run_features
    from wbtm.features.spec import FeaturesSpec

    data = to_spec(cfg.data, DataSpec, "data")
    spec = to_spec(cfg.features, FeaturesSpec, "features")
    if not data.root:
        raise ConfigError("data.root: the dataset folder is required (e.g. data.root=DIR)")
    root = Path(data.root).expanduser()
    out = run_features(root, spec, output_dir() / "corpus", cache_dir=cache_path(cfg.cache_dir),
                       scenes=data.scenes or None)
    for scene, folder in out.items():
        log.info("%s: corpus in %s", scene, folder)
    write_summary(status="ok", data_root=str(root.resolve()),
                  outputs={"corpus": {scene: str(folder) for scene, folder in out.items()}})
    return 0
