"""``wbtm-simulate``: write a simulated Watch-n-Patch-style dataset (``sim=small|paper``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir

__all__ = ["main", "SimulateApp"]


@dataclass
class SimulateApp:
    """``out``: dataset folder to write ('' = ``dataset/`` in the run directory)."""

    sim: Any = None
    out: str = ""


@hydra_app("simulate", SimulateApp)
def main(cfg) -> int:
    from wbtm.config import to_spec
    from wbtm.sim.generate import simulate
    from wbtm.sim.spec import SimSpec

    spec = to_spec(cfg.sim, SimSpec, "sim")
    out = Path(cfg.out).expanduser() if cfg.out else output_dir() / "dataset"
    root = simulate(spec, out)
    print(f"dataset written to {root}")
    return 0
