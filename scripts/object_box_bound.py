"""How well could any localisation find the forgotten object from the query's own object tracks,
and how often does the depth cue find it?

Usage: python scripts/object_box_bound.py DATASET_ROOT [--scene office] [--split test]
       [--cache DIR] [--jobs N]

For every forgotten test video of the scene (with the forgotten object's box in the last frame,
from the recording's annotations), over all clips with an object box in the corpus (the box in
the clip's last frame, as Algorithm 1 sees it): the best IoU of any of them with the true box,
and the IoU of the last one. With the best at or below FO-Acc's threshold
(``wbtm.eval.metrics.BOX_IOU``) no choice among the query's boxes gives a correct FO-Acc
answer, whatever the detector and the superpixel search do; the last box is the query box
Algorithm 1 starts from when the object-topic has no other clip. Features come from
``wbtm.features.pipeline.build_corpus`` with the default settings (cached in ``--cache``).

The third figure is the box the localisation returns first when depth frames exist, the largest
region that appeared since the video's first frames (``wbtm.detection.locate.appeared_regions``
with the default ``LocateSpec``), per forgotten object: it does not depend on any model.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from wbtm.data import open_dataset
from wbtm.detection.locate import LocateSpec
from wbtm.eval.metrics import BOX_IOU, box_iou
from wbtm.eval.protocol import scene_data
from wbtm.features.corpus import MISSING_WORD
from wbtm.features.pipeline import build_corpus
from wbtm.features.spec import FeaturesSpec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", type=Path)
    ap.add_argument("--scene", default="office")
    ap.add_argument("--split", default="test", choices=("train", "test"))
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    ds = open_dataset(args.root)
    spec = dataclasses.replace(FeaturesSpec(), n_jobs=args.jobs)
    corpus, _ = build_corpus(ds, args.scene, spec, cache_dir=args.cache, progress=True)
    sd = scene_data(ds, args.scene, corpus)
    docs = sd.test.documents if args.split == "test" else sd.train.documents
    best, last, cue, names = [], [], [], []
    for d in docs:
        truth = sd.truth_of(d.name)
        if not truth.forgotten_class or truth.object_box is None or d.object_boxes is None:
            continue
        boxes = np.asarray(d.object_boxes)
        ok = np.all(np.isfinite(boxes), axis=1) & (np.asarray(d.object_words) != MISSING_WORD)
        ious = np.array([box_iou(b, truth.object_box) for b in boxes[ok]])
        best.append(float(ious.max()) if ious.size else 0.0)
        last.append(float(ious[-1]) if ious.size else 0.0)
        regions = sd.appeared(d.name, LocateSpec()) if sd.appeared else []
        cue.append(box_iou(regions[0][0], truth.object_box) if regions else 0.0)
        names.append(ds.load(args.scene, d.name).annotations.forgotten.object_name)
        print(f"{d.name} class {truth.forgotten_class} ({names[-1]}): best IoU {best[-1]:.2f}, "
              f"last box {last[-1]:.2f}, appeared region {cue[-1]:.2f} "
              f"({len(regions)} regions)")
    if not best:
        print(f"{args.scene}: no forgotten {args.split} video with an object box")
        return 1
    b, la, c = np.array(best), np.array(last), np.array(cue) > BOX_IOU
    print(f"{args.scene}: {len(b)} forgotten {args.split} videos; some tracked box has IoU > "
          f"{BOX_IOU} in {np.mean(b > BOX_IOU):.1%}, the last box in {np.mean(la > BOX_IOU):.1%}, "
          f"the largest appeared region in {np.mean(c):.1%}")
    for name in sorted(set(names)):
        sel = np.array(names) == name
        print(f"  {name}: appeared region on it in {int(c[sel].sum())} of {int(sel.sum())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
