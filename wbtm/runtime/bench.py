"""Runtime benchmarks: pointing latency in the rig simulator, codec throughput, watch-loop fps.

``benchmark(quick)`` returns rows ``{"name", "value", "unit", "note"}`` for ``wbtm-bench``.
This module must not touch real devices.
"""

from __future__ import annotations

import io
import statistics
import time

import numpy as np

__all__ = ["benchmark"]


def _codec_rows(n: int) -> list[dict]:
    from wbtm.runtime import codec_ascii as ca
    from wbtm.runtime import codec_maestro as cm

    rows = []
    cmds = [ca.Move(1234, -567), ca.QueryPosition(), ca.SetLaser(True), ca.Ping()]
    t = time.perf_counter()
    for i in range(n):
        ca.decode_command(ca.encode_command(cmds[i & 3]))
        ca.decode_reply(ca.encode_reply(ca.Position(i % 18000, -5, True, False)))
    dt = time.perf_counter() - t
    rows.append({"name": "runtime.codec_ascii_roundtrips", "value": 2 * n / dt, "unit": "msg/s",
                 "note": "encode+decode of commands and replies, pure Python"})
    mc = [cm.SetTarget(0, 6000), cm.GetPosition(2), cm.GetErrors()]
    t = time.perf_counter()
    for i in range(n):
        cm.decode_command(cm.encode_command(mc[i % 3]))
        cm.decode_u16(cm.encode_u16(i & 0xFFFF))
    dt = time.perf_counter() - t
    rows.append({"name": "runtime.codec_maestro_roundtrips", "value": 2 * n / dt,
                 "unit": "msg/s", "note": "encode+decode, pure Python"})
    return rows


def _pointing_rows(seeds: list[int]) -> list[dict]:
    from wbtm.runtime.trial import run_pointing_trial

    lat, own, steps, ok = [], [], [], 0
    for s in seeds:
        r = run_pointing_trial(seed=s, start_range_deg=10.0)
        ok += r.success
        if r.status == "on_target":
            lat.append(r.seconds)
            own.append(r.seconds - r.camera_seconds)
            steps.append(r.steps)
    n = len(seeds)
    note = f"ptsim:// ASCII, {n} seeds, random start +-10 deg, 320x240 camera, ORB"
    rows = [{"name": "runtime.pointing_success_rate", "value": ok / n, "unit": "fraction",
             "note": "laser on the target object (ground truth), " + note}]
    if lat:
        rows += [
            {"name": "runtime.pointing_latency_median", "value": statistics.median(lat),
             "unit": "s", "note": "box given -> laser on target, incl. simulator rendering, "
                                  + note},
            {"name": "runtime.pointing_latency_max", "value": max(lat), "unit": "s",
             "note": note},
            {"name": "runtime.pointing_latency_without_camera_median",
             "value": statistics.median(own), "unit": "s",
             "note": "the same minus the time in camera.grab (simulator rendering): "
                     "homography, spot finding, serial round trips, servo settling"},
            {"name": "runtime.pointing_steps_mean", "value": float(np.mean(steps)),
             "unit": "steps", "note": note},
        ]
    # the share the simulator itself costs (two renders per step), measured in the same run
    from wbtm.runtime.sim import RigSim, synthetic_scene

    rig = RigSim(synthetic_scene(0))
    rig.render()
    n = 3 if len(seeds) == 1 else 10
    t = time.perf_counter()
    for _ in range(n):
        rig.render()
    render = (time.perf_counter() - t) / n
    rows.append({"name": "runtime.sim_render", "value": render * 1000, "unit": "ms/frame",
                 "note": "pan/tilt camera view 320x240 from a 480x270 scene (2 per step)"})
    return rows


def _watch_rows(n_frames: int) -> list[dict]:
    from wbtm.data import Video
    from wbtm.runtime.sources import ReplaySource
    from wbtm.runtime.watch import WatchSpec, watch

    rng = np.random.default_rng(0)
    bodies = (np.array([0.0, 0.0, 2.0]) + rng.normal(0, 0.3, (n_frames, 6, 25, 3))).astype(
        np.float32)
    tracked = np.zeros((n_frames, 6), bool)
    tracked[: n_frames - 40, 0] = True
    video = Video.from_arrays("bench", "office", bodies, tracked)

    class Null:
        def feed(self, frame):
            pass

        def detect(self):
            return None

    rep = watch(ReplaySource(video=video, images=False), Null(), WatchSpec(), out=io.StringIO())
    return [{"name": "runtime.watch_loop_fps", "value": rep.fps, "unit": "frames/s",
             "note": "replay (skeletons, no images) + activity segmentation, null detector; "
                     "the lead's detector adds its own cost"}]


def _replay_rows(n_frames: int) -> list[dict]:
    """fps of a full replay (1920 x 1080 JPEG + depth .mat per frame) through the watch loop."""
    import tempfile

    from wbtm.data import Video, write_video
    from wbtm.runtime.sources import ReplaySource
    from wbtm.runtime.watch import WatchSpec, watch

    rng = np.random.default_rng(0)
    bodies = (np.array([0.0, 0.0, 2.0]) + rng.normal(0, 0.3, (n_frames, 6, 25, 3))).astype(
        np.float32)
    tracked = np.zeros((n_frames, 6), bool)
    tracked[:, 0] = True
    video = Video.from_arrays("data_00-00-00", "office", bodies, tracked)
    rgb = (rng.integers(0, 255, (135, 240, 3))).astype(np.uint8)
    import cv2

    rgb = cv2.resize(rgb, (1920, 1080), interpolation=cv2.INTER_LINEAR)
    depth = np.full((424, 512), 2000, np.uint16)

    class Null:
        def feed(self, frame):
            pass

        def detect(self):
            return None

    with tempfile.TemporaryDirectory() as tmp:
        path = write_video(tmp, video, ((rgb, depth) for _ in range(n_frames)))
        rep = watch(ReplaySource(path), Null(), WatchSpec(), out=io.StringIO())
    return [{"name": "runtime.replay_with_images_fps", "value": rep.fps, "unit": "frames/s",
             "note": f"{n_frames} frames, 1920x1080 JPEG + 512x424 depth read per frame, "
                     "watch loop, null detector"}]


def benchmark(quick: bool = False) -> list[dict]:
    """Runtime benchmark rows; ``quick`` finishes in a few seconds."""
    rows = _codec_rows(2000 if quick else 20000)
    rows += _pointing_rows([0] if quick else list(range(10)))
    rows += _watch_rows(300 if quick else 3000)
    rows += _replay_rows(5 if quick else 60)
    return rows


if __name__ == "__main__":
    for r in benchmark(quick=False):
        print(f"{r['name']:40s} {r['value']:12.4g} {r['unit']:10s} {r['note']}")
