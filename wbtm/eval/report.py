"""Reports of an evaluation: ``results.json``, a Table-I-style markdown table, metric-vs-K plots
and detection pictures.

Everything here turns per-run metric dicts into summaries and images (numpy arrays); the only
file writers are :func:`write_json` and :func:`write_png`. Plots are drawn with OpenCV (no
matplotlib dependency). Nothing here trains or scores a model.

``results.json`` schema (fractions in [0, 1]; ``null`` where a metric does not apply, e.g.
``fo_acc`` for CaTM, which has no objects, or on a skeleton-only dataset)::

    {"<method>": {"<scene>": {"seg_acc": m, "seg_ap": m, "frame_acc": m, "fa_acc": m,
                              "fo_acc": m or null, "std": {...same keys...}, "seeds": n}}}

``std`` is the sample standard deviation over seeds (``ddof=1``; 0 for a single seed); a
metric that is null for some seeds is averaged over the seeds where it exists.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = [
    "METRICS",
    "METRIC_TITLES",
    "METHOD_TITLES",
    "PAPER_TABLE_I",
    "aggregate",
    "sweep_summary",
    "markdown_table",
    "line_chart",
    "sweep_plots",
    "detection_picture",
    "collect_results",
    "results_table",
    "to_jsonable",
    "write_json",
    "write_png",
]

METRICS = ("seg_acc", "seg_ap", "frame_acc", "fa_acc", "fo_acc")
METRIC_TITLES = {"seg_acc": "Seg-Acc", "seg_ap": "Seg-AP", "frame_acc": "Frame-Acc",
                 "fa_acc": "FA-Acc", "fo_acc": "FO-Acc"}
METHOD_TITLES = {"hmm": "HMM", "lda": "LDA", "catm": "CaTM", "wbtm": "WBTM"}


def _title(method: str) -> str:
    return METHOD_TITLES.get(method, method)


def _paper(row: Sequence[float | None]) -> dict[str, float | None]:
    return {k: (None if v is None else v / 100) for k, v in zip(METRICS, row, strict=True)}


PAPER_TABLE_I: dict[str, dict[str, dict[str, float | None]]] = {
    "office": {
        "hmm": _paper((19.4, 23.1, 27.3, 32.2, 20.4)),
        "lda": _paper((12.2, 19.6, 18.4, 15.7, 10.5)),
        "catm": _paper((32.9, 34.6, 38.5, 41.5, None)),
        "wbtm": _paper((35.2, 36.0, 41.2, 46.2, 36.4)),
    },
    "kitchen": {
        "hmm": _paper((17.2, 18.8, 20.3, 12.4, 5.3)),
        "lda": _paper((6.7, 17.1, 14.4, 10.8, 5.3)),
        "catm": _paper((29.0, 25.5, 34.0, 20.5, None)),
        "wbtm": _paper((30.7, 28.5, 36.9, 24.4, 20.6)),
    },
}
"""The paper's Table I (docs/results.md, *The metrics*) as fractions; None where the paper has no
figure."""


def _finite(values: Sequence[Any]) -> list[float]:
    return [float(v) for v in values if v is not None and math.isfinite(float(v))]


def _mean_std(values: Sequence[Any]) -> tuple[float | None, float | None]:
    v = _finite(values)
    if not v:
        return None, None
    std = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
    return float(np.mean(v)), std


def aggregate(runs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """``results.json`` from per-run records ``{"method", "scene", "seed", "metrics": {...}}``.

    Methods and scenes keep the order in which they first appear.
    """
    grouped: dict[str, dict[str, list[Mapping[str, Any]]]] = {}
    for r in runs:
        grouped.setdefault(r["method"], {}).setdefault(r["scene"], []).append(r["metrics"])
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for method, scenes in grouped.items():
        out[method] = {}
        for scene, metrics in scenes.items():
            entry: dict[str, Any] = {}
            std: dict[str, Any] = {}
            for key in METRICS:
                entry[key], std[key] = _mean_std([m.get(key) for m in metrics])
            entry["std"] = std
            entry["seeds"] = len(metrics)
            out[method][scene] = entry
    return out


def sweep_summary(runs: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, dict[int, Any]]]:
    """Mean/std per method, scene and number of action-topics from records that also carry
    ``"n_action_topics"``: ``{method: {scene: {K: {metric: m, "std": {...}, "seeds": n}}}}``."""
    out: dict[str, dict[str, dict[int, Any]]] = {}
    keyed: dict[tuple[str, str, int], list[Mapping[str, Any]]] = {}
    for r in runs:
        keyed.setdefault((r["method"], r["scene"], int(r["n_action_topics"])), []).append(r)
    for (method, scene, k), rs in keyed.items():
        agg = aggregate(rs)[method][scene]
        out.setdefault(method, {}).setdefault(scene, {})[k] = agg
    for method in out:
        for scene in out[method]:
            out[method][scene] = dict(sorted(out[method][scene].items()))
    return out


def _fmt(mean: float | None, std: float | None = None) -> str:
    if mean is None:
        return "-"
    return f"{100 * mean:.1f}" + ("" if std is None else f" ± {100 * std:.1f}")


def _paper_scene(scene: str) -> str | None:
    """The paper's environment for a scene name: ``office`` / ``kitchen`` (``kitchen1`` too)."""
    base = scene.rstrip("0123456789")
    return base if base in PAPER_TABLE_I else None


