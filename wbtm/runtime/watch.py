"""The watch loop: frames in as they arrive, end of activity -> detector -> reminder + pointing.

An activity starts when a person is tracked and moving; it ends when the person leaves the view
for ``leave_s``, stays still for ``idle_s``, or the source ends. Then the injected
:class:`Detector` (fed every frame, incrementally) is asked for a :class:`Reminder`; a reminder
is written as one JSON line and handed to the pointer (e.g. :class:`LaserPointer`), whose result
is a second JSON line. Everything model-specific lives behind ``Detector``.

This module must not load models, encode bytes or open ports.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from typing import IO, Protocol, runtime_checkable

import numpy as np

from wbtm.detection.calibration import threshold_for_json
from wbtm.runtime.pointing import Camera, PointingResult, PointingSpec, point_at
from wbtm.runtime.safety import SafePanTilt
from wbtm.runtime.sources import Frame

__all__ = ["Detector", "Reminder", "WatchSpec", "WatchReport", "ActivityEnd", "watch",
           "LaserPointer", "INF_THRESHOLD_HINT"]


@dataclass(frozen=True)
class Reminder:
    """A detected forgotten action: class (id 1-based as in the class table, and name), the
    related object's name and colour-image box ``(x0, y0, x1, y1)`` in the last frame's pixels,
    the detector's score, and the frame/time it refers to (filled in by :func:`watch`)."""

    class_id: int
    class_name: str
    object_name: str
    box: tuple[float, float, float, float]
    score: float
    frame_index: int = -1
    time: float = math.nan

    def to_json(self) -> str:
        d = asdict(self)
        d["box"] = [round(float(c), 2) for c in self.box]
        return json.dumps({"event": "reminder", **d}, allow_nan=True)


@runtime_checkable
class Detector(Protocol):
    """What the watcher needs from the model side.

    ``feed(frame)`` is called for every frame (features/inference incrementally);
    ``detect()`` at the end of an activity returns a :class:`Reminder` or None. If the object
    has a ``reset()`` method it is called after each activity.
    """

    def feed(self, frame: Frame) -> None: ...

    def detect(self) -> Reminder | None: ...


@dataclass(frozen=True)
class WatchSpec:
    """Config group ``runtime.watch``: seconds are sensor time (``Frame.time``).

    A person is still when the median speed of their tracked joints is below
    ``idle_speed_m_s``; activities shorter than ``min_activity_s`` are ignored.
    """

    leave_s: float = 1.0
    idle_s: float = 5.0
    idle_speed_m_s: float = 0.05
    min_activity_s: float = 2.0
    point: bool = True
    hold_s: float = 5.0

    def validate(self) -> WatchSpec:
        for name in ("leave_s", "idle_s", "idle_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"runtime.watch.{name}: expected > 0, found "
                                 f"{getattr(self, name)!r}")
        if self.min_activity_s < 0 or self.hold_s < 0:
            raise ValueError("runtime.watch.min_activity_s and hold_s must be >= 0")
        return self


@dataclass(frozen=True)
class ActivityEnd:
    start_time: float
    end_time: float
    frame_index: int
    reason: str  # "left", "idle", "end_of_stream"


@dataclass
class WatchReport:
    """What a :func:`watch` run did: frames, wall time, activities, reminders, pointing
    results, and per reminder the seconds from activity end to detection and to laser on."""

    n_frames: int = 0
    wall_s: float = 0.0
    activities: list[ActivityEnd] = field(default_factory=list)
    reminders: list[Reminder] = field(default_factory=list)
    pointing: list[PointingResult] = field(default_factory=list)
    detect_latency_s: list[float] = field(default_factory=list)
    pointing_latency_s: list[float] = field(default_factory=list)

    @property
    def fps(self) -> float:
        return self.n_frames / self.wall_s if self.wall_s > 0 else math.inf


