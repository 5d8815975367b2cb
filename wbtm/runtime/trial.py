"""Pointing trials in the rig simulator and the runtime assembly used by ``wbtm-watch``.

:func:`run_pointing_trial` is one trial of the paper's robotic experiment (Table II, Succ-Rate):
a rig simulator over a scene, the real drivers through ``ptsim://``, the safety layer, and the
pointing loop; success means the simulated beam hits the target object. :func:`open_runtime`
builds the device, safety layer, camera and pointer from a :class:`RuntimeSpec`.

This module must not load models or recordings.
"""

from __future__ import annotations

import itertools
import json
import statistics
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np

from wbtm.data.camera import KinectCamera
from wbtm.runtime.devices import DeviceSpec, open_pantilt
from wbtm.runtime.pointing import OpenCVCamera, PointingResult, PointingSpec, point_at
from wbtm.runtime.safety import SafePanTilt, SafetySpec, heads_from_bodies, laser_guard
from wbtm.runtime.sim import (
    RigSim,
    Scene,
    SimCamera,
    SimSpec,
    get_rig,
    register_rig,
    scene_from_frame,
    synthetic_scene,
    unregister_rig,
)
from wbtm.runtime.sources import Frame, FrameSource
from wbtm.runtime.spec import RuntimeSpec
from wbtm.runtime.watch import Detector, LaserPointer, Reminder, WatchReport, watch

__all__ = ["TrialResult", "run_pointing_trial", "trial_from_video", "Runtime", "open_runtime",
           "run_watch", "summarise_trials"]

_counter = itertools.count()


@dataclass(frozen=True)
class TrialResult:
    """One trial: ``success`` = the beam ends on the target object (ground truth from the
    simulator), plus the pointing loop's own verdict and cost."""

    success: bool
    status: str
    steps: int
    seconds: float
    target: str
    hit: str
    start_pose: tuple[float, float]
    pointing: PointingResult
    camera_seconds: float = 0.0  # of ``seconds``, the time spent rendering camera frames


def run_pointing_trial(scene: Scene | None = None, target: str | None = None,
                       box: tuple[float, float, float, float] | None = None,
                       reference: np.ndarray | None = None, seed: int = 0,
                       start_pose: tuple[float, float] | None = None,
                       start_range_deg: float = 8.0, protocol: str = "ascii",
                       pointing: PointingSpec | None = None,
                       safety: SafetySpec | None = None, sim: SimSpec | None = None,
                       heads: np.ndarray | None = None) -> TrialResult:
    """Point at ``target`` in a simulated rig and report whether the laser lands on it.

    Parameters
    ----------
    scene : what the rig sees (default ``synthetic_scene(seed)``; for a recording use
        ``scene_from_frame(last_rgb, last_depth, object_boxes)``)
    target : ground-truth object name (default: object ``seed % n`` of the scene)
    box : the box to point at, in ``reference`` pixels (default: the target's true box). Give
        the detector's box here to score detection + pointing together.
    reference : the Kinect colour frame the box refers to (default ``scene.image``)
    start_pose : initial pan/tilt (default uniform in +-``start_range_deg`` from ``seed``)
    protocol : ``"ascii"`` or ``"maestro"``, both through ``ptsim://``
    heads : (N, 3) heads in the colour frame for the interlock (default none)
    """
    pointing = pointing or PointingSpec()
    safety = safety or SafetySpec()
    sim = sim or SimSpec()
    rng = np.random.default_rng(seed)
    scene = scene if scene is not None else synthetic_scene(seed, sim.scene_width, sim.n_objects)
    target = target if target is not None else scene.names[seed % len(scene.names)]
    if target not in scene.names:
        raise ValueError(f"target: {target!r} is not in the scene ({scene.names})")
    if box is None:
        box = scene.box(target)
        if reference is not None:
            raise ValueError("reference given without box: give the box in its pixels")
    reference = scene.image if reference is None else reference
    if start_pose is None:
        start_pose = tuple(float(x) for x in rng.uniform(-start_range_deg, start_range_deg, 2))
    rig = RigSim(scene, sim.geometry, sim.camera, sim.servo, sim.watchdog_ms / 1000.0, seed)
    name = f"trial{next(_counter)}"
    register_rig(name, rig)
    try:
        dev = open_pantilt(DeviceSpec(serial_url=f"ptsim://{name}", protocol=protocol))
        with SafePanTilt(dev, safety) as safe:
            if heads is not None:
                safe.update_heads(heads)
            safe.move_to(*start_pose)
            t_end = time.monotonic() + 2.0
            while rig.reported_position()[2] and time.monotonic() < t_end:
                time.sleep(0.005)
            camera = _TimedCamera(SimCamera(rig))
            res = point_at(safe, camera, reference, box, pointing)
            _, label = rig.laser_hit()
            hit = scene.names[label - 1] if label > 0 else ""
            success = res.success and hit == target
    finally:
        unregister_rig(name)
    return TrialResult(success, res.status, len(res.steps), res.seconds, target, hit,
                       start_pose, res, camera.seconds)


