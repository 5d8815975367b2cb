"""The topic-model facade: configs, determinism, checkpoints and resume, save/load, inference
outputs, forgotten-action candidates, TensorBoard logging, and planted-topic recovery."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from wbtm.features.corpus import Corpus, Document
from wbtm.inference import time_model as tm
from wbtm.models.base import Estimator
from wbtm.models.checkpoint import CheckpointError
from wbtm.models.generate import matched_accuracy, sample_corpus
from wbtm.models.monitor import TrainingMonitor
from wbtm.models.spec import TopicModelSpec, TrainSpec, chain_seed, preset
from wbtm.models.topic_model import TopicModel

CONF = Path(__file__).resolve().parents[2] / "conf"
QUICK = TrainSpec(n_sweeps=8, burn_in=4, init_lda_sweeps=2, checkpoint_every=3,
                  infer_sweeps=6, infer_burn_in=2, seed=3, n_chains=1)


def small(name="wbtm", **kw):
    spec = preset(name, n_action_topics=4, n_object_topics=3, **kw)
    corpus, truth = sample_corpus(preset("wbtm", n_action_topics=4, n_object_topics=3),
                                  n_docs=12, n_clips=25, seed=1, clip_jitter=4)
    if not spec.use_objects:
        corpus = Corpus(tuple(replace(d, object_words=None) for d in corpus.documents),
                        corpus.n_human_words, 0)
    return spec, corpus, truth


@pytest.mark.parametrize("name", ["wbtm", "catm", "lda", "wbtm_paper", "catm_paper"])
def test_model_configs_convert_one_to_one(name):
    from hydra import compose, initialize_config_module

    import wbtm.cli.train  # noqa: F401  (registers the app's schema)

    with initialize_config_module("wbtm.conf", version_base="1.3"):
        node = compose("train", overrides=[f"model={name}"]).model
    cfg = OmegaConf.merge(OmegaConf.structured(TopicModelSpec), node)
    model, _, paper = name.partition("_")
    assert OmegaConf.to_object(cfg) == preset(model, paper=bool(paper))


def test_presets_have_temporal_coherence_and_the_paper_model_without():
    for name in ("wbtm", "catm"):
        on, off = preset(name), preset(name, paper=True)
        assert (on.sticky_chain, on.word_temper, on.object_sharing) == (True, "clip_overlap", 20.0)
        assert (on.temporal_weight, off.temporal_weight) == (0.3, 1.0)  # docs/design.md
        assert (on.object_chain, on.z1_objects) == ((True, "conditional") if name == "wbtm"
                                                    else (False, "marginal"))
        assert (on.init, off.init) == ("windows", "lda")  # docs/design.md, *Initialisation*
        assert off == replace(TopicModelSpec(name=name), use_objects=name == "wbtm")
    assert not preset("lda").sticky_chain and preset("lda").draw_dtype == "float32"
    assert preset("lda").init == "lda"


@pytest.mark.parametrize("name", ["default", "quick"])
def test_train_configs_convert(name):
    cfg = OmegaConf.merge(OmegaConf.structured(TrainSpec),
                          OmegaConf.load(CONF / "train" / f"{name}.yaml"))
    ts = OmegaConf.to_object(cfg)
    assert isinstance(ts, TrainSpec) and ts.n_sweeps > ts.burn_in


def _state_equal(a: TopicModel, b: TopicModel) -> bool:
    same = torch.equal(a.log_phi1_, b.log_phi1_)
    same &= all(np.array_equal(x.action_topics, y.action_topics)
                for x, y in zip(a.assignments_, b.assignments_, strict=False))
    if a.log_phi12_ is not None:
        same &= torch.equal(a.log_phi12_, b.log_phi12_)
    if a.time_ is not None:
        same &= torch.equal(a.time_.mean_pos, b.time_.mean_pos)
    return bool(same)


@pytest.mark.parametrize("name", ["wbtm", "catm", "lda"])
def test_same_seed_same_result_other_seed_differs(name):
    spec, corpus, _ = small(name)
    a = TopicModel(spec, QUICK).fit(corpus)
    b = TopicModel(spec, QUICK).fit(corpus)
    c = TopicModel(spec, replace(QUICK, seed=4)).fit(corpus)
    assert isinstance(a, Estimator)
    assert _state_equal(a, b)
    assert not _state_equal(a, c)
    ia, ib = a.infer(corpus), b.infer(corpus)
    assert all(np.array_equal(x.action_probs, y.action_probs) for x, y in zip(ia, ib, strict=False))


class _Interrupt(Exception):
    pass


class _StopAt(TrainingMonitor):
    def __init__(self, at):
        super().__init__(None, progress=False)
        self.at = at

    def record(self, step, scalars):
        super().record(step, scalars)
        if step == self.at:
            raise _Interrupt


def test_resume_after_interruption_is_identical(tmp_path):
    spec, corpus, _ = small()
    full = TopicModel(spec, QUICK).fit(corpus)
    with pytest.raises(_Interrupt):
        TopicModel(spec, QUICK).fit(corpus, monitor=_StopAt(5), checkpoint_dir=tmp_path)
    assert (tmp_path / "last.pt").exists()  # written at sweep 3: at most 3 sweeps lost
    assert TopicModel.resume_step(tmp_path) == 3 and TopicModel.resume_step(None) == 0
    resumed = TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path)
    assert _state_equal(full, resumed)
    assert [r["step"] for r in resumed.history_] == [float(i) for i in range(1, 9)]
    # a finished checkpoint resumes to the same result without sampling
    again = TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path)
    assert _state_equal(full, again)


def test_several_chains_keep_the_one_with_the_highest_joint_loglik(tmp_path):
    """n_chains = 3 is the three one-chain fits seeded chain_seed(seed, c), of which the model
    keeps the one whose mean post-burn-in loglik/joint is highest; the choice survives save /
    load, the chains checkpoint apart and a finished run resumes to the same model."""
    spec, corpus, _ = small()
    seeds = [chain_seed(QUICK.seed, c) for c in range(3)]
    assert seeds[0] == QUICK.seed and len(set(seeds)) == 3
    assert chain_seed(QUICK.seed + 1, 1) not in seeds  # not seed + chain
    singles = [TopicModel(spec, replace(QUICK, seed=s)).fit(corpus) for s in seeds]
    means = [float(np.mean([r["loglik/joint"] for r in m.history_[QUICK.burn_in:]]))
             for m in singles]
    assert len(set(means)) == 3
    mon = TrainingMonitor(tmp_path / "tb", progress=False)
    three = TopicModel(spec, replace(QUICK, n_chains=3)).fit(
        corpus, monitor=mon, checkpoint_dir=tmp_path / "ckpt")
    mon.close()
    best = int(np.argmax(means))
    assert three.chain_ == best and three.chain_loglik_ == pytest.approx(means, rel=1e-12)
    assert _state_equal(three, singles[best])
    assert three.train_spec.n_chains == 3 and three.train_spec.seed == QUICK.seed
    assert sorted(p.parent.name for p in (tmp_path / "ckpt").rglob("last.pt")) == [
        "chain0", "chain1", "chain2"]
    assert {p.name for p in (tmp_path / "tb").iterdir() if p.is_dir()} >= {"chain0", "chain2"}
    again = TopicModel(spec, replace(QUICK, n_chains=3)).fit(
        corpus, checkpoint_dir=tmp_path / "ckpt")
    assert _state_equal(three, again) and again.chain_ == best
    loaded = TopicModel.load(three.save(tmp_path / "model.pt"))
    assert (loaded.chain_, loaded.chain_loglik_) == (best, three.chain_loglik_)
    assert f"kept chain {best} of 3" in loaded.summary()
    one = TopicModel(spec, QUICK).fit(corpus)
    assert one.chain_ == 0 and one.chain_loglik_ == pytest.approx(means[:1], rel=1e-12)


@pytest.mark.parametrize("change", ["spec", "seed", "corpus"])
def test_incompatible_checkpoint_is_refused(tmp_path, change):
    spec, corpus, _ = small()
    TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path)
    train = QUICK
    if change == "spec":
        spec = replace(spec, n_action_topics=5)
    elif change == "seed":
        train = replace(QUICK, seed=99)
    else:
        corpus = Corpus(corpus.documents[:-1], corpus.n_human_words, corpus.n_object_words)
    with pytest.raises(CheckpointError, match="another configuration"):
        TopicModel(spec, train).fit(corpus, checkpoint_dir=tmp_path)
    TopicModel(spec, train).fit(corpus, checkpoint_dir=tmp_path, resume=False)  # allowed


@pytest.mark.parametrize("name", ["wbtm", "catm", "lda"])
def test_save_load_roundtrip_and_infer_outputs(tmp_path, name):
    spec, corpus, _ = small(name)
    model = TopicModel(spec, QUICK).fit(corpus)
    path = model.save(tmp_path / "m.pt")
    loaded = TopicModel.load(path)
    assert loaded.spec == model.spec
    a, b = model.infer(corpus), loaded.infer(corpus)
    for x, y, d in zip(a, b, corpus.documents, strict=False):
        assert np.array_equal(x.action_probs, y.action_probs)
        assert x.action_probs.shape == (d.num_clips, 4)
        np.testing.assert_allclose(x.action_probs.sum(1), 1.0)
        assert np.array_equal(x.action_topics, x.action_probs.argmax(1))
        assert x.action_prior.shape == (4,) and abs(x.action_prior.sum() - 1) < 1e-9
        if spec.use_objects:
            assert x.object_probs.shape == (d.num_clips, 3)
            np.testing.assert_allclose(x.object_probs.sum(1), 1.0)
        else:
            assert x.object_topics is None and x.object_probs is None
    s = model.score(corpus)
    assert np.isfinite(s) and s < 0
    assert "TopicModel" in loaded.summary()
    assert len(model.top_words(3)["human"]) == 4


def test_load_refuses_other_checkpoints(tmp_path):
    spec, corpus, _ = small()
    TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path)
    with pytest.raises(CheckpointError, match="not a fitted topic model"):
        TopicModel.load(tmp_path / "last.pt")


def test_load_estimator_says_what_to_pass_instead(tmp_path):
    """A training checkpoint, a folder, a corrupt file and a pickle of foreign objects each get
    a message that says what the file is and what to pass; torch's advice to load with
    ``weights_only=False`` (which would run the file's code) is never passed on."""
    import datetime

    from wbtm.models.registry import load_estimator

    spec, corpus, _ = small()
    TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path / "checkpoints")
    with pytest.raises(CheckpointError, match=r"last\.pt: this is a training checkpoint.*"
                                              r"pass <run>/<scene>/model\.pt"):
        load_estimator(tmp_path / "checkpoints" / "last.pt")
    TopicModel(spec, QUICK).fit(corpus).save(tmp_path / "run" / "model.pt")
    with pytest.raises(CheckpointError, match=r"a folder.*pass the model\.pt inside it"):
        load_estimator(tmp_path / "run")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    torch.save({"when": datetime.datetime(2026, 1, 1)}, tmp_path / "pickled.pt")
    for name, why in (("junk.pt", "corrupt, truncated or of another format"),
                      ("pickled.pt", "it holds a pickled datetime.datetime")):
        with pytest.raises(CheckpointError, match=why) as err:
            load_estimator(tmp_path / name)
        assert "weights_only" not in str(err.value) and err.value.__cause__ is None


