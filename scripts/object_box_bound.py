"""How well could any localisation find the forgotten object from the query's own object tracks?

Usage: python scripts/object_box_bound.py DATASET_ROOT [--scene office] [--cache DIR] [--jobs N]

For every forgotten test video of the scene (with the forgotten object's box in the last frame,
from the recording's annotations), over all clips with an object box in the corpus (the box in
the clip's last frame, as Algorithm 1 sees it): the best IoU of any of them with the true box,
and the IoU of the last one. With the best at or below FO-Acc's threshold
(``wbtm.eval.metrics.BOX_IOU``) no choice among the query's boxes gives a correct FO-Acc
answer, whatever the detector and the superpixel search do; the last box is the query box
Algorithm 1 starts from when the object-topic has no other clip. Features come from
``wbtm.features.pipeline.build_corpus`` with the default settings (cached in ``--cache``).
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from wbtm.data import open_dataset
from wbtm.eval.metrics import BOX_IOU, box_iou
from wbtm.eval.protocol import scene_data
from wbtm.features.corpus import MISSING_WORD
from wbtm.features.pipeline import build_corpus
from wbtm.features.spec import FeaturesSpec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", type=Path)
    ap.add_argument("--scene", default="office")
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    ds = open_dataset(args.root)
    spec = dataclasses.replace(FeaturesSpec(), n_jobs=args.jobs)
    corpus, _ = build_corpus(ds, args.scene, spec, cache_dir=args.cache, progress=True)
    sd = scene_data(ds, args.scene, corpus)
    best, last = [], []
    for d in sd.test.documents:
        truth = sd.truth_of(d.name)
        if not truth.forgotten_class or truth.object_box is None or d.object_boxes is None:
            continue
        boxes = np.asarray(d.object_boxes)
        ok = np.all(np.isfinite(boxes), axis=1) & (np.asarray(d.object_words) != MISSING_WORD)
        ious = np.array([box_iou(b, truth.object_box) for b in boxes[ok]])
        best.append(float(ious.max()) if ious.size else 0.0)
        last.append(float(ious[-1]) if ious.size else 0.0)
        print(f"{d.name} class {truth.forgotten_class}: best IoU {best[-1]:.2f}, "
              f"last box {last[-1]:.2f}")
    if not best:
        print(f"{args.scene}: no forgotten test video with an object box")
        return 1
    b, la = np.array(best), np.array(last)
    print(f"{args.scene}: {len(b)} forgotten test videos; some tracked box has IoU > {BOX_IOU} "
          f"in {np.mean(b > BOX_IOU):.1%}, the last box in {np.mean(la > BOX_IOU):.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
