"""The sampler's ablation on a dataset's TRAINING split: each temporal-coherence change of WBTM
on its own and all together, with the temporal weight c re-examined, over seeds; and the HMM
baseline's emission weight and sticky prior.

For every configuration and seed it fits WBTM (or CaTM, or the HMM) on the training videos of
each scene,
infers them with the globals fixed and scores the training split under its own topic-to-class
mapping: segments per video against the true count, Frame-Acc, Seg-Acc, Seg-AP, the share of
the videos' actions whose class owns a topic ("actions named"), and Frame-Acc and Seg-Acc with
each video scored under the mapping fitted on the other half of the videos (even / odd), which
does not reward more topics for fitting their own videos' labels; every row also
holds its mean post-burn-in joint log-likelihood (``loglik_joint``, what ``train.n_chains``
chooses chains by; the HMM's, its last EM log-likelihood). Nothing here
looks at the test split, so its tables can choose defaults. Writes ``choose_sampler.json``
and ``choose_sampler.md`` in ``--out`` (a row per configuration and scene, mean ± std over
seeds), one line per run as it goes.

    python scripts/choose_sampler.py DATASET --out runs/choose [--seeds 0,1,2]
        [--configs paper,chain,...] [--scenes office,kitchen] [--sweeps 200]
        [--clip-length 10] [--chains 1]

DATASET is a dataset folder (``wbtm-simulate preset=bench out=DATASET``); features come from
the cache (``--cache``, default ~/.cache/wbtm), extracted first when missing.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

# (method, paper, overrides): the single changes on top of the paper's model (c = 1, as the
# paper's sampler was chosen); "all" is every temporal-coherence switch on, c = 0.3, started as
# the paper's model is (random topics and LDA sweeps: the default before the windowed start);
# "windows" is today's default preset (the start from windowed word histograms, docs/design.md,
# *Initialisation*); "(c=1)" marks the rows measured before c was chosen, at c = 1; the
# "hmm" rows override the paper's HMM (HMMSpec's defaults; "sticky": a self-transition
# pseudo-count of 100)
_R = {"init": "lda"}
_C1 = {"temporal_weight": 1.0, **_R}
CONFIGS = {
    "paper": ("wbtm", True, {}),
    "marginal": ("wbtm", True, {"z1_objects": "marginal"}),
    "temper": ("wbtm", True, {"word_temper": "clip_overlap"}),
    "sharing": ("wbtm", True, {"object_sharing": 20.0}),
    "chain": ("wbtm", True, {"sticky_chain": True}),
    "chain+temper": ("wbtm", True, {"sticky_chain": True, "word_temper": "clip_overlap"}),
    "all": ("wbtm", False, {**_R}),
    "all (c=1)": ("wbtm", False, _C1),
    "all, z2 summed out, no object chain (c=1)": ("wbtm", False, {
        "object_chain": False, "z1_objects": "marginal", **_C1}),
    "all, z2 summed out, no object chain, c=0.3": ("wbtm", False, {
        "object_chain": False, "z1_objects": "marginal", **_R}),
    "all, no object chain (c=1)": ("wbtm", False, {"object_chain": False, **_C1}),
    "all c=3": ("wbtm", False, {"temporal_weight": 3.0, **_R}),
    "all c=0.1": ("wbtm", False, {"temporal_weight": 0.1, **_R}),
    "all c=0": ("wbtm", False, {"temporal_weight": 0.0, **_R}),
    "all sharing=5 (c=1)": ("wbtm", False, {"object_sharing": 5.0, **_C1}),
    "all sharing=50 (c=1)": ("wbtm", False, {"object_sharing": 50.0, **_C1}),
    "all eps fixed 0.01": ("wbtm", False, {"sample_switch": False, **_R}),
    "all eps fixed 0.05": ("wbtm", False, {"sample_switch": False, "switch_prob": 0.05, **_R}),
    "all K=12": ("wbtm", False, {"n_action_topics": 12, **_R}),
    "all transitions": ("wbtm", False, {"transitions": True, **_R}),
    "all K=15": ("wbtm", False, {"n_action_topics": 15, **_R}),
    "all K=30": ("wbtm", False, {"n_action_topics": 30, **_R}),
    "all K=40": ("wbtm", False, {"n_action_topics": 40, **_R}),
    **{f"all temper x{m:g}": ("wbtm", False, {"word_temper_scale": m, **_R})
       for m in (2.0, 4.0)},
    "windows": ("wbtm", False, {}),
    **{f"windows W={w}": ("wbtm", False, {"init_window": w}) for w in (15, 30, 100)},
    "catm paper": ("catm", True, {}),
    "catm all": ("catm", False, {**_R}),
    "catm all (c=1)": ("catm", False, _C1),
    "catm all K=12": ("catm", False, {"n_action_topics": 12, **_R}),
    "catm all transitions": ("catm", False, {"transitions": True, **_R}),
    "catm windows": ("catm", False, {}),
    **{f"catm windows W={w}": ("catm", False, {"init_window": w}) for w in (15, 30, 100)},
    "hmm": ("hmm", True, {}),
    **{f"hmm w={w}": ("hmm", False, {"emission_weight": w}) for w in (0.5, 0.2, 0.1, 0.05)},
    **{f"hmm w={w} sticky": ("hmm", False, {"emission_weight": w,
                                            "self_transition_pseudocount": 100.0})
       for w in (0.2, 0.05)},
}


def training_split(dataset, scene: str, cache: Path | None, clip_length: int = 0):
    """The training split of a scene's corpus (features from ``cache``; ``clip_length`` 0: the
    features' default); also used by word_bound.py and oracle_ranking.py."""
    from wbtm.features.pipeline import build_corpus
    from wbtm.features.spec import FeaturesSpec

    spec = FeaturesSpec(clip_length=clip_length) if clip_length else FeaturesSpec()
    corpus, _ = build_corpus(dataset, scene, spec, cache_dir=cache, progress=False)
    names = set(corpus.meta.get("train", dataset.scenes[scene].train))
    return replace(corpus, documents=tuple(d for d in corpus.documents if d.name in names))


