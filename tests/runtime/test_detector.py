"""ModelDetector on a tiny in-memory, skeleton-only corpus (fast): the online query document is
the offline one, detection is Algorithm 1 on it, the calibration and mapping are the
protocol's, a stored calibration is used when it was made with the same settings."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from wbtm.data import Video
from wbtm.detection.calibration import Calibration
from wbtm.detection.detect import detect
from wbtm.detection.store import load_calibration, save_calibration
from wbtm.eval.protocol import SceneData, evaluate_run
from wbtm.features.corpus import Corpus
from wbtm.runtime.detector import ModelDetector
from wbtm.runtime.sources import Frame
from wbtm.runtime.watch import Detector, Reminder

from ._bundle import DETECT, FSPEC, SPEC, tiny_bundle


@pytest.fixture(scope="module")
def bundle():
    return tiny_bundle()


def _frames(video: Video):
    for i in range(video.num_frames):
        yield Frame(i, i / 30.0, None, None, video.bodies[i], video.body_tracked[i])


def _detector(bundle, **kw) -> ModelDetector:
    _, corpus, dicts, hmm, truth = bundle
    kw.setdefault("truth", truth)
    return ModelDetector(hmm, corpus, dicts, FSPEC, class_names=("a", "b", "c"), spec=DETECT,
                         **kw)


def test_is_a_runtime_detector(bundle):
    det = _detector(bundle)
    assert isinstance(det, Detector)
    assert [d.name for d in det.train.documents] == [v.name for v in bundle[0][:4]]
    assert det.detect() is None  # nothing fed yet


def test_online_document_is_the_offline_one(bundle):
    videos, corpus, *_ = bundle
    det = _detector(bundle)
    for video, offline in zip(videos, corpus.documents, strict=True):
        det.reset()
        for f in _frames(video):
            det.feed(f)
        q = det.document(video.name)
        assert det.n_frames == video.num_frames
        np.testing.assert_array_equal(q.human_words, offline.human_words)
        np.testing.assert_array_equal(q.frame_ranges, offline.frame_ranges)
        np.testing.assert_array_equal(q.timestamps, offline.timestamps)
        np.testing.assert_array_equal(q.frame_features, offline.frame_features)
        assert q.object_words is None and q.object_boxes is None


def test_reset_starts_a_new_activity(bundle):
    videos, corpus, *_ = bundle
    det = _detector(bundle)
    for f in _frames(videos[0]):
        det.feed(f)
    det.reset()
    for f in _frames(videos[2]):
        det.feed(f)
    np.testing.assert_array_equal(det.document().human_words, corpus.documents[2].human_words)


def test_calibration_is_the_protocols(bundle, tmp_path):
    videos, corpus, _, hmm, truth = bundle
    det = _detector(bundle)
    train = corpus.training_part()
    test = Corpus(corpus.documents[4:], 6, 0, "office")
    res = evaluate_run(hmm, SceneData("office", train, test, truth), SPEC, DETECT, "hmm")
    assert det.calibration == res.calibration and det.calibration.rule == "pseudo"
    np.testing.assert_array_equal(det.mapping, res.topic_classes)
    fixed = _detector(bundle, threshold=0.25).calibration
    assert (fixed.threshold, fixed.rule) == (0.25, "given")
    # a stored calibration is used as it is, but only with the settings it was made with
    stored = Calibration(-1.5, 0.5, "pseudo", 3, 4, 0.7)
    path = save_calibration(tmp_path / "calibration.json", stored, DETECT)
    assert load_calibration(path, DETECT) == stored
    assert _detector(bundle, calibration=load_calibration(path, DETECT)).calibration == stored
    with pytest.warns(RuntimeWarning, match="min_run_clips"):
        assert load_calibration(path, replace(DETECT, min_run_clips=3)) is None
    assert load_calibration(tmp_path / "absent.json", DETECT) is None
    infinite = save_calibration(tmp_path / "inf.json", replace(stored, threshold=math.inf),
                                DETECT)
    assert '"threshold": "inf"' in infinite.read_text()
    assert load_calibration(infinite, DETECT).threshold == math.inf


@pytest.mark.parametrize("index", [2, 4])
def test_detect_is_algorithm_1_on_the_query(bundle, index):
    videos, corpus, _, hmm, _ = bundle
    det = _detector(bundle, threshold=-math.inf, remind_without_box=True)
    for f in _frames(videos[index]):
        det.feed(f)
    rem = det.detect()
    offline = corpus.documents[index]
    d = det.detector
    want = detect(offline, hmm.infer(Corpus((offline,), 6))[0], d.bank, d.spec, d.structure,
                  hmm, -math.inf, det.mapping)
    got = det.last_detection
    assert (got.reason, got.action_topic, got.video, got.start, got.score) == \
        (want.reason, want.action_topic, want.video, want.start, want.score)
    if want.forgotten:
        assert isinstance(rem, Reminder)
        assert rem.score == want.score and rem.class_id == want.action_class
        assert rem.class_name == ("a", "b", "c")[rem.class_id - 1] if rem.class_id else \
            rem.class_name == f"action-topic-{want.action_topic}"
        assert all(math.isnan(v) for v in rem.box)  # skeleton only: no object box
        quiet = _detector(bundle, threshold=-math.inf)  # no box: no reminder by default
        for f in _frames(videos[index]):
            quiet.feed(f)
        assert quiet.detect() is None and quiet.last_detection.forgotten
    else:
        assert rem is None


def test_threshold_above_every_score_claims_none(bundle):
    videos, *_ = bundle
    det = _detector(bundle, threshold=math.inf, remind_without_box=True)
    for f in _frames(videos[4]):
        det.feed(f)
    assert det.detect() is None
    assert det.last_detection.forgotten is False


def test_bad_frames_and_bundles_are_clear_errors(bundle):
    videos, corpus, dicts, hmm, _ = bundle
    det = _detector(bundle)
    with pytest.raises(ValueError, match="frame 7: bodies must be"):
        det.feed(Frame(7, 0.0, None, None, np.zeros((25, 3)), np.zeros(6, bool)))
    with pytest.raises(ValueError, match="no 'human' entry"):
        ModelDetector(hmm, corpus, {}, FSPEC)
    with pytest.raises(ValueError, match="human dictionary has 6 words, the corpus 9"):
        ModelDetector(hmm, Corpus(corpus.documents, 9, 0, "office"), dicts, FSPEC)


def test_the_box_is_what_appeared_in_depth_since_the_activity_began(bundle):
    """Colour and depth fed with the bodies (objects off, so no tracker): an object put down
    halfway through the activity is the reminder's box; one there from the start is not."""
    from wbtm.data.camera import Intrinsics, KinectCamera

    lens = Intrinsics(50.0, 50.0, 31.5, 23.5, 64, 48)  # depth (u, v) -> colour (u, v)
    cam = KinectCamera(depth=lens, color=lens, translation=(0.0, 0.0, 0.0))
    videos, *_ = bundle
    rng = np.random.default_rng(0)
    claimed = 0
    for video in videos:
        det = _detector(bundle, threshold=-math.inf, camera=cam)
        for i, f in enumerate(_frames(video)):
            depth = (3000 + rng.normal(0, 8, (48, 64))).astype(np.uint16)
            depth[30:40, 40:50] = 2000                 # there from the start
            if i >= video.num_frames // 2:
                depth[20:30, 10:22] = 2500             # put down halfway
            color = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
            det.feed(Frame(f.index, f.time, color, depth, f.bodies, f.body_tracked))
        rem = det.detect()
        if det.last_detection.forgotten:
            claimed += 1
            assert det.last_detection.box_source == "depth_change"
            assert rem.box == (10.0, 20.0, 22.0, 30.0)
    assert claimed >= 1