def test_a_corpus_of_another_run_is_a_corpus_mismatch():
    from wbtm.models.base import CorpusMismatchError

    spec, corpus, _ = small()
    model = TopicModel(spec, QUICK).fit(corpus)
    other = Corpus(corpus.documents, corpus.n_human_words + 5, corpus.n_object_words)
    with pytest.raises(CorpusMismatchError, match=r"the corpus has \d+ human words, the model "
                                                  r"was fitted on \d+: they come from different"):
        model.infer(other)


def test_validation_messages():
    spec, corpus, _ = small()
    bad = Document(name="bad", human_words=np.array([0, 1]), timestamps=np.array([0.5, 0.2]),
                   object_words=np.array([0, 0]))
    with pytest.raises(ValueError, match="'bad'.*timestamps"):
        TopicModel(spec, QUICK).fit(Corpus((bad,), corpus.n_human_words,
                                           corpus.n_object_words))
    with pytest.raises(ValueError, match="n_action_topics"):
        TopicModel(replace(spec, n_action_topics=1), QUICK).fit(corpus)
    with pytest.raises(ValueError, match="word_temper_scale: expected > 0, found 0"):
        TopicModel(replace(spec, word_temper_scale=0.0), QUICK).fit(corpus)
    with pytest.raises(ValueError, match="model.init: expected one of"):
        TopicModel(replace(spec, init="kmeans"), QUICK).fit(corpus)
    with pytest.raises(ValueError, match="model.init_window: expected >= 1, found 0"):
        TopicModel(replace(spec, init_window=0), QUICK).fit(corpus)
    with pytest.raises(ValueError, match="train.n_chains: expected >= 1, found 0"):
        TopicModel(spec, replace(QUICK, n_chains=0)).fit(corpus)
    nob = Corpus(tuple(replace(d, object_words=None) for d in corpus.documents),
                 corpus.n_human_words, 0)
    with pytest.raises(ValueError, match="use_objects"):
        TopicModel(spec, QUICK).fit(nob)