def _speed(prev: Frame | None, cur: Frame) -> float:
    """Median joint speed (m/s) of the person tracked in both frames; inf if unknown."""
    if prev is None or cur.time <= prev.time:
        return math.inf
    both = np.asarray(prev.body_tracked) & np.asarray(cur.body_tracked)
    if not both.any():
        return math.inf
    slot = int(np.argmax(both))
    d = np.linalg.norm(cur.bodies[slot] - prev.bodies[slot], axis=-1)
    d = d[np.isfinite(d)]
    if len(d) == 0:
        return math.inf
    return float(np.median(d)) / (cur.time - prev.time)


INF_THRESHOLD_HINT = ("the claim threshold is inf, so no forgotten action is ever claimed (the "
                      "calibration found none worth claiming on the training videos); pass "
                      "threshold=<value> to force one")
"""Said wherever the calibrated threshold is +inf (the watcher then never reminds)."""


def _no_reminder(detection, f: Frame) -> dict:
    """The ``no_reminder`` event of an activity that ended without one: why (Algorithm 1's
    ``reason``, or ``no_object_box`` for a claim with nothing to point at), the best candidate's
    class and score and the threshold (null where unknown; ``"inf"`` / ``"-inf"`` where
    infinite, with :data:`INF_THRESHOLD_HINT` as ``hint`` where +inf is why nothing was
    claimed)."""
    event = {"event": "no_reminder", "reason": "unknown", "class_id": None, "score": None,
             "threshold": None, "frame_index": f.index, "time": f.time}
    if detection is not None:
        d = detection.to_dict()  # non-finite scores already null
        event.update(reason="no_object_box" if d["forgotten"] else d["reason"],
                     class_id=d["action_class"], score=d["score"],
                     threshold=threshold_for_json(detection.threshold))
        if event["threshold"] == "inf" and event["reason"] == "below_threshold":
            event["hint"] = INF_THRESHOLD_HINT
    return event


