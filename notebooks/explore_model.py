# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Exploring a trained WBTM
#
# Train a Watch-Bot topic model on one scene and look inside it:
#
# 1. the **action-topics as example clips**: for each topic, the clips it explains best, with
#    their frames and the action class the topic maps to (the cluster-to-class mapping of the
#    evaluation, fitted on the training split);
# 2. the **learned co-occurrence**: Sigma of the correlated prior, as a correlation matrix, and
#    what it implies for which action- and object-topics appear together in a video;
# 3. the **before/after relations**: the relative-time tables theta (which topic comes after
#    which, and how far apart).
#
# It runs as a plain script too (`python notebooks/explore_model.py`), or in Jupyter through
# jupytext. Settings come from the environment:
#
# | variable | meaning | default |
# |---|---|---|
# | `WBTM_NOTEBOOK_TINY` | `1`: a tiny simulated scene, a short run (the test suite) | off |
# | `WBTM_DATA_ROOT` | a dataset folder (Watch-n-Patch layout) | simulate |
# | `WBTM_SCENE` | the scene to train on | `office` |
# | `WBTM_CACHE_DIR` | simulation and feature cache (shared with `wbtm-eval`) | `~/.cache/wbtm` |
# | `WBTM_NOTEBOOK_OUT` | where figures and `explore_model.json` go | `notebook_out/` |
#
# Off, the run uses the `small` simulated preset and the `conf/` defaults (minutes on 2 cores);
# tiny, seconds, and a model too short-trained to be right: it only shows the machinery.
#
# Figures are drawn with matplotlib when it is installed; otherwise the arrays are printed and
# the pictures are written as PNG with OpenCV.

# %%
import dataclasses
import hashlib
import importlib.resources
import json
import os
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from omegaconf import OmegaConf

from wbtm.config import to_spec
from wbtm.data import open_dataset
from wbtm.eval.mapping import fit_mapping
from wbtm.eval.metrics import clip_confidence
from wbtm.eval.protocol import scene_data
from wbtm.eval.report import write_json, write_png
from wbtm.features.frames import frame_predictions
from wbtm.features.pipeline import build_corpus
from wbtm.features.spec import FeaturesSpec
from wbtm.inference.stickbreak import log_stick_breaking
from wbtm.models.registry import model_spec, train_spec
from wbtm.models.topic_model import TopicModel
from wbtm.sim.generate import simulate
from wbtm.sim.spec import SceneSplit, SimSpec

INTERACTIVE = "ipykernel" in sys.modules  # in Jupyter: show figures; as a script: save them
try:
    import matplotlib

    if not INTERACTIVE:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # matplotlib is optional: arrays are printed instead
    plt = None


def show() -> None:
    """Display the current figures in Jupyter; close them as a script (already saved)."""
    plt.show() if INTERACTIVE else plt.close("all")

