"""Benchmarks of the topic-model sampler (``wbtm-bench`` calls :func:`benchmark`).

Rows: seconds per full default WBTM sweep (MH + z1 chain blocks + z2 + moments) at
Watch-n-Patch scale (458 videos x 880 clips, Nw = No = 500, K = P = 20) beside the paper's sweep
(``preset("wbtm", paper=True)``: no chain, z1 given z2); the default sweep with the naive
exact time term (direct sum over all other clips per clip; its z1 scan is timed on the first
positions and scaled to the video length, which is exact because every naive step costs the
same) and the speed-up;
LDA mode against tomotopy's LDA on the same word ids and K (skipped when tomotopy is not
installed); and sweep time against clips per video (200, 400, 880, 1760).

Timings use one thread (``torch.set_num_threads(1)`` for the duration) and the best of a few
repetitions of the process's CPU time (``time.process_time``), which other processes competing
for the cores do not inflate the way they inflate wall-clock time; the best wall-clock time of
the main rows is given in their notes.
This module writes no files.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from wbtm.features.corpus import Corpus, Document
from wbtm.inference import gibbs
from wbtm.models.params import make_batch, window_topics
from wbtm.models.spec import preset
from wbtm.models.topic_model import TopicModel

__all__ = ["benchmark", "random_corpus"]


def random_corpus(n_docs: int, n_clips: int, n_human_words: int, n_object_words: int,
                  seed: int = 0, missing_rate: float = 0.1) -> Corpus:
    """Uniformly random word ids, evenly spaced timestamps (timing only; no structure)."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n_clips) + 0.5) / n_clips
    docs = []
    for d in range(n_docs):
        ow = rng.integers(0, n_object_words, n_clips)
        ow[rng.uniform(size=n_clips) < missing_rate] = -1
        docs.append(Document(name=f"r{d:04d}", human_words=rng.integers(0, n_human_words,
                                                                        n_clips),
                             timestamps=t, object_words=ow))
    return Corpus(tuple(docs), n_human_words, n_object_words)


def _setup(name: str, corpus: Corpus, K: int, P: int, **kw):
    model = TopicModel(preset(name, n_action_topics=K, n_object_topics=P, **kw))
    hyper = model._hyper(corpus.n_human_words, corpus.n_object_words)
    batch = make_batch(corpus, model.spec.use_objects, model.spec.temporal_weight,
                       model.spec.temporal_weight_mode)
    gen = torch.Generator().manual_seed(0)
    state = gibbs.init_state(hyper, batch, gen, lda_sweeps=1)
    state, _ = gibbs.sweep(hyper, state, batch, gen)  # warm-up
    return hyper, batch, gen, state


_WALL: list[float] = []  # wall-clock seconds of the last _best call (for the notes)


def _best(fn, reps: int) -> float:
    """Best-of-``reps`` CPU time of this process (``time.process_time``: robust to other
    processes competing for the cores; one thread, so it is the compute time); the best
    wall-clock time goes to ``_WALL``."""
    best, wall = float("inf"), float("inf")
    for _ in range(reps):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        best = min(best, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - t0)
    _WALL[:] = [wall]
    return best


def _sweep_time(hyper, batch, gen, state, reps: int) -> float:
    return _best(lambda: gibbs.sweep(hyper, state, batch, gen), reps)