class _TimedCamera:
    def __init__(self, camera) -> None:
        self.camera, self.seconds = camera, 0.0

    def grab(self) -> np.ndarray:
        t = time.perf_counter()
        try:
            return self.camera.grab()
        finally:
            self.seconds += time.perf_counter() - t


def trial_from_video(video, box: tuple[float, float, float, float] | None = None,
                     target: str | None = None, seed: int = 0, frame: int = -1,
                     use_heads: bool = True, **kwargs) -> TrialResult:
    """One robot-experiment trial on a recording: the rig looks at frame ``frame`` (default the
    last) re-projected, the objects' boxes there come from ``video.annotations``, the target is
    the forgotten object (or ``target``), and ``box`` is the detector's box in that frame's
    colour pixels (default: the ground-truth box, i.e. pointing alone is scored).

    ``video``: a ``wbtm.data.Video`` with frames on disk; ``use_heads``: the people tracked in
    that frame feed the eye-safety interlock (a trial can then end ``"interlock"``);
    ``kwargs`` go to :func:`run_pointing_trial` (``protocol``, ``pointing``, ``safety``...).
    """
    ann = video.annotations
    if ann is None or not ann.objects:
        raise ValueError(f"{video.path or video.name}: no object annotations "
                         "(wbtm_annotations.json); cannot score pointing")
    i = frame % video.num_frames
    rgb, depth = video.rgb(i), video.depth(i)
    if rgb is None or depth is None:
        raise ValueError(f"{video.path or video.name}: frame {i} has no colour/depth images")
    boxes = {o.name: tuple(float(x) for x in o.color_boxes[i]) for o in ann.objects
             if np.isfinite(o.color_boxes[i]).all()}
    if target is None:
        if ann.forgotten is None:
            raise ValueError(f"{video.path or video.name}: no forgotten action; give target=")
        target = ann.forgotten.object_name
    if target not in boxes:
        raise ValueError(f"{video.path or video.name}: object {target!r} is not visible in "
                         f"frame {i} (visible: {sorted(boxes)})")
    sim = kwargs.get("sim") or SimSpec()
    scene = scene_from_frame(rgb, depth, boxes, video.camera, sim.scene_width)
    if use_heads and "heads" not in kwargs:
        kwargs["heads"] = heads_from_bodies(video.bodies[i], video.camera)
    return run_pointing_trial(scene=scene, target=target,
                              box=boxes[target] if box is None else box, reference=rgb,
                              seed=seed, **kwargs)


@dataclass
class Runtime:
    """The opened hardware side: safe device, pan/tilt camera, pointer; close() when done."""

    device: SafePanTilt
    camera: object
    pointer: LaserPointer
    rig: RigSim | None

    def close(self) -> None:
        self.pointer.cancel()
        try:
            self.device.close()
        finally:
            close = getattr(self.camera, "close", None)
            if callable(close):
                close()

    def __enter__(self) -> Runtime:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_runtime(spec: RuntimeSpec, scene: Scene | None = None) -> Runtime:
    """Open the device named by ``spec.serial_url`` behind the safety layer, the camera
    and a :class:`LaserPointer`. With ``ptsim://NAME`` the rig is the registered one (or a new
    one over ``scene``, else ``synthetic_scene(spec.sim.seed)``) and the camera is its view."""
    spec.validate()
    rig = None
    device = spec.device_spec()
    url = device.serial_url
    if spec.simulated:
        name = url[len("ptsim://"):].split("?")[0] or "default"
        if scene is not None:
            s = spec.sim
            register_rig(name, RigSim(scene, s.geometry, s.camera, s.servo,
                                      s.watchdog_ms / 1000.0, s.seed))
        rig = get_rig(name, spec.sim)
        camera = SimCamera(rig)
    else:
        cam = spec.camera_source()
        camera = OpenCVCamera(int(cam) if cam.isdigit() else cam)
    dev = open_pantilt(device)
    safe = SafePanTilt(dev, spec.safety)
    return Runtime(safe, camera, LaserPointer(safe, camera, spec.pointing, spec.watch.hold_s),
                   rig)


def summarise_trials(results: Sequence[TrialResult]) -> dict:
    """Table II style: number of trials, Succ-Rate (laser on the object), steps and seconds."""
    n = len(results)
    if n == 0:
        raise ValueError("summarise_trials: no trials")
    return {"trials": n, "succ_rate": sum(r.success for r in results) / n,
            "on_target_rate": sum(r.status == "on_target" for r in results) / n,
            "mean_steps": float(np.mean([r.steps for r in results])),
            "median_seconds": float(statistics.median(r.seconds for r in results))}


