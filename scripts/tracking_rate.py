"""Measure how well the interactive-object tracker finds the held object on a simulated dataset.

Usage: python scripts/tracking_rate.py DATASET_ROOT [--limit N] [--scene office] [--set k=v ...]

Each video runs through ``wbtm.features.pipeline.extract_video`` (the feature extraction's own
tracker and clip selection) and is compared with the simulator's ground truth (the per-frame
colour boxes of each object and whether a hand holds it, ``video.annotations.objects``).

Per scene it prints: carrying clips (a held object in the clip's first and last frames); the
fraction with an object; the fraction whose box (the clip's last frame, as in the corpus) has
IoU > 0.4 with the held object's true box; and, for diagnosis, the frame-level rate: held frames
in which *some* track's box has IoU > 0.4 (a clip rate far below it means the wrong track was
chosen; a low frame rate means the object was never found or boxed wrongly).

The simulator's true box is the whole object's even where the person's hand or body hides it.
Where the dataset records how much of each object the camera sees (``ObjectTrack.visible``,
written by the simulator since it draws it), the same rates are also given over the clips and
frames in which the held object is at least half visible (``seen``): what a tracker of what
the camera shows can be asked to find.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import cv2
import numpy as np
import torch

from wbtm.data import open_dataset
from wbtm.features.objects import box_iou
from wbtm.features.pipeline import extract_video
from wbtm.features.spec import FeaturesSpec, ObjectSpec

IOU = 0.4


SEEN = 0.5
COLUMNS = ("clips", "object", "IoU>0.4", "frames", "frame rate", "seen clips", "IoU>0.4",
           "seen frames", "frame rate")


def held_boxes(video) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, K, 4) true colour boxes of the objects a hand holds (NaN where not held), (T,) any
    held, (T, K) bool held and at least half visible (False where visibility is not recorded)."""
    objs = video.annotations.objects if video.annotations is not None else ()
    t = video.num_frames
    if not objs:
        return np.full((t, 1, 4), np.nan, np.float32), np.zeros(t, bool), np.zeros((t, 1), bool)
    boxes = np.stack([np.where(o.held[:, None], o.color_boxes, np.nan) for o in objs], axis=1)
    seen = np.stack([o.held & (o.visible >= SEEN) if o.visible is not None
                     else np.zeros(t, bool) for o in objs], axis=1)
    return boxes, np.isfinite(boxes).all(axis=2).any(axis=1), seen & np.isfinite(boxes).all(2)


def best_iou(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(n,) IoU of boxes ``pred`` (n, 4) with the best of ``truth`` (n, K, 4)."""
    return box_iou(pred[:, None, :], truth).max(axis=1)


def video_counts(video, spec: FeaturesSpec) -> np.ndarray:
    """[carrying clips, with object, IoU > 0.4, held frames, frames with a good track box,
    the same three counts for clips and frames whose held object is at least half visible]."""
    vf = extract_video(video, spec)
    truth, held, seen = held_boxes(video)
    first, last = vf.clips.frame_ranges[:, 0], vf.clips.frame_ranges[:, 1] - 1
    same = np.isfinite(truth[first]).all(-1) & np.isfinite(truth[last]).all(-1)
    carrying = same.any(axis=1)
    _, has, boxes = vf.object_features(spec)
    clip_ok = best_iou(boxes, np.where(same[:, :, None], truth[last], np.nan)) > IOU
    clip_seen = (same & seen[last]).any(axis=1)
    seen_ok = best_iou(boxes, np.where((same & seen[last])[:, :, None], truth[last], np.nan)) \
        > IOU
    tr = vf.objects
    frame_ok = np.zeros(video.num_frames, bool)
    frame_seen_ok = np.zeros(video.num_frames, bool)
    seen_truth = np.where(seen[:, :, None], truth, np.nan)
    for i in range(tr.num_tracks):
        b = tr.track_boxes(i)
        frame_ok |= best_iou(b, truth) > IOU
        frame_seen_ok |= best_iou(b, seen_truth) > IOU
    any_seen = seen.any(axis=1)
    return np.array([carrying.sum(), (has & carrying).sum(), (clip_ok & carrying).sum(),
                     held.sum(), (frame_ok & held).sum(), clip_seen.sum(),
                     (seen_ok & clip_seen).sum(), any_seen.sum(), (frame_seen_ok & any_seen).sum()])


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
    frac = lambda a, b: f"{a / b:11.1%}" if b else f"{'-':>11}"  # noqa: E731
    for scene in args.scene or sorted(ds.scenes):
        names = sorted(ds.scenes[scene].videos)[:args.limit or None]
        t0 = time.perf_counter()
        c = sum((video_counts(ds.load(scene, n), spec) for n in names), np.zeros(9, np.int64))
        print(f"{scene:8} {len(names):6d} {c[0]:11d} {frac(c[1], c[0])} {frac(c[2], c[0])} "
              f"{c[3]:11d} {frac(c[4], c[3])} {c[5]:11d} {frac(c[6], c[5])} {c[7]:11d} "
              f"{frac(c[8], c[7])} {time.perf_counter() - t0:5.0f}", flush=True)


if __name__ == "__main__":
    main()
