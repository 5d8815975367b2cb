"""``wbtm-bench``: run every package's benchmark and print figures and same-run ratios.

Each package that has performance goals provides ``bench.benchmark(quick) -> list[dict]`` with
rows ``{"name", "value", "unit", "note"}``; this app only collects, prints and saves them
(``bench.json`` in the run directory).
"""

from __future__ import annotations

import importlib
import json
import platform
import time
from dataclasses import dataclass, field

from wbtm.cli._app import hydra_app, output_dir

__all__ = ["main", "BenchApp", "SUITES"]

# suite name -> module providing benchmark(quick)
SUITES = {
    "models": "wbtm.models.bench",
    "hmm": "wbtm.models.hmm_bench",
    "features": "wbtm.features.bench",
    "sim": "wbtm.sim.bench",
    "runtime": "wbtm.runtime.bench",
    "eval": "wbtm.eval.bench",
}


@dataclass
class BenchApp:
    """``suites``: which suites to run (empty = all); ``quick``: small sizes (smoke test)."""

    suites: list[str] = field(default_factory=list)
    quick: bool = False
    threads: int = 0


def run_suites(suites: list[str], quick: bool) -> list[dict]:
    unknown = sorted(set(suites) - set(SUITES))
    if unknown:
        from wbtm.config import ConfigError

        raise ConfigError(f"suites: unknown {unknown}; known: {sorted(SUITES)}")
    rows: list[dict] = []
    for name in suites or list(SUITES):
        module = importlib.import_module(SUITES[name])
        t0 = time.perf_counter()
        for row in module.benchmark(quick=quick):
            rows.append({"suite": name, **row})
        print(f"[{name}] done in {time.perf_counter() - t0:.1f} s", flush=True)
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'suite':<9} {'figure':<58} {'value':>12}  unit", "-" * 92]
    for r in rows:
        v = r["value"]
        shown = f"{v:12.4g}" if isinstance(v, float) else f"{v!s:>12}"
        lines.append(f"{r['suite']:<9} {r['name']:<58} {shown}  {r['unit']}"
                     + (f"   ({r['note']})" if r.get("note") else ""))
    return "\n".join(lines)


@hydra_app("bench", BenchApp)
def main(cfg) -> int:
    import torch

    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    rows = run_suites(list(cfg.suites), bool(cfg.quick))
    print(format_rows(rows))
    info = {"machine": platform.processor() or platform.machine(), "python":
            platform.python_version(), "torch": torch.__version__, "threads":
            torch.get_num_threads(), "date": time.strftime("%Y-%m-%d"), "quick": bool(cfg.quick)}
    (output_dir() / "bench.json").write_text(json.dumps({"info": info, "rows": rows}, indent=1))
    return 0
