"""The public Python API: ``wbtm`` re-exports lazily, ``corpus_from_words`` builds a corpus from
plain arrays and names bad input, ``predict`` is ``infer``'s per-clip topics, and the README's
Python API example runs as written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wbtm
from wbtm import HMM, TopicModel, TrainSpec, corpus_from_words
from wbtm.features.corpus import MISSING_WORD

ROOT = Path(__file__).resolve().parents[1]
QUICK = TrainSpec(n_sweeps=8, burn_in=4, init_lda_sweeps=2, infer_sweeps=6, infer_burn_in=2,
                  n_chains=1)


def test_import_wbtm_loads_no_heavy_module():
    code = ("import sys, wbtm; heavy = [m for m in ('torch', 'numpy', 'scipy', 'cv2', 'hydra') "
            "if m in sys.modules]; print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"


def test_every_public_name_resolves():
    for name in wbtm.__all__:
        assert getattr(wbtm, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'Topicmodel'"):
        wbtm.Topicmodel  # noqa: B018


def test_corpus_from_words_defaults():
    corpus = corpus_from_words([[0, 3, 3, 1], [2, 2]], [[0, MISSING_WORD, 4, 4], None])
    assert len(corpus) == 2 and corpus.n_human_words == 4 and corpus.n_object_words == 5
    a, b = corpus.documents
    assert (a.name, b.name) == ("video000", "video001")
    np.testing.assert_allclose(a.timestamps, [0.125, 0.375, 0.625, 0.875])
    np.testing.assert_allclose(b.timestamps, [0.25, 0.75])
    assert a.human_words.dtype == np.int64 and b.object_words is None and corpus.has_objects
    skeleton = corpus_from_words([[1, 0]], names=["mine"], n_human_words=10, scene="office")
    assert skeleton.n_human_words == 10 and skeleton.n_object_words == 0
    assert skeleton.documents[0].name == "mine" and skeleton.scene == "office"


@pytest.mark.parametrize("kwargs, match", [
    ({"human_words": []}, r"human_words: expected at least one video"),
    ({"human_words": [[0, 1], [[0, 1]]]}, r"human_words\[1\]: expected a non-empty 1-D"),
    ({"human_words": [[0, -2]]}, r"human_words\[0\]: expected ids >= 0, found -2"),
    ({"human_words": [[0.5, 1]]}, r"human_words\[0\]: expected whole-number word ids"),
    ({"human_words": [[0, 7]], "n_human_words": 5}, r"n_human_words: 5 words, but the word "
                                                    r"ids go up to 7"),
    ({"human_words": [[0, 1]], "object_words": [[0, 1], [1]]},
     r"object_words: expected one entry per video \(1\), found 2"),
    ({"human_words": [[0, 1]], "object_words": [[0]]}, r"object_words\[0\]: expected 2 ids"),
    ({"human_words": [[0, 1]], "object_words": [[0, -3]]}, r"object_words\[0\]: expected ids "
                                                           r">= -1"),
    ({"human_words": [[0, 1]], "timestamps": [[0.5, 0.2]]}, r"timestamps\[0\]: expected 2 "
                                                            r"non-decreasing values"),
    ({"human_words": [[0, 1]], "timestamps": [[0.0, 0.5]]}, r"strictly inside \(0, 1\)"),
    ({"human_words": [[0], [1]], "names": ["a", "a"]}, r"names: expected unique"),
])
def test_corpus_from_words_names_the_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        corpus_from_words(**kwargs)


def _planted(n_docs=10, n_clips=30, seed=0):
    rng = np.random.default_rng(seed)
    human = [np.repeat(rng.permutation(4), n_clips // 4 + 1)[:n_clips] * 3
             + rng.integers(0, 3, n_clips) for _ in range(n_docs)]
    objects = [h // 3 for h in human]
    return corpus_from_words(human, objects)


@pytest.mark.parametrize("make", [lambda: TopicModel.wbtm(QUICK, n_action_topics=4,
                                                          n_object_topics=2),
                                  lambda: TopicModel.lda(QUICK, n_action_topics=4),
                                  lambda: HMM(n_action_topics=4, n_object_topics=2, n_iter=5)])
def test_predict_is_the_per_clip_topic_of_infer(make):
    corpus = _planted()
    model = make()
    assert model.fit(corpus) is model
    predicted = model.predict(corpus)
    inferred = model.infer(corpus)
    assert len(predicted) == len(corpus)
    for p, a, d in zip(predicted, inferred, corpus.documents, strict=True):
        assert p.shape == (d.num_clips,) and p.dtype == np.int64
        np.testing.assert_array_equal(p, a.action_topics)
        np.testing.assert_array_equal(p, a.action_probs.argmax(-1))


def _readme_api_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert blocks, "README.md: no ```python block under '## Python API'"
    return blocks[0]


def test_readme_python_api_example_runs(tmp_path, monkeypatch, capsys):
    """The README's example as written, in an empty folder (it saves a model.pt there)."""
    monkeypatch.chdir(tmp_path)
    code = _readme_api_example()
    assert len(code.strip().splitlines()) <= 15
    namespace: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), namespace)  # noqa: S102
    assert (tmp_path / "model.pt").is_file()
    assert float(capsys.readouterr().out) < 0  # the printed log-likelihood per word
    topics, corpus = namespace["topics"], namespace["corpus"]
    assert [t.shape for t in topics] == [(d.num_clips,) for d in corpus.documents]
    assert type(namespace["same"]) is type(namespace["model"])