def test_forgotten_candidates_follow_eq3():
    spec, corpus, _ = small()
    model = TopicModel(spec, QUICK).fit(corpus)
    doc = corpus.documents[0]
    asg = model.infer(Corpus((doc,), corpus.n_human_words, corpus.n_object_words))[0]
    asg = replace(asg, action_topics=np.minimum(asg.action_topics, 1))  # topics 2, 3 missing
    ts = np.array([0.3, 0.7])
    cands = model.forgotten_candidates(doc, asg, ts)
    missing = sorted(set(range(4)) - set(asg.action_topics.tolist()))
    assert len(cands) == len(missing) * 3 * 2
    assert {c.action_topic for c in cands} == set(missing)
    scores = [c.log_score for c in cands]
    assert scores == sorted(scores, reverse=True)
    # brute force of the best candidate's score
    c = cands[0]
    t = doc.timestamps
    z = asg.action_topics
    tab = model.time_
    w = spec.temporal_weight / len(t)  # c / ((N_d + 1) - 1)
    lt = 0.0
    for m in range(len(t)):
        after = bool(t[m] > ts[c.boundary])
        lt += float(tm.log_omega(torch.tensor(t[m] - ts[c.boundary]), torch.tensor(z[m]),
                                 torch.tensor(c.action_topic), torch.tensor(after), tab, True))
        lt += float(tm.log_omega(torch.tensor(ts[c.boundary] - t[m]), torch.tensor(c.action_topic),
                                 torch.tensor(z[m]), torch.tensor(not after), tab, True))
    mass = float(model.pair_mass_[c.action_topic, c.object_topic])
    want = (np.log(asg.action_prior[c.action_topic]) + np.log(asg.object_prior[c.object_topic])
            + w * lt + np.log((mass + 1e-6) / (1 + 1e-6 * 12)))
    assert abs(c.log_score - want) < 1e-6
    # no missing topic -> nothing to propose
    full = replace(asg, action_topics=np.arange(doc.num_clips) % 4)
    assert model.forgotten_candidates(doc, full, ts) == []


