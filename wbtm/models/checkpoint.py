"""Checkpoints: a versioned file of named tensors plus JSON metadata, written atomically.

The file is a ``torch.save`` of ``{"format": str, "version": int, "meta": str (JSON),
"tensors": {name: Tensor}}`` and is read back with ``torch.load(weights_only=True)``, so loading
never executes pickled code. This module knows nothing about any model: callers put their spec
and counters in ``meta`` and their state in ``tensors``, and check compatibility themselves with
:func:`require_compatible`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch

from wbtm._atomic import atomic_write

__all__ = ["CheckpointError", "FORMAT", "VERSION", "save_checkpoint", "load_checkpoint",
           "require_compatible"]

FORMAT = "wbtm-checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint file is missing, corrupt, of another format or version, or incompatible."""


def save_checkpoint(path: str | os.PathLike, tensors: dict[str, torch.Tensor],
                    meta: dict[str, Any]) -> Path:
    """Write ``tensors`` (moved to CPU) and JSON-serialisable ``meta`` to ``path`` atomically.

    The data goes to a temporary file in the same folder, is flushed to disk, then renamed over
    ``path``: a crash leaves either the old checkpoint or the new one, never half a file.
    """
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "meta": json.dumps(meta, sort_keys=True),
        "tensors": {k: v.detach().to("cpu").contiguous() for k, v in tensors.items()},
    }
    return atomic_write(path, lambda fh: torch.save(payload, fh), fsync=True)


def load_checkpoint(path: str | os.PathLike,
                    map_location: str | torch.device = "cpu"
                    ) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read a checkpoint written by :func:`save_checkpoint`; returns ``(tensors, meta)``."""
    path = Path(path)
    if path.is_dir():
        hint = " (pass the model.pt inside it)" if (path / "model.pt").is_file() else ""
        raise CheckpointError(f"{path}: a folder, expected a checkpoint file{hint}")
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as exc:  # corrupt, truncated, or a pickle that is not plain data
        raise CheckpointError(f"{path}: not a readable wbtm checkpoint ({_why(exc)}); use a "
                              "model.pt written by wbtm-train") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a wbtm checkpoint (format field missing or wrong)")
    if payload.get("version") != VERSION:
        raise CheckpointError(f"{path}: checkpoint version {payload.get('version')!r}, "
                              f"this wbtm reads version {VERSION}")
    return dict(payload["tensors"]), json.loads(payload["meta"])


def _why(exc: Exception) -> str:
    """What a failed ``torch.load`` means, in a few words. torch's own message is not passed on:
    it advises loading with ``weights_only=False``, which would run any code the file holds."""
    import pickle
    import re

    text = str(exc)
    found = re.search(r"Unsupported global: GLOBAL ([\w.]+)", text)
    if found:
        return f"it holds a pickled {found.group(1)}, wbtm writes only tensors and JSON"
    if isinstance(exc, pickle.UnpicklingError) or "zip archive" in text:
        return "the file is corrupt, truncated or of another format"
    return type(exc).__name__


def require_compatible(path: str | os.PathLike, found: dict[str, Any],
                       expected: dict[str, Any]) -> None:
    """Raise :class:`CheckpointError` naming every key where ``found`` differs from ``expected``."""
    diffs = [f"{k}: checkpoint has {found.get(k)!r}, config asks for {v!r}"
             for k, v in expected.items() if found.get(k) != v]
    if diffs:
        raise CheckpointError(f"{path}: checkpoint was made with another configuration; "
                              + "; ".join(diffs))