def score(docs, assignments, k: int) -> dict[str, float]:
    from wbtm.eval.mapping import apply_mapping, fit_mapping
    from wbtm.eval.metrics import (
        clip_confidence,
        frame_accuracy,
        run_count,
        segment_accuracy,
        segment_average_precision,
    )
    from wbtm.features.frames import frame_predictions

    frames = [frame_predictions(a.action_topics, d.frame_ranges, d.num_frames,
                                clip_confidence(a.action_topics, a.action_probs))
              for d, a in zip(docs, assignments, strict=True)]
    mapping = fit_mapping([z for z, _ in frames], [d.labels for d in docs], k)
    labels = [np.asarray(d.labels, np.int64) for d in docs]
    classes = [apply_mapping(z, mapping) for z, _ in frames]
    # the mapping fitted on the other half of the videos (even / odd): more topics always fit
    # their own videos' labels better, so the in-sample mapping favours larger K
    half = np.arange(len(docs)) % 2
    held = [None] * len(docs)
    for h in (0, 1):
        m = fit_mapping([z for (z, _), g in zip(frames, half, strict=True) if g != h],
                        [d.labels for d, g in zip(docs, half, strict=True) if g != h], k)
        for i in np.flatnonzero(half == h):
            held[i] = apply_mapping(frames[i][0], m)
    named = set(mapping.tolist())
    occurring = [c for y in labels for c in np.unique(y) if c != 0]
    return {
        "segments": float(np.mean([run_count(a.action_topics) for a in assignments])),
        "true_segments": float(np.mean([run_count(d.labels, drop=0) for d in docs])),
        "frame_acc": frame_accuracy(labels, classes).mean,
        "seg_acc": segment_accuracy(labels, classes).mean,
        "seg_ap": segment_average_precision(labels, classes, [c for _, c in frames]).mean,
        # the share of the videos' actions whose class owns a topic: the others can never be
        # named, so they can never be found missing (forgotten-action detection)
        "classes_named": float(np.mean([c in named for c in occurring])) if occurring else 0.0,
        "frame_acc_held": frame_accuracy(labels, held).mean,
        "seg_acc_held": segment_accuracy(labels, held).mean,
    }


