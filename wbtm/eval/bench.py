"""Benchmarks of the evaluation and detection code (wired into ``wbtm-bench`` by the CLI).

Sizes follow the real data (docs/data-format.md, *The dataset*): a test split of 133 videos of
about 900 frames, clips of 20 frames at step 1, a training bank of 129 videos. Inputs are
synthetic and seeded; nothing is read from disk. ``benchmark(quick=True)`` finishes in well
under 20 s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from wbtm.detection.bank import BankSegment, SegmentBank
from wbtm.detection.detect import detect
from wbtm.detection.locate import LocateSpec, locate_object
from wbtm.detection.ranking import learn_structure
from wbtm.detection.score import forget_score
from wbtm.detection.spec import DetectSpec
from wbtm.eval.metrics import (
    frame_accuracy,
    segment_accuracy,
    segment_average_precision,
)
from wbtm.features.corpus import Document
from wbtm.features.frames import frame_predictions
from wbtm.models.base import Assignment, Candidate

__all__ = ["benchmark"]


def _best_time(fn: Callable[[], object], repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _runs(rng: np.random.Generator, t: int, n_values: int, mean_len: int) -> np.ndarray:
    lengths = rng.integers(mean_len // 2, 3 * mean_len // 2, size=t // (mean_len // 2) + 2)
    values = rng.integers(0, n_values, size=lengths.size)
    return np.repeat(values, lengths)[:t]


class _BenchEstimator:
    """Benchmark double: a fixed candidate list (no model), so only Algorithm 1 is timed."""

    def __init__(self, n_topics: int, n_points: int) -> None:
        self.n_action_topics = n_topics
        self._n_points = n_points

    def forgotten_candidates(self, document, assignment, boundary_times):
        missing = sorted(set(range(self.n_action_topics)) - set(assignment.action_topics.tolist()))
        return [Candidate(k, p, b, -0.1 * k - 0.01 * p - 0.001 * b)
                for k in missing for p in range(3) for b in range(len(boundary_times))]


def benchmark(quick: bool = False) -> list[dict]:
    """Timings: clip-to-frame conversion, the segmentation scores, forget_score, one detection
    and object localisation. Returns ``{"name", "value", "unit", "note"}`` rows."""
    rng = np.random.default_rng(0)
    n_videos, t, clip = (30, 900, 20) if quick else (133, 900, 20)
    k = 20
    repeat = 2 if quick else 3
    rows: list[dict] = []

    starts = np.arange(t - clip + 1)
    ranges = np.stack([starts, starts + clip], axis=1)
    clip_topics = [_runs(rng, starts.size, k, 60) for _ in range(n_videos)]
    conf = rng.uniform(0.3, 1.0, size=starts.size)
    for rule in ("start", "centre", "majority"):
        sec = _best_time(lambda r=rule: [frame_predictions(z, ranges, t, conf, r)
                                         for z in clip_topics], repeat)
        rows.append({"name": f"eval.frame_predictions.{rule}", "value": n_videos * t / sec,
                     "unit": "frames/s", "note": f"{n_videos} videos x {t} frames, K={k}"})
    ratio = rows[2]["value"] / rows[0]["value"]
    rows.append({"name": "eval.frame_predictions.majority_vs_start", "value": ratio,
                 "unit": "x", "note": "throughput ratio, same run"})

    labels = [_runs(rng, t, 11, 120) for _ in range(n_videos)]
    preds = [_runs(rng, t, 11, 90) for _ in range(n_videos)]
    confs = [rng.uniform(size=t) for _ in range(n_videos)]
    sec = _best_time(lambda: (frame_accuracy(labels, preds), segment_accuracy(labels, preds),
                              segment_average_precision(labels, preds, confs)), repeat)
    rows.append({"name": "eval.segment_scores", "value": sec, "unit": "s",
                 "note": f"Frame-Acc + Seg-Acc + Seg-AP over {n_videos} videos x {t} frames"})

    feats_dim = 60
    seg = rng.normal(size=(150, feats_dim))
    before, after = rng.normal(size=(120, feats_dim)), rng.normal(size=(200, feats_dim))
    n_calls = 200 if quick else 1000
    sec = _best_time(lambda: [forget_score(seg, before, after) for _ in range(n_calls)], repeat)
    rows.append({"name": "detection.forget_score", "value": 1e6 * sec / n_calls, "unit": "us",
                 "note": f"segments of 120-200 frames, F={feats_dim}"})

    n_bank = 40 if quick else 129
    bank_feats = {f"v{i}": rng.normal(size=(t, feats_dim)).astype(np.float32)
                  for i in range(n_bank)}
    bank_segs = []
    for i in range(n_bank):
        cuts = np.sort(rng.choice(np.arange(30, t - 30), size=5, replace=False))
        bounds = np.concatenate([[0], cuts, [t]])
        for j in range(6):
            bank_segs.append(BankSegment(f"v{i}", int(rng.integers(k)), int(rng.integers(3)),
                                         int(bounds[j]), int(bounds[j + 1]), None))
    bank = SegmentBank(bank_segs, bank_feats)
    q_topics = np.repeat(np.arange(5), starts.size // 5 + 1)[: starts.size]
    query = Document("q", np.zeros(starts.size, np.int64), (starts + 0.5) / starts.size,
                     frame_ranges=ranges,
                     frame_features=rng.normal(size=(t, feats_dim)).astype(np.float32))
    assign = Assignment("q", q_topics, np.eye(k)[q_topics])
    est = _BenchEstimator(k, 4)
    paper = DetectSpec(ranking="paper", claim_score="forget_score")
    sec = _best_time(lambda: detect(query, assign, bank, paper, estimator=est), repeat)
    rows.append({"name": "detection.detect_paper", "value": 1e3 * sec, "unit": "ms",
                 "note": f"one query, Eq. 3 ranking, bank of {len(bank_segs)} segments, top-3 "
                         "tuples"})
    train_docs, train_assigns = [], []
    for i in range(n_bank):
        z = np.repeat(rng.permutation(k)[:6], starts.size // 6 + 1)[: starts.size]
        train_docs.append(replace(query, name=f"v{i}"))
        train_assigns.append(Assignment(f"v{i}", z, np.eye(k)[z]))
    t0 = time.perf_counter()
    structure = learn_structure(train_docs, train_assigns, k)
    t_learn = time.perf_counter() - t0
    spec = DetectSpec()
    sec = _best_time(lambda: detect(query, assign, bank, spec, structure), repeat)
    rows.append({"name": "detection.detect_structure", "value": 1e3 * sec, "unit": "ms",
                 "note": f"one query, ranking learned from {n_bank} training videos (learning "
                         f"it: {1e3 * t_learn:.0f} ms), same bank"})

    h, w = 1080, 1920
    img = np.clip(rng.normal(120, 8, (h, w, 3)), 0, 255).astype(np.uint8)
    img[400:600, 800:1000] = (200, 30, 30)
    patch = np.full((20, 20, 3), (200, 30, 30), np.uint8)
    for side in (480,) if quick else (480, 960):
        spec = LocateSpec(max_side=side)
        sec = _best_time(lambda s=spec: locate_object(img, (780, 420, 1010, 610),
                                                      reference_patch=patch, spec=s), repeat)
        rows.append({"name": f"locate.locate_object.max_side_{side}", "value": 1e3 * sec,
                     "unit": "ms", "note": f"{w}x{h} frame, SLIC {spec.n_segments} superpixels"})
    return rows
