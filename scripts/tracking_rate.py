"""Measure how well the interactive-object tracker finds the held object on a simulated dataset.

Usage: python scripts/tracking_rate.py DATASET_ROOT [--limit N] [--scene office] [--set k=v ...]

Each video runs through the feature extraction's own tracker and clip choice and is compared
with the dataset's true object boxes (``wbtm.features.truth``, which says what is counted). Per
scene it prints the carrying clips, the share with an object and with the box on the held object
(IoU > 0.4), the held frames and the share in which some track is on it, and the same rates
over the clips and frames whose held object is at least half visible ("seen").
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import cv2
import torch

from wbtm.data import open_dataset
from wbtm.features.spec import FeaturesSpec, ObjectSpec
from wbtm.features.truth import TrackingCounts, tracking_counts

COLUMNS = ("clips", "object", "IoU>0.4", "frames", "frame rate", "seen clips", "IoU>0.4",
           "seen frames", "frame rate")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", help="simulated dataset folder (with wbtm ground-truth annotations)")
    ap.add_argument("--limit", type=int, default=0, help="at most N videos per scene (0 = all)")
    ap.add_argument("--scene", action="append", help="scene(s) to measure (default: all)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override an ObjectSpec field, e.g. --set max_track_gap=10")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    fields = [f.name for f in dataclasses.fields(ObjectSpec)]
    overrides = {}
    for kv in args.set:
        key, sep, value = kv.partition("=")
        if not sep or key not in fields:
            ap.error(f"--set {kv!r}: expected KEY=VALUE with KEY an ObjectSpec field "
                     f"({', '.join(fields)})")
        default = getattr(ObjectSpec(), key)
        overrides[key] = (value.lower() in ("1", "true", "yes")) if isinstance(default, bool) \
            else type(default)(value)
    spec = FeaturesSpec(objects=dataclasses.replace(ObjectSpec(), **overrides))
    ds = open_dataset(args.root)
    print(f"{'scene':8} {'videos':>6} " + " ".join(f"{c:>11}" for c in COLUMNS) + f" {'s':>5}")
    frac = lambda a, b: f"{TrackingCounts.rate(a, b):11.1%}"  # noqa: E731
    for scene in args.scene or sorted(ds.scenes):
        names = sorted(ds.scenes[scene].videos)[:args.limit or None]
        t0 = time.perf_counter()
        c = sum((tracking_counts(ds.load(scene, n), spec) for n in names), TrackingCounts())
        print(f"{scene:8} {len(names):6d} {c.clips:11d} {frac(c.clips_with_object, c.clips)} "
              f"{frac(c.clips_on_object, c.clips)} {c.frames:11d} "
              f"{frac(c.frames_on_object, c.frames)} {c.seen_clips:11d} "
              f"{frac(c.seen_clips_on_object, c.seen_clips)} {c.seen_frames:11d} "
              f"{frac(c.seen_frames_on_object, c.seen_frames)} {time.perf_counter() - t0:5.0f}",
              flush=True)


if __name__ == "__main__":
    main()