def _cell(rows: list[dict], key: str, scale: float = 100.0) -> str:
    v = np.array([x[key] for x in rows]) * scale
    return f"{v.mean():.1f} ± {v.std(ddof=1) if len(v) > 1 else 0:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--scenes", default="")
    ap.add_argument("--sweeps", type=int, default=200)
    ap.add_argument("--cache", default="")
    ap.add_argument("--chains", type=int, default=1,
                    help="chains per fit (train.n_chains; 1: one chain a seed, as the "
                         "configurations were compared)")
    ap.add_argument("--clip-length", type=int, default=0,
                    help="frames per clip of the features (0: features.clip_length's default)")
    args = ap.parse_args()

    from wbtm.cli.features import cache_path
    from wbtm.data import open_dataset
    from wbtm.models.hmm import HMM, HMMSpec
    from wbtm.models.spec import TrainSpec, preset
    from wbtm.models.topic_model import TopicModel

    torch.set_num_threads(1)
    dataset = open_dataset(Path(args.dataset))
    scenes = args.scenes.split(",") if args.scenes else sorted(dataset.scenes)
    configs = args.configs.split(",")
    unknown = [c for c in configs if c not in CONFIGS]
    if unknown:
        raise SystemExit(f"--configs: unknown {unknown}; known: {list(CONFIGS)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cache = cache_path(args.cache)
    rows = []
    for scene in scenes:
        train = training_split(dataset, scene, cache, args.clip_length)
        for name in configs:
            method, paper, overrides = CONFIGS[name]
            for seed in map(int, args.seeds.split(",")):
                if method == "hmm":
                    model, corpus = HMM(HMMSpec(**overrides, seed=seed)), train
                else:
                    spec = preset(method, paper=paper, **overrides)
                    corpus = train if spec.use_objects else replace(train, n_object_words=0)
                    model = TopicModel(spec, TrainSpec(n_sweeps=args.sweeps,
                                                       burn_in=args.sweeps // 2, seed=seed,
                                                       n_chains=args.chains))
                t0 = time.perf_counter()
                model.fit(corpus)
                fit_s = time.perf_counter() - t0
                row = {"scene": scene, "config": name, "seed": seed, "fit_s": round(fit_s, 1),
                       "switch_prob": getattr(model, "switch_prob_", None),
                       "chain_accept": (model.history_[-1].get("chain/accept")
                                        if method != "hmm" else None),
                       "transition_weight": getattr(model, "trans_weight_", None),
                       "loglik_joint": (model.history_[-1]["loglik/joint"] if method == "hmm"
                                        else model.chain_loglik_[model.chain_]),
                       **score(corpus.documents, model.infer(corpus), model.n_action_topics)}
                rows.append(row)
                print(json.dumps(row), flush=True)
                (out / "choose_sampler.json").write_text(json.dumps(rows, indent=1))
    lines = ["| scene | configuration | segments / video (true) | Frame-Acc | Seg-Acc | Seg-AP | "
             "actions named | Frame-Acc, Seg-Acc (held-out mapping) |",
             "|---|---|---|---|---|---|---|---|"]
    for scene in scenes:
        for name in configs:
            r = [x for x in rows if x["scene"] == scene and x["config"] == name]
            lines.append(f"| {scene} | {name} | {_cell(r, 'segments', 1)} "
                         f"({r[0]['true_segments']:.1f}) | {_cell(r, 'frame_acc')} | "
                         f"{_cell(r, 'seg_acc')} | {_cell(r, 'seg_ap')} | "
                         f"{_cell(r, 'classes_named')} | {_cell(r, 'frame_acc_held')}, "
                         f"{_cell(r, 'seg_acc_held')} |")
    (out / "choose_sampler.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