def _naive_sweep_time(hyper, batch, gen, state, positions: int, reps: int) -> float:
    """Sweep time with the naive time term: phi, pi, z2, moments and the naive z1 scan on the
    first ``positions`` positions, scaled to all C positions."""
    C = batch.n_positions
    n = min(positions, C)
    naive = type(hyper)(**{**hyper.__dict__, "naive_time": True})

    def rest():
        s = gibbs.sample_phi(naive, state, batch, gen)
        s, _ = gibbs.sample_pi(naive, s, batch, gen)
        s = gibbs.sample_z2(naive, s, batch, gen)
        gibbs.update_moments(naive, s.replace(time_stats=gibbs.weighted_pair_statistics(
            naive, s.z1, batch)), batch)

    def scan():
        L = gibbs.base_logits(naive, state, batch, time_major=True)
        U = torch.rand(C, batch.n_videos, 1, dtype=L.dtype, generator=gen)
        z = state.z1.clone()
        tw = batch.temporal_weight[:, None]
        for i in range(n):
            lt = gibbs._naive_time_term(naive, state, batch, z, i)
            z[:, i] = gibbs._draw(L[i] + tw * lt, U[i])

    t_scan = _best(scan, max(1, reps - 1))
    return _best(rest, reps) + t_scan * C / n


def _tomotopy_sweep_time(corpus: Corpus, K: int, iters: int) -> float | None:
    try:
        import tomotopy as tp
    except ImportError:
        return None
    model = tp.LDAModel(k=K, alpha=0.1, eta=0.01, seed=0)
    for d in corpus.documents:
        model.add_doc([f"w{w}" for w in d.human_words.tolist()])
    model.train(0, workers=1)
    model.train(2, workers=1)
    return _best(lambda: model.train(iters, workers=1), 3) / iters


