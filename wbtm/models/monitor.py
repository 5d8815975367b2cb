"""The training monitor: sweep history, console progress bar and TensorBoard, in one object.

Estimators call :meth:`TrainingMonitor.record` once per sweep (or EM iteration) with scalars,
and optionally :meth:`image`, :meth:`text` and :meth:`hparams`. The monitor owns the
``SummaryWriter``; kernels never log. With ``log_dir=None`` nothing is written to disk, which is
what tests use.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["TrainingMonitor"]


class TrainingMonitor:
    """History of per-step scalars, a tqdm bar and an optional TensorBoard writer."""

    def __init__(self, log_dir: str | Path | None = None, total: int | None = None,
                 desc: str = "sweeps", progress: bool = True, start: int = 0) -> None:
        self.log_dir = None if log_dir is None else Path(log_dir)
        self.total = total
        self.desc = desc
        self.progress = progress
        self.start = start
        self.history: list[dict[str, float]] = []
        self._writer = None
        self._bar = None

    def child(self, name: str, start: int = 0) -> TrainingMonitor:
        """A monitor of one part of the run (a chain): TensorBoard under ``log_dir/name``, its
        own bar; the caller closes it."""
        return TrainingMonitor(None if self.log_dir is None else self.log_dir / name,
                               total=self.total, desc=f"{self.desc} {name}",
                               progress=self.progress, start=start)

    def _ensure(self, bar: bool = True) -> None:
        if self.log_dir is not None and self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(log_dir=str(self.log_dir))
        if bar and self.progress and self._bar is None:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=self.total, initial=self.start, desc=self.desc,
                             dynamic_ncols=True, leave=False)

    def record(self, step: int, scalars: dict[str, float]) -> None:
        """Log scalars (tags like ``loglik/joint``) for ``step`` and advance the bar."""
        self._ensure()
        row = {"step": float(step), **{k: float(v) for k, v in scalars.items()}}
        self.history.append(row)
        if self._writer is not None:
            for k, v in scalars.items():
                self._writer.add_scalar(k, float(v), step)
        if self._bar is not None:
            self._bar.update(1)
            shown = {k.split("/")[-1]: f"{v:.4g}" for k, v in list(scalars.items())[:3]}
            self._bar.set_postfix(shown, refresh=False)

    def image(self, tag: str, array: np.ndarray, step: int) -> None:
        """Log a (H, W) array as a heat-map image, scaled to [0, 1] by its own range."""
        self._ensure(bar=False)
        if self._writer is None:
            return
        a = np.asarray(array, dtype=np.float64)
        lo, hi = np.nanmin(a), np.nanmax(a)
        a = np.zeros_like(a) if not hi > lo else (a - lo) / (hi - lo)
        self._writer.add_image(tag, np.nan_to_num(a)[None], step, dataformats="CHW")

    def text(self, tag: str, text: str, step: int) -> None:
        self._ensure(bar=False)
        if self._writer is not None:
            self._writer.add_text(tag, text, step)

    def hparams(self, hparams: dict[str, Any], metrics: dict[str, float]) -> None:
        """Log the run's hyperparameters with its final scores (TensorBoard's HPARAMS tab)."""
        self._ensure(bar=False)
        if self._writer is not None:
            clean = {k: (v if isinstance(v, (int, float, str, bool)) else str(v))
                     for k, v in hparams.items()}
            self._writer.add_hparams(clean, {f"hparam/{k}": float(v) for k, v in metrics.items()},
                                     run_name=".")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._writer is not None:
            self._writer.flush()
            self._writer.close()
            self._writer = None
