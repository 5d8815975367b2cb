"""scripts/choose_sampler.py's score: the held-out mapping and "actions named", hand-worked."""

import numpy as np
import pytest

from tests.conftest import load_script
from wbtm.features.corpus import Document
from wbtm.models.base import Assignment


@pytest.fixture(scope="module")
def score():
    return load_script("choose_sampler").score


def _doc(name, classes, topics):
    """Non-overlapping 10-frame clips, one class each; its topics as a one-hot assignment."""
    c = len(classes)
    starts = np.arange(c) * 10
    doc = Document(name=name, human_words=np.zeros(c, np.int64), timestamps=(np.arange(c) + .5) / c,
                   frame_ranges=np.stack([starts, starts + 10], 1),
                   labels=np.repeat(np.asarray(classes, dtype=np.int16), 10))
    z = np.asarray(topics, dtype=np.int64)
    return doc, Assignment(name, z, np.eye(4)[z])


def test_the_held_out_mapping_does_not_reward_topics_of_one_video(score):
    # videos 0 and 2 (one half) name class 1 with topic 0 and class 2 with topic 1; videos 1 and 3
    # (the other half) name class 1 with topic 2 and class 2 with topic 3. In-sample every topic
    # maps to its class (Frame-Acc 1); under the other half's mapping each video's topics map to
    # nothing (class 0), so Frame-Acc is 0.
    pairs = [_doc(f"v{i}", [1, 1, 2, 2], [0, 0, 1, 1] if i % 2 == 0 else [2, 2, 3, 3])
             for i in range(4)]
    s = score([d for d, _ in pairs], [a for _, a in pairs], 4)
    assert s["frame_acc"] == 1.0 and s["seg_acc"] == 1.0
    assert s["frame_acc_held"] == 0.0 and s["seg_acc_held"] == 0.0
    assert s["classes_named"] == 1.0


def test_an_action_no_topic_owns_is_not_named(score):
    # class 3 (one clip in every video) shares topic 1 with class 2, which has more of its frames
    pairs = [_doc(f"v{i}", [1, 1, 2, 2, 3], [0, 0, 1, 1, 1]) for i in range(4)]
    s = score([d for d, _ in pairs], [a for _, a in pairs], 4)
    assert s["classes_named"] == pytest.approx(2 / 3)
    assert s["frame_acc_held"] == s["frame_acc"] == pytest.approx(2 / 3)