def test_forgotten_candidates_catm_and_lda():
    spec, corpus, _ = small("catm")
    model = TopicModel(spec, QUICK).fit(corpus)
    asg = model.infer(Corpus(corpus.documents[:1], corpus.n_human_words, 0))[0]
    asg = replace(asg, action_topics=np.zeros_like(asg.action_topics))
    cands = model.forgotten_candidates(corpus.documents[0], asg, np.array([0.5]))
    assert cands and all(c.object_topic is None for c in cands)
    spec, corpus, _ = small("lda")
    assert spec.forgotten_word_term == "none"
    model = TopicModel(spec, QUICK).fit(corpus)
    asg = model.infer(Corpus(corpus.documents[:1], corpus.n_human_words,
                             corpus.n_object_words))[0]
    asg = replace(asg, action_topics=np.zeros_like(asg.action_topics))
    cands = model.forgotten_candidates(corpus.documents[0], asg, np.array([0.2, 0.8]))
    assert len(cands) == 3 * 3 * 2
    for c in cands:  # prior only: the boundary does not matter
        want = np.log(asg.action_prior[c.action_topic]) + np.log(asg.object_prior[c.object_topic])
        assert abs(c.log_score - want) < 1e-9


def test_monitor_writes_tensorboard(tmp_path):
    spec, corpus, _ = small()
    mon = TrainingMonitor(tmp_path / "tb", total=QUICK.n_sweeps, progress=False)
    TopicModel(spec, replace(QUICK, log_every=4)).fit(corpus, monitor=mon)
    mon.close()
    assert list((tmp_path / "tb").rglob("events.out.tfevents*"))
    keys = set(mon.history[-1])
    assert {"loglik/joint", "loglik/per_word", "loglik/time", "mh/accept_independence",
            "topic_size/k00", "chain/switch_prob", "chain/segments_per_video",
            "chain/object_switch_prob", "chain/object_segments_per_video"} <= keys
    assert len(mon.history) == QUICK.n_sweeps


