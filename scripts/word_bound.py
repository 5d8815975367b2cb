"""How much the clip words of a labelled dataset say about the actions: supervised bounds on its
TRAINING split, leave-one-video-out. Each training video in turn is decoded with counts taken
from the other training videos' ground-truth labels (a clip's class is its centre frame's),
and Frame-Acc is computed as ``wbtm-eval`` computes it, with the class as the topic (the
HMMs are :class:`wbtm.eval.supervised.SupervisedHMM`):

* ``word``: each clip gets the class most often seen with its human word (no time, no objects);
* ``hmm``: a supervised HMM over classes (start and transition counts, human-word emissions),
  decoded by Viterbi;
* ``hmm+objects``: the same with the clip's object word (or its absence) as a second emission;
* ``tempered``, ``tempered+objects``: ``hmm`` and ``hmm+objects`` with the word log-likelihoods
  weighted by step / clip length, as the topic models weight theirs (overlapping clips share
  their frames); ``tempered+objects`` is what ``wbtm-eval eval.oracle=supervised`` decodes with.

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


def bounds(docs, n_human_words: int, n_object_words: int) -> dict[str, float]:
    """Frame-Acc (0-1) of the five supervised decoders of the module docstring over labelled
    documents (``Document.labels`` per frame), each decoded with counts from the others."""
    import numpy as np

    from wbtm.detection.segments import label_assignment
    from wbtm.eval.metrics import frame_accuracy
    from wbtm.eval.supervised import SupervisedHMM
    from wbtm.features.corpus import Corpus
    from wbtm.features.frames import frame_predictions
    from wbtm.models.params import word_weight

    n_cls = 1 + max(int(np.max(d.labels)) for d in docs)
    classes = [label_assignment(d, n_cls).action_topics for d in docs]
    tau = word_weight(Corpus(tuple(docs), n_human_words, n_object_words), "clip_overlap")
    decoded: dict[str, list] = {"word": [], "hmm": [], "hmm+objects": [], "tempered": [],
                                "tempered+objects": []}
    for i, doc in enumerate(docs):
        others = docs[:i] + docs[i + 1:]
        word = np.zeros((n_cls, n_human_words))
        for j, d in enumerate(docs):
            if j != i:
                np.add.at(word, (classes[j], np.asarray(d.human_words)), 1)
        decoded["word"].append(word.argmax(0)[np.asarray(doc.human_words)])
        decoded["hmm"].append(SupervisedHMM.fit(others, n_cls, n_human_words).decode(doc))
        decoded["hmm+objects"].append(
            SupervisedHMM.fit(others, n_cls, n_human_words, n_object_words).decode(doc))
        decoded["tempered"].append(
            SupervisedHMM.fit(others, n_cls, n_human_words, 0, tau).decode(doc))
        decoded["tempered+objects"].append(
            SupervisedHMM.fit(others, n_cls, n_human_words, n_object_words, tau).decode(doc))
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
    keys = ("word", "hmm", "hmm+objects", "tempered", "tempered+objects")
    print("| scene | training videos | " + " | ".join(keys) + " |")
    print("|---|---|" + "---|" * len(keys))
    for scene in scenes:
        train = training_split(dataset, scene, cache_path(args.cache))
        docs = list(train.documents)
        acc = bounds(docs, train.n_human_words, train.n_object_words)
        print(f"| {scene} | {len(docs)} | "
              + " | ".join(f"{100 * acc[k]:.1f}" for k in keys) + " |", flush=True)


if __name__ == "__main__":
    main()
