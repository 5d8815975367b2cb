"""The windowed start of the action-topics (``wbtm.models.params.window_topics``), hand-worked."""

from __future__ import annotations

import numpy as np
import torch

from wbtm.features.corpus import Corpus, Document
from wbtm.inference import gibbs
from wbtm.models import topic_model
from wbtm.models.params import make_batch, window_histograms, window_topics
from wbtm.models.spec import TrainSpec, preset
from wbtm.models.topic_model import TopicModel


def _corpus(words):
    docs = [Document(name=f"v{i}", human_words=np.asarray(w, np.int64),
                     timestamps=(np.arange(len(w)) + 0.5) / len(w)) for i, w in enumerate(words)]
    return Corpus(tuple(docs), 4, 0)


def test_window_histograms_count_the_words_around_each_clip_and_ignore_padding():
    batch = make_batch(_corpus([[0, 0, 1, 1, 1], [2, 3, 3]]), False, 1.0, "constant")
    h = window_histograms(batch.human, batch.mask, 4, 1).numpy()
    # video 0, window of one clip each side: {0,0}, {0,0,1}, {0,1,1}, {1,1,1}, {1,1}
    np.testing.assert_allclose(h[0] ** 2, [[1, 0, 0, 0], [2 / 3, 1 / 3, 0, 0],
                                            [1 / 3, 2 / 3, 0, 0], [0, 1, 0, 0], [0, 1, 0, 0]],
                               atol=1e-6)
    # video 1 is padded to 5 positions: its last clip's window holds {3, 3} only, the padding
    # is all zero
    np.testing.assert_allclose(h[1, :3] ** 2, [[0, 0, 0.5, 0.5], [0, 0, 1 / 3, 2 / 3],
                                               [0, 0, 0, 1]], atol=1e-6)
    assert not h[1, 3:].any()


def test_window_topics_start_in_runs_shared_across_videos():
    # two regimes of words (0/1 then 2/3) in every video, at different places, one odd word
    # inside each run: the start is one run per regime, and a regime has one topic in all videos
    rng = np.random.default_rng(0)
    words, regimes = [], []
    for cut in (12, 20, 28):
        w = np.r_[rng.integers(0, 2, cut), rng.integers(2, 4, 40 - cut)]
        w[cut // 2] = 3
        words.append(w)
        regimes.append(np.r_[np.zeros(cut, int), np.ones(40 - cut, int)])
    batch = make_batch(_corpus(words), False, 1.0, "constant")

    def one_topic_per_regime(z):
        first = z[0][0]
        assert set(z[0][regimes[0] == 1]) == {1 - first}
        for v, r in enumerate(regimes):
            assert set(z[v][r == 0]) == {first} and set(z[v][r == 1]) == {1 - first}

    z = window_topics(batch, 4, 2, 3, torch.Generator().manual_seed(0)).numpy()
    one_topic_per_regime(z)
    # the same seed, the same start; a subsample for the centres still labels every clip
    again = window_topics(batch, 4, 2, 3, torch.Generator().manual_seed(0)).numpy()
    np.testing.assert_array_equal(z, again)
    one_topic_per_regime(window_topics(batch, 4, 2, 3, torch.Generator().manual_seed(0),
                                       max_rows=30, videos_per_block=2).numpy())


def test_init_state_keeps_given_topics_without_lda_sweeps():
    words = [np.r_[np.zeros(15, int), np.full(15, 2)], np.r_[np.full(10, 2), np.zeros(20, int)]]
    corpus = _corpus(words)
    model = TopicModel(preset("catm", n_action_topics=2, n_object_topics=1))
    batch = make_batch(corpus, False, 1.0, "constant")
    hyper = model._hyper(corpus.n_human_words, 0)
    z1 = window_topics(batch, 4, 2, 2, torch.Generator().manual_seed(0))
    state = gibbs.init_state(hyper, batch, torch.Generator().manual_seed(1), 0, z1=z1)
    np.testing.assert_array_equal(state.z1.numpy(), z1.numpy())
    # phi starts from those topics: each topic's words are the words of its runs
    top = state.log_phi1.exp().numpy().argmax(1)
    assert sorted(top.tolist()) == [0, 2]


def test_fit_starts_each_chain_from_the_windows_only_with_init_windows(monkeypatch):
    calls = []

    def spy(batch, n_words, n_topics, window, generator):
        calls.append((n_words, n_topics, window))
        return window_topics(batch, n_words, n_topics, window, generator)

    monkeypatch.setattr(topic_model, "window_topics", spy)
    corpus = _corpus([np.r_[np.zeros(15, int), np.full(15, 2)]] * 3)
    train = TrainSpec(n_sweeps=4, burn_in=2, infer_sweeps=2, infer_burn_in=1, n_chains=2)
    TopicModel(preset("catm", n_action_topics=2, init_window=5), train).fit(corpus)
    assert calls == [(4, 2, 5), (4, 2, 5)]  # once per chain
    TopicModel(preset("catm", n_action_topics=2, init="lda"), train).fit(corpus)
    assert len(calls) == 2
