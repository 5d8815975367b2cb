"""scripts/word_bound.py: the supervised bounds on hand-built labelled documents."""

import numpy as np
import pytest

from tests.conftest import load_script
from wbtm.features.corpus import MISSING_WORD, Document


@pytest.fixture(scope="module")
def bounds():
    return load_script("word_bound").bounds


def _doc(name, classes, human, objects=None, frames_per_clip=20):
    """Non-overlapping clips of ``frames_per_clip`` frames, one class and one word each."""
    c = len(classes)
    starts = np.arange(c) * frames_per_clip
    return Document(name=name, human_words=np.asarray(human, dtype=np.int64),
                    timestamps=(np.arange(c) + 0.5) / c,
                    object_words=None if objects is None else np.asarray(objects, np.int64),
                    frame_ranges=np.stack([starts, starts + frames_per_clip], 1),
                    labels=np.repeat(np.asarray(classes, dtype=np.int16), frames_per_clip))


def test_words_that_name_the_class_give_every_bound_one(bounds):
    docs = [_doc(f"v{i}", [1, 1, 2, 2, 3], [0, 0, 1, 1, 2]) for i in range(4)]
    keys = ("word", "hmm", "hmm+objects", "tempered", "tempered+objects")
    assert bounds(docs, 3, 0) == dict.fromkeys(keys, 1.0)


def test_leave_one_video_out_misses_a_word_only_its_own_video_has(bounds):
    # video v2 says its class-2 clips with word 2, which the other videos never show: decoded
    # from the others' counts, the per-word rule cannot name class 2 there. Class 1's frames are
    # all right, class 2's in two videos of three: Frame-Acc (1 + 2/3) / 2.
    docs = [_doc("v0", [1, 1, 2, 2], [0, 0, 1, 1]), _doc("v1", [1, 1, 2, 2], [0, 0, 1, 1]),
            _doc("v2", [1, 1, 2, 2], [0, 0, 2, 2])]
    assert bounds(docs, 3, 0)["word"] == pytest.approx((1 + 2 / 3) / 2)


def test_object_words_help_only_where_they_carry_the_class(bounds):
    rng = np.random.default_rng(0)
    classes = [1] * 6 + [2] * 6 + [3] * 6
    docs = []
    for i in range(8):
        objects = [c - 1 for c in classes]
        objects[::4] = [MISSING_WORD] * len(objects[::4])
        docs.append(_doc(f"v{i}", classes, rng.integers(0, 5, len(classes)), objects))
    b = bounds(docs, 5, 3)
    assert b["hmm+objects"] == 1.0
    assert b["word"] < 0.8
