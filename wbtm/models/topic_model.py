"""The topic-model estimator: WBTM, CaTM and LDA as switch sets of one exact Gibbs sampler.

:class:`TopicModel` implements :class:`wbtm.models.base.Estimator`: ``fit`` on a
:class:`~wbtm.features.corpus.Corpus` (initialisation, burn-in, sweeps, moments; TensorBoard and
progress through a :class:`~wbtm.models.monitor.TrainingMonitor`; atomic checkpoints and
resume), ``infer`` on new videos with the learned globals fixed, ``predict`` (each clip's most
probable action-topic), ``score`` (mean log-likelihood per word), ``forgotten_candidates``
(Eq. 3 of the paper), ``save`` / ``load`` (the ``wbtm.models.checkpoint`` format, no pickle),
``summary`` and ``top_words``.

The sampling itself lives in :mod:`wbtm.inference.gibbs`; this module validates input, moves
tensors, averages samples and does the I/O. It does not read videos, compute features or know
the evaluation metrics.

Design choices (documented here once):

- LDA draws pi_d explicitly from Dir(alpha + counts) every sweep (uncollapsed in pi and phi),
  so all its clips are updated at once; it is the same code path with correlation and time off.
- The fitted phi1 / phi12 are posterior means from the word counts averaged over the
  post-burn-in sweeps; mu, Sigma and theta are the moment estimates of the last sweep.
- Clips without an object-word have their z2 marginalised out (no object likelihood, no count).
- The time tables are moment estimates from pair statistics in which each video's pairs carry
  that video's temporal weight: the moment step then maximises the same tempered objective the
  z1 updates sample from (with weight c / (N_d - 1) every video counts in proportion to its
  clips, not to their square).
- Inference and ``score`` use their own generator stream (``seed + 1``), so they are
  deterministic too.

Shapes: V videos, C clips, K action-topics, P object-topics, Nw / No vocabularies.
"""

from __future__ import annotations

import hashlib
import math
import warnings
from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document, check_timestamps
from wbtm.inference import gibbs
from wbtm.inference import moments as _mom
from wbtm.inference import time_model as _tm
from wbtm.inference.state import Batch, Hyper, SamplerState, TimeTables
from wbtm.models.base import Assignment, Candidate, CorpusMismatchError
from wbtm.models.checkpoint import (
    CheckpointError,
    load_checkpoint,
    require_compatible,
    save_checkpoint,
)
from wbtm.models.monitor import TrainingMonitor
from wbtm.models.params import (
    make_batch,
    own_frame_share,
    temporal_weights,
    window_topics,
    word_weight,
)
from wbtm.models.spec import (
    TopicModelSpec,
    TrainSpec,
    chain_seed,
    preset,
    validate_spec,
    validate_train_spec,
)

__all__ = ["TopicModel", "MODEL_KIND", "TRAIN_KIND"]

MODEL_KIND = "wbtm-topic-model"
TRAIN_KIND = "wbtm-topic-model-training"
_TRAIN_COMPAT = ("seed", "burn_in", "init_lda_sweeps", "device")
_TIME_FIELDS = ("log_after", "log_before", "mean_pos", "var_pos", "mean_neg", "var_neg")


def _validate_corpus(corpus: Corpus, use_objects: bool) -> None:
    if not isinstance(corpus, Corpus):
        raise TypeError(f"corpus: expected a wbtm Corpus, found {type(corpus).__name__}")
    if len(corpus) == 0:
        raise ValueError("corpus: expected at least one document, found none")
    if corpus.n_human_words < 1:
        raise ValueError(f"corpus.n_human_words: expected >= 1, found {corpus.n_human_words}")
    if use_objects and not corpus.has_objects:
        raise ValueError("model.use_objects is True but the corpus has no object-words "
                         "(n_object_words 0 or every document's object_words None); use the "
                         "catm preset or set use_objects: false")
    for d in corpus.documents:
        c = d.num_clips
        if c < 1:
            raise ValueError(f"document {d.name!r}: expected at least one clip, found 0")
        hw = np.asarray(d.human_words)
        if hw.shape != (c,) or hw.min() < 0 or hw.max() >= corpus.n_human_words:
            raise ValueError(f"document {d.name!r}: human_words must be {c} ids in "
                             f"[0, {corpus.n_human_words}), found range [{hw.min()}, "
                             f"{hw.max()}] shape {hw.shape}")
        check_timestamps(d.timestamps, c, f"document {d.name!r}: timestamps")
        if use_objects and d.object_words is not None:
            ow = np.asarray(d.object_words)
            ok = ow != MISSING_WORD
            if ow.shape != (c,) or (ok.any() and (ow[ok].min() < 0
                                                  or ow[ok].max() >= corpus.n_object_words)):
                raise ValueError(f"document {d.name!r}: object_words must be {c} ids in "
                                 f"[0, {corpus.n_object_words}) or MISSING_WORD (-1)")


def _fingerprint(corpus: Corpus) -> dict:
    h = hashlib.sha1()
    for d in corpus.documents:
        h.update(d.name.encode())
        h.update(np.ascontiguousarray(d.human_words, dtype=np.int64).tobytes())
        h.update(np.ascontiguousarray(d.timestamps, dtype=np.float64).tobytes())
        if d.object_words is not None:
            h.update(np.ascontiguousarray(d.object_words, dtype=np.int64).tobytes())
    return {"n_documents": len(corpus), "n_human_words": corpus.n_human_words,
            "n_object_words": corpus.n_object_words, "sha1": h.hexdigest()}


