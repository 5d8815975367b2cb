"""Collect a ``wbtm-eval`` multirun's ``results.json`` files into one markdown table.

Usage: python scripts/collect_sweep.py SWEEP_DIR [--per-job] [--out table.md]

SWEEP_DIR is the multirun folder (``hydra.sweep.dir``, e.g. ``multirun/sweep_k/<date>``). Jobs
that differ only in their seed (``eval.seeds=`` / ``train.seed=``) are pooled into one row,
mean ± std over all their seeds; ``--per-job`` prints one row per job instead. Exit status 2
when the folder holds no results. See :mod:`wbtm.eval.sweep`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from wbtm.eval.sweep import collect_sweep


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="the multirun folder (hydra.sweep.dir)")
    parser.add_argument("--per-job", action="store_true", help="one row per job: no pooling")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    try:
        table = collect_sweep(args.sweep_dir, merge=not args.per_job)
    except (FileNotFoundError, ValueError) as exc:
        print(f"collect_sweep: error: {exc}", file=sys.stderr)
        return 2
    print(table, end="")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
