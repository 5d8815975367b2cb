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
# # A reminder, step by step (Algorithm 1)
#
# One test video through Watch-Bot's forgotten-action detection as the paper has it (Eq. 3,
# forget_score, the threshold chosen on the training split's forgotten videos), every step
# spelled out with the same functions `wbtm-eval` uses (`wbtm.detection`). wbtm's default ranks
# the candidates by what normal videos showed and calibrates without labels
# (`docs/design.md`, *Eq. 3 and the forgotten-action ranking*); this walkthrough follows the
# paper (`detect.ranking=paper detect.claim_score=forget_score detect.calibration=labelled`):
#
# 1. assign action-topics to the query's clips (inference with the learned model);
# 2. merge clips into **segments** and find the **segmentation points**;
# 3. the **missing action-topics** (claim "none" when every topic is present);
# 4. score every (missing action-topic, object-topic, point) **tuple** with Eq. 3 and keep the
#    top three;
# 5. the **candidate** training segments of those topics, each scored with **forget_score**;
# 6. the **threshold**, chosen on the training split's forgotten videos;
# 7. **locate** the related object in the current (last) frame: superpixels near the object
#    seen in the query and in the retrieved segment, merged, the largest boxed.
#
# At the end the step-by-step result is checked against `wbtm.detection.detect.detect`. In the
# tiny mode the model is too short-trained to be right (it only shows the machinery); run it
# without `WBTM_NOTEBOOK_TINY` for a meaningful answer. Settings come from
# the environment, as in `explore_model.py`: `WBTM_NOTEBOOK_TINY=1` (a tiny simulated scene,
# seconds), `WBTM_DATA_ROOT`, `WBTM_SCENE` (default `office`), `WBTM_VIDEO` (a test video name;
# default the first test video with a forgotten action), `WBTM_CACHE_DIR`,
# `WBTM_NOTEBOOK_OUT` (default `notebook_out/`).

# %%
import dataclasses
import hashlib
import importlib.resources
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from wbtm.config import to_spec
from wbtm.data import open_dataset
from wbtm.detection.bank import SegmentBank
from wbtm.detection.calibration import choose_threshold
from wbtm.detection.detect import apply_threshold, detect
from wbtm.detection.locate import locate_object
from wbtm.detection.score import forget_score
from wbtm.detection.segments import clip_segments, segmentation_points
from wbtm.detection.spec import DetectSpec
from wbtm.eval.mapping import fit_mapping
from wbtm.eval.metrics import (
    box_iou,
    clip_confidence,
    forgotten_correct,
    object_correct,
)
from wbtm.eval.protocol import scene_data
from wbtm.eval.report import detection_picture, write_json, write_png
from wbtm.features.frames import frame_predictions
from wbtm.features.pipeline import build_corpus
from wbtm.features.spec import FeaturesSpec
from wbtm.models.registry import model_spec, train_spec
from wbtm.models.topic_model import TopicModel
from wbtm.sim.generate import simulate
from wbtm.sim.spec import SceneSplit, SimSpec

INTERACTIVE = "ipykernel" in sys.modules
try:
    import matplotlib

    if not INTERACTIVE:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # matplotlib is optional
    plt = None

