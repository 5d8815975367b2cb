"""The calibration file: ``calibration.json``, written by ``wbtm-train`` beside ``model.pt`` so
that the watcher needs no labelled data (and no re-calibration) to decide. The one module of
:mod:`wbtm.detection` that touches files.

Format (JSON): ``{"calibration": Calibration.to_dict(), "detect": the DetectSpec settings the
calibration depends on}``; an infinite threshold is written as ``"inf"``.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict
from pathlib import Path

from wbtm._atomic import atomic_write_bytes
from wbtm.detection.calibration import Calibration
from wbtm.detection.spec import DetectSpec

__all__ = ["CALIBRATION_FILE", "CalibrationFileError", "save_calibration", "load_calibration"]

CALIBRATION_FILE = "calibration.json"


class CalibrationFileError(ValueError):
    """A calibration file that cannot be read."""


def save_calibration(path: str | Path, calibration: Calibration, spec: DetectSpec) -> Path:
    """Write ``calibration.json`` (the calibration and the settings it was made with)."""
    return atomic_write_bytes(path, (json.dumps({"calibration": calibration.to_dict(),
                                                 "detect": _settings(spec)}, indent=2)
                                      + "\n").encode())


def _settings(spec: DetectSpec) -> dict:
    """The settings a calibration depends on (not where the object is looked for)."""
    return {k: v for k, v in asdict(spec).items() if k not in ("locate", "time_weight")}


def load_calibration(path: str | Path, spec: DetectSpec) -> Calibration | None:
    """The calibration of ``calibration.json`` when it was made with the same detection settings
    as ``spec``; None (with a warning naming the settings that differ) when not, or when there
    is no such file."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        cal = Calibration.from_dict(data["calibration"])
        stored = data["detect"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CalibrationFileError(f"{path}: not a wbtm calibration file ({exc})") from None
    now = json.loads(json.dumps(_settings(spec)))
    differ = sorted(k for k in now if stored.get(k) != now[k])
    if differ:
        warnings.warn(f"{path}: made with other detection settings ({', '.join(differ)}); "
                      "calibrating again on the training split", RuntimeWarning, stacklevel=2)
        return None
    return cal