def benchmark(quick: bool = False) -> list[dict]:
    """Timing rows (see the module docstring); ``quick`` uses a small corpus (< 20 s)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _benchmark(quick)
    finally:
        torch.set_num_threads(threads)


def _benchmark(quick: bool) -> list[dict]:
    if quick:
        V, C, Nw, K, reps, clip_grid, naive_pos = 40, 120, 100, 8, 2, (60, 120, 240), 20
    else:
        V, C, Nw, K, reps, clip_grid, naive_pos = 458, 880, 500, 20, 3, (200, 400, 880, 1760), 24
    P, No = K, Nw
    scale = f"{V} videos x {C} clips, Nw=No={Nw}, K=P={K}, 1 thread"
    rows = []
    corpus = random_corpus(V, C, Nw, No)
    hyper, batch, gen, state = _setup("wbtm", corpus, K, P)
    t_fast = _sweep_time(hyper, batch, gen, state, reps)
    rows.append({"name": "wbtm_sweep", "value": t_fast, "unit": "s/sweep",
                 "note": f"full default WBTM sweep (MH + z1 chain blocks + z2 + moments), running "
                         f"time term; {scale}; CPU time (best wall {_WALL[0]:.3f} s)"})
    ph, pb, pg, ps = _setup("wbtm", corpus, K, P, paper=True)
    t_paper = _sweep_time(ph, pb, pg, ps, reps)
    rows.append({"name": "wbtm_paper_sweep", "value": t_paper, "unit": "s/sweep",
                 "note": f"the paper's WBTM sweep (model=wbtm_paper: clips drawn one by one "
                         f"given z2, no chain); {scale}; CPU time (best wall {_WALL[0]:.3f} s)"})
    rows.append({"name": "wbtm_coherent_vs_paper", "value": t_fast / t_paper, "unit": "x",
                 "note": "default (coherent) sweep time / the paper's, measured in the same run"})
    del pb, ps
    th, tb, tg, ts = _setup("wbtm", corpus, K, P, transitions=True)
    t_trans = _sweep_time(th, tb, tg, ts, reps)
    rows.append({"name": "wbtm_transitions_sweep", "value": t_trans, "unit": "s/sweep",
                 "note": f"default WBTM sweep with learned topic transitions "
                         f"(model.transitions=true); {scale}; CPU time (best wall "
                         f"{_WALL[0]:.3f} s)"})
    rows.append({"name": "wbtm_transitions_vs_default", "value": t_trans / t_fast, "unit": "x",
                 "note": "sweep with learned transitions / the default's, same run"})
    del tb, ts
    t_naive = _naive_sweep_time(hyper, batch, gen, state, naive_pos, reps)
    rows.append({"name": "wbtm_sweep_naive_time", "value": t_naive, "unit": "s/sweep",
                 "note": f"same sweep, naive O(N_d K) per clip time term (z1 scan timed on "
                         f"{naive_pos} positions, scaled to {C}); {scale}"})
    rows.append({"name": "wbtm_time_term_speedup", "value": t_naive / t_fast, "unit": "x",
                 "note": "naive / running, measured in the same run"})
    spec = preset("wbtm")
    t_start = _best(lambda b=batch: window_topics(b, Nw, K, spec.init_window,
                                            torch.Generator().manual_seed(0)), 1)
    rows.append({"name": "wbtm_window_start", "value": t_start, "unit": "s/chain",
                 "note": f"the windowed start of one chain (model.init=windows, W = "
                         f"{spec.init_window}: window histograms and k-means); {scale}; CPU "
                         f"time (wall {_WALL[0]:.1f} s)"})
    rows.append({"name": "wbtm_window_start_in_sweeps", "value": t_start / t_fast,
                 "unit": "sweeps", "note": "the start's time in default sweeps, same run"})
    del state, batch
    # LDA mode vs tomotopy on the same human-word ids
    h_corpus = Corpus(tuple(Document(name=d.name, human_words=d.human_words,
                                     timestamps=d.timestamps) for d in corpus.documents), Nw, 0)
    lh, lb, lg, ls = _setup("lda", h_corpus, K, P, use_objects=False)
    t_lda = _sweep_time(lh, lb, lg, ls, reps + 2)
    rows.append({"name": "lda_sweep", "value": t_lda, "unit": "s/sweep",
                 "note": f"LDA mode (human words only, explicit pi and phi draws, the LDA "
                         f"preset's draw_dtype={lh.draw_dtype}); {V} x {C} tokens, K={K}; CPU "
                         f"time (best wall {_WALL[0]:.3f} s)"})
    lh64 = type(lh)(**{**lh.__dict__, "draw_dtype": "float64"})
    t_lda64 = _sweep_time(lh64, lb, lg, ls, reps + 2)
    rows.append({"name": "lda_sweep_float64", "value": t_lda64, "unit": "s/sweep",
                 "note": "LDA mode with draw_dtype=float64 (same sampler, double-precision "
                         "probabilities)"})
    t_tp = _tomotopy_sweep_time(h_corpus, K, 5 if quick else 10)
    if t_tp is not None:
        rows.append({"name": "tomotopy_lda_sweep", "value": t_tp, "unit": "s/sweep",
                     "note": f"tomotopy LDAModel.train, 1 worker, same word ids, K={K}; CPU "
                             f"time (best wall {_WALL[0] / (5 if quick else 10):.4f} s)"})
        rows.append({"name": "lda_vs_tomotopy", "value": t_lda / t_tp, "unit": "x",
                     "note": "wbtm LDA-mode sweep time / tomotopy sweep time (lower is better)"})
    del lb, ls
    # scaling with clips per video
    times = []
    for c in clip_grid:
        cc = random_corpus(V, c, Nw, No, seed=1)
        h, b, g, s = _setup("wbtm", cc, K, P)
        tc = _sweep_time(h, b, g, s, max(1, reps - 1))
        times.append(tc)
        rows.append({"name": f"wbtm_sweep_{c}_clips", "value": tc, "unit": "s/sweep",
                     "note": f"{V} videos x {c} clips, Nw=No={Nw}, K=P={K}; CPU time (best "
                             f"wall {_WALL[0]:.3f} s)"})
        del b, s
    rows.append({"name": "wbtm_sweep_growth", "value": times[-1] / times[0], "unit": "x",
                 "note": f"sweep time at {clip_grid[-1]} / at {clip_grid[0]} clips per video "
                         f"(linear growth: {clip_grid[-1] / clip_grid[0]:.1f}x, quadratic "
                         f"{(clip_grid[-1] / clip_grid[0]) ** 2:.0f}x)"})
    return rows
