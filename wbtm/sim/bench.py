"""Benchmarks of the simulator: frames per second of generation at reduced and full resolution.

``benchmark(quick)`` returns rows ``{"name", "value", "unit", "note"}``; ``quick=True`` finishes
in well under 20 s. Writes only to a temporary folder that it removes.
"""

from __future__ import annotations

import tempfile
import time

import numpy as np

from wbtm.sim.generate import VideoPlan, generate_video
from wbtm.sim.render import Renderer, RenderParams
from wbtm.sim.spec import SceneSplit, SimSpec

__all__ = ["benchmark"]


def _spec(color, depth, render=True) -> SimSpec:
    return SimSpec(splits=[SceneSplit("kitchen", 1, 0, 0, 0)], duration_scale=0.3,
                   color_size=color, depth_size=depth, render=render, n_jobs=1,
                   progress=False)


def benchmark(quick: bool = False) -> list[dict]:
    from wbtm.data import write_video

    rows = []
    plan = VideoPlan("kitchen", "kitchen1", 0, "data_00-00-00", "train", False)
    n_vid = 1 if quick else 6
    # skeletons, labels and ground truth only (no images)
    t0 = time.perf_counter()
    frames = 0
    for i in range(n_vid):
        g = generate_video(_spec((480, 270), (256, 212), render=False),
                           VideoPlan("kitchen", "kitchen1", i, "x", "train", False))
        frames += g.video.num_frames
    dt = time.perf_counter() - t0
    rows.append({"name": "sim.skeleton_only", "value": frames / dt, "unit": "frames/s",
                 "note": f"{n_vid} kitchen videos, motion + tracking noise + object boxes"})
    results, videos = {}, {}
    for label, color, depth, n in (("reduced", (480, 270), (256, 212), 40 if quick else 300),
                                   ("full", (1920, 1080), (512, 424), 3 if quick else 60)):
        t0 = time.perf_counter()
        g = generate_video(_spec(color, depth), plan)
        setup = time.perf_counter() - t0
        n = min(n, g.video.num_frames)
        t0 = time.perf_counter()
        for i, _ in enumerate(g.frames):
            if i + 1 >= n:
                break
        fps = n / (time.perf_counter() - t0)
        results[label] = fps
        videos[label] = g
        rows.append({"name": f"sim.render_{label}", "value": fps, "unit": "frames/s",
                     "note": f"colour {color[0]}x{color[1]}, depth {depth[0]}x{depth[1]}; "
                             f"per-video setup (room ray casting, motion) {setup:.2f} s"})
    # the visibility ground truth: one more drawing of the depth image per frame (in the setup)
    g = videos["reduced"]
    renderer = Renderer(g.scene, g.pose, g.video.camera,
                        RenderParams(color_size=(480, 270), depth_size=(256, 212)),
                        np.random.default_rng(0))
    n = min(40 if quick else 300, g.video.num_frames)
    perf = g.performance.truncated(n)
    t0 = time.perf_counter()
    renderer.object_visibility(perf)
    rows.append({"name": "sim.visibility_reduced", "value": n / (time.perf_counter() - t0),
                 "unit": "frames/s", "note": "share of each movable object the depth image "
                 "shows (ObjectTrack.visible), depth 256x212"})
    rows.append({"name": "sim.render_full_vs_reduced",
                 "value": results["full"] / results["reduced"],
                 "unit": "ratio", "note": "full-resolution frame rate / reduced frame rate"})
    # end to end through the data layer (jpg, depth .mat, body.mat, gnd.mat, annotations)
    with tempfile.TemporaryDirectory() as tmp:
        spec = _spec((480, 270), (256, 212))
        if quick:
            spec = SimSpec(**{**spec.__dict__, "duration_scale": 0.08})
        t0 = time.perf_counter()
        g = generate_video(spec, plan)
        write_video(tmp, g.video, frames=g.frames, scene_folder="kitchen1")
        dt = time.perf_counter() - t0
        rows.append({"name": "sim.write_reduced", "value": g.video.num_frames / dt,
                     "unit": "frames/s", "note": f"one video of {g.video.num_frames} frames "
                     "generated and written through wbtm.data (one process)"})
    return rows
