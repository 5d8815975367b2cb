"""The HMM baseline: EM against hmmlearn, planted recovery, facade, candidates, checkpoints."""

from __future__ import annotations

from dataclasses import fields, replace
from pathlib import Path

import numpy as np
import pytest
import torch

from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.inference.forward_backward import viterbi
from wbtm.models.checkpoint import CheckpointError
from wbtm.models.hmm import (
    HMM,
    ChainParams,
    HMMSpec,
    build_chain_data,
    chain_log_obs,
    e_step,
    m_step,
)
from wbtm.models.monitor import TrainingMonitor

SEED = 1966  # Baum & Petrie

ML = HMMSpec(start_pseudocount=0.0, transition_pseudocount=0.0, emission_pseudocount=0.0,
             min_variance=0.0, reseed_mass=0.0)


def _sample_hmm(rng, start, trans, n):
    s = [rng.choice(len(start), p=start)]
    for _ in range(1, n):
        s.append(rng.choice(len(start), p=trans[s[-1]]))
    return np.array(s)


def _planted(seed=SEED, n_docs=24, K=3, Nw=24, No=12, stay=0.97, lengths=(40, 120),
             missing=0.2, with_objects=True):
    """Videos drawn from a known HMM: each state owns a disjoint block of words."""
    rng = np.random.default_rng(seed)
    trans = np.full((K, K), (1 - stay) / (K - 1))
    np.fill_diagonal(trans, stay)
    start = np.full(K, 1.0 / K)
    phi = np.zeros((K, Nw))
    psi = np.zeros((K, No))
    for k in range(K):
        phi[k, k * (Nw // K):(k + 1) * (Nw // K)] = 1.0
        psi[k, k * (No // K):(k + 1) * (No // K)] = 1.0
    phi = 0.9 * phi / phi.sum(1, keepdims=True) + 0.1 / Nw
    psi = 0.9 * psi / psi.sum(1, keepdims=True) + 0.1 / No
    docs, states = [], []
    for d in range(n_docs):
        n = int(rng.integers(*lengths))
        s = _sample_hmm(rng, start, trans, n)
        hw = np.array([rng.choice(Nw, p=phi[k]) for k in s])
        ow = None
        if with_objects:
            ow = np.array([rng.choice(No, p=psi[k]) for k in s])
            ow[rng.random(n) < missing] = MISSING_WORD
        docs.append(Document(f"video{d:02d}", hw, (np.arange(n) + 0.5) / n, ow))
        states.append(s)
    return Corpus(tuple(docs), Nw, No if with_objects else 0), states


def _accuracy_up_to_permutation(pred, true, K):
    import itertools

    p, t = np.concatenate(pred), np.concatenate(true)
    return max(np.mean(np.array(perm)[p] == t) for perm in itertools.permutations(range(K)))


def _random_params(rng, K, vocab=(), dims=()):
    start = rng.dirichlet(np.ones(K))
    trans = rng.dirichlet(np.ones(K) * 2, size=K)
    cat = tuple(torch.tensor(rng.dirichlet(np.ones(v), size=K)) for v in vocab)
    means = tuple(torch.tensor(rng.normal(size=(K, f))) for f in dims)
    var = tuple(torch.tensor(rng.uniform(0.5, 2.0, size=(K, f))) for f in dims)
    return ChainParams(torch.tensor(start), torch.tensor(trans), torch.full((K,), 1.0 / K), cat,
                       means, var)


# ---------------------------------------------------------------------------- hmmlearn parity


def test_categorical_loglik_and_em_step_match_hmmlearn():
    hmm = pytest.importorskip("hmmlearn.hmm")
    rng = np.random.default_rng(SEED)
    K, V = 4, 9
    lengths = [13, 5, 21, 1, 8]
    seqs = [rng.integers(V, size=n) for n in lengths]
    p0 = _random_params(rng, K, vocab=(V,))
    data = build_chain_data([seqs], [V], max_batch_cells=40)  # forces several batches
    assert len(data.batches) > 1
    ref = hmm.CategoricalHMM(n_components=K, n_features=V, init_params="", params="ste",
                             n_iter=1, tol=-np.inf, implementation="log")
    ref.startprob_ = p0.start.numpy().copy()
    ref.transmat_ = p0.trans.numpy().copy()
    ref.emissionprob_ = p0.categorical[0].numpy().copy()
    X = np.concatenate(seqs)[:, None]
    ll_ref = ref.score(X, lengths)
    st = e_step(p0, data)
    np.testing.assert_allclose(st.log_lik, ll_ref, rtol=1e-12)
    p1, reseeded = m_step(st, ML)
    assert reseeded == []
    ref.fit(X, lengths)
    np.testing.assert_allclose(p1.start.numpy(), ref.startprob_, atol=1e-12)
    np.testing.assert_allclose(p1.trans.numpy(), ref.transmat_, atol=1e-12)
    np.testing.assert_allclose(p1.categorical[0].numpy(), ref.emissionprob_, atol=1e-12)
    np.testing.assert_allclose(e_step(p1, data).log_lik, ref.score(X, lengths), rtol=1e-12)


def test_gaussian_diag_loglik_and_em_step_match_hmmlearn():
    hmm = pytest.importorskip("hmmlearn.hmm")
    rng = np.random.default_rng(SEED + 1)
    K, F = 3, 5
    lengths = [17, 4, 30, 9]
    seqs = [rng.normal(size=(n, F)) * 1.5 + rng.normal(size=F) for n in lengths]
    p0 = _random_params(rng, K, dims=(F,))
    data = build_chain_data([], [], [seqs])
    ref = hmm.GaussianHMM(n_components=K, covariance_type="diag", init_params="",
                          params="stmc", n_iter=1, tol=-np.inf, covars_prior=0.0,
                          covars_weight=1.0, means_prior=0.0, means_weight=0.0,
                          implementation="log")
    ref.startprob_ = p0.start.numpy().copy()
    ref.transmat_ = p0.trans.numpy().copy()
    ref.means_ = p0.means[0].numpy().copy()
    ref.covars_ = p0.variances[0].numpy().copy()
    X = np.concatenate(seqs)
    st = e_step(p0, data)
    np.testing.assert_allclose(st.log_lik, ref.score(X, lengths), rtol=1e-12)
    p1, _ = m_step(st, ML)
    ref.fit(X, lengths)
    np.testing.assert_allclose(p1.start.numpy(), ref.startprob_, atol=1e-10)
    np.testing.assert_allclose(p1.trans.numpy(), ref.transmat_, atol=1e-10)
    np.testing.assert_allclose(p1.means[0].numpy(), ref.means_, atol=1e-10)
    np.testing.assert_allclose(p1.variances[0].numpy(),
                               np.stack([np.diag(c) for c in ref.covars_]), atol=1e-10)


# ---------------------------------------------------------------------------- EM kernels


def test_em_steps_increase_likelihood_monotonically():
    rng = np.random.default_rng(SEED + 2)
    K = 3
    corpus, _ = _planted(seed=SEED + 2, n_docs=6)
    words = [[d.human_words for d in corpus.documents], [d.object_words for d in
                                                         corpus.documents]]
    data = build_chain_data(words, [corpus.n_human_words, corpus.n_object_words])
    p = _random_params(rng, K, vocab=(corpus.n_human_words, corpus.n_object_words))
    lls = []
    for _ in range(8):
        st = e_step(p, data)
        lls.append(st.log_lik)
        p, _ = m_step(st, ML)
    assert np.all(np.diff(lls) > -1e-8 * abs(lls[0])), lls
    assert lls[-1] > lls[0] + 1.0


def test_missing_object_words_emit_nothing():
    rng = np.random.default_rng(SEED + 3)
    p = _random_params(rng, 2, vocab=(5, 4))
    hw = [np.array([0, 3, 1])]
    full = build_chain_data([hw], [5])
    blank = build_chain_data([hw, [np.full(3, MISSING_WORD)]], [5, 4])
    torch.testing.assert_close(
        chain_log_obs(replace(p, categorical=p.categorical[:1]), full.batches[0]),
        chain_log_obs(p, blank.batches[0]))


def test_empty_state_is_reseeded_without_nan():
    rng = np.random.default_rng(SEED + 4)
    K, V = 3, 6
    seqs = [rng.integers(4, size=50) for _ in range(3)]  # words 4, 5 never occur
    p = _random_params(rng, K, vocab=(V,))
    cat = p.categorical[0].clone()
    cat[2] = torch.tensor([0, 0, 0, 0, 0.5, 0.5], dtype=torch.float64)  # state 2 explains nothing
    p = replace(p, categorical=(cat,))
    data = build_chain_data([seqs], [V])
    st = e_step(p, data, n_worst=K)
    assert float(st.mass[2]) == 0.0
    spec = replace(ML, reseed_mass=1.0, emission_pseudocount=0.01)
    p1, reseeded = m_step(st, spec, data, p)
    assert reseeded == [2]
    for t in (p1.start, p1.trans, p1.categorical[0]):
        assert torch.isfinite(t).all()
        torch.testing.assert_close(t.sum(-1), torch.ones_like(t.sum(-1)))
    st1 = e_step(p1, data)
    assert np.isfinite(st1.log_lik)
    assert float(st1.mass[2]) > 1.0


# ---------------------------------------------------------------------------- the facade


def test_fit_recovers_planted_states_and_infer_contract():
    corpus, states = _planted()
    model = HMM(HMMSpec(n_action_topics=3, n_object_topics=3, n_iter=30, seed=3)).fit(corpus)
    out = model.infer(corpus)
    assert [a.name for a in out] == [d.name for d in corpus.documents]
    for a, d in zip(out, corpus.documents, strict=True):
        assert a.action_probs.shape == (d.num_clips, 3)
        np.testing.assert_allclose(a.action_probs.sum(1), 1.0, atol=1e-12)
        np.testing.assert_array_equal(a.action_topics, a.action_probs.argmax(1))
        np.testing.assert_allclose(a.object_probs.sum(1), 1.0, atol=1e-12)
        assert a.object_topics.shape == (d.num_clips,)
    acc = _accuracy_up_to_permutation([a.action_topics for a in out], states, 3)
    acc_obj = _accuracy_up_to_permutation([a.object_topics for a in out], states, 3)
    assert acc > 0.95, acc
    assert acc_obj > 0.9, acc_obj
    h = model.history_
    assert h[-1]["loglik/per_word"] >= h[0]["loglik/per_word"]
    assert np.isfinite(model.score(corpus))


def test_estimator_protocol_and_float32():
    from wbtm.models.base import Estimator

    corpus, states = _planted(n_docs=8)
    model = HMM(n_action_topics=3, n_object_topics=3, n_iter=10, dtype="float32", seed=3)
    assert isinstance(model, Estimator)
    out = model.fit(corpus).infer(corpus)
    assert model.action_params_.trans.dtype == torch.float32
    np.testing.assert_allclose(out[0].action_probs.sum(1), 1.0, atol=1e-9)
    assert _accuracy_up_to_permutation([a.action_topics for a in out], states, 3) > 0.95
    assert "K=3 action states" in model.summary()
    assert len(model.top_words(4)["action.view0"]) == 3


def test_viterbi_decoding_matches_kernel():
    corpus, _ = _planted(n_docs=5)
    model = HMM(n_action_topics=3, n_object_topics=2, n_iter=3, decode="viterbi").fit(corpus)
    out = model.infer(corpus)
    p = model.action_params_
    d = corpus.documents[1]
    data = build_chain_data([[d.human_words], [d.object_words]],
                            [corpus.n_human_words, corpus.n_object_words])
    path, _ = viterbi(p.start.log(), p.trans.log(), chain_log_obs(p, data.batches[0]),
                      data.batches[0].lengths)
    np.testing.assert_array_equal(out[1].action_topics, path[0].numpy())


def test_gaussian_emissions_fit_planted():
    rng = np.random.default_rng(SEED + 5)
    corpus, states = _planted(seed=SEED + 5, n_docs=10, with_objects=False)
    centers = rng.normal(scale=4.0, size=(3, 6))
    feats = [centers[s] + rng.normal(size=(len(s), 6)) for s in states]
    model = HMM(emission="gaussian", n_action_topics=3, n_iter=20, seed=1)
    model.fit(corpus, features=feats)
    out = model.infer(corpus, features=feats)
    assert out[0].object_topics is None
    acc = _accuracy_up_to_permutation([a.action_topics for a in out], states, 3)
    assert acc > 0.95, acc
    with pytest.raises(ValueError, match="features"):
        model.infer(corpus)
    # object features too (NaN rows: no object): two Gaussian views in the action chain and
    # an object chain
    ofeats = [centers[s][:, :4] * 0.5 + rng.normal(size=(len(s), 4)) for s in states]
    for x in ofeats:
        x[rng.random(len(x)) < 0.3] = np.nan
    both = HMM(emission="gaussian", n_action_topics=3, n_object_topics=3, n_iter=10, seed=1)
    both.fit(corpus, features=feats, object_features=ofeats)
    assert len(both.action_params_.means) == 2 and both.object_params_ is not None
    out = both.infer(corpus, features=feats, object_features=ofeats)
    assert _accuracy_up_to_permutation([a.action_topics for a in out], states, 3) > 0.95
    assert np.isfinite(out[0].object_probs).all()


def test_seeded_fit_is_reproducible():
    corpus, _ = _planted(n_docs=6)
    spec = HMMSpec(n_action_topics=4, n_object_topics=3, n_iter=4, seed=11)
    a, b = HMM(spec).fit(corpus), HMM(spec).fit(corpus)
    c = HMM(replace(spec, seed=12)).fit(corpus)
    for name in ("start", "trans"):
        assert torch.equal(getattr(a.action_params_, name), getattr(b.action_params_, name))
    assert torch.equal(a.object_params_.categorical[0], b.object_params_.categorical[0])
    assert not torch.equal(a.action_params_.categorical[0], c.action_params_.categorical[0])


def test_checkpoint_round_trip_and_resume(tmp_path: Path):
    corpus, _ = _planted(n_docs=6)
    spec = HMMSpec(n_action_topics=3, n_object_topics=2, n_iter=6, tol=0.0, seed=5,
                   transition_pseudocount=0.0, start_pseudocount=0.0, checkpoint_every=1)
    full = HMM(spec).fit(corpus)
    path = full.save(tmp_path / "m.pt")
    back = HMM.load(path)
    assert back.spec == full.spec and back.n_iter_ == full.n_iter_
    for x, y in zip(full.infer(corpus), back.infer(corpus), strict=True):
        np.testing.assert_array_equal(x.action_probs, y.action_probs)
        np.testing.assert_array_equal(x.object_topics, y.object_topics)
    # interrupted after 3 iterations, resumed to 6: identical to the uninterrupted run
    HMM(replace(spec, n_iter=3)).fit(corpus, checkpoint_dir=tmp_path / "run")
    assert (tmp_path / "run" / "last.pt").is_file()
    resumed = HMM(spec).fit(corpus, checkpoint_dir=tmp_path / "run")
    assert resumed.n_iter_ == full.n_iter_
    torch.testing.assert_close(resumed.action_params_.trans, full.action_params_.trans,
                               rtol=0, atol=1e-12)
    assert [h["loglik/joint"] for h in resumed.history_] == pytest.approx(
        [h["loglik/joint"] for h in full.history_], rel=1e-12)
    with pytest.raises(CheckpointError, match="n_action_topics"):
        HMM(replace(spec, n_action_topics=4)).fit(corpus, checkpoint_dir=tmp_path / "run")


def test_monitor_receives_iterations(tmp_path: Path):
    corpus, _ = _planted(n_docs=4)
    mon = TrainingMonitor(tmp_path / "tb", total=3, progress=False)
    HMM(n_action_topics=3, n_object_topics=2, n_iter=3, tol=0.0).fit(corpus, monitor=mon)
    mon.close()
    assert [h["step"] for h in mon.history] == [1.0, 2.0, 3.0]
    for key in ("loglik/per_word", "loglik/action", "loglik/object", "states/action_min_size",
                "states/object_used", "time/em_iteration_s", "state_size/action_k02"):
        assert key in mon.history[-1]
    assert list((tmp_path / "tb").glob("events.out.tfevents.*"))


def test_long_video_and_too_many_states_give_no_nan():
    rng = np.random.default_rng(SEED + 6)
    n = 3000
    doc = Document("long", rng.integers(2, size=n), (np.arange(n) + 0.5) / n,
                   np.where(rng.random(n) < 0.5, MISSING_WORD, rng.integers(3, size=n)))
    corpus = Corpus((doc,), 50, 10)
    model = HMM(n_action_topics=6, n_object_topics=4, n_iter=3, tol=0.0).fit(corpus)
    for p in (model.action_params_, model.object_params_):
        for t in (p.start, p.trans, p.end, *p.categorical):
            assert torch.isfinite(t).all()
    assert all(np.isfinite(v) for h in model.history_ for v in h.values())
    a = model.infer(corpus)[0]
    assert np.isfinite(a.action_probs).all()
    np.testing.assert_allclose(a.action_probs.sum(1), 1.0, atol=1e-9)


def test_corpora_with_and_without_objects():
    corpus, _ = _planted(n_docs=5)
    model = HMM(n_action_topics=3, n_object_topics=2, n_iter=3).fit(corpus)
    bare = Corpus(tuple(Document(d.name, d.human_words, d.timestamps) for d in
                        corpus.documents), corpus.n_human_words)
    out = model.infer(bare)  # skeleton-only videos: the object side emits nothing
    assert out[0].object_probs.shape == (corpus.documents[0].num_clips, 2)
    np.testing.assert_allclose(out[0].action_probs.sum(1), 1.0, atol=1e-12)
    assert np.isfinite(model.score(bare))
    only_h = HMM(n_action_topics=3, n_iter=3).fit(bare)
    assert only_h.object_params_ is None and len(only_h.action_params_.categorical) == 1
    assert only_h.infer(corpus)[0].object_topics is None  # objects it never saw are ignored
    blank = Corpus(tuple(Document(d.name, d.human_words, d.timestamps,
                                  np.full(d.num_clips, MISSING_WORD)) for d in
                         corpus.documents), corpus.n_human_words, corpus.n_object_words)
    m3 = HMM(n_action_topics=3, n_iter=2).fit(blank)  # no object word at all: no object chain
    assert m3.object_params_ is None
    assert m3.infer(blank)[0].object_topics is None
    assert m3.infer(bare)[0].action_probs.shape[1] == 3


def test_train_spec_supplies_seed_and_device():
    from types import SimpleNamespace

    train = SimpleNamespace(seed=7, device="cpu", checkpoint_every=0, n_sweeps=200)
    m = HMM(HMMSpec(seed=1, checkpoint_every=3), train, n_iter=4)
    assert (m.spec.seed, m.spec.device, m.spec.checkpoint_every, m.spec.n_iter) == (7, "cpu", 3, 4)


def test_invalid_input_is_named():
    doc = Document("bad", np.array([0, 7]), np.array([0.25, 0.75]))
    with pytest.raises(ValueError, match="'bad'.*\\[0, 5\\)"):
        HMM(n_iter=1).fit(Corpus((doc,), 5))
    with pytest.raises(ValueError, match=r"model\.emission"):
        HMM(emission="poisson").fit(Corpus((doc,), 8))


# ---------------------------------------------------------------------------- candidates


def _hand_model():
    A = np.array([[0.7, 0.2, 0.1], [0.1, 0.6, 0.3], [0.25, 0.25, 0.5]])
    start = np.array([0.5, 0.3, 0.2])
    end = np.array([0.1, 0.2, 0.7])
    B = np.array([[0.9, 0.1], [0.4, 0.6]])
    m = HMM(n_action_topics=3, n_object_topics=2)
    m.action_params_ = ChainParams(torch.tensor(start), torch.tensor(A), torch.tensor(end))
    m.object_params_ = ChainParams(torch.tensor([0.6, 0.4], dtype=torch.float64),
                                   torch.tensor(B), torch.tensor([0.5, 0.5], dtype=torch.float64))
    return m, np.log(A), np.log(start), np.log(end), np.log(B)


def test_forgotten_candidates_hand_worked():
    from wbtm.models.base import Assignment

    m, lA, ls, le, lB = _hand_model()
    doc = Document("q", np.zeros(4, dtype=np.int64), np.array([0.1, 0.3, 0.6, 0.8]))
    asg = Assignment("q", np.array([0, 0, 1, 1]), np.full((4, 3), 1 / 3),
                     np.array([0, 1, 1, 1]), np.full((4, 2), 0.5))
    # boundaries: between clips 1 and 2 (actions 0 -> 1, objects 1 -> 1), before the first
    # clip, after the last
    cands = m.forgotten_candidates(doc, asg, np.array([0.45, 0.05, 0.95]))
    assert {c.action_topic for c in cands} == {2}  # the only missing state
    assert len(cands) == 3 * 2
    got = {(c.boundary, c.object_topic): c.log_score for c in cands}
    lo_start = np.log([0.6, 0.4])
    lo_end = np.log([0.5, 0.5])
    exp = {}
    for p in range(2):
        exp[(0, p)] = (lA[0, 2] + lA[2, 1] - lA[0, 1]) + (lB[1, p] + lB[p, 1] - lB[1, 1])
        exp[(1, p)] = (ls[2] + lA[2, 0] - ls[0]) + (lo_start[p] + lB[p, 0] - lo_start[0])
        exp[(2, p)] = (lA[1, 2] + le[2] - le[1]) + (lB[1, p] + lo_end[p] - lo_end[1])
    assert got.keys() == exp.keys()
    for k, v in exp.items():
        assert got[k] == pytest.approx(v, abs=1e-12)
    scores = [c.log_score for c in cands]
    assert scores == sorted(scores, reverse=True)
    # the "path" variant drops the direct-transition term
    m.spec = replace(m.spec, candidate_score="path")
    c0 = [c for c in m.forgotten_candidates(doc, asg, np.array([0.45]))
          if c.object_topic == 0][0]
    assert c0.log_score == pytest.approx(lA[0, 2] + lA[2, 1] + lB[1, 0] + lB[0, 1], abs=1e-12)
    # nothing missing: no candidates
    full = Assignment("q", np.array([0, 2, 1, 1]), np.full((4, 3), 1 / 3))
    assert m.forgotten_candidates(doc, full, np.array([0.45])) == []


# ---------------------------------------------------------------------------- config


def test_config_file_matches_spec():
    from omegaconf import OmegaConf

    path = Path(__file__).resolve().parents[2] / "conf" / "model" / "hmm.yaml"
    cfg = OmegaConf.merge(OmegaConf.structured(HMMSpec), OmegaConf.load(path))
    spec = OmegaConf.to_object(cfg)
    assert isinstance(spec, HMMSpec)
    assert set(OmegaConf.load(path).keys()) == {f.name for f in fields(HMMSpec)}
    assert spec == HMMSpec().validate()


# ---------------------------------------------------------------------------- bench and GPU


def test_benchmark_quick_rows_and_parity():
    pytest.importorskip("hmmlearn")
    from wbtm.models.hmm_bench import benchmark

    rows = benchmark(quick=True)
    assert all(set(r) == {"name", "value", "unit", "note"} for r in rows)
    by = {r["name"]: r["value"] for r in rows}
    assert by["hmm/wbtm_categorical_em_iter"] > 0 and by["hmm/speedup_categorical"] > 0
    assert by["hmm/loglik_rel_diff"] < 1e-12  # same numbers as hmmlearn, not just fast
    assert by["hmm/params_max_abs_diff"] < 1e-9


@pytest.mark.gpu
def test_cuda_fit_matches_cpu(tmp_path: Path):
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device")
    corpus, _ = _planted(n_docs=8)
    spec = HMMSpec(n_action_topics=3, n_object_topics=3, n_iter=5, seed=2)
    cpu = HMM(spec).fit(corpus)
    gpu = HMM(replace(spec, device="cuda")).fit(corpus)
    assert gpu.action_params_.trans.device.type == "cuda"
    torch.testing.assert_close(gpu.action_params_.trans.cpu(), cpu.action_params_.trans,
                               rtol=0, atol=1e-9)
    for a, b in zip(cpu.infer(corpus), gpu.infer(corpus), strict=True):
        np.testing.assert_allclose(a.action_probs, b.action_probs, atol=1e-9)
        np.testing.assert_array_equal(a.object_topics, b.object_topics)
    back = HMM.load(gpu.save(tmp_path / "gpu.pt"))  # a CUDA-trained model loads on the CPU
    assert back.action_params_.trans.device.type == "cpu"


def test_self_transition_pseudocount_is_added_to_the_diagonal_only():
    """The sticky prior: m_step's transition rows are (expected counts + a + kappa [i = j]),
    normalised, worked out on one hand-made set of counts."""
    rng = np.random.default_rng(SEED)
    K, V = 3, 4
    seqs = [rng.integers(V, size=n) for n in (7, 9)]
    data = build_chain_data([seqs], [V])
    st = e_step(_random_params(rng, K, vocab=(V,)), data)
    sticky = replace(ML, transition_pseudocount=0.5, self_transition_pseudocount=4.0)
    trans = m_step(st, sticky)[0].trans.numpy()
    want = st.trans.numpy() + 0.5 + 4.0 * np.eye(K)
    np.testing.assert_allclose(trans, want / want.sum(1, keepdims=True), atol=1e-12)
    with pytest.raises(ValueError, match="self_transition_pseudocount"):
        replace(ML, self_transition_pseudocount=-1.0).validate()


def _enumerated(p: ChainParams, seq, w):
    """log sum over every state path of start * trans * emission^w, and the posterior expected
    transition counts, by brute force."""
    import itertools

    K = p.n_states
    ls, lt = p.start.log().numpy(), p.trans.log().numpy()
    le = w * p.categorical[0].log().numpy()
    paths = list(itertools.product(range(K), repeat=len(seq)))
    logw = np.array([ls[s[0]] + sum(lt[a, b] for a, b in itertools.pairwise(s))
                     + sum(le[k, x] for k, x in zip(s, seq, strict=True)) for s in paths])
    post = np.exp(logw - logw.max())
    post /= post.sum()
    trans = np.zeros((K, K))
    for q, s in zip(post, paths, strict=True):
        for a, b in itertools.pairwise(s):
            trans[a, b] += q
    return np.logaddexp.reduce(logw), trans, post, paths


def test_emission_weight_tempers_the_e_step_and_the_decode_as_enumeration_does():
    """The tempered E-step: log-likelihood and expected transitions equal a brute-force sum
    over all paths of start * trans * emission^w; and the fitted model's marginals too."""
    rng = np.random.default_rng(SEED)
    K, V = 3, 4
    seq = rng.integers(V, size=5)
    data = build_chain_data([[seq]], [V])
    p = _random_params(rng, K, vocab=(V,))
    for w in (1.0, 0.3):
        ll, trans, _, _ = _enumerated(p, seq, w)
        st = e_step(p, data, emission_weight=w)
        np.testing.assert_allclose(st.log_lik, ll, rtol=1e-12)
        np.testing.assert_allclose(st.trans.numpy(), trans, atol=1e-12)
    # the model's decode uses the same weight: its marginals are the enumeration's under its
    # own fitted parameters (one chain: no object words, action states emit human words only)
    doc = Document("v", seq, (np.arange(5) + 0.5) / 5)
    corpus = Corpus((doc,), V, 0)
    model = HMM(HMMSpec(n_action_topics=K, n_iter=2, seed=0, emission_weight=0.3)).fit(corpus)
    _, _, post, paths = _enumerated(model.action_params_, seq, 0.3)
    marg = np.zeros((5, K))
    for q, s in zip(post, paths, strict=True):
        marg[np.arange(5), list(s)] += q
    np.testing.assert_allclose(model.infer(corpus)[0].action_probs, marg, atol=1e-10)
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match="emission_weight"):
            HMMSpec(emission_weight=bad).validate()
