"""``wbtm-watch``: the deployed Watch-Bot. Watch a frame source (``source=replay
source.path=VIDEO`` or a live device), detect forgotten actions with a trained bundle
(``checkpoint=`` a ``wbtm-train`` model with the calibration it stored beside it, ``corpus=``
the scene folder ``wbtm-features`` wrote, optionally ``data_root=`` the dataset it came from, for
class names and the training frames), print
each reminder as a JSON line and point the laser at the object (``runtime.serial_url=ptsim://``
for the rig simulator, a serial port for hardware).

Every JSON line also goes to ``events.jsonl`` in the run directory. Exit status: 0 when the
run ended normally, 2 on a configuration, data, checkpoint or device error, 130 after Ctrl-C,
143 after SIGTERM; the laser is off on every exit path (``wbtm.runtime.trial.run_watch``).
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir, write_summary

__all__ = ["main", "WatchApp"]

log = logging.getLogger(__name__)

HELP = """\
wbtm-watch: the deployed Watch-Bot. Watch a frame source (a replayed recording or a live
Kinect), detect a forgotten action at the end of each activity with a trained model, print each
reminder as a JSON line and point the laser at the object (the simulated rig or real hardware).

Options that matter:
  checkpoint=RUN/SCENE/model.pt   the model wbtm-train saved (required)
  corpus=RUN/corpus/SCENE         the corpus folder of the same run (required)
  source.path=DATA/office/data_HH-MM-SS   the recording to replay (source=replay)
  source=kinect_bridge source._target_=my.Source   a live frame source (docs/hardware.md)
  data_root=DATA                  the dataset: class names, training frames (default: the
                                  dataset a replayed recording sits in)
  runtime=sim                     the whole rig simulated (runtime.serial_url=ptsim://)
  runtime.serial_url=/dev/ttyACM0 runtime=maestro   real hardware (ASCII firmware or Maestro)
  threshold=X                     a fixed claim threshold instead of the calibrated one
  detect.*                        detection settings, as wbtm-eval's (conf/detect)
  device=cpu|cuda

Example:
  wbtm-watch source.path=data/small/office/data_10-56-19 runtime=sim \\
    checkpoint=runs/office/office/model.pt corpus=runs/office/corpus/office

Every JSON line also goes to events.jsonl in the run directory. Exit status 0, 2 on a
configuration, data, checkpoint or device error, 130 after Ctrl-C, 143 after SIGTERM; the laser
is off on every exit path."""


@dataclass
class WatchApp:
    """``threshold``: a fixed claim threshold (null: the calibration ``wbtm-train`` stored beside
    the checkpoint, else calibrated on the training split without labels);
    ``remind_without_box``: also report a forgotten action whose object was not found (nothing
    is pointed at then)."""

    runtime: Any = None
    source: Any = None
    detect: Any = None
    checkpoint: str = ""
    corpus: str = ""
    data_root: str = ""
    threshold: float | None = None
    device: str = "cpu"
    remind_without_box: bool = False


class _Tee:
    def __init__(self, *streams) -> None:
        self.streams = streams

    def write(self, s: str) -> int:
        for st in self.streams:
            st.write(s)
        return len(s)

    def flush(self) -> None:
        for st in self.streams:
            st.flush()


def _data_root(cfg: Any, source: Any) -> Path | None:
    """``data_root``, else the dataset a replayed recording sits in (``<root>/<scene folder>/
    <name>`` with a split file): class names and the training videos' frames."""
    if cfg.data_root:
        return Path(cfg.data_root).expanduser()
    path = getattr(source, "path", None)
    if path is not None:
        root = Path(path).expanduser().resolve().parent.parent
        if any(root.glob("*_split.mat")):
            return root
    return None


def _camera(root: Path | None, source: Any) -> Any:
    """The Kinect calibration of the frames: a replayed recording's own (``load_video`` takes
    its dataset's), else the dataset's, else None (the published calibration)."""
    video = getattr(source, "video", None)
    if video is not None:
        return video.camera
    if root is not None:
        from wbtm.data import open_dataset

        return open_dataset(root).camera
    return None


@hydra_app("watch", WatchApp, HELP)
def main(cfg) -> int:
    from omegaconf import OmegaConf

    from wbtm.config import ConfigError, check_device, to_spec
    from wbtm.detection.calibration import threshold_for_json
    from wbtm.detection.spec import DetectSpec
    from wbtm.models.base import CorpusMismatchError
    from wbtm.runtime.errors import Terminated
    from wbtm.runtime.spec import RuntimeSpec
    from wbtm.runtime.watch import INF_THRESHOLD_HINT

    for key in ("checkpoint", "corpus"):
        if not cfg[key]:
            raise ConfigError(f"{key}: expected a path (checkpoint=model.pt corpus=CORPUS_DIR), "
                              "found nothing")
    runtime = to_spec(cfg.runtime, RuntimeSpec, "runtime")
    spec = to_spec(cfg.detect, DetectSpec, "detect")
    check_device(cfg.device, "device")
    try:
        runtime.validate()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    checkpoint, corpus = Path(cfg.checkpoint).expanduser(), Path(cfg.corpus).expanduser()
    status, detector, report = 0, None, None
    try:
        from wbtm.runtime.detector import ModelDetector
        from wbtm.runtime.sources import make_source
        from wbtm.runtime.trial import run_watch

        try:
            source = make_source(cfg.source)
        except (ValueError, TypeError) as exc:
            raise ConfigError(str(exc)) from None
        root = _data_root(cfg, source)
        camera = _camera(root, source)
        try:
            detector = ModelDetector.from_paths(
                checkpoint, corpus, root, spec=spec, threshold=cfg.threshold, camera=camera,
                device=cfg.device, remind_without_box=bool(cfg.remind_without_box))
        except CorpusMismatchError as exc:
            raise ConfigError(f"checkpoint={checkpoint} and corpus={corpus} do not belong "
                              f"together: {exc}; a run's corpus is <run>/corpus/<scene>") from None
        cal = detector.calibration
        log.info("claim threshold %s (%s)", cal.threshold, {
            "given": "given",
            "pseudo": f"calibrated on {cal.n_positive} pseudo-forgotten and {cal.n_negative} "
                      "untouched training videos",
            "labelled": "chosen on the training videos with a labelled forgotten action",
            "none": "nothing to calibrate on: claims whenever there is a candidate"}[cal.rule])
        if cal.threshold == math.inf:
            log.warning(INF_THRESHOLD_HINT)
        with open(output_dir() / "events.jsonl", "w") as events:
            report = run_watch(runtime, source, detector, out=_Tee(sys.stdout, events),
                               camera=camera)
    except KeyboardInterrupt:
        log.warning("wbtm-watch: interrupted (Ctrl-C); laser off")
        status = 130
    except Terminated:
        log.warning("wbtm-watch: terminated (SIGTERM); laser off")
        status = 143
    figures = {} if report is None else {
        "frames": report.n_frames, "activities": len(report.activities),
        "reminders": [{"class": r.class_name, "object": r.object_name, "frame": r.frame_index}
                      for r in report.reminders],
        "pointing_success": [p.success for p in report.pointing]}
    write_summary(status={0: "ok", 130: "interrupted", 143: "terminated"}[status],
                  checkpoint=str(checkpoint.resolve()), corpus=str(corpus.resolve()),
                  source=OmegaConf.to_container(cfg.source),
                  threshold=threshold_for_json(None if detector is None
                                               else detector.calibration.threshold),
                  **figures, outputs={"events": str(output_dir() / "events.jsonl")})
    return status


if __name__ == "__main__":
    main()