def markdown_table(
    results: Mapping[str, Mapping[str, Mapping[str, Any]]],
    paper: Mapping[str, Mapping[str, Mapping[str, float | None]]] = PAPER_TABLE_I,
    none: Mapping[str, float | None] | None = None,
    position: Mapping[str, Mapping[str, float | None]] | None = None,
) -> str:
    """Table I per scene: ours as ``mean ± std`` in percent, the paper's figure beside it;
    with ``none`` ({scene: FA-Acc of always answering "no forgotten action"}), a last row
    for that baseline; with ``position`` ({scene: {metric: value}}, the position-only control
    of :mod:`wbtm.eval.attribution`, no model), a row for it."""
    scenes: list[str] = []
    for per_scene in results.values():
        scenes += [s for s in per_scene if s not in scenes]
    lines = []
    for scene in scenes:
        env = _paper_scene(scene)
        has_paper = env is not None and env in paper
        seeds = {results[m][scene]["seeds"] for m in results if scene in results[m]}
        lines.append(f"### {scene} (%, mean ± std over {'/'.join(map(str, sorted(seeds)))} "
                     f"seeds{'; paper in brackets' if has_paper else ''})")
        lines.append("")
        lines.append("| method | " + " | ".join(METRIC_TITLES[k] for k in METRICS) + " |")
        lines.append("|---|" + "---|" * len(METRICS))
        for method, per_scene in results.items():
            if scene not in per_scene:
                continue
            r = per_scene[scene]
            cells = []
            for k in METRICS:
                cell = _fmt(r.get(k), r.get("std", {}).get(k))
                if has_paper:
                    p = paper[env].get(method, {}).get(k)  # type: ignore[index]
                    cell += f" ({_fmt(p)})"
                cells.append(cell)
            lines.append(f"| {_title(method)} | " + " | ".join(cells) + " |")
        if position is not None and position.get(scene) is not None:
            cells = [_fmt(position[scene][k]) if position[scene].get(k) is not None else ""
                     for k in METRICS]
            lines.append("| position only (no model) | " + " | ".join(cells) + " |")
        if none is not None and none.get(scene) is not None:
            cells = [_fmt(none[scene]) if k == "fa_acc" else "" for k in METRICS]
            lines.append('| always "none" | ' + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


_COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127)]  # RGB