def test_object_chain_switch_probability_is_learned_saved_and_checked(tmp_path):
    """WBTM's object chain: eps2 is the post-burn-in mean of its logged values, survives
    save / load, and the spec refuses it with z2 summed out of the z1 update."""
    spec, corpus, _ = small()
    model = TopicModel(spec, QUICK).fit(corpus)
    logged = [r["chain/object_switch_prob"] for r in model.history_[QUICK.burn_in:]]
    assert model.object_switch_prob_ == pytest.approx(float(np.mean(logged)), rel=1e-12)
    assert model.object_switch_prob_ != spec.switch_prob
    loaded = TopicModel.load(model.save(tmp_path / "m.pt"))
    assert loaded.object_switch_prob_ == model.object_switch_prob_
    assert TopicModel(preset("catm"), QUICK).spec.object_chain is False
    with pytest.raises(ValueError, match="model.object_chain: needs model.z1_objects"):
        TopicModel(replace(spec, z1_objects="marginal"), QUICK).fit(corpus)


def test_learned_transitions_are_sampled_averaged_saved_and_resumed(tmp_path):
    """``transitions=True``: lam is the post-burn-in mean of its logged values, A the mean of
    its post-burn-in draws (rows sum to 1, not uniform); both survive save / load and are what
    inference uses; an interrupted run resumes to the same result; the spec refuses them
    without the chain."""
    spec, corpus, _ = small(transitions=True)
    model = TopicModel(spec, QUICK).fit(corpus)
    logged = [r["chain/transition_weight"] for r in model.history_[QUICK.burn_in:]]
    assert model.trans_weight_ == pytest.approx(float(np.mean(logged)), rel=1e-12)
    np.testing.assert_allclose(model.trans_.sum(-1).numpy(), 1.0)
    assert model.trans_.std() > 0.01
    assert TopicModel(preset("wbtm"), QUICK).fit(corpus).trans_ is None
    loaded = TopicModel.load(model.save(tmp_path / "m.pt"))
    assert torch.equal(loaded.trans_, model.trans_)
    assert loaded.trans_weight_ == model.trans_weight_
    assert all(np.array_equal(x.action_probs, y.action_probs)
               for x, y in zip(model.infer(corpus), loaded.infer(corpus), strict=True))
    loaded.trans_ = torch.eye(4, dtype=torch.float64)
    assert not all(np.array_equal(x.action_probs, y.action_probs)
                   for x, y in zip(model.infer(corpus), loaded.infer(corpus), strict=True))
    with pytest.raises(_Interrupt):
        TopicModel(spec, QUICK).fit(corpus, monitor=_StopAt(5), checkpoint_dir=tmp_path / "c")
    resumed = TopicModel(spec, QUICK).fit(corpus, checkpoint_dir=tmp_path / "c")
    assert _state_equal(model, resumed) and torch.equal(resumed.trans_, model.trans_)
    with pytest.raises(ValueError, match="model.transitions: needs model.sticky_chain"):
        TopicModel(replace(spec, sticky_chain=False), QUICK).fit(corpus)


