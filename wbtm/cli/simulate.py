"""``wbtm-simulate``: write a simulated Watch-n-Patch-style dataset (``preset=small|bench|paper``,
``out=DIR``; an earlier one there is replaced only with ``overwrite=true``)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir, write_summary

__all__ = ["main", "SimulateApp"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-simulate: write a simulated RGB-D dataset in the real Watch-n-Patch layout (office/,
kitchen1/, kitchen2/, labels, class tables, splits), with the forgotten-action ground truth.

Options that matter:
  preset=small|bench|paper   the dataset (small: 40 short videos, minutes; bench: 100 videos;
                             paper: the published counts, 458 videos)
  out=DIR                    where to write it (default: dataset/ in the run directory)
  overwrite=true             replace an earlier simulated dataset in out (refused otherwise)
  sim.seed=N sim.n_jobs=N    seed; worker processes (the files do not depend on them)
  sim.render=false           skeletons and labels only, no colour or depth frames

Example:
  wbtm-simulate preset=small out=data/small"""


@dataclass
class SimulateApp:
    """``out``: dataset folder to write ('' = ``dataset/`` in the run directory);
    ``overwrite``: replace an earlier simulated dataset in ``out``."""

    sim: Any = None
    out: str = ""
    overwrite: bool = False


@hydra_app("simulate", SimulateApp, HELP)
def main(cfg) -> int:
    from wbtm.config import to_spec
    from wbtm.sim.generate import simulate
    from wbtm.sim.spec import SimSpec

    spec = to_spec(cfg.sim, SimSpec, "sim")
    out = Path(cfg.out).expanduser() if cfg.out else output_dir() / "dataset"
    root = simulate(spec, out, overwrite=bool(cfg.overwrite))
    videos = {s.scene: s.total for s in spec.splits}
    log.info("dataset written to %s (videos: %s)", root,
             ", ".join(f"{scene} {n}" for scene, n in videos.items()))
    write_summary(status="ok", preset=spec.preset, seed=spec.seed, videos=videos,
                  outputs={"dataset": str(root.resolve())})
    return 0
