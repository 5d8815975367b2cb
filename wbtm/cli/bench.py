"""``wbtm-bench``: run every package's benchmark and print figures and same-run ratios.

Each package that has performance goals provides ``bench.benchmark(quick) -> list[dict]`` with
rows ``{"name", "value", "unit", "note"}``; this app only collects, prints and saves them
(``bench.json`` in the run directory).
"""

from __future__ import annotations

import importlib
import json
import logging
import platform
import time
from dataclasses import dataclass, field

from wbtm.cli._app import hydra_app, library_versions, output_dir, write_summary

__all__ = ["main", "BenchApp", "SUITES"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-bench: every performance figure of wbtm with its baseline measured in the same run (the
sampler against a naive time term, the HMM against hmmlearn, LDA against tomotopy, feature
extraction, simulator, pointing and replay rates), printed as a table and saved as bench.json.

Options that matter:
  suites=[models,hmm]         only these suites (models, hmm, features, sim, runtime, eval)
  quick=true                  small sizes (a smoke test, seconds)
  threads=N                   torch threads (0: torch's default)

Example:
  wbtm-bench suites=[hmm] quick=true"""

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
        log.info("[%s] done in %.1f s", name, time.perf_counter() - t0)
    return rows


def format_rows(rows: list[dict]) -> str:
    lines = [f"{'suite':<9} {'figure':<58} {'value':>12}  unit", "-" * 92]
    for r in rows:
        v = r["value"]
        shown = f"{v:12.4g}" if isinstance(v, float) else f"{v!s:>12}"
        lines.append(f"{r['suite']:<9} {r['name']:<58} {shown}  {r['unit']}"
                     + (f"   ({r['note']})" if r.get("note") else ""))
    return "\n".join(lines)


@hydra_app("bench", BenchApp, HELP)
def main(cfg) -> int:
    import torch

    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    rows = run_suites(list(cfg.suites), bool(cfg.quick))
    print(format_rows(rows))
    info = {"machine": platform.processor() or platform.machine(), **library_versions(),
            "threads": torch.get_num_threads(), "date": time.strftime("%Y-%m-%d"),
            "quick": bool(cfg.quick)}
    path = output_dir() / "bench.json"
    path.write_text(json.dumps({"info": info, "rows": rows}, indent=1))
    write_summary(status="ok", suites=sorted({r["suite"] for r in rows}), figures=len(rows),
                  machine=info, outputs={"bench": str(path)})
    return 0