def test_planted_recovery_wbtm_beats_lda():
    """Look-alike action pairs that only their time order separates, correlated priors: WBTM
    recovers the planted action-topics far better than LDA on the same corpora (mean over
    three corpora: single runs can stop in a local mode that merges a look-alike pair).

    Temporal weight c = 1 (c / (N_d - 1)): on these corpora, drawn from the model itself with
    60 independent clips per video, c = 1 recovers best (0.67 at c = 3, which the simulated
    bench preset's training split prefers; docs/design.md, *Temporal weight*)."""
    spec = preset("wbtm", n_action_topics=4, n_object_topics=3, temporal_weight=1.0)
    train = TrainSpec(n_sweeps=60, burn_in=30, init_lda_sweeps=3, infer_sweeps=20,
                      infer_burn_in=10, seed=0, n_chains=1)
    acc = {"wbtm": [], "lda": []}
    for seed in (0, 1, 2):
        corpus, truth = sample_corpus(spec, n_docs=40, n_clips=60, seed=seed,
                                      actions_per_video=4)
        for name in acc:
            model = TopicModel(preset(name, n_action_topics=4, n_object_topics=3,
                                      temporal_weight=1.0), train)
            model.fit(corpus)
            pred = [a.action_topics for a in model.infer(corpus)]
            acc[name].append(matched_accuracy(truth.z1, pred, 4, 4))
    print(acc)
    assert np.mean(acc["wbtm"]) > 0.75
    assert np.mean(acc["wbtm"]) > np.mean(acc["lda"]) + 0.15


@pytest.mark.slow
def test_planted_recovery_wbtm_best_at_k6():
    """Larger planted corpora (K = 6, P = 4, three look-alike pairs): WBTM has the best mean
    matched accuracy of the three models. Measured (seeds 0-2, 100 sweeps): LDA 0.58, CaTM
    0.56, WBTM 0.63; all three stop in local modes that merge look-alike pairs, so the margin
    is small at this K (300 sweeps: WBTM 0.66)."""
    spec = preset("wbtm", n_action_topics=6, n_object_topics=4, temporal_weight=1.0)
    train = TrainSpec(n_sweeps=100, burn_in=50, init_lda_sweeps=3, infer_sweeps=20,
                      infer_burn_in=10, seed=0, n_chains=1)
    acc = {"lda": [], "catm": [], "wbtm": []}
    for seed in (0, 1, 2):
        corpus, truth = sample_corpus(spec, n_docs=60, n_clips=80, seed=seed,
                                      actions_per_video=4)
        for name in acc:
            c = corpus
            if name == "catm":
                c = Corpus(tuple(replace(d, object_words=None) for d in corpus.documents),
                           corpus.n_human_words, 0)
            model = TopicModel(preset(name, n_action_topics=6, n_object_topics=4,
                                      temporal_weight=1.0), train)
            pred = [a.action_topics for a in model.fit(c).infer(c)]
            acc[name].append(matched_accuracy(truth.z1, pred, 6, 6))
    means = {k: float(np.mean(v)) for k, v in acc.items()}
    print(acc, means)
    assert means["wbtm"] > max(means["lda"], means["catm"]) + 0.03


@pytest.mark.gpu
def test_cuda_runs_the_same_algorithm():
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    spec, corpus, _ = small()
    model = TopicModel(spec, replace(QUICK, device="cuda")).fit(corpus)
    a = model.infer(corpus)
    assert np.isfinite(model.score(corpus)) and len(a) == len(corpus)