def _forgotten_object(video) -> tuple[str, tuple[float, float, float, float]] | None:
    """The annotated forgotten object of a replayed recording (name, last-frame colour box), or
    None (live sources, recordings without that annotation)."""
    f = getattr(getattr(video, "annotations", None), "forgotten", None)
    if f is None:
        return None
    box = tuple(float(v) for v in f.last_frame_box)
    if len(box) != 4 or not np.all(np.isfinite(box)) or box[2] <= box[0] or box[3] <= box[1]:
        return None
    return str(f.object_name), box  # type: ignore[return-value]


def run_watch(spec: RuntimeSpec, source: FrameSource, detector: Detector,
              out: IO[str] | None = None, camera: KinectCamera | None = None,
              wait_hold: bool = True) -> WatchReport:
    """What ``wbtm-watch`` runs: open the runtime, watch ``source`` with ``detector``, point at
    every reminder, and always end with the laser off (exceptions, Ctrl-C, SIGTERM included).

    With a ``ptsim://`` device the simulated rig looks at the reminder's frame re-projected
    (``scene_from_frame`` of its colour + depth, the reminder's box as the object), so the
    pointing runs against the recording itself. ``camera``: the recording's Kinect calibration
    (default: ``source.video.camera`` when the source has one). With ``wait_hold`` the laser
    stays on the last target for ``spec.watch.hold_s`` before the runtime closes. A final JSON
    line ``{"event": "summary", ...}`` is written to ``out`` (default stdout):
    ``laser_on_target`` (the pointing loop ended with the spot in the reminder's box and the
    laser on) and, in the simulated rig, ``sim_hit`` (the scene object the beam ends on, "" for
    none). When the replayed recording is annotated with its forgotten action, the rig's scene
    also holds that object's true box, and ``true_object`` / ``laser_on_true_object`` say
    whether the beam ends on the real object, not only on the box the detector gave.
    """
    out = out if out is not None else sys.stdout
    video = getattr(source, "video", None)
    if camera is None:
        camera = getattr(video, "camera", None) or KinectCamera()
    truth = _forgotten_object(video)
    runtime = open_runtime(spec)
    pointer = runtime.pointer
    if runtime.rig is not None:
        rig = runtime.rig

        def pointer(rem: Reminder, frame: Frame, _inner=runtime.pointer):
            if frame.color is not None and frame.depth is not None:
                # the reminder's box, then the true object (labelled last, so it wins where
                # they overlap): the summary then says which one the beam ends on
                boxes = {rem.object_name: rem.box}
                if truth is not None:
                    boxes.pop(truth[0], None)
                    boxes[truth[0]] = truth[1]
                rig.set_scene(scene_from_frame(frame.color, frame.depth, boxes, camera,
                                               spec.sim.scene_width))
            # The simulated rig looks at this frame frozen, so the person in it stays where the
            # frame has them: keep the interlock fed with those bodies while pointing even when
            # a finite replay has ended (only for the simulated device, never for hardware).
            stop = threading.Event()

            def refresh() -> None:
                while not stop.wait(0.2):
                    runtime.device.update_bodies(frame.bodies, camera)

            feeder = threading.Thread(target=refresh, daemon=True)
            feeder.start()
            try:
                return _inner(rem, frame)
            finally:
                stop.set()
                feeder.join()

    with runtime, laser_guard(runtime.device):
        report = watch(source, detector, spec.watch, pointer=pointer, out=out,
                       on_frame=[lambda f: runtime.device.update_bodies(f.bodies, camera)])
        on_target = bool(report.pointing) and report.pointing[-1].success \
            and runtime.device.laser_is_on
        hit = None
        if runtime.rig is not None and runtime.device.laser_is_on:
            label = runtime.rig.laser_hit()[1]
            hit = runtime.rig.scene.names[label - 1] if label > 0 else ""
        summary = {
            "event": "summary", "frames": report.n_frames, "fps": round(report.fps, 1),
            "activities": len(report.activities), "reminders": len(report.reminders),
            "laser_on_target": on_target, "sim_hit": hit,
            "pointing_latency_s": [round(x, 3) for x in report.pointing_latency_s]}
        if runtime.rig is not None and truth is not None:
            summary["true_object"] = truth[0]
            summary["laser_on_true_object"] = hit == truth[0]
        out.write(json.dumps(summary) + "\n")
        out.flush()
        if wait_hold and on_target and spec.watch.hold_s > 0:
            t_end = time.monotonic() + spec.watch.hold_s
            while runtime.device.laser_is_on and time.monotonic() < t_end:
                time.sleep(0.05)
    return report
