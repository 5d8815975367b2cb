"""Benchmarks of feature extraction: frames per second per core, reduced and full resolution.

``benchmark(quick)`` returns rows ``{"name", "value", "unit", "note"}``. Frames come from the
simulator (``wbtm.sim``) and are written through the data layer into a temporary folder, so
"end to end" includes JPEG decoding and depth ``.mat`` reading, as on real recordings. Runs with
one torch and one OpenCV thread (per-core numbers). ``quick=True`` finishes in < 20 s.
"""

from __future__ import annotations

import cProfile
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["benchmark"]


def _sim_video(color, depth, max_frames):
    from wbtm.sim.generate import VideoPlan, generate_video
    from wbtm.sim.spec import SceneSplit, SimSpec

    spec = SimSpec(splits=[SceneSplit("office", 1, 0, 0, 0)], duration_scale=0.3,
                   color_size=color, depth_size=depth, n_jobs=1, progress=False)
    g = generate_video(spec, VideoPlan("office", "office", 0, "data_00-00-00", "train", False))
    frames = []
    for i, f in enumerate(g.frames):
        if i >= max_frames:
            break
        frames.append(f)
    return g.video, frames


def _truncate(video, n):
    from wbtm.data import Video

    return Video.from_arrays(video.name, video.scene, video.bodies[:n], video.body_tracked[:n],
                             video.body_states[:n], None if video.labels is None
                             else video.labels[:n], video.camera)


def _top_functions(prof: cProfile.Profile, n: int = 4) -> str:
    st = pstats.Stats(prof)
    rows = sorted(st.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:n]  # tottime
    total = sum(v[2] for v in st.stats.values()) or 1.0
    return ", ".join(f"{k[2]} {100 * v[2] / total:.0f}%" for k, v in rows)


def benchmark(quick: bool = False) -> list[dict]:
    import cv2
    import torch

    from wbtm.data import load_video, write_video
    from wbtm.features.clips import make_clips
    from wbtm.features.dictionary import fit_dictionary
    from wbtm.features.objects import ObjectTracker
    from wbtm.features.pipeline import extract_video
    from wbtm.features.skeleton import clip_features, normalize_skeleton
    from wbtm.features.spec import FeaturesSpec

    threads, cv_threads = torch.get_num_threads(), cv2.getNumThreads()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    rows: list[dict] = []
    try:
        spec = FeaturesSpec()
        # skeleton features alone
        rng = np.random.default_rng(0)
        t = 900
        joints = np.cumsum(rng.normal(0, 0.01, (t, 25, 3)), 0) + rng.normal(0, 0.3, (25, 3)) \
            + np.array([0, 0, 2.0])
        t0 = time.perf_counter()
        reps = 2 if quick else 10
        for _ in range(reps):
            sk = normalize_skeleton(joints)
            cf = clip_features(sk, make_clips(t))
        dt = (time.perf_counter() - t0) / reps
        rows.append({"name": "features.skeleton", "value": t / dt, "unit": "frames/s",
                     "note": f"normalise + {cf.shape[1]}-d clip features of a {t}-frame video "
                             "(20-frame clips, step 1), one core"})
        fps = {}
        for label, color, depth, n in (("reduced", (480, 270), (256, 212), 60 if quick else 300),
                                       ("full", (1920, 1080), (512, 424), 8 if quick else 60)):
            video, frames = _sim_video(color, depth, n)
            n = len(frames)
            video = _truncate(video, n)
            sk = normalize_skeleton(video.joints, video.joint_state)
            # objects only, frames in memory
            tracker = ObjectTracker(video.camera, spec.objects)
            prof = cProfile.Profile()
            t0 = time.perf_counter()
            prof.enable()
            for i, (rgb, d) in enumerate(frames):
                if color[0] > 960:  # what reduced JPEG decoding delivers
                    rgb = cv2.resize(rgb, (color[0] // 4, color[1] // 4),
                                     interpolation=cv2.INTER_AREA)
                tracker.update(rgb, d, sk.filled[i])
            prof.disable()
            obj_fps = n / (time.perf_counter() - t0)
            tracks = tracker.finish()
            rows.append({"name": f"features.objects_{label}", "value": obj_fps,
                         "unit": "frames/s",
                         "note": f"object pipeline on in-memory frames, colour {color[0]}x"
                                 f"{color[1]} (decoded at 1/4 for full HD), depth {depth[0]}x"
                                 f"{depth[1]}, {n} simulated office frames, {tracks.num_tracks}"
                                 f" tracks; top self time: {_top_functions(prof)}"})
            with tempfile.TemporaryDirectory() as tmp:
                path = write_video(Path(tmp), video, frames=frames)
                loaded = load_video(path, camera=video.camera)
                t0 = time.perf_counter()
                vf = extract_video(loaded, spec)
                e2e = n / (time.perf_counter() - t0)
                t0 = time.perf_counter()
                for i in range(n):
                    loaded.depth(i)
                    cv2.imread(str(path / "rgbjpg" / f"{i + 1:04d}.jpg"),
                               cv2.IMREAD_REDUCED_COLOR_4 if color[0] > 960 else cv2.IMREAD_COLOR)
                io_fps = n / (time.perf_counter() - t0)
            fps[label] = e2e
            rows.append({"name": f"features.end_to_end_{label}", "value": e2e,
                         "unit": "frames/s",
                         "note": f"extract_video from disk (JPEG + depth .mat reading, skeleton, "
                                 f"objects), colour {color[0]}x{color[1]}, depth {depth[0]}x"
                                 f"{depth[1]}, one core; reading alone {io_fps:.0f} frames/s; "
                                 f"{vf.objects.num_tracks} tracks"})
            rows.append({"name": f"features.realtime_factor_{label}", "value": e2e / 30.0,
                         "unit": "x 30 fps", "note": ">= 1 keeps up with a Kinect stream"})
        rows.append({"name": "features.full_vs_reduced", "value": fps["full"] / fps["reduced"],
                     "unit": "ratio", "note": "end-to-end frame rate, full / reduced resolution"})
        # dictionary fitting
        n, d, k = (4000, 2364, 100) if quick else (60000, 2364, 500)
        x = rng.normal(size=(n, d)).astype(np.float32)
        t0 = time.perf_counter()
        fit_dictionary(x, k, seed=0, iters=10, pca_dims=128)
        rows.append({"name": "features.kmeans_fit", "value": time.perf_counter() - t0,
                     "unit": "s", "note": f"{n} x {d} clip features, PCA 128, {k} words, "
                                          "k-means++ + 10 Lloyd iterations, one core"})
    finally:
        torch.set_num_threads(threads)
        cv2.setNumThreads(cv_threads)
    return rows


if __name__ == "__main__":  # pragma: no cover
    import sys

    for r in benchmark(quick="--quick" in sys.argv):
        print(f"{r['name']:34s} {r['value']:10.2f} {r['unit']:10s} {r['note']}")