def _post_burn_in_mean(history: list[dict], burn_in: int, key: str,
                       last: torch.Tensor | float | None) -> float | None:
    """The mean of ``key`` over the post-burn-in sweeps (a chain's switch probability for
    inference, the joint log-likelihood chains are chosen by); ``last`` when none was logged,
    None when ``last`` is None (that chain does not exist)."""
    if last is None:
        return None
    vals = [r[key] for r in history[burn_in:] if key in r]
    return float(np.mean(vals)) if vals else float(last)


def _runs_per_video(z: torch.Tensor, batch: Batch) -> float:
    """Mean number of runs of equal topics per video (topic changes between real clips + 1)."""
    return float(((z[:, 1:] != z[:, :-1]) & batch.mask[:, 1:]).sum() / batch.n_videos) + 1.0


def _scalar(value: float | None, dev) -> torch.Tensor | None:
    return None if value is None else torch.tensor(value, dtype=torch.float64, device=dev)


def _correlation(sigma: np.ndarray) -> np.ndarray:
    s = np.sqrt(np.clip(np.diag(sigma), 1e-300, None))
    return sigma / s[:, None] / s[None, :]


class TopicModel:
    """WBTM / CaTM / LDA (see :func:`wbtm.models.spec.preset`).

    Parameters
    ----------
    spec : TopicModelSpec, optional
        The model (default: WBTM with K = P = 20).
    train_spec : TrainSpec, optional
        Sweeps, seed, device.

    Fitted attributes
    -----------------
    log_phi1_ : (K, Nw) float64 tensor
    log_phi12_ : (K, P, No) float64 tensor or None
    mu_ : (D,) or None, sigma_ : (D, D) or None
    time_ : TimeTables or None
    pair_mass_ : (K, P) (or (K, 1) without objects) float64: fraction of training clips per
        topic pair, averaged over post-burn-in sweeps.
    n_human_words_, n_object_words_ : int
    switch_prob_, object_switch_prob_ : float or None
        The chains' switch probabilities (eps, eps2) averaged over the post-burn-in sweeps,
        used by inference; None without that chain.
    trans_ : (K, K) float64 tensor or None, trans_weight_ : float or None
        The learned transitions A and lam (``transitions``), averaged over the post-burn-in
        sweeps, used by inference; None without them.
    sweeps_done_ : int
    history_ : list of dict (one row per sweep)
    assignments_ : list of Assignment of the training corpus (last sweep's topics)
    chain_loglik_ : list of float, chain_ : int
        Each chain's mean post-burn-in ``loglik/joint`` and the chain kept (``train.n_chains``);
        the attributes above are the kept chain's.
    """

    def __init__(self, spec: TopicModelSpec | None = None,
                 train_spec: TrainSpec | None = None) -> None:
        self.spec = spec if spec is not None else TopicModelSpec()
        self.train_spec = train_spec if train_spec is not None else TrainSpec()

    # ------------------------------------------------------------------ presets
    @classmethod
    def preset(cls, name: str, train_spec: TrainSpec | None = None, **overrides) -> TopicModel:
        """``TopicModel.preset("wbtm" | "catm" | "lda", train_spec, n_action_topics=..)``."""
        return cls(preset(name, **overrides), train_spec)

    @classmethod
    def wbtm(cls, train_spec: TrainSpec | None = None, **overrides) -> TopicModel:
        return cls.preset("wbtm", train_spec, **overrides)

    @classmethod
    def catm(cls, train_spec: TrainSpec | None = None, **overrides) -> TopicModel:
        return cls.preset("catm", train_spec, **overrides)

    @classmethod
    def lda(cls, train_spec: TrainSpec | None = None, **overrides) -> TopicModel:
        return cls.preset("lda", train_spec, **overrides)

    @property
    def n_action_topics(self) -> int:
        return self.spec.n_action_topics

    @property
    def n_object_topics(self) -> int:
        return self.spec.n_object_topics if self.spec.use_objects else 0

    # ------------------------------------------------------------------ helpers
    def _hyper(self, n_human_words: int, n_object_words: int, tau: float = 1.0) -> Hyper:
        s = self.spec
        return Hyper(n_action_topics=s.n_action_topics,
                     n_object_topics=s.n_object_topics if s.use_objects else 0,
                     n_human_words=n_human_words,
                     n_object_words=n_object_words if s.use_objects else 0,
                     beta1=s.beta1, beta12=s.beta12, alpha=s.alpha, use_objects=s.use_objects,
                     use_correlation=s.use_correlation, use_time=s.use_time,
                     time_pseudo_count=s.time_pseudo_count, time_var_floor=s.time_var_floor,
                     time_normalise=s.time_normalise, sigma_reg=s.sigma_reg,
                     mh_independence_steps=s.mh_independence_steps,
                     mh_random_walk_steps=s.mh_random_walk_steps, mh_rw_scale=s.mh_rw_scale,
                     naive_time=s.time_term == "naive", draw_dtype=s.draw_dtype,
                     chain=s.sticky_chain, switch_prob=s.switch_prob,
                     switch_prior_a=s.switch_prior_a, switch_prior_b=s.switch_prior_b,
                     sample_switch=s.sample_switch, z1_objects=s.z1_objects,
                     word_weight=tau, object_sharing=s.object_sharing if s.use_objects else 0.0,
                     object_chain=s.object_chain and s.use_objects,
                     transitions=s.transitions and s.sticky_chain,
                     transition_prior=s.transition_prior)

    def _device(self) -> torch.device:
        dev = torch.device(self.train_spec.device)
        if dev.type == "cuda" and not torch.cuda.is_available():
            raise ValueError(f"train.device: {self.train_spec.device!r} requested but CUDA is "
                             "not available")
        return dev

    def _batch(self, corpus: Corpus) -> Batch:
        return make_batch(corpus, self.spec.use_objects, self.spec.temporal_weight,
                          self.spec.temporal_weight_mode, self._device())

    def _check_fitted(self) -> None:
        if not hasattr(self, "log_phi1_"):
            raise RuntimeError("TopicModel: call fit() or load() first")

    def _check_vocab(self, corpus: Corpus) -> None:
        for side, found, fitted in (("human", corpus.n_human_words, self.n_human_words_),
                                    ("object", corpus.n_object_words, self.n_object_words_)):
            if found != fitted and (side == "human" or self.spec.use_objects):
                raise CorpusMismatchError(
                    f"the corpus has {found} {side} words, the model was fitted on {fitted}: "
                    "they come from different runs (use the corpus the model was trained on)")

    def _compat(self, corpus: Corpus) -> dict:
        t = self.train_spec.to_dict()
        return {"kind": TRAIN_KIND, "spec": self.spec.to_dict(),
                "train": {k: t[k] for k in _TRAIN_COMPAT}, "corpus": _fingerprint(corpus)}

    @staticmethod
    def _state_tensors(state: SamplerState) -> dict[str, torch.Tensor]:
        out = {}
        for f in fields(state):
            val = getattr(state, f.name)
            if isinstance(val, torch.Tensor):
                out[f"state.{f.name}"] = val
            elif isinstance(val, TimeTables):
                for g in _TIME_FIELDS:
                    out[f"state.time.{g}"] = getattr(val, g)
        return out

    @staticmethod
    def _state_from(tensors: dict[str, torch.Tensor], device) -> SamplerState:
        kw = {}
        for f in fields(SamplerState):
            key = f"state.{f.name}"
            if key in tensors:
                kw[f.name] = tensors[key].to(device)
        if "state.time.log_after" in tensors:
            kw["time"] = TimeTables(**{g: tensors[f"state.time.{g}"].to(device)
                                       for g in _TIME_FIELDS})
        return SamplerState(**kw)

    # ------------------------------------------------------------------ fit
    @staticmethod
    def resume_step(checkpoint_dir: str | Path | None) -> int:
        """Sweeps already done by the training checkpoint in ``checkpoint_dir`` (0 when there
        is none): what a caller passes as ``TrainingMonitor(start=...)`` before resuming."""
        if checkpoint_dir is None or not (Path(checkpoint_dir) / "last.pt").exists():
            return 0
        _, meta = load_checkpoint(Path(checkpoint_dir) / "last.pt")
        return int(meta.get("sweeps_done", 0))

    def fit(self, corpus: Corpus, monitor: TrainingMonitor | None = None,
            checkpoint_dir: str | Path | None = None, resume: bool = True) -> TopicModel:
        """Learn the model from ``corpus``; returns self.

        Parameters
        ----------
        corpus : Corpus
        monitor : TrainingMonitor, optional
            Receives per-sweep scalars (``loglik/joint``: log p(w, z, t, v | globals) with the
            tempered time term; ``loglik/per_word``: log p(words | topics, phi) per word;
            ``loglik/time``; ``mh/accept_independence`` / ``mh/accept_random_walk``;
            ``topics/active``; ``topic_size/kNN``: fraction of clips per action-topic), images
            every ``log_every`` sweeps (time tables, Sigma as a correlation matrix, the learned
            transitions), top words
            as text and the hparams at the end. Default: an in-memory monitor without a
            progress bar.
        checkpoint_dir : path, optional
            ``last.pt`` there is written atomically every ``checkpoint_every`` sweeps and at the
            end (with ``train.n_chains`` > 1, one per chain in ``chain<c>/``).
        resume : bool
            Continue from ``checkpoint_dir/last.pt`` when it exists (same spec, seed, burn-in,
            device and corpus, else :class:`CheckpointError`); the result is identical to an
            uninterrupted run.

        With ``train.n_chains`` > 1 the chains run one after another (chain c from
        :func:`~wbtm.models.spec.chain_seed`, TensorBoard scalars under ``chain<c>/`` of the
        monitor's directory) and the model keeps the one with the highest mean
        ``loglik/joint`` over its post-burn-in sweeps; ``chain_loglik_`` holds every chain's,
        ``chain_`` the one kept.
        """
        validate_spec(self.spec)
        validate_train_spec(self.train_spec)
        _validate_corpus(corpus, self.spec.use_objects)
        tr = self.train_spec
        if tr.n_chains == 1:
            self._fit_chain(corpus, monitor, checkpoint_dir, resume)
            self.chain_loglik_, self.chain_ = [self._chain_score()], 0
            return self
        scores, best, kept = [], 0, None
        for c in range(tr.n_chains):
            chain = TopicModel(self.spec, replace(tr, seed=chain_seed(tr.seed, c), n_chains=1))
            sub = None if checkpoint_dir is None else Path(checkpoint_dir) / f"chain{c}"
            child = None if monitor is None else monitor.child(
                f"chain{c}", start=self.resume_step(sub) if resume else 0)
            try:
                chain._fit_chain(corpus, child, sub, resume)
            finally:
                if child is not None:
                    child.close()
            scores.append(chain._chain_score())
            if kept is None or scores[-1] > scores[best]:
                best, kept = c, chain  # only the best chain so far is held
        for name, value in vars(kept).items():
            if name.endswith("_"):
                setattr(self, name, value)
        self.chain_loglik_, self.chain_ = scores, best
        if monitor is not None:
            monitor.text("chains", "  \n".join(
                f"chain {c} (seed {chain_seed(tr.seed, c)}): mean loglik/joint {v:.6g}"
                + (" (kept)" if c == best else "") for c, v in enumerate(scores)), tr.n_sweeps)
        return self

    def _chain_score(self) -> float:
        """What chains are chosen by: the mean ``loglik/joint`` of the post-burn-in sweeps."""
        return _post_burn_in_mean(self.history_, self.train_spec.burn_in, "loglik/joint",
                                  -math.inf)

    def _fit_chain(self, corpus: Corpus, monitor: TrainingMonitor | None,
                   checkpoint_dir: str | Path | None, resume: bool) -> None:
        """One chain of :meth:`fit` (seeded ``train.seed``; inputs validated)."""
        tr = self.train_spec
        dev = self._device()
        hyper = self._hyper(corpus.n_human_words, corpus.n_object_words,
                            word_weight(corpus, self.spec.word_temper,
                                        self.spec.word_temper_scale))
        batch = self._batch(corpus)
        K, P = hyper.n_action_topics, max(1, hyper.n_object_topics)
        gen = torch.Generator(device=dev).manual_seed(int(tr.seed))
        ckpt = None if checkpoint_dir is None else Path(checkpoint_dir) / "last.pt"
        compat = self._compat(corpus)
        start = 0
        acc1 = torch.zeros(K, hyper.n_human_words, dtype=torch.float64, device=dev)
        acc12 = (torch.zeros(K, P, hyper.n_object_words, dtype=torch.float64, device=dev)
                 if hyper.use_objects else None)
        acc_trans = (torch.zeros(K, K, dtype=torch.float64, device=dev)
                     if hyper.transitions else None)
        n_acc = 0
        history: list[dict] = []
        if ckpt is not None and resume and ckpt.exists():
            tensors, meta = load_checkpoint(ckpt, map_location=dev)
            if meta.get("kind") != TRAIN_KIND:
                raise CheckpointError(f"{ckpt}: not a topic-model training checkpoint "
                                      f"(kind {meta.get('kind')!r})")
            require_compatible(ckpt, {k: meta.get(k) for k in compat}, compat)
            state = self._state_from(tensors, dev)
            gen.set_state(tensors["generator"].cpu())
            acc1 = tensors["acc.n1"].to(dev)
            if acc12 is not None:
                acc12 = tensors["acc.n12"].to(dev)
            if acc_trans is not None:
                acc_trans = tensors["acc.trans"].to(dev)
            n_acc = int(meta["n_acc"])
            start = int(meta["sweeps_done"])
            history = list(meta.get("history", []))
        elif self.spec.init == "windows":
            z1 = window_topics(batch, hyper.n_human_words, K, self.spec.init_window, gen)
            state = gibbs.init_state(hyper, batch, gen, 0, z1=z1)
        else:
            state = gibbs.init_state(hyper, batch, gen, tr.init_lda_sweeps)
        own_monitor = monitor is None
        if own_monitor:
            monitor = TrainingMonitor(None, total=tr.n_sweeps, progress=False, start=start)

        def checkpoint(done: int) -> None:
            if ckpt is None:
                return
            tensors = {**self._state_tensors(state), "generator": gen.get_state(),
                       "acc.n1": acc1}
            if acc12 is not None:
                tensors["acc.n12"] = acc12
            if acc_trans is not None:
                tensors["acc.trans"] = acc_trans
            save_checkpoint(ckpt, tensors, {**compat, "sweeps_done": done, "n_acc": n_acc,
                                            "history": history})

        for s in range(start, tr.n_sweeps):
            state, info = gibbs.sweep(hyper, state, batch, gen)
            if s >= tr.burn_in:
                n1, n12 = _mom.word_counts(batch.human, batch.objects, batch.mask,
                                           batch.has_object, state.z1, state.z2, K,
                                           hyper.n_object_topics, hyper.n_human_words,
                                           hyper.n_object_words)
                acc1 += n1
                if acc12 is not None:
                    acc12 += n12
                if acc_trans is not None:
                    acc_trans += state.trans
                n_acc += 1
            row = self._sweep_scalars(hyper, state, batch, info)
            history.append({"step": float(s + 1), **row})
            monitor.record(s + 1, row)
            if (s + 1) % tr.log_every == 0 or s + 1 == tr.n_sweeps:
                self._log_images(monitor, state, s + 1)
            if tr.checkpoint_every and (s + 1) % tr.checkpoint_every == 0 \
                    and s + 1 < tr.n_sweeps:
                checkpoint(s + 1)
        if start < tr.n_sweeps or not ckpt or not ckpt.exists():
            checkpoint(max(start, tr.n_sweeps))
        self._finalise(hyper, state, batch, corpus, acc1, acc12, acc_trans, n_acc, history)
        if start < tr.n_sweeps:
            self._log_images(monitor, state, tr.n_sweeps)
            monitor.text("top_words", self._top_words_text(), tr.n_sweeps)
            final = {k: v for k, v in history[-1].items()
                     if k in ("loglik/joint", "loglik/per_word")}
            monitor.hparams({**{f"model.{k}": v for k, v in self.spec.to_dict().items()},
                             **{f"train.{k}": v for k, v in tr.to_dict().items()}},
                            {k.replace("/", "_"): v for k, v in final.items()})
        if own_monitor:
            monitor.close()

    def _sweep_scalars(self, hyper: Hyper, state: SamplerState, batch: Batch,
                       info: gibbs.SweepInfo) -> dict[str, float]:
        ll = gibbs.joint_loglik(hyper, state, batch)
        n_words = int(batch.mask.sum()) + (int(batch.has_object.sum()) if hyper.use_objects
                                           else 0)
        row = {"loglik/joint": float(ll["joint"]),
               "loglik/per_word": float(ll["words"]) / max(1, n_words)}
        if "time" in ll:
            row["loglik/time"] = float(ll["time"])
        if hyper.use_correlation:
            row["mh/accept_independence"] = info.accept_independence
            row["mh/accept_random_walk"] = info.accept_random_walk
        if hyper.object_chain:
            row["chain/object_switch_prob"] = float(state.eps2)
            row["chain/object_segments_per_video"] = _runs_per_video(state.z2, batch)
        if hyper.transitions:
            row["chain/transition_weight"] = float(state.trans_weight)
        if hyper.chain:
            row["chain/switch_prob"] = float(state.eps)
            row["chain/accept"] = info.accept_chain
            row["chain/segments_per_video"] = _runs_per_video(state.z1, batch)
        sizes = torch.bincount(state.z1[batch.mask], minlength=hyper.n_action_topics)
        frac = (sizes.to(torch.float64) / max(1, int(batch.mask.sum()))).tolist()
        row["topics/active"] = float(sum(1 for f in frac if f > 0))
        for k, f in enumerate(frac):
            row[f"topic_size/k{k:02d}"] = f
        return {k: v for k, v in row.items() if not (isinstance(v, float) and math.isnan(v))}

    def _log_images(self, monitor: TrainingMonitor, state: SamplerState, step: int) -> None:
        if state.time is not None:
            monitor.image("time/p_after", state.time.log_after.exp().cpu().numpy(), step)
            monitor.image("time/mean_pos", state.time.mean_pos.cpu().numpy(), step)
            monitor.image("time/sd_pos", state.time.var_pos.sqrt().cpu().numpy(), step)
        if state.sigma is not None:
            monitor.image("prior/sigma_correlation",
                          _correlation(state.sigma.cpu().numpy()), step)
        if state.trans is not None:
            monitor.image("chain/transitions", state.trans.cpu().numpy(), step)

    def _finalise(self, hyper, state, batch, corpus, acc1, acc12, acc_trans, n_acc,
                  history) -> None:
        if acc_trans is not None:
            self.trans_ = acc_trans / n_acc if n_acc else state.trans
        else:
            self.trans_ = None
        self.trans_weight_ = _post_burn_in_mean(history, self.train_spec.burn_in,
                                                "chain/transition_weight", state.trans_weight)
        if n_acc == 0:  # resumed past the end with nothing accumulated: use the last state
            n1, n12 = _mom.word_counts(batch.human, batch.objects, batch.mask, batch.has_object,
                                       state.z1, state.z2, hyper.n_action_topics,
                                       hyper.n_object_topics, hyper.n_human_words,
                                       hyper.n_object_words)
            acc1, acc12, n_acc = n1, n12, 1
        m1 = acc1 / n_acc
        self.n_human_words_ = corpus.n_human_words
        self.n_object_words_ = corpus.n_object_words if hyper.use_objects else 0
        tau = hyper.word_weight
        self.log_phi1_ = _mom.log_mean_dirichlet(tau * m1, hyper.beta1)
        if acc12 is not None:
            m12 = acc12 / n_acc
            prior = gibbs._object_prior(hyper, state)
            c12 = tau * m12 + prior
            self.log_phi12_ = torch.log(c12) - torch.log(c12.sum(-1, keepdim=True))
            mass = m12.sum(-1)
        else:
            self.log_phi12_ = None
            mass = m1.sum(-1, keepdim=True)
        self.pair_mass_ = mass / mass.sum().clamp_min(1e-300)
        self.mu_ = state.mu
        self.sigma_ = state.sigma
        self.time_ = state.time
        self.word_weight_ = tau
        self.switch_prob_ = _post_burn_in_mean(history, self.train_spec.burn_in,
                                               "chain/switch_prob", state.eps)
        self.object_switch_prob_ = _post_burn_in_mean(history, self.train_spec.burn_in,
                                                      "chain/object_switch_prob", state.eps2)
        self.sweeps_done_ = max(self.train_spec.n_sweeps, int(history[-1]["step"])
                                if history else 0)
        self.history_ = history
        self.assignments_ = self._assignments(corpus, state, batch,
                                              torch.nn.functional.one_hot(
                                                  state.z1, hyper.n_action_topics
                                              ).to(torch.float64), None,
                                              state.log_pi1.exp(),
                                              None if state.log_pi2 is None
                                              else state.log_pi2.exp(), state.z2)

    # ------------------------------------------------------------------ inference
    def _fixed_state(self, corpus: Corpus):
        self._check_fitted()
        _validate_corpus(corpus, self.spec.use_objects)
        self._check_vocab(corpus)
        hyper = self._hyper(self.n_human_words_, self.n_object_words_, self.word_weight_)
        batch = self._batch(corpus)
        dev = batch.human.device
        gen = torch.Generator(device=dev).manual_seed(int(self.train_spec.seed) + 1)
        mv = lambda x: None if x is None else x.to(dev)  # noqa: E731
        time = None if self.time_ is None else TimeTables(
            **{g: getattr(self.time_, g).to(dev) for g in _TIME_FIELDS})
        state = gibbs.init_state(hyper, batch, gen, self.train_spec.init_lda_sweeps,
                                 log_phi1=mv(self.log_phi1_), log_phi12=mv(self.log_phi12_),
                                 mu=mv(self.mu_), sigma=mv(self.sigma_), time=time,
                                 eps=_scalar(self.switch_prob_, dev),
                                 eps2=_scalar(self.object_switch_prob_, dev),
                                 trans=None if self.trans_ is None else (
                                     _scalar(self.trans_weight_, dev), self.trans_.to(dev)))
        return hyper, batch, gen, state

    def _sample(self, corpus: Corpus):
        hyper, batch, gen, state = self._fixed_state(corpus)
        tr = self.train_spec
        V, C = batch.n_videos, batch.n_positions
        K, P = hyper.n_action_topics, hyper.n_object_topics
        dt = torch.float64
        acc1 = torch.zeros(V, C, K, dtype=dt, device=batch.human.device)
        acc2 = torch.zeros(V, C, max(P, 1), dtype=dt, device=batch.human.device)
        pi1 = torch.zeros(V, K, dtype=dt, device=batch.human.device)
        pi2 = torch.zeros(V, max(P, 1), dtype=dt, device=batch.human.device)
        ll_sum, n = 0.0, 0
        n_words = 1
        for s in range(tr.infer_sweeps):
            state, _ = gibbs.sweep(hyper, state, batch, gen, fixed_globals=True)
            if s < tr.infer_burn_in:
                continue
            acc1.scatter_add_(2, state.z1[..., None], torch.ones_like(acc1[..., :1]))
            pi1 += state.log_pi1.exp()
            if hyper.use_objects:
                acc2.scatter_add_(2, state.z2.clamp_min(0)[..., None],
                                  batch.has_object[..., None].to(dt))
                pi2 += state.log_pi2.exp()
            ll, n_words = gibbs.word_loglik(hyper, state, batch)
            ll_sum += float(ll)
            n += 1
        return hyper, batch, state, acc1 / n, acc2 / n, pi1 / n, pi2 / n, ll_sum / n / n_words

    def _assignments(self, corpus, state, batch, p1, p2, pi1, pi2, z2=None) -> list[Assignment]:
        out = []
        use_obj = self.spec.use_objects
        for i, d in enumerate(corpus.documents):
            c = d.num_clips
            a = p1[i, :c].cpu().numpy()
            a = a / a.sum(-1, keepdims=True)
            kw = {}
            if use_obj:
                if p2 is None:  # training state: one-hot of the last sweep
                    zz = z2[i, :c].cpu().numpy()
                    o = np.tile(pi2[i].cpu().numpy(), (c, 1))
                    has = zz >= 0
                    o[has] = np.eye(o.shape[1])[zz[has]]
                else:
                    o = p2[i, :c].cpu().numpy()
                    has = batch.has_object[i, :c].cpu().numpy()
                    o[~has] = pi2[i].cpu().numpy()
                o = o / o.sum(-1, keepdims=True)
                kw = dict(object_topics=o.argmax(-1).astype(np.int64), object_probs=o,
                          object_prior=pi2[i].cpu().numpy().astype(np.float64))
            out.append(Assignment(name=d.name, action_topics=a.argmax(-1).astype(np.int64),
                                  action_probs=a,
                                  action_prior=pi1[i].cpu().numpy().astype(np.float64), **kw))
        return out

    def infer(self, corpus: Corpus) -> list[Assignment]:
        """Topics of every document of ``corpus`` with the learned globals fixed: per-clip
        marginals averaged over the post-burn-in sweeps of ``infer_sweeps``, their argmax, and
        the posterior means of pi1_d / pi2_d as ``action_prior`` / ``object_prior``."""
        hyper, batch, state, p1, p2, pi1, pi2, _ = self._sample(corpus)
        return self._assignments(corpus, state, batch, p1, p2 if hyper.use_objects else None,
                                 pi1, pi2 if hyper.use_objects else None)

    def predict(self, corpus: Corpus) -> list[np.ndarray]:
        """The most probable action-topic of every clip, one (C,) int64 array per document
        (the ``action_topics`` of :meth:`infer`)."""
        return [a.action_topics for a in self.infer(corpus)]

    def score(self, corpus: Corpus) -> float:
        """Mean log-likelihood per word (human-words plus object-words) of ``corpus``, topics
        summed out, pi_d from inference with the globals fixed (averaged over post-burn-in
        sweeps); the time term is not a word and is not included."""
        return float(self._sample(corpus)[-1])

    # ------------------------------------------------------------------ forgotten actions
    def forgotten_candidates(self, document: Document, assignment: Assignment,
                             boundary_times: np.ndarray) -> list[Candidate]:
        """Eq. 3 of the paper for every missing action-topic k, object-topic p and boundary.

        ``log_score = log pi1_d[k] + log pi2_d[p] + w log p(t_s | z1, theta) + log mass(k, p)``: pi
        from ``assignment`` (uniform where absent); the time term scores a clip of topic k inserted
        at t_s against every clip of the document in both pair directions (weight w as for a video
        of N_d + 1 clips; clips at exactly t_s count as before it; absent without time); the word
        term is the fraction of training clips assigned to (k, p) (``forgotten_word_term =
        "pair_mass"``, docs/design.md, *Eq. 3 and the forgotten-action ranking*; the paper's
        marginal sum is identically 1) or 0 (``"none"``). Without objects ``object_topic`` is None.
        Best first.
        """
        self._check_fitted()
        K = self.n_action_topics
        present = set(np.asarray(assignment.action_topics).tolist())
        missing = [k for k in range(K) if k not in present]
        ts = np.atleast_1d(np.asarray(boundary_times, dtype=np.float64))
        if not missing or ts.size == 0:
            return []
        prior1 = (np.full(K, 1.0 / K) if assignment.action_prior is None
                  else np.asarray(assignment.action_prior, dtype=np.float64))
        lp1 = np.log(np.clip(prior1, 1e-300, None))
        if self.spec.use_objects:
            P = self.spec.n_object_topics
            prior2 = (np.full(P, 1.0 / P) if assignment.object_prior is None
                      else np.asarray(assignment.object_prior, dtype=np.float64))
            lp2 = np.log(np.clip(prior2, 1e-300, None))
        else:
            P, lp2 = 1, np.zeros(1)
        lt = np.zeros((ts.size, K))
        if self.spec.use_time and self.time_ is not None:
            t = torch.as_tensor(np.asarray(document.timestamps, dtype=np.float64))
            z = torch.as_tensor(np.asarray(assignment.action_topics, dtype=np.int64))
            tab = TimeTables(**{g: getattr(self.time_, g).cpu() for g in _TIME_FIELDS})
            w = float(temporal_weights(np.array([t.numel() + 1]), self.spec.temporal_weight,
                                       self.spec.temporal_weight_mode,
                                       np.array([own_frame_share(document)]))[0])
            ks = torch.arange(K)
            for s, t_s in enumerate(ts):
                rel = (t - t_s)[:, None]                        # t_m - t_new
                after = (t > t_s)[:, None]                      # m after the new clip
                a = _tm.log_omega(rel, z[:, None], ks[None, :], after, tab,
                                  self.spec.time_normalise)
                b = _tm.log_omega(-rel, ks[None, :], z[:, None], ~after, tab,
                                  self.spec.time_normalise)
                lt[s] = w * (a + b).sum(0).numpy()
        if self.spec.forgotten_word_term == "pair_mass":
            mass = self.pair_mass_.cpu().numpy()
            lw = np.log((mass * 1e6 + 1.0) / (1e6 + mass.size))  # Laplace-smoothed fraction
        else:
            lw = np.zeros((K, P))
        out = []
        for k in missing:
            for p in range(P):
                for s in range(ts.size):
                    out.append(Candidate(action_topic=k,
                                         object_topic=p if self.spec.use_objects else None,
                                         boundary=s,
                                         log_score=float(lp1[k] + lp2[p] + lt[s, k] + lw[k, p])))
        out.sort(key=lambda c: -c.log_score)
        return out

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | Path) -> Path:
        """Write the fitted model (``wbtm.models.checkpoint`` format, no pickle)."""
        self._check_fitted()
        tensors = {"log_phi1": self.log_phi1_, "pair_mass": self.pair_mass_}
        for name in ("log_phi12", "mu", "sigma", "trans"):
            val = getattr(self, name + "_")
            if val is not None:
                tensors[name] = val
        if self.time_ is not None:
            for g in _TIME_FIELDS:
                tensors[f"time.{g}"] = getattr(self.time_, g)
        meta = {"kind": MODEL_KIND, "spec": self.spec.to_dict(),
                "train": self.train_spec.to_dict(), "n_human_words": self.n_human_words_,
                "n_object_words": self.n_object_words_, "sweeps_done": self.sweeps_done_,
                "word_weight": self.word_weight_, "switch_prob": self.switch_prob_,
                "object_switch_prob": self.object_switch_prob_,
                "transition_weight": self.trans_weight_, "history": self.history_,
                "chain_loglik": self.chain_loglik_, "chain": self.chain_}
        return save_checkpoint(path, tensors, meta)

    @classmethod
    def load(cls, path: str | Path, device: str | None = None) -> TopicModel:
        """Read a model written by :meth:`save` (onto ``device``, default its train device or
        CPU when that is unavailable)."""
        tensors, meta = load_checkpoint(path)
        if meta.get("kind") != MODEL_KIND:
            raise CheckpointError(f"{path}: not a fitted topic model (kind "
                                  f"{meta.get('kind')!r}, expected {MODEL_KIND!r})")
        try:
            spec = TopicModelSpec(**meta["spec"])
            train = TrainSpec(**meta["train"])
        except TypeError as exc:
            raise CheckpointError(f"{path}: spec fields do not match this wbtm ({exc})") from exc
        if device is None:
            device = train.device
            if device.startswith("cuda") and not torch.cuda.is_available():
                warnings.warn(f"{path}: trained on {device}, loading on cpu", stacklevel=2)
                device = "cpu"
        train = TrainSpec(**{**train.to_dict(), "device": device})
        model = cls(spec, train)
        dev = torch.device(device)
        model.log_phi1_ = tensors["log_phi1"].to(dev)
        model.log_phi12_ = tensors["log_phi12"].to(dev) if "log_phi12" in tensors else None
        model.mu_ = tensors["mu"].to(dev) if "mu" in tensors else None
        model.sigma_ = tensors["sigma"].to(dev) if "sigma" in tensors else None
        model.trans_ = tensors["trans"].to(dev) if "trans" in tensors else None
        tw = meta.get("transition_weight")
        model.trans_weight_ = None if tw is None else float(tw)
        model.pair_mass_ = tensors["pair_mass"].to(dev)
        model.time_ = (TimeTables(**{g: tensors[f"time.{g}"].to(dev) for g in _TIME_FIELDS})
                       if "time.log_after" in tensors else None)
        model.n_human_words_ = int(meta["n_human_words"])
        model.n_object_words_ = int(meta["n_object_words"])
        model.sweeps_done_ = int(meta["sweeps_done"])
        model.word_weight_ = float(meta.get("word_weight", 1.0))
        sp = meta.get("switch_prob")
        model.switch_prob_ = None if sp is None else float(sp)
        sp2 = meta.get("object_switch_prob")
        model.object_switch_prob_ = None if sp2 is None else float(sp2)
        model.history_ = list(meta.get("history", []))
        model.chain_loglik_ = [float(v) for v in meta.get("chain_loglik", [])]
        model.chain_ = int(meta.get("chain", 0))
        return model

    # ------------------------------------------------------------------ reports
    def top_words(self, n: int = 10) -> dict[str, list[list[int]]]:
        """Most probable word ids: ``{"human": K lists, "object": K*P lists (k-major) or []}``."""
        self._check_fitted()
        h = torch.argsort(self.log_phi1_, dim=-1, descending=True)[:, :n].cpu().tolist()
        o = []
        if self.log_phi12_ is not None:
            K, P, No = self.log_phi12_.shape
            o = torch.argsort(self.log_phi12_.reshape(K * P, No), dim=-1,
                              descending=True)[:, :n].cpu().tolist()
        return {"human": h, "object": o}

    def _top_words_text(self, n: int = 10) -> str:
        tw = self.top_words(n)
        mass = self.pair_mass_.sum(-1).cpu().numpy()
        lines = [f"action-topic {k:2d} ({100 * mass[k]:.1f}% of clips): "
                 + " ".join(map(str, ws)) for k, ws in enumerate(tw["human"])]
        return "  \n".join(lines)

    def summary(self) -> str:
        """A few lines: the model, its switches, training length and the last scores."""
        s = self.spec
        lines = [f"TopicModel {s.name}: K={s.n_action_topics}"
                 + (f", P={s.n_object_topics}" if s.use_objects else "")
                 + f", objects={s.use_objects}, correlation={s.use_correlation}, "
                   f"time={s.use_time} (weight {s.temporal_weight}, {s.temporal_weight_mode})"]
        if hasattr(self, "log_phi1_"):
            lines.append(f"fitted: {self.sweeps_done_} sweeps, Nw={self.n_human_words_}, "
                         f"No={self.n_object_words_}")
            if len(self.chain_loglik_) > 1:
                lines.append(f"kept chain {self.chain_} of {len(self.chain_loglik_)} (mean "
                             "post-burn-in loglik/joint " + ", ".join(
                                 f"{v:.6g}" for v in self.chain_loglik_) + ")")
            if self.history_:
                last = self.history_[-1]
                lines.append("last sweep: " + ", ".join(
                    f"{k}={last[k]:.4g}" for k in ("loglik/joint", "loglik/per_word",
                                                   "mh/accept_independence",
                                                   "mh/accept_random_walk") if k in last))
            lines.append(self._top_words_text(5))
        else:
            lines.append("not fitted")
        return "\n".join(lines)