def watch(source: Iterable[Frame], detector: Detector, spec: WatchSpec = WatchSpec(),
          pointer: Callable[[Reminder, Frame], PointingResult] | None = None,
          out: IO[str] | None = None, on_frame: Iterable[Callable[[Frame], None]] = (),
          clock: Callable[[], float] = time.monotonic, max_frames: int | None = None
          ) -> WatchReport:
    """Watch ``source`` until it ends (or ``max_frames``); returns a :class:`WatchReport`.

    Reminders and pointing results are written to ``out`` (default stdout) as JSON lines; an
    activity that ends without a reminder writes a ``no_reminder`` line saying why (from the
    detector's ``last_detection`` when it has one).
    Pointing runs on a worker thread while frames keep flowing (one pointing at a time; the run
    waits for the last one), so ``on_frame`` callbacks, which see every frame first (e.g.
    ``SafePanTilt.update_bodies``), keep the interlock's heads fresh during pointing. An
    exception in the pointer is re-raised here.
    """
    spec.validate()
    out = out if out is not None else sys.stdout
    report = WatchReport()
    t_wall = clock()
    active = False
    start = last_seen = 0.0
    still_since: float | None = None
    prev: Frame | None = None
    frame: Frame | None = None
    callbacks = tuple(on_frame)
    workers: list[threading.Thread] = []
    out_lock = threading.Lock()
    errors: list[BaseException] = []

    def point(rem: Reminder, f: Frame, t_end: float) -> None:
        # runs beside the frame loop, so on_frame keeps the interlock's heads fresh
        try:
            res = pointer(rem, f)
        except BaseException as e:  # noqa: BLE001 - re-raised in the watch thread
            errors.append(e)
            return
        with out_lock:
            report.pointing.append(res)
            report.pointing_latency_s.append(clock() - t_end)
            out.write(json.dumps({
                "event": "pointing", "status": res.status, "success": res.success,
                "steps": len(res.steps), "seconds": round(res.seconds, 4),
                "frame_index": f.index, "message": res.message}) + "\n")
            out.flush()

    def join_pointing() -> None:
        while workers:
            workers.pop(0).join()
        if errors:
            raise errors.pop(0)

    def end(reason: str, f: Frame) -> None:
        nonlocal active, still_since
        active, still_since = False, None
        t_end = clock()
        report.activities.append(ActivityEnd(start, f.time, f.index, reason))
        if f.time - start >= spec.min_activity_s:
            rem = detector.detect()
            if rem is None:
                why = _no_reminder(getattr(detector, "last_detection", None), f)
                with out_lock:
                    out.write(json.dumps(why) + "\n")
                    out.flush()
            if rem is not None:
                rem = Reminder(rem.class_id, rem.class_name, rem.object_name,
                               tuple(float(c) for c in rem.box), float(rem.score), f.index,
                               f.time)
                report.reminders.append(rem)
                report.detect_latency_s.append(clock() - t_end)
                with out_lock:
                    out.write(rem.to_json() + "\n")
                    out.flush()
                if pointer is not None and spec.point:
                    join_pointing()
                    worker = threading.Thread(target=point, args=(rem, f, t_end),
                                              name="wbtm-pointing", daemon=True)
                    workers.append(worker)
                    worker.start()
        reset = getattr(detector, "reset", None)
        if callable(reset):
            reset()

    try:
        for frame in source:
            for cb in callbacks:
                cb(frame)
            detector.feed(frame)
            report.n_frames += 1
            t = frame.time
            if frame.person_present:
                speed = _speed(prev, frame)
                moving = speed >= spec.idle_speed_m_s
                if not active and moving:
                    active, start, still_since = True, t, None
                last_seen = t
                if active:
                    if moving:
                        still_since = None
                    elif still_since is None:
                        still_since = t
                    if still_since is not None and t - still_since >= spec.idle_s:
                        end("idle", frame)
            elif active and t - last_seen >= spec.leave_s:
                end("left", frame)
            prev = frame
            if errors:
                join_pointing()
            if max_frames is not None and report.n_frames >= max_frames:
                break
        if active and frame is not None:
            end("end_of_stream", frame)
        join_pointing()
    except BaseException:
        abort = getattr(pointer, "abort", None)
        if callable(abort):
            abort()
        for w in workers:  # bounded: the aborted pointer stops at its next step
            w.join(timeout=2.0)
        raise
    finally:
        report.wall_s = clock() - t_wall
        close = getattr(source, "close", None)
        if callable(close):
            close()
    return report


class LaserPointer:
    """``pointer(reminder, frame)`` for :func:`watch`: point a :class:`SafePanTilt` at the
    reminder's box using ``frame.color`` as the Kinect reference, then leave the laser on for
    ``hold_s`` (a timer switches it off; the safety layer's limits still apply)."""

    def __init__(self, device: SafePanTilt, camera: Camera, spec: PointingSpec | None = None,
                 hold_s: float = 5.0) -> None:
        self.device, self.camera, self.hold_s = device, camera, float(hold_s)
        self.spec = spec or PointingSpec()
        self._timer: threading.Timer | None = None
        self._abort = threading.Event()

    def __call__(self, reminder: Reminder, frame: Frame) -> PointingResult:
        if frame.color is None:
            return PointingResult("no_reference", (), 0.0,
                                  message="the frame has no colour image to point from")
        self.cancel()
        self.device.update_bodies(frame.bodies)
        res = point_at(self.device, self.camera, frame.color, reminder.box, self.spec,
                       cancel=self._abort.is_set)
        if res.success and self.hold_s > 0:
            self._timer = threading.Timer(self.hold_s, self._off)
            self._timer.daemon = True
            self._timer.start()
        return res

    def _off(self) -> None:
        try:
            self.device.laser(False)
        except Exception:  # noqa: BLE001 - the driver switched it off or the device is gone
            pass

    def abort(self) -> None:
        """Stop a pointing in progress and lock the laser out (the watch loop is dying)."""
        self._abort.set()
        self.cancel()
        self.device.lockout("watch loop aborted")

    def cancel(self) -> None:
        """Cancel the pending hold timer (the laser stays as it is)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None