def line_chart(
    x: Sequence[float],
    series: Mapping[str, Sequence[float | None]],
    title: str,
    xlabel: str = "number of action-topics",
    ylabel: str = "%",
    size: tuple[int, int] = (480, 360),
    y_range: tuple[float, float] = (0.0, 100.0),
    colours: Mapping[str, tuple[int, int, int]] | None = None,
) -> np.ndarray:
    """A line chart as an (H, W, 3) uint8 RGB image; None values leave gaps. ``colours`` fixes
    a series' RGB colour (default: a palette in series order)."""
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 50, 20, 30, 45
    pw, ph = w - left - right, h - top - bottom
    xs = np.asarray(x, dtype=float)
    x0, x1 = (float(xs.min()), float(xs.max())) if xs.size else (0.0, 1.0)
    if x1 == x0:
        x0, x1 = x0 - 1, x1 + 1
    y0, y1 = y_range

    def px(xv: float, yv: float) -> tuple[int, int]:
        return (int(round(left + (xv - x0) / (x1 - x0) * pw)),
                int(round(top + ph - (min(max(yv, y0), y1) - y0) / (y1 - y0) * ph)))

    font = cv2.FONT_HERSHEY_SIMPLEX
    black, grey = (0, 0, 0), (220, 220, 220)
    for yt in np.linspace(y0, y1, 6):
        p = px(x0, yt)
        cv2.line(img, (left, p[1]), (left + pw, p[1]), grey, 1)
        cv2.putText(img, f"{yt:.0f}", (5, p[1] + 4), font, 0.4, black, 1, cv2.LINE_AA)
    for xt in xs:
        p = px(xt, y0)
        cv2.line(img, (p[0], top + ph), (p[0], top + ph + 4), black, 1)
        cv2.putText(img, f"{xt:g}", (p[0] - 8, top + ph + 18), font, 0.4, black, 1, cv2.LINE_AA)
    cv2.rectangle(img, (left, top), (left + pw, top + ph), black, 1)
    cv2.putText(img, title, (left, 20), font, 0.55, black, 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, (left + pw // 2 - 70, h - 8), font, 0.45, black, 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, top - 10), font, 0.4, black, 1, cv2.LINE_AA)
    for i, (name, ys) in enumerate(series.items()):
        colour = (colours or {}).get(name, _COLOURS[i % len(_COLOURS)])
        pts = [(xv, yv) for xv, yv in zip(xs, ys, strict=True) if yv is not None]
        for (xa, ya), (xb, yb) in zip(pts[:-1], pts[1:], strict=True):
            cv2.line(img, px(xa, ya), px(xb, yb), colour, 2, cv2.LINE_AA)
        for xv, yv in pts:
            cv2.circle(img, px(xv, yv), 3, colour, -1, cv2.LINE_AA)
        ly = top + 14 + 16 * i
        cv2.line(img, (left + pw - 90, ly - 4), (left + pw - 70, ly - 4), colour, 2)
        cv2.putText(img, name, (left + pw - 65, ly), font, 0.4, black, 1, cv2.LINE_AA)
    return img


def sweep_plots(
    sweep: Mapping[str, Mapping[str, Mapping[int, Mapping[str, Any]]]],
) -> dict[str, np.ndarray]:
    """Images named ``<scene>_segmentation`` (Seg-Acc and Seg-AP, like the paper's Fig. 6) and
    ``<scene>_forgotten`` (FA-Acc and FO-Acc, like Fig. 7), panels side by side, in percent."""
    scenes: list[str] = []
    for per_scene in sweep.values():
        scenes += [s for s in per_scene if s not in scenes]
    colours = {_title(m): _COLOURS[i % len(_COLOURS)] for i, m in enumerate(sweep)}
    out = {}
    for scene in scenes:
        ks = sorted({k for m in sweep.values() for k in m.get(scene, {})})
        for group, keys in (("segmentation", ("seg_acc", "seg_ap")),
                            ("forgotten", ("fa_acc", "fo_acc"))):
            panels = []
            for key in keys:
                series = {}
                for method, per_scene in sweep.items():
                    vals = [per_scene.get(scene, {}).get(k, {}).get(key) for k in ks]
                    if any(v is not None for v in vals):
                        series[_title(method)] = [None if v is None else 100 * v for v in vals]
                panels.append(line_chart(ks, series, f"{scene}: {METRIC_TITLES[key]}",
                                         colours=colours))
            out[f"{scene}_{group}"] = np.concatenate(panels, axis=1)
    return out


def detection_picture(
    query_frame: np.ndarray,
    box: Sequence[float] | None,
    segment_frames: Sequence[np.ndarray],
    height: int = 240,
    caption: str = "",
) -> np.ndarray:
    """The query's last frame with the returned box (green) beside frames of the retrieved
    segment, all scaled to ``height`` pixels: (height, W, 3) uint8 RGB."""

    def fit(img: np.ndarray) -> np.ndarray:
        scale = height / img.shape[0]
        return cv2.resize(np.ascontiguousarray(img), (max(1, round(img.shape[1] * scale)),
                                                      height), interpolation=cv2.INTER_AREA)

    q = fit(query_frame)
    if box is not None and all(math.isfinite(float(v)) for v in box):
        scale = height / query_frame.shape[0]
        x0, y0, x1, y1 = (int(round(float(v) * scale)) for v in box)
        cv2.rectangle(q, (x0, y0), (x1 - 1, y1 - 1), (0, 255, 0), 2)
    tiles = [q] + [fit(f) for f in segment_frames]
    gap = np.full((height, 6, 3), 255, np.uint8)
    row = [tiles[0]]
    for t in tiles[1:]:
        row += [gap, t]
    img = np.concatenate(row, axis=1)
    if caption:
        cv2.putText(img, caption, (8, height - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (255, 255, 0), 1, cv2.LINE_AA)
    return img


def collect_results(root: str | Path) -> list[dict[str, Any]]:
    """Every ``results.json`` under ``root`` (a Hydra multirun folder, or any tree of runs) as
    rows ``{"run", "overrides", "method", "scene", <metrics>, "std", "seeds"}``.

    ``overrides`` is the job's ``.hydra/overrides.yaml`` joined by spaces (empty when absent);
    ``run`` is the run folder relative to ``root``. Rows are sorted by run folder.
    """
    import yaml

    root = Path(root)
    rows = []
    for path in sorted(root.rglob("results.json")):
        run = path.parent
        over = run / ".hydra" / "overrides.yaml"
        overrides = ""
        if over.is_file():
            loaded = yaml.safe_load(over.read_text()) or []
            overrides = " ".join(str(x) for x in loaded)
        try:
            results = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not valid JSON ({exc})") from None
        for method, per_scene in results.items():
            for scene, entry in per_scene.items():
                row = {"run": str(run.relative_to(root)), "overrides": overrides,
                       "method": method, "scene": scene}
                row.update(entry)
                rows.append(row)
    return rows


def results_table(rows: Sequence[Mapping[str, Any]]) -> str:
    """One markdown table of :func:`collect_results` rows (percent, mean ± std)."""
    lines = ["| run | overrides | method | scene | "
             + " | ".join(METRIC_TITLES[k] for k in METRICS) + " | seeds |",
             "|---|---|---|---|" + "---|" * len(METRICS) + "---|"]
    for r in rows:
        cells = [_fmt(r.get(k), (r.get("std") or {}).get(k)) for k in METRICS]
        lines.append(f"| {r['run']} | {r['overrides'] or '-'} | {_title(r['method'])} | "
                     f"{r['scene']} | " + " | ".join(cells) + f" | {r.get('seeds', '')} |")
    return "\n".join(lines) + "\n"


def to_jsonable(obj: Any) -> Any:
    """Nested dicts/lists with numpy scalars made plain and non-finite floats made None."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(float(obj)) else None
    return obj


def write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON (see :func:`to_jsonable`); creates parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_jsonable(obj), indent=2) + "\n")
    return path


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an RGB uint8 image as PNG; creates parent folders."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2BGR)):
        raise OSError(f"{path}: could not write PNG")
    return path
