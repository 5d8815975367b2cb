"""One table for a Hydra multirun of ``wbtm-eval``: every job's ``results.json``, with the jobs
that differ only in their seed pooled into one row (mean ± std over all their seeds).

The files are read by :func:`wbtm.eval.report.collect_results` and the table is drawn by
:func:`wbtm.eval.report.results_table`; this module only groups and pools rows. It trains
nothing, scores nothing and writes no file (``scripts/collect_sweep.py`` prints or saves it).

Pooling is exact for the quantities ``results.json`` keeps: a group of jobs with seed counts
``n_i``, means ``m_i`` and sample standard deviations ``s_i`` (``ddof=1``) has mean
``sum(n_i m_i) / N`` and variance ``(sum((n_i - 1) s_i^2) + sum(n_i (m_i - m)^2)) / (N - 1)``,
``N = sum(n_i)``: the figures the protocol would have reported had it run all the seeds in one
job. A metric that is null in a job (``fo_acc`` for CaTM) is left out of that job's share.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from wbtm.eval.report import METRICS, collect_results, results_table

__all__ = ["SEED_KEYS", "split_overrides", "pool_mean_std", "merge_seeds", "collect_sweep"]

SEED_KEYS = ("eval.seeds", "train.seed")
"""Override keys that only choose seeds: jobs differing only in these are pooled."""

# An override starts with an optional +, ++ or ~ and a dotted key (group paths with / and @).
_OVERRIDE_START = re.compile(r"\s+(?=(?:\+\+|\+|~)?[A-Za-z_][\w./@-]*=)")


def split_overrides(overrides: str) -> list[str]:
    """The overrides that :func:`~wbtm.eval.report.collect_results` joined by spaces, split
    again; a value with spaces inside (``eval.methods=[hmm, lda]``) stays in one piece."""
    overrides = overrides.strip()
    return _OVERRIDE_START.split(overrides) if overrides else []


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def pool_mean_std(
    counts: Sequence[int], means: Sequence[float | None], stds: Sequence[float | None]
) -> tuple[float | None, float | None]:
    """Mean and sample standard deviation of the union of groups given by their sizes, means
    and sample standard deviations (``ddof=1``; None for a group of one is read as 0).

    Groups whose mean is None are skipped; (None, None) when none is left. The std is None when
    a group of more than one has no std, and 0 for a single observation.
    """
    groups = [(int(n), float(m), s) for n, m, s in zip(counts, means, stds, strict=True)
              if m is not None and math.isfinite(float(m)) and n > 0]
    if not groups:
        return None, None
    total = sum(n for n, _, _ in groups)
    mean = sum(n * m for n, m, _ in groups) / total
    if total == 1:
        return mean, 0.0
    within = 0.0
    for n, _, s in groups:
        if s is None or not math.isfinite(float(s)):
            if n > 1:
                return mean, None
            continue
        within += (n - 1) * float(s) ** 2
    between = sum(n * (m - mean) ** 2 for n, m, _ in groups)
    return mean, math.sqrt(max(within + between, 0.0) / (total - 1))


def _natural(run: str) -> list[Any]:
    """Sort key putting job folder 10 after 9."""
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", run)]


def merge_seeds(
    rows: Sequence[Mapping[str, Any]], seed_keys: Sequence[str] = SEED_KEYS
) -> list[dict[str, Any]]:
    """Pool :func:`~wbtm.eval.report.collect_results` rows whose overrides differ only in
    ``seed_keys``, per method and scene.

    A pooled row has ``run`` the pooled job folders joined by commas, ``overrides`` the
    remaining ones, the pooled metrics and ``std`` (:func:`pool_mean_std`) and ``seeds`` the
    total. Rows keep the order of their group's first job. Warns when two jobs of a group chose
    the same seed (their results would be counted twice).
    """
    seed_keys = tuple(seed_keys)
    groups: dict[tuple[tuple[str, ...], str, str], list[tuple[Mapping[str, Any], str]]] = {}
    shown: dict[tuple[tuple[str, ...], str, str], str] = {}
    for r in rows:
        parts = split_overrides(r.get("overrides") or "")
        rest = [p for p in parts if _key(p) not in seed_keys]
        seeds = " ".join(p for p in parts if _key(p) in seed_keys)
        key = (tuple(sorted(rest)), r["method"], r["scene"])  # the order of overrides is moot
        groups.setdefault(key, []).append((r, seeds))
        shown.setdefault(key, " ".join(rest))
    out = []
    for key, members in groups.items():
        rest, (_, method, scene) = shown[key], key
        chosen = [s for _, s in members if s]
        if len(set(chosen)) < len(chosen):
            warnings.warn(f"jobs {', '.join(m['run'] for m, _ in members)} ({method}, {scene}) "
                          f"repeat a seed ({'; '.join(chosen)}): pooled as separate seeds",
                          stacklevel=2)
        counts = [int(m.get("seeds") or 1) for m, _ in members]
        row: dict[str, Any] = {"run": ",".join(m["run"] for m, _ in members),
                               "overrides": rest, "method": method, "scene": scene}
        std: dict[str, float | None] = {}
        for key in METRICS:
            row[key], std[key] = pool_mean_std(
                counts, [m.get(key) for m, _ in members],
                [(m.get("std") or {}).get(key) for m, _ in members])
        row["std"] = std
        row["seeds"] = sum(counts)
        out.append(row)
    return out


def collect_sweep(sweep_dir: str | Path, merge: bool = True,
                  seed_keys: Sequence[str] = SEED_KEYS) -> str:
    """The markdown table of a ``wbtm-eval`` multirun folder (or any tree of runs).

    Parameters
    ----------
    sweep_dir
        The multirun folder (``hydra.sweep.dir``); every ``results.json`` under it is a job.
    merge
        Pool the jobs that differ only in ``seed_keys`` (:func:`merge_seeds`); False: one row
        per job, method and scene.

    Returns
    -------
    str
        A line naming the folder, the number of jobs and the overrides they all share, then
        the :func:`~wbtm.eval.report.results_table` table (percent, mean ± std), with the shared
        overrides left out of its rows. Jobs are in natural order of their folders (9 before 10).

    Raises
    ------
    FileNotFoundError
        When ``sweep_dir`` does not exist or holds no ``results.json``.
    """
    root = Path(sweep_dir)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such sweep folder (expected a Hydra multirun "
                                f"directory, hydra.sweep.dir)")
    rows = sorted(collect_results(root), key=lambda r: _natural(r["run"]))
    if not rows:
        raise FileNotFoundError(f"{root}: no results.json under it (expected one per finished "
                                f"wbtm-eval job, in <sweep dir>/<job number>/)")
    jobs = sorted({r["run"] for r in rows}, key=_natural)
    per_job = [split_overrides(r.get("overrides") or "") for r in rows]
    common = [p for p in per_job[0] if all(p in other for other in per_job[1:])]
    trimmed = [dict(r, overrides=" ".join(p for p in parts if p not in common))
               for r, parts in zip(rows, per_job, strict=True)]
    if merge:
        trimmed = merge_seeds(trimmed, seed_keys)
    head = (f"Sweep `{root}`: {len(jobs)} job{'s' if len(jobs) != 1 else ''}"
            + (f", all with `{' '.join(common)}`" if common else "")
            + ("; jobs differing only in " + ", ".join(seed_keys) + " pooled" if merge else "")
            + ".\n\n")
    return head + results_table(trimmed)