TINY = os.environ.get("WBTM_NOTEBOOK_TINY", "") not in ("", "0")
OUT = Path(os.environ.get("WBTM_NOTEBOOK_OUT", "notebook_out"))
OUT.mkdir(parents=True, exist_ok=True)
CACHE = Path(os.environ.get("WBTM_CACHE_DIR")
             or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wbtm")
SCENE = os.environ.get("WBTM_SCENE", "office")
CONF = importlib.resources.files("wbtm.conf")
if TINY:
    torch.set_num_threads(1)


def conf(path: str) -> dict:
    """A shipped config file (``conf/<path>``) as a plain dict ({} when absent)."""
    f = CONF.joinpath(path)
    return OmegaConf.to_container(OmegaConf.load(str(f))) if f.is_file() else {}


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
PAPER = dataclasses.replace(to_spec(conf("detect/default.yaml"), DetectSpec, "detect"),
                            ranking="paper", claim_score="forget_score", calibration="labelled")
RULE, ENDS, MIN_RUN = PAPER.frame_rule, PAPER.include_video_ends, PAPER.min_run_clips

# %% [markdown]
# ## Data and model
#
# The scene (simulated unless `WBTM_DATA_ROOT` is set, cached like `wbtm-eval` caches it), its
# features, and WBTM trained on the training split; topics are mapped to classes on the
# training frames, as the evaluation does.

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
corpus, _ = build_corpus(dataset, SCENE, FEATURES, cache_dir=CACHE, progress=False)
scene = scene_data(dataset, SCENE, corpus)
if not scene.train.has_objects and MODEL.use_objects:
    # a skeleton-only dataset has no object-words: WBTM without objects is CaTM
    print("no object-words in this dataset: training CaTM instead of WBTM")
    MODEL = dataclasses.replace(model_spec(conf("model/catm.yaml")),
                                n_action_topics=MODEL.n_action_topics,
                                n_object_topics=MODEL.n_object_topics)
model = TopicModel(MODEL, TRAIN).fit(scene.train)
K = model.n_action_topics
train_docs = scene.train.documents
train_a = {a.name: a for a in model.infer(scene.train)}


def frame_topics(doc, a):
    return frame_predictions(a.action_topics, doc.frame_ranges, len(doc.labels),
                             clip_confidence(a.action_topics, a.action_probs), RULE)[0]


topic_classes = fit_mapping([frame_topics(d, train_a[d.name]) for d in train_docs],
                            [d.labels for d in train_docs], K)


def class_name(c: int | None) -> str:
    if not c:
        return "(none)"
    names = scene.class_names
    return names[c - 1] if c <= len(names) and names[c - 1] else f"#{c}"


print(f"{ROOT}: {len(scene.train)} training / {len(scene.test)} test videos; {MODEL.name} "
      f"K={K}, P={model.n_object_topics}; topic -> class:",
      {k: class_name(int(c)) for k, c in enumerate(topic_classes)},
      f"({time.perf_counter() - t0:.1f} s)")

# %% [markdown]
# ## The query
#
# A test video in which the person forgot an action (the ground truth is only used to judge
# the answer at the end).

# %%
test_docs = {d.name: d for d in scene.test.documents}
wanted = os.environ.get("WBTM_VIDEO")
if wanted:
    query = test_docs[wanted]
else:
    forgotten_tests = [d for d in scene.test.documents if scene.truth_of(d.name).forgotten_class]
    query = (forgotten_tests or list(scene.test.documents))[0]
truth = scene.truth_of(query.name)
print(f"query {query.name}: {query.num_clips} clips, {len(query.labels)} frames; truth: "
      f"forgot {class_name(truth.forgotten_class)}, object box {truth.object_box}")

# %% [markdown]
# ## Step 1: action-topics of the query's clips
#
# Inference with the learned globals fixed; each clip takes its most probable topic.

# %%
assignment = model.infer(dataclasses.replace(scene.test, documents=(query,)))[0]
z = assignment.action_topics
runs = np.flatnonzero(np.diff(z)) + 1
starts, ends = np.concatenate([[0], runs]), np.concatenate([runs, [z.size]])
print("clip topics as runs (topic x clips):",
      " ".join(f"{z[s]}x{e - s}" for s, e in zip(starts, ends, strict=True)))

# %% [markdown]
# ## Step 2: segments and segmentation points
#
# A segment is a run of clips with one topic, over the frames those clips cover under the
# evaluation's clip-to-frame rule; a segmentation point lies between two segments (at the mean
# timestamp of the last clip of one and the first of the next).

# %%
segments = clip_segments(query, assignment, RULE)
points = segmentation_points(query, segments, ENDS)
SHOW = 12  # rows printed of long lists
print(f"{len(segments)} segments, {len(points)} segmentation points")
for i, s in enumerate(segments[:SHOW]):
    print(f"segment {i}: topic {s.action_topic} ({class_name(int(topic_classes[s.action_topic]))})"
          f", clips {s.clip_start}-{s.clip_end}, frames {s.start}-{s.end}")
for j, b in enumerate(points[:SHOW]):
    print(f"point {j}: t={b.time:.3f}, frame {b.frame}, between segments {b.before} and "
          f"{b.after}")
if max(len(segments), len(points)) > SHOW:
    print(f"... (first {SHOW} shown)")

# %% [markdown]
# ## Step 3: missing action-topics
#
# Topics the model knows but the query never shows. With none missing, Watch-Bot claims that
# nothing was forgotten.

# %%
present = {int(k) for k in np.unique(z)}
missing = [k for k in range(K) if k not in present]
print("present:", sorted(present), " missing:", missing,
      [class_name(int(topic_classes[k])) for k in missing])

# %% [markdown]
# ## Step 4: candidate tuples (Eq. 3)
#
# For every missing action-topic k, object-topic p and segmentation point t_s the model scores
# log pi1[k] + log pi2[p] + w log p(t_s | topics, theta) + the word term; the top three tuples go
# on.

# %%
ranked = [c for c in model.forgotten_candidates(query, assignment,
                                                np.array([b.time for b in points]))
          if c.action_topic not in present and 0 <= c.boundary < len(points)]
ranked.sort(key=lambda c: -c.log_score)
top, seen = [], set()
for c in ranked:
    if (c.action_topic, c.object_topic, c.boundary) not in seen:
        seen.add((c.action_topic, c.object_topic, c.boundary))
        top.append(c)
    if len(top) == PAPER.top_tuples:
        break

def log_prior(c) -> float:
    """log pi1[k] + log pi2[p] of a tuple, from the query's inferred topic proportions."""
    lp = math.log(max(float(assignment.action_prior[c.action_topic]), 1e-300))
    if c.object_topic is not None and assignment.object_prior is not None:
        lp += math.log(max(float(assignment.object_prior[c.object_topic]), 1e-300))
    return lp


print(f"{len(ranked)} tuples; the best ten (* = kept), with the score split into the prior "
      "terms and the rest (time + word terms):")
for c in ranked[:10]:
    print(f"  {'*' if c in top else ' '} action-topic {c.action_topic} "
          f"({class_name(int(topic_classes[c.action_topic]))}), object-topic {c.object_topic},"
          f" point {c.boundary} (t={points[c.boundary].time:.2f}): log score "
          f"{c.log_score:.2f} = prior {log_prior(c):.2f} + {c.log_score - log_prior(c):.2f}")

# %% [markdown]
# ## Step 5: candidate segments and forget_score
#
# Each kept tuple brings the training segments of its action-topic (and object-topic, when
# any has it). A candidate inserted at the point should differ from its neighbours in the
# middle and match them at the joins: forget_score = ave(D(middle, tail before), D(middle,
# front after)) - max(D(front, tail before), D(tail, front after)), D the mean distance of
# frame features. The highest score wins.

# %%
bank = SegmentBank.from_corpus(scene.train, list(train_a.values()), RULE, MIN_RUN)
feats = np.asarray(query.frame_features)
table = []
for c in top:
    b = points[c.boundary]
    before = None if b.before is None else feats[segments[b.before].start:segments[b.before].end]
    after = None if b.after is None else feats[segments[b.after].start:segments[b.after].end]
    for s in bank.candidates(c.action_topic, c.object_topic):
        seg = bank.features(s)
        if seg.shape[0]:
            table.append((forget_score(seg, before, after), c, s))
best_score, best_tuple, best_segment = max(table, key=lambda r: r[0]) if table else (None,) * 3
for score, c, s in sorted(table, key=lambda r: -r[0])[:8]:
    print(f"  {score:+.3f}  {s.video} frames {s.start}-{s.end} (topic {s.action_topic}, "
          f"object-topic {s.object_topic}) at point {c.boundary}")
print(f"{len(table)} candidates; best: {best_segment}")

# %% [markdown]
# ## Step 6: the threshold
#
# The same steps on every training video with a forgotten action (never retrieving from the
# video itself) give scores and right/wrong answers; the threshold is the one that maximises
# FA-Acc on them. The query claims a forgotten action when its best score reaches it.

# %%
scores, oks, forgot = [], [], []
for doc in train_docs:
    t = scene.truth_of(doc.name)
    if not t.forgotten_class:
        continue
    d = detect(doc, train_a[doc.name], bank, PAPER, estimator=model, topic_classes=topic_classes,
               exclude_video=doc.name)
    seg_labels = None if d.video is None else bank.frame_labels(d.video, d.start, d.end)
    scores.append(d.score)
    oks.append(d.video is not None and forgotten_correct(t.forgotten_class, True, seg_labels))
    forgot.append(True)
    print(f"  {doc.name}: best score {d.score}, right segment: {oks[-1]}")
threshold = choose_threshold(scores, oks, forgot) if scores else -math.inf
claimed = best_score is not None and best_score >= threshold
answer = (f"forgotten: {class_name(int(topic_classes[best_tuple.action_topic]))}" if claimed
          else "none")
print(f"threshold {threshold:.3f}; query's best score "
      f"{'-' if best_score is None else f'{best_score:.3f}'} -> {answer}")

# %% [markdown]
# ## Step 7: locate the related object in the current frame
#
# Start from the object's box seen in the query (its last clip with the chosen object-topic);
# in the current (last) frame take the superpixels near it whose colour matches the object's
# crops from the query and from the retrieved segment, merge adjacent ones and box the largest.
# Done here for the best candidate even when it is below the threshold, to show what Watch-Bot
# would point at.

# %%
def read(video, frame):
    return None if scene.frames is None or frame is None else scene.frames(video, int(frame))


def crop(img, box):
    """The pixels of ``box`` in ``img`` (outward to whole pixels, as wbtm-eval crops them)."""
    if img is None or box is None:
        return None
    h, w = img.shape[:2]
    x0, y0 = max(0, math.floor(box[0])), max(0, math.floor(box[1]))
    x1, y1 = min(w, math.ceil(box[2])), min(h, math.ceil(box[3]))
    return img[y0:y1, x0:x1] if x1 > x0 and y1 > y0 else None


located_box, qbox, qframe = None, None, None
if (best_tuple is not None and query.object_boxes is not None
        and query.object_words is not None and assignment.object_topics is not None):
    # the object extracted in the query: its last clip with an object of the chosen
    # object-topic (else its last clip with any object), seen in that clip's last frame
    boxes = np.asarray(query.object_boxes, np.float64)
    valid = np.all(np.isfinite(boxes), axis=1) & (np.asarray(query.object_words) >= 0)
    same = valid & (np.asarray(assignment.object_topics) == best_tuple.object_topic)
    pick = np.flatnonzero(same if same.any() else valid)
    if pick.size:
        qbox = tuple(float(v) for v in boxes[pick[-1]])
        qframe = int(query.frame_ranges[pick[-1]][1]) - 1
    current = read(query.name, len(query.labels) - 1)
    if current is None:
        located_box = qbox  # no colour frames: the box extracted in the query
    else:
        located_box = locate_object(
            current, qbox, best_segment.box,
            reference_patch=crop(read(best_segment.video, best_segment.box_frame),
                                 best_segment.box),
            query_patch=crop(read(query.name, qframe), qbox), spec=PAPER.locate)
print("query's object box:", qbox, "\nlocated box:", located_box,
      "\ntrue box:", truth.object_box)
if truth.object_box is not None and located_box is not None:
    print(f"IoU with the truth {box_iou(truth.object_box, located_box):.2f} "
          f"(FO-Acc counts > 0.4)")

# %% [markdown]
# ## Check against `detect` and judge the answer

# %%
detection = apply_threshold(
    detect(query, assignment, bank, PAPER, estimator=model, topic_classes=topic_classes),
    threshold)
stepwise = {
    "forgotten": bool(claimed), "action_topic": None if best_tuple is None
    else best_tuple.action_topic, "object_topic": None if best_tuple is None
    else best_tuple.object_topic, "boundary": None if best_tuple is None else best_tuple.boundary,
    "video": None if best_segment is None else best_segment.video,
    "start": None if best_segment is None else best_segment.start,
    "end": None if best_segment is None else best_segment.end, "score": best_score,
    "query_box": qbox, "query_box_frame": qframe,
}
matches = all(getattr(detection, k) == v for k, v in stepwise.items())
print("step by step == detection.detect:", matches)
seg_labels = (None if not claimed else bank.frame_labels(best_segment.video, best_segment.start,
                                                         best_segment.end))
fa_correct = forgotten_correct(truth.forgotten_class, claimed, seg_labels)
fo_correct = (None if truth.object_box is None or not MODEL.use_objects  # FO-Acc: n/a
              else object_correct(truth.object_box, located_box if claimed else None))
print(f"FA correct: {fa_correct}; FO correct: {fo_correct}")

current = read(query.name, len(query.labels) - 1)
if current is not None and best_segment is not None:
    idx = sorted({best_segment.start, (best_segment.start + best_segment.end - 1) // 2,
                  best_segment.end - 1})
    picture = detection_picture(current, located_box,
                                [f for f in (read(best_segment.video, i) for i in idx)
                                 if f is not None],
                                caption=f"{query.name}: "
                                        f"{class_name(int(topic_classes[best_tuple.action_topic]))}")
    write_png(OUT / "reminder.png", picture)
    print("picture:", OUT / "reminder.png", picture.shape)
    if plt is not None:
        plt.figure(figsize=(10, 3))
        plt.imshow(picture)
        plt.axis("off")
        plt.show() if INTERACTIVE else plt.close("all")
write_json(OUT / "reminder_walkthrough.json",
           {"query": query.name, "stepwise": stepwise, "threshold": threshold,
            "located_box": located_box, "truth_class": truth.forgotten_class,
            "truth_box": truth.object_box, "fa_correct": fa_correct, "fo_correct": fo_correct,
            "matches_detect": matches})
