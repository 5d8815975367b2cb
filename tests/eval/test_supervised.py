"""The supervised HMM: its tables counted by hand, its decode against enumeration of every path,
and ``eval.oracle=supervised`` reading the words, not the labels."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from wbtm.detection.spec import DetectSpec
from wbtm.eval.protocol import evaluate_run, run_protocol
from wbtm.eval.spec import EvalSpec
from wbtm.eval.supervised import PSEUDO_COUNT, SupervisedHMM
from wbtm.features.corpus import MISSING_WORD, Document

from .test_protocol import ONE_STRUCTURE, make_doc, make_scene


def _doc(name, classes, human, objects=None):
    """One clip of 2 frames per class entry; the clip's centre frame carries its class."""
    c = len(classes)
    starts = np.arange(c) * 2
    return Document(name=name, human_words=np.asarray(human, np.int64),
                    timestamps=(np.arange(c) + 0.5) / c,
                    object_words=None if objects is None else np.asarray(objects, np.int64),
                    frame_ranges=np.stack([starts, starts + 2], 1),
                    labels=np.repeat(np.asarray(classes, np.int16), 2))


def _rows(counts):
    c = np.asarray(counts, float) + PSEUDO_COUNT
    return np.log(c / c.sum(-1, keepdims=True))


def test_tables_are_the_counts_of_the_labelled_clips():
    docs = [_doc("a", [1, 1, 2], [0, 1, 1], [0, MISSING_WORD, 1]),
            _doc("b", [2, 0], [1, 0], [1, 1])]
    hmm = SupervisedHMM.fit(docs, 3, 2, 2)
    np.testing.assert_allclose(hmm.log_start, _rows([0, 1, 1]))
    np.testing.assert_allclose(hmm.log_trans, _rows([[0, 0, 0], [0, 1, 1], [1, 0, 0]]))
    np.testing.assert_allclose(hmm.log_human, _rows([[1, 0], [1, 1], [0, 2]]))
    # object symbols 0, 1 and the last column for "no object word"
    np.testing.assert_allclose(hmm.log_object, _rows([[0, 1, 0], [1, 0, 1], [0, 2, 0]]))
    # without object words (or with a document that has none) the object table is left out
    assert SupervisedHMM.fit(docs, 3, 2).log_object is None
    assert SupervisedHMM.fit(docs + [_doc("c", [1], [0])], 3, 2, 2).log_object is None


def test_decode_is_the_best_path_of_an_enumeration():
    rng = np.random.default_rng(3)
    train = [_doc(f"t{i}", rng.integers(0, 3, 6), rng.integers(0, 4, 6), rng.integers(-1, 2, 6))
             for i in range(5)]
    hmm = SupervisedHMM.fit(train, 3, 4, 2, word_weight=0.3)
    for i in range(5):
        doc = _doc(f"q{i}", np.ones(5, int), rng.integers(0, 4, 5), rng.integers(-1, 2, 5))
        ow = np.where(doc.object_words == MISSING_WORD, 2, doc.object_words)
        obs = 0.3 * (hmm.log_human.T[doc.human_words] + hmm.log_object.T[ow])

        def score(path, obs=obs):
            return (hmm.log_start[path[0]] + obs[np.arange(5), path].sum()
                    + sum(hmm.log_trans[a, b] for a, b in itertools.pairwise(path)))

        best = max(itertools.product(range(3), repeat=5), key=score)
        np.testing.assert_array_equal(hmm.decode(doc), best)
        a = hmm.assignment(doc)
        np.testing.assert_array_equal(a.action_probs, np.eye(3)[list(best)])


def test_bad_documents_are_named():
    hmm = SupervisedHMM.fit([_doc("a", [1, 2], [0, 1], [0, 1])], 3, 2, 2)
    with pytest.raises(ValueError, match="'q'.*has none"):
        hmm.decode(_doc("q", [1], [0]))
    with pytest.raises(ValueError, match="'q'.*human words outside 0..1"):
        hmm.decode(_doc("q", [1], [5], [0]))
    with pytest.raises(ValueError, match="no training documents"):
        SupervisedHMM.fit([], 3, 2)
    with pytest.raises(ValueError, match="word_weight must be in"):
        SupervisedHMM.fit([_doc("a", [1], [0])], 3, 2, word_weight=0.0)


def test_tempered_words_let_the_transitions_smooth_stray_clips():
    # class 1 and 2 each say their own word; two class-1 clips of the query say class 2's word.
    # Counted as independent, the stray words make a class-2 run; tempered, the long runs of
    # the training videos keep it in class 1
    train = [_doc(f"t{i}", [1] * 8 + [2] * 8, [0] * 8 + [1] * 8) for i in range(4)]
    query = _doc("q", [1] * 8, [0] * 3 + [1, 1] + [0] * 3)
    assert 2 in SupervisedHMM.fit(train, 3, 2).decode(query)
    np.testing.assert_array_equal(SupervisedHMM.fit(train, 3, 2, word_weight=0.1).decode(query),
                                  np.ones(8))


def test_supervised_segments_come_from_the_words_not_the_labels(tmp_path):
    spec = EvalSpec(methods=("wbtm",), seeds=(0,), oracle="supervised", n_pictures=0,
                    write_predictions=False)
    # the fixture's words name the classes: the decode is the truth and detection the oracle's
    r = evaluate_run(None, make_scene(), spec, ONE_STRUCTURE, "supervised", 0)
    assert r.metrics == pytest.approx(
        {"seg_acc": 1.0, "seg_ap": 1.0, "frame_acc": 1.0, "fa_acc": 1.0, "fo_acc": None})
    # the full test video says class 1's word throughout: decoded as class 1, frames of classes
    # 2 and 3 wrong, and class 2 found missing there, so "none" is no longer claimed
    scene = make_scene()
    mute = make_doc("test_full", [1, 2, 3])
    mute = replace(mute, human_words=np.zeros_like(mute.human_words))
    scene = replace(scene, test=replace(scene.test, documents=(mute,) + scene.test.documents[1:]))
    r = evaluate_run(None, scene, spec, ONE_STRUCTURE, "supervised", 0)
    assert r.metrics["frame_acc"] < 1.0 and r.metrics["fa_acc"] < 1.0
    out = run_protocol([make_scene()], lambda *a: None, spec, DetectSpec(), tmp_path)
    assert list(out) == ["supervised"] and out["supervised"]["office"]["seeds"] == 1
