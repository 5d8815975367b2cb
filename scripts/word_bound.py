"""How much the clip words of a labelled dataset say about the actions: supervised bounds on its
TRAINING split, leave-one-video-out. Each training video in turn is decoded with counts taken
from the other training videos' ground-truth labels (a clip's class is its centre frame's),
and Frame-Acc is computed as ``wbtm-eval`` computes it, with the class as the topic:

* ``word``: each clip gets the class most often seen with its human word (no time, no objects);
* ``hmm``: a supervised HMM over classes (start and transition counts, human-word emissions),
  decoded by Viterbi;
* ``hmm+objects``: the same with the clip's object word (or its absence) as a second emission.

An unsupervised topic model on the same words cannot be expected to pass the supervised HMM:
when a model's training Frame-Acc (``train_frame_acc`` in ``runs.jsonl``) is near these
figures, better features, not a better sampler, are what would raise it (docs/results.md,
*What the words carry*).

    python scripts/word_bound.py DATASET [--scenes office,kitchen] [--cache DIR]

DATASET is a dataset folder with per-frame labels; features come from the cache (``--cache``,
default ~/.cache/wbtm), extracted first when missing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

PSEUDO_COUNT = 0.1  # added to every count of the supervised tables


def bounds(docs, n_human_words: int, n_object_words: int) -> dict[str, float]:
    """Frame-Acc (0-1) of the three supervised decoders of the module docstring over labelled
    documents (``Document.labels`` per frame), each decoded with counts from the others."""
    import numpy as np
    import torch

    from wbtm.eval.metrics import frame_accuracy
    from wbtm.features.corpus import MISSING_WORD
    from wbtm.features.frames import frame_predictions
    from wbtm.inference.forward_backward import viterbi

    def log_rows(counts):
        c = counts + PSEUDO_COUNT
        return np.log(c / c.sum(-1, keepdims=True))

    n_cls = 1 + max(int(np.max(d.labels)) for d in docs)
    n_ow = n_object_words + 1  # the last symbol: no object word
    clips = []
    for d in docs:
        fr = np.asarray(d.frame_ranges)
        y = np.asarray(d.labels, dtype=np.int64)[(fr[:, 0] + fr[:, 1] - 1) // 2]
        ow = (np.full(len(y), MISSING_WORD) if d.object_words is None
              else np.asarray(d.object_words))
        clips.append((np.asarray(d.human_words), np.where(ow == MISSING_WORD, n_ow - 1, ow), y))
    decoded: dict[str, list] = {"word": [], "hmm": [], "hmm+objects": []}
    for i in range(len(docs)):
        hw_c = np.zeros((n_cls, n_human_words))
        ow_c = np.zeros((n_cls, n_ow))
        tr_c = np.zeros((n_cls, n_cls))
        st_c = np.zeros(n_cls)
        for j, (hw, ow, y) in enumerate(clips):
            if j != i:
                np.add.at(hw_c, (y, hw), 1)
                np.add.at(ow_c, (y, ow), 1)
                np.add.at(tr_c, (y[:-1], y[1:]), 1)
                st_c[y[0]] += 1
        hw, ow, _ = clips[i]
        decoded["word"].append(hw_c.argmax(0)[hw])
        log_hw, log_ow = log_rows(hw_c).T[hw], log_rows(ow_c).T[ow]
        start = torch.from_numpy(log_rows(st_c))
        trans = torch.from_numpy(log_rows(tr_c))
        for key, obs in (("hmm", log_hw), ("hmm+objects", log_hw + log_ow)):
            path, _ = viterbi(start, trans, torch.from_numpy(obs)[None], torch.tensor([len(hw)]))
            decoded[key].append(path[0].numpy())
    labels = [np.asarray(d.labels, dtype=np.int64) for d in docs]
    out = {}
    for key, per_video in decoded.items():
        frames = [frame_predictions(z, d.frame_ranges, d.num_frames)[0]
                  for z, d in zip(per_video, docs, strict=True)]
        out[key] = frame_accuracy(labels, frames).mean
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("--scenes", default="")
    ap.add_argument("--cache", default="")
    args = ap.parse_args()

    from choose_sampler import training_split

    from wbtm.cli.features import cache_path
    from wbtm.data import open_dataset

    dataset = open_dataset(Path(args.dataset))
    scenes = args.scenes.split(",") if args.scenes else sorted(dataset.scenes)
    print("| scene | training videos | word | hmm | hmm+objects |")
    print("|---|---|---|---|---|")
    for scene in scenes:
        train = training_split(dataset, scene, cache_path(args.cache))
        docs = list(train.documents)
        acc = bounds(docs, train.n_human_words, train.n_object_words)
        print(f"| {scene} | {len(docs)} | {100 * acc['word']:.1f} | {100 * acc['hmm']:.1f} | "
              f"{100 * acc['hmm+objects']:.1f} |", flush=True)


if __name__ == "__main__":
    main()
