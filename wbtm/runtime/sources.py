"""Frame sources: one :class:`FrameSource` protocol yielding timestamped :class:`Frame` objects.

Built in: :class:`ReplaySource`, a recording in the Watch-n-Patch layout read through
``wbtm.data.load_video`` (as fast as possible, or in real time dropping frames the consumer is
too slow for, like a live sensor). Live devices plug in through :func:`make_source`: any class
named by a Hydra ``_target_`` that yields :class:`Frame` objects, imported only when built.

A Kinect v2 bridge (e.g. pylibfreenect2 for colour + registered depth, plus a skeleton provider:
the Windows SDK streamed over a socket or a 3D pose estimator) is a class with ``__iter__``
yielding ``Frame(index, time, color, depth, bodies, body_tracked)`` and ``close()``; configure it
with ``_target_: my_package.KinectV2Source`` and its keyword arguments. Without skeletons,
``bodies`` is all NaN and ``body_tracked`` all False (the watcher then sees nobody).

This module must not run models or touch the pan/tilt device.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Frame", "FrameSource", "ReplaySource", "make_source"]


@dataclass(frozen=True, eq=False)
class Frame:
    """One sensor frame.

    Attributes
    ----------
    index : frame number in the source, from 0
    time : seconds since the source's first frame (sensor time)
    color : (H, W, 3) uint8 RGB or None
    depth : (H, W) uint16 millimetres or None
    bodies : (6, 25, 3) float32 camera-space metres, NaN where untracked
    body_tracked : (6,) bool
    """

    index: int
    time: float
    color: np.ndarray | None
    depth: np.ndarray | None
    bodies: np.ndarray
    body_tracked: np.ndarray

    @property
    def person_present(self) -> bool:
        return bool(np.any(self.body_tracked))


@runtime_checkable
class FrameSource(Protocol):
    """Iterating yields :class:`Frame` objects in time order; ``close()`` releases the device."""

    def __iter__(self) -> Iterator[Frame]: ...

    def close(self) -> None: ...


class ReplaySource:
    """Replay a recording (``data_HH-MM-SS`` folder, or a loaded ``Video``).

    Parameters
    ----------
    path : recording folder, read with ``wbtm.data.load_video`` when iteration starts
    realtime : pace frames at ``fps * speed``; late frames are dropped when ``drop_late``
    images : read colour and depth frames (False: skeletons only, much faster)
    start, stop : frame range [start, stop); stop None = to the end
    """

    def __init__(self, path: str | Path | None = None, *, video: Any = None,
                 realtime: bool = False, fps: float = 30.0, speed: float = 1.0,
                 drop_late: bool = True, images: bool = True, start: int = 0,
                 stop: int | None = None, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if (path is None) == (video is None):
            raise ValueError("ReplaySource: give exactly one of path= or video=")
        if not fps > 0 or not speed > 0:
            raise ValueError(f"ReplaySource: fps and speed must be > 0, found {fps}, {speed}")
        self.path = None if path is None else Path(path)
        self._video = video
        self.realtime, self.fps, self.speed, self.drop_late = realtime, fps, speed, drop_late
        self.images, self.start, self.stop = images, int(start), stop
        self._clock, self._sleep = clock, sleep
        self.dropped = 0

    @property
    def video(self):
        if self._video is None:
            from wbtm.data import load_video

            self._video = load_video(self.path)
        return self._video

    def __iter__(self) -> Iterator[Frame]:
        v = self.video
        n = v.num_frames if self.stop is None else min(self.stop, v.num_frames)
        period = 1.0 / (self.fps * self.speed)
        t0 = self._clock()
        i = self.start
        while i < n:
            if self.realtime:
                due = t0 + (i - self.start) * period
                now = self._clock()
                if now < due:
                    self._sleep(due - now)
                elif self.drop_late and now - due >= period:
                    skip = min(int((now - due) / period), n - 1 - i)
                    self.dropped += skip
                    i += skip
            color = v.rgb(i) if self.images else None
            depth = v.depth(i) if self.images else None
            yield Frame(i, (i - self.start) / self.fps, color, depth, v.bodies[i],
                        v.body_tracked[i])
            i += 1

    def close(self) -> None:
        pass


def make_source(cfg: Mapping[str, Any] | Any) -> FrameSource:
    """Build the source a config names by ``_target_`` (imported now, not before).

    ``cfg`` is a mapping or DictConfig like ``{"_target_": "wbtm.runtime.sources.ReplaySource",
    "path": "...", "realtime": true}``.
    """
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    target = cfg.get("_target_") if hasattr(cfg, "get") else None
    if not target:
        raise ValueError(f"source: expected a config with a _target_ (e.g. "
                         f"wbtm.runtime.sources.ReplaySource), found {cfg!r}")
    if not OmegaConf.is_config(cfg):
        cfg = OmegaConf.create(dict(cfg))
    try:
        src = instantiate(cfg, _convert_="all")
    except Exception as e:
        # Hydra's lines name the problem; its advice about HYDRA_FULL_ERROR is not ours
        why = " ".join(line.strip() for line in str(e).splitlines()
                       if line.strip() and not line.startswith("full_key:"))
        why = why.replace(", set env var HYDRA_FULL_ERROR=1 to see chained exception.", "")
        raise ValueError(f"source._target_={target}: cannot build it: {why}") from e
    if not isinstance(src, FrameSource):
        raise TypeError(f"source._target_={target}: built a {type(src).__name__}, which has "
                        "no __iter__/close (expected a FrameSource)")
    return src