TINY = os.environ.get("WBTM_NOTEBOOK_TINY", "") not in ("", "0")
OUT = Path(os.environ.get("WBTM_NOTEBOOK_OUT", "notebook_out"))
OUT.mkdir(parents=True, exist_ok=True)
CACHE = Path(os.environ.get("WBTM_CACHE_DIR")
             or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wbtm")
SCENE = os.environ.get("WBTM_SCENE", "office")
CONF = importlib.resources.files("wbtm.conf")
if TINY:
    torch.set_num_threads(1)
np.set_printoptions(precision=2, suppress=True, linewidth=150)


def conf(path: str) -> dict:
    """A shipped config file (``conf/<path>``) as a plain dict ({} when absent)."""
    f = CONF.joinpath(path)
    return OmegaConf.to_container(OmegaConf.load(str(f))) if f.is_file() else {}


# %% [markdown]
# ## Settings
#
# The full run uses the configs the command-line apps use (`conf/sim/small.yaml`,
# `conf/features/default.yaml`, `conf/model/wbtm.yaml`, `conf/train/default.yaml`); the tiny
# run shrinks every one of them.

# %%
if TINY:
    SIM = SimSpec(preset="notebook-tiny", seed=1, splits=[SceneSplit(SCENE, 2, 2, 0, 1)],
                  duration_scale=0.12, max_actions=3, color_size=(96, 54), depth_size=(64, 53),
                  n_jobs=1, progress=False)
    FEATURES = FeaturesSpec(n_human_words=16, n_object_words=8, kmeans_iters=10,
                            human_pca_dims=16, object_pca_dims=8)
    MODEL = dataclasses.replace(model_spec(conf("model/wbtm.yaml")), n_action_topics=12,
                                n_object_topics=4)
    TRAIN = dataclasses.replace(train_spec(conf("train/quick.yaml")), n_sweeps=100, burn_in=50,
                                checkpoint_every=0)
else:
    SIM = to_spec(conf("sim/small.yaml"), SimSpec, "sim")
    FEATURES = to_spec(conf("features/default.yaml"), FeaturesSpec, "features")
    MODEL = model_spec(conf("model/wbtm.yaml"))
    TRAIN = train_spec(conf("train/default.yaml"))
print("tiny" if TINY else "full", "run;", MODEL.name, "K =", MODEL.n_action_topics,
      "P =", MODEL.n_object_topics, "; sweeps", TRAIN.n_sweeps)

# %% [markdown]
# ## Data: a dataset, or a simulated one (cached like `wbtm-eval` caches it)

# %%
t0 = time.perf_counter()
if os.environ.get("WBTM_DATA_ROOT"):
    ROOT = Path(os.environ["WBTM_DATA_ROOT"]).expanduser()
else:
    key = hashlib.sha256(json.dumps(dataclasses.asdict(SIM), sort_keys=True,
                                    default=str).encode()).hexdigest()[:16]
    ROOT = CACHE / "sim" / f"{SIM.preset}-{key}"
    if not (ROOT / ".complete").is_file():
        print("simulating into", ROOT)
        simulate(SIM, ROOT, overwrite=True)  # a cache folder: one without .complete is redone
        (ROOT / ".complete").write_text("ok\n")
dataset = open_dataset(ROOT)
corpus, dictionaries = build_corpus(dataset, SCENE, FEATURES, cache_dir=CACHE, progress=False)
scene = scene_data(dataset, SCENE, corpus)
class_names = scene.class_names


def class_name(c: int) -> str:
    """Class id (1-based; 0: no action) to its name."""
    if c == 0:
        return "(no action)"
    return class_names[c - 1] if c <= len(class_names) and class_names[c - 1] else f"#{c}"


print(f"{ROOT}: scene {SCENE!r}, {len(scene.train)} training and {len(scene.test)} test videos,"
      f" {corpus.n_human_words} human-words, {corpus.n_object_words} object-words "
      f"({time.perf_counter() - t0:.1f} s)")

# %% [markdown]
# ## Train

# %%
t0 = time.perf_counter()
if not scene.train.has_objects and MODEL.use_objects:
    # a skeleton-only dataset has no object-words: WBTM without objects is CaTM
    print("no object-words in this dataset: training CaTM instead of WBTM")
    MODEL = dataclasses.replace(model_spec(conf("model/catm.yaml")),
                                n_action_topics=MODEL.n_action_topics,
                                n_object_topics=MODEL.n_object_topics)
model = TopicModel(MODEL, TRAIN).fit(scene.train)
print(f"fitted in {time.perf_counter() - t0:.1f} s")
print(model.summary())
per_word = [row["loglik/per_word"] for row in model.history_]
if plt is not None:
    plt.figure(figsize=(5, 3))
    plt.plot(range(1, len(per_word) + 1), per_word)
    plt.xlabel("sweep")
    plt.ylabel("log-likelihood per word")
    plt.tight_layout()
    plt.savefig(OUT / "training_curve.png")
    show()
else:
    print("log-likelihood per word by sweep:", np.round(per_word, 3))

# %% [markdown]
# ## Action-topics as example clips
#
# Topics are mapped to classes as the evaluation maps them (each topic to the class it
# overlaps most on the training frames). For every topic: its share of the clips, its class,
# its purity (the fraction of its frames that carry that class) and the three clips it
# explains best (highest posterior probability), with their frame ranges and true classes.

# %%
K = model.n_action_topics
train_docs = scene.train.documents
train_a = {a.name: a for a in model.infer(scene.train)}
frame_topics, frame_labels = [], []
for doc in train_docs:
    a = train_a[doc.name]
    z, _ = frame_predictions(a.action_topics, doc.frame_ranges, len(doc.labels),
                             clip_confidence(a.action_topics, a.action_probs), "centre")
    frame_topics.append(z)
    frame_labels.append(np.asarray(doc.labels, np.int64))
topic_classes = fit_mapping(frame_topics, frame_labels, K)
all_z = np.concatenate(frame_topics)
all_y = np.concatenate(frame_labels)
clip_share = np.bincount(np.concatenate([train_a[d.name].action_topics for d in train_docs]),
                         minlength=K) / sum(d.num_clips for d in train_docs)

examples: dict[int, list[dict]] = {}
for k in range(K):
    scored = [(float(p), doc, int(c)) for doc in train_docs
              for c, p in enumerate(train_a[doc.name].action_probs[:, k])]
    scored.sort(key=lambda s: -s[0])
    rows: list[dict] = []
    for prob, doc, c in scored:  # best first, no two overlapping clips of one video
        f0, f1 = (int(x) for x in doc.frame_ranges[c])
        if any(r["video"] == doc.name and r["frames"][0] < f1 and f0 < r["frames"][1]
               for r in rows):
            continue
        truth = np.bincount(np.asarray(doc.labels[f0:f1], np.int64)).argmax()
        rows.append({"video": doc.name, "clip": c, "frames": [f0, f1], "prob": prob,
                     "true_class": class_name(int(truth))})
        if len(rows) == 3 or prob < 0.5:
            break
    examples[k] = rows
    mine = all_z == k
    purity = float(np.mean(all_y[mine] == topic_classes[k])) if mine.any() else float("nan")
    print(f"topic {k:2d}: {100 * clip_share[k]:4.1f}% of clips -> {class_name(topic_classes[k])}"
          f" (purity {purity:.2f})")
    for r in rows:
        print(f"    {r['video']} clip {r['clip']:4d} frames {r['frames'][0]}-{r['frames'][1]}"
              f"  p={r['prob']:.2f}  true: {r['true_class']}")

# %% [markdown]
# The same clips as pictures (the middle frame of each), one row per topic, when the dataset
# has colour frames.

# %%
montage = None
if scene.frames is not None:
    rows_img = []
    for k in range(K):
        tiles = []
        for r in examples[k]:
            img = scene.frames(r["video"], (r["frames"][0] + r["frames"][1]) // 2)
            if img is not None:
                tiles.append(np.asarray(img, np.uint8))
        if tiles:
            h, w = tiles[0].shape[:2]
            tiles += [np.full((h, w, 3), 255, np.uint8)] * (3 - len(tiles))
            row = np.concatenate([t[:h, :w] for t in tiles], axis=1)
            scale = 120 / h  # every row 120 pixels high, whatever the frames' size
            row = cv2.resize(row, (round(row.shape[1] * scale), 120),
                             interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_NEAREST)
            cv2.putText(row, f"topic {k}: {class_name(topic_classes[k])}", (4, 14),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 0), 1, cv2.LINE_AA)
            rows_img.append(row)
    if rows_img:
        montage = np.concatenate(rows_img, axis=0)
        write_png(OUT / "topic_examples.png", montage)
        if plt is not None:
            plt.figure(figsize=(6, 1.2 * len(rows_img)))
            plt.imshow(montage)
            plt.axis("off")
            show()
        print("example clips:", OUT / "topic_examples.png", montage.shape)

# %% [markdown]
# ## Learned co-occurrence
#
# WBTM's prior on a video's topic proportions is a correlated Gaussian on the stick-breaking
# coordinates v = (v1, v2) (K-1 action sticks, then P-1 object sticks), with mean mu and
# covariance Sigma. Sigma as a correlation matrix is the direct view; drawing v from
# N(mu, Sigma) and breaking sticks shows what it means for the topics: the correlation of the
# action-topic proportions pi1 with each other and with the object-topic proportions pi2.

# %%
sigma = model.sigma_.cpu().numpy()
mu = model.mu_.cpu().numpy()
sd = np.sqrt(np.diag(sigma))
sigma_corr = sigma / sd[:, None] / sd[None, :]
print("Sigma as correlation, shape", sigma_corr.shape)
print(sigma_corr)

rng = np.random.default_rng(0)
v = torch.as_tensor(rng.multivariate_normal(mu, sigma, size=2000 if TINY else 20000))
pi1 = log_stick_breaking(v[:, : K - 1]).exp().numpy()
P = model.n_object_topics
parts = [pi1] + ([log_stick_breaking(v[:, K - 1:]).exp().numpy()] if P > 1 else [])
joint = np.corrcoef(np.concatenate(parts, axis=1), rowvar=False)
cooccurrence = joint[:K, :K]            # action-topic vs action-topic
action_object = joint[:K, K:]           # action-topic vs object-topic ((K, 0) without objects)
pairs = sorted(((cooccurrence[a, b], a, b) for a in range(K) for b in range(a + 1, K)),
               reverse=True)
print("action-topics that appear together most (correlation of their proportions):")
for r, a, b in pairs[:5]:
    print(f"    {a:2d} {class_name(topic_classes[a]):>16s} & {b:2d} "
          f"{class_name(topic_classes[b]):<16s} {r:+.2f}")
if P > 1:
    print("each action-topic's most correlated object-topic:",
          {k: int(np.argmax(action_object[k])) for k in range(K)})
if plt is not None:
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, m, title in ((axes[0], sigma_corr, "Sigma as correlation (sticks)"),
                         (axes[1], cooccurrence, "corr(pi1_a, pi1_b)")):
        im = ax.imshow(m, vmin=-1, vmax=1, cmap="RdBu_r")
        ax.set_title(title)
        fig.colorbar(im, ax=ax)
    fig.tight_layout()
    fig.savefig(OUT / "cooccurrence.png")
    show()
else:
    print("implied action-topic co-occurrence (correlation of pi1):")
    print(cooccurrence)

# %% [markdown]
# ## Before/after relations
#
# For a clip m of topic a and a clip n of topic b, `p_after[a, b]` = P(m comes after n), and
# when it does, t_m - t_n is normal with mean `mean_after[a, b]` (in units of the video's
# length). The strongest orderings are the model's "what follows what".

# %%
tables = model.time_
p_after = tables.log_after.exp().cpu().numpy()
mean_after = tables.mean_pos.cpu().numpy()
sd_after = tables.var_pos.sqrt().cpu().numpy()
active = [k for k in range(K) if clip_share[k] >= 0.01]
print("P(a after b), rows a, columns b (active topics", active, ")")
print(p_after[np.ix_(active, active)])
print("mean gap t_a - t_b when a is after b:")
print(mean_after[np.ix_(active, active)])
orderings = sorted(((p_after[a, b], a, b) for a in active for b in active if a != b),
                   reverse=True)
print("strongest orderings:")
for p, a, b in orderings[:6]:
    print(f"    {class_name(topic_classes[a])} (topic {a}) after {class_name(topic_classes[b])}"
          f" (topic {b}): p={p:.2f}, gap {mean_after[a, b]:.2f} ± {sd_after[a, b]:.2f}")
if plt is not None:
    plt.figure(figsize=(4.5, 4))
    plt.imshow(p_after, vmin=0, vmax=1, cmap="viridis")
    plt.colorbar(label="P(row after column)")
    plt.xlabel("topic b")
    plt.ylabel("topic a")
    plt.tight_layout()
    plt.savefig(OUT / "before_after.png")
    show()

# %% [markdown]
# ## Saved summary

# %%
summary = {
    "root": str(ROOT), "scene": SCENE, "tiny": TINY, "n_action_topics": K,
    "n_object_topics": P, "sweeps": model.sweeps_done_,
    "topics": [{"topic": k, "class": class_name(topic_classes[k]),
                "clip_share": float(clip_share[k]), "examples": examples[k]} for k in range(K)],
    "sigma_correlation": sigma_corr, "cooccurrence": cooccurrence, "p_after": p_after,
    "mean_after": mean_after,
}
write_json(OUT / "explore_model.json", summary)
print("wrote", OUT / "explore_model.json")
