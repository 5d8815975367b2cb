"""``wbtm-watch``: the deployed Watch-Bot. Watch a frame source (``source=replay
source.path=VIDEO`` or a live device), detect forgotten actions with a trained bundle
(``checkpoint=`` a ``wbtm-train`` model, ``corpus=`` the scene folder ``wbtm-features`` wrote,
optionally ``data_root=`` the dataset it came from, for the threshold and class names), print
each reminder as a JSON line and point the laser at the object (``runtime.serial_url=ptsim://``
for the rig simulator, a serial port for hardware).

Every JSON line also goes to ``events.jsonl`` in the run directory. Exit status: 0 when the
run ended normally, 2 on a configuration, data, checkpoint or device error, 130 after Ctrl-C,
143 after SIGTERM; the laser is off on every exit path (``wbtm.runtime.trial.run_watch``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wbtm.cli._app import hydra_app, output_dir

__all__ = ["main", "WatchApp"]


@dataclass
class WatchApp:
    """``threshold``: a fixed forget_score threshold (null: chosen on the training split's
    forgotten videos, which needs ``data_root``, by default the dataset a replayed recording
    sits in); ``remind_without_box``: also report a forgotten action whose object was not
    found (nothing is pointed at then)."""

    runtime: Any = None
    source: Any = None
    eval: Any = None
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
    <name>`` with a split file): its training split calibrates the threshold."""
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


@hydra_app("watch", WatchApp)
def main(cfg) -> int:
    from wbtm.config import ConfigError, to_spec
    from wbtm.eval.spec import EvalSpec
    from wbtm.runtime.errors import Terminated
    from wbtm.runtime.spec import RuntimeSpec

    for key in ("checkpoint", "corpus"):
        if not cfg[key]:
            raise ConfigError(f"{key}: expected a path (checkpoint=model.pt corpus=CORPUS_DIR), "
                              "found nothing")
    runtime = to_spec(cfg.runtime, RuntimeSpec, "runtime")
    spec = to_spec(cfg.eval, EvalSpec, "eval")
    try:
        runtime.validate()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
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
        detector = ModelDetector.from_paths(
            Path(cfg.checkpoint).expanduser(), Path(cfg.corpus).expanduser(), root, spec=spec,
            threshold=cfg.threshold, camera=camera, device=cfg.device,
            remind_without_box=bool(cfg.remind_without_box))
        with open(output_dir() / "events.jsonl", "w") as log:
            run_watch(runtime, source, detector, out=_Tee(sys.stdout, log), camera=camera)
    except KeyboardInterrupt:
        print("wbtm-watch: interrupted (Ctrl-C); laser off", file=sys.stderr)
        return 130
    except Terminated:
        print("wbtm-watch: terminated (SIGTERM); laser off", file=sys.stderr)
        return 143
    return 0


if __name__ == "__main__":
    main()
