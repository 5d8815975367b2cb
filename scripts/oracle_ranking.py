"""The structure ranking on oracle segments of a dataset's TRAINING split, leave-one-out: each
training video with a labelled forgotten action is a query, the structure is learned from the
other training videos' ground-truth segments (topic = class), and the script counts how often
the forgotten class is ranked first, for each presence term and time weight. Nothing here
looks at the test split, so it can choose ``detect.presence`` (docs/design.md, *Eq. 3 and the
forgotten-action ranking*).

    python scripts/oracle_ranking.py DATASET [--scenes office,kitchen] [--cache DIR]

DATASET is a dataset folder with annotations (``wbtm-simulate preset=bench out=DATASET``);
features come from the cache (``--cache``, default ~/.cache/wbtm), extracted first when missing.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("--scenes", default="")
    ap.add_argument("--cache", default="")
    args = ap.parse_args()

    import numpy as np
    from choose_sampler import training_split

    from wbtm.cli.features import cache_path
    from wbtm.data import open_dataset
    from wbtm.detection import ranking
    from wbtm.detection.segments import clip_segments, label_assignment, segmentation_points
    from wbtm.eval.protocol import truth_from_annotations

    dataset = open_dataset(Path(args.dataset))
    scenes = args.scenes.split(",") if args.scenes else sorted(dataset.scenes)
    print("| scene | presence | time weight | forgotten class ranked first |")
    print("|---|---|---|---|")
    for scene in scenes:
        docs = list(training_split(dataset, scene, cache_path(args.cache)).documents)
        k = 1 + max(int(np.max(d.labels)) for d in docs)
        assigns = [label_assignment(d, k) for d in docs]
        forgotten = [truth_from_annotations(dataset.load(scene, d.name).annotations)
                     .forgotten_class for d in docs]
        queries = [i for i, c in enumerate(forgotten) if c]
        for term in ("evidence", "probability"):
            for weight in (0.0, 1.0):
                hits = 0
                for i in queries:
                    s = ranking.learn_structure([d for j, d in enumerate(docs) if j != i],
                                                [a for j, a in enumerate(assigns) if j != i], k)
                    segs = clip_segments(docs[i], assigns[i])
                    present = ranking.present_topics(assigns[i].action_topics, k)
                    allowed = {t for t in range(k) if not present[t] and s.base_rate[t] > 0}
                    ranked = ranking.rank_candidates(s, assigns[i], segs,
                                                     segmentation_points(docs[i], segs), weight,
                                                     allowed=allowed, term=term)
                    hits += bool(ranked) and ranked[0].action_topic == forgotten[i]
                print(f"| {scene} | {term} | {weight:g} | {hits} of {len(queries)} |", flush=True)


if __name__ == "__main__":
    main()
