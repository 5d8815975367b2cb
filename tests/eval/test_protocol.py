"""The protocol end to end on a tiny hand-made scene, with test doubles for the models.

``PlantedTopics`` is a TEST DOUBLE, not a model: it learns nothing and reads each clip's topic off
its human word, which the fixture plants as ``class - 1``. ``OneTopic`` (also a test double)
puts every clip in topic 0. With them, every metric has a value worked out by hand below.
"""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from wbtm.detection.calibration import VideoTruth
from wbtm.detection.locate import LocateSpec
from wbtm.detection.spec import DetectSpec
from wbtm.eval.attribution import position_labels, position_prior
from wbtm.eval.metrics import frame_accuracy
from wbtm.eval.protocol import SceneData, evaluate_run, run_protocol, with_corpus
from wbtm.eval.report import aggregate
from wbtm.eval.spec import EvalSpec
from wbtm.features.corpus import MISSING_WORD, Corpus, Document
from wbtm.models.base import Assignment, Candidate

ACTION = 10  # frames per action
CLIP = 3  # 3-frame clips at step 1
BOOK = (10.0, 10.0, 20.0, 20.0)  # the object's box, seen during class 1


def make_doc(name, actions):
    labels = np.repeat(np.array(actions, dtype=np.int16), ACTION)
    t = labels.size
    starts = np.arange(t - CLIP + 1)
    ranges = np.stack([starts, starts + CLIP], axis=1)
    cls = labels[starts + CLIP // 2].astype(np.int64)  # the class at the clip's centre frame
    obj_words = np.where(cls == 1, 0, MISSING_WORD)
    boxes = np.full((starts.size, 4), np.nan, np.float32)
    boxes[cls == 1] = BOOK
    feats = (10.0 * np.eye(4)[labels]).astype(np.float32)  # one-hot of the class, times 10
    return Document(name, cls - 1, (starts + 0.5) / starts.size, object_words=obj_words,
                    frame_ranges=ranges, object_boxes=boxes, frame_features=feats, labels=labels)


def make_scene(frames=None):
    # Train: 3 full videos (classes 1,2,3) and 2 with class 2 forgotten; test: 1 full, 2 forgotten.
    train = [make_doc(f"full{i}", [1, 2, 3]) for i in range(3)]
    train += [make_doc(f"forgot{i}", [1, 3]) for i in range(2)]
    test = [make_doc("test_full", [1, 2, 3]), make_doc("test_forgot0", [1, 3]),
            make_doc("test_forgot1", [1, 3])]
    truth = {d.name: VideoTruth(2, BOOK) for d in train + test if "forgot" in d.name}
    return SceneData("office", Corpus(tuple(train), 3, 1), Corpus(tuple(test), 3, 1), truth,
                     ("fetch-book", "put-back-book", "leave-office"), frames)


class PlantedTopics:
    """TEST DOUBLE: topic = human word (planted as class - 1); object-topic 0 everywhere; the
    candidates rank missing topics by id, then boundaries by position. No learning at all."""

    n_action_topics = 3

    def __init__(self, objects=True, permutation=(0, 1, 2)):
        self.objects, self.perm = objects, np.array(permutation)

    def fit(self, corpus):
        return self

    def infer(self, corpus):
        out = []
        for d in corpus.documents:
            z = self.perm[d.human_words]
            obj = np.zeros(d.num_clips, np.int64) if self.objects else None
            out.append(Assignment(d.name, z, np.eye(3)[z], object_topics=obj))
        return out

    def forgotten_candidates(self, document, assignment, boundary_times):
        missing = sorted(set(range(3)) - set(assignment.action_topics.tolist()))
        p = 0 if self.objects else None
        return [Candidate(k, p, b, -float(k) - 0.1 * b)
                for k in missing for b in range(len(boundary_times))]


class OneTopic(PlantedTopics):
    """TEST DOUBLE: every clip in topic 0."""

    def infer(self, corpus):
        return [Assignment(d.name, np.zeros(d.num_clips, np.int64), np.eye(3)[[0] * d.num_clips],
                           object_topics=np.zeros(d.num_clips, np.int64)) for d in corpus.documents]


SPEC = EvalSpec(methods=("wbtm",), seeds=(0,))
PAPER = DetectSpec(ranking="paper", claim_score="forget_score", calibration="labelled")
"""Algorithm 1 as the paper has it: the estimator's Eq. 3, forget_score, labelled threshold."""
ONE_STRUCTURE = DetectSpec(calibration_folds=0)
"""The default detection, calibrated with one structure learned from all five training videos.
The hand-worked values below need it: topic 1's companions are in every video, so its presence
evidence is 0 for every query in exact arithmetic, and the per-fold structures of the default
(tests/detection/test_calibration.py) round it differently from the full one (0.0 against
-6e-8), which puts the test queries just below a threshold placed at the tied scores."""


def test_planted_topics_score_perfectly():
    # Topics equal classes - 1, so the mapping is [1, 2, 3] and every frame is right: Frame-Acc,
    # Seg-Acc, Seg-AP = 1. The full test video has every topic -> "none" (right). The forgotten
    # ones miss topic 1 (class 2): the bank's class-2 segments (frames [10,20) of the full
    # training videos) are 100% class 2 -> right. Every forget_score is 0 (one-hot features:
    # all distances 10*sqrt(2)), the training threshold is that lowest score, 0, so the test
    # videos claim. No colour frames: the box is the query's book box -> FO-Acc 1.
    r = evaluate_run(PlantedTopics(), make_scene(), SPEC, PAPER, "wbtm", 0)
    np.testing.assert_array_equal(r.topic_classes, [1, 2, 3])
    assert r.train_frame_acc == 1.0
    assert r.metrics == pytest.approx(
        {"seg_acc": 1.0, "seg_ap": 1.0, "frame_acc": 1.0, "fa_acc": 1.0, "fo_acc": 1.0})
    assert r.threshold == 0.0
    by_video = {d["query"]: d for d in r.detections}
    assert by_video["test_full"]["reason"] == "all_topics_present"
    d = by_video["test_forgot0"]
    assert d["forgotten"] and d["action_class"] == 2 and d["class_name"] == "put-back-book"
    assert (d["video"], d["start"], d["end"]) == ("full0", 10, 20)
    assert d["box_source"] == "query_box" and d["object_box"] == list(BOOK)
    assert d["fa_correct"] and d["fo_correct"]
    assert d["truth_class_topics"] == 1 and by_video["test_full"]["truth_class_topics"] is None


def test_topic_permutation_changes_nothing():
    perm = evaluate_run(PlantedTopics(permutation=(2, 0, 1)), make_scene(), SPEC, PAPER)
    np.testing.assert_array_equal(perm.topic_classes, [2, 3, 1])
    plain = evaluate_run(PlantedTopics(), make_scene(), SPEC, PAPER)
    assert perm.metrics == pytest.approx(plain.metrics)


def test_one_topic_hand_worked():
    # Train frames of topic 0: class 1: 50, class 2: 30, class 3: 50 -> tie 1/3 -> class 1.
    # Frame-Acc: class 1 all right, classes 2 and 3 all wrong -> 1/3.
    # Seg-Acc: one predicted class-1 segment per video. Class-1 GT IoU: full video 10/30 (miss),
    # forgotten 10/20 = 0.5 (hit) -> 2/3; classes 2, 3: 0 -> mean 2/9.
    # Seg-AP class 1: equal confidences keep video order: full (FP), forgot0 (TP, precision
    # 1/2), forgot1 (TP, 2/3) over 3 GT -> (1/2 + 2/3)/3 = 7/18; mean (7/18 + 0 + 0)/3 = 7/54.
    # FA: one segment, no segmentation point -> "none" everywhere: only the full video is
    # right -> 1/3. FO: nothing claimed -> 0 of 2.
    r = evaluate_run(OneTopic(), make_scene(), SPEC, PAPER)
    assert r.metrics == pytest.approx({"seg_acc": 2 / 9, "seg_ap": 7 / 54, "frame_acc": 1 / 3,
                                       "fa_acc": 1 / 3, "fo_acc": 0.0})
    assert math.isinf(r.threshold)  # no training video had a candidate
    # training split: every frame in the one mapped class -> that class right, the other two
    # wrong: 1/3 averaged over classes, as on the test split
    assert r.train_frame_acc == pytest.approx(1 / 3)
    # topic 0 maps to one class, unused topics to none: the forgotten class 2 has no topic
    np.testing.assert_array_equal(r.topic_classes != 2, True)
    assert {d["truth_class_topics"] for d in r.detections if d["truth_forgotten_class"]} == {0}


def test_no_objects_gives_null_fo_acc():
    r = evaluate_run(PlantedTopics(objects=False), make_scene(), SPEC, PAPER)
    assert r.metrics["fo_acc"] is None and r.metrics["fa_acc"] == 1.0


def red_book_frames(video, frame):
    """Colour frames of the fixture: grey noise with a red book at BOOK (same in every video)."""
    rng = np.random.default_rng(frame)
    img = np.clip(rng.normal(120, 5, (60, 80, 3)), 0, 255)
    img[10:20, 10:20] = (200, 30, 30)
    return img.astype(np.uint8)


def test_locates_with_superpixels_when_frames_exist():
    r = evaluate_run(PlantedTopics(), make_scene(red_book_frames), SPEC, PAPER, n_pictures=1)
    d = {x["query"]: x for x in r.detections}["test_forgot1"]
    assert d["box_source"] == "superpixels" and d["fo_correct"]
    assert r.metrics["fo_acc"] == 1.0
    (pic,) = r.pictures.values()
    assert pic.ndim == 3 and pic.shape[0] == 240


def test_what_appeared_in_depth_comes_before_superpixels():
    """With depth frames the box is the largest region that appeared (here: on the book in one
    test video, elsewhere in the other); ``locate.change`` false restores the paper's rule."""
    regions = {"test_forgot0": [(BOOK, 50)], "test_forgot1": [((40.0, 40.0, 60.0, 60.0), 80)]}
    scene = replace(make_scene(red_book_frames), appeared=lambda video, spec: regions[video])
    r = evaluate_run(PlantedTopics(), scene, SPEC, PAPER, n_pictures=0)
    d = {x["query"]: x for x in r.detections}
    assert d["test_forgot0"]["box_source"] == "depth_change" and d["test_forgot0"]["fo_correct"]
    assert d["test_forgot1"]["object_box"] == [40.0, 40.0, 60.0, 60.0]
    assert not d["test_forgot1"]["fo_correct"] and r.metrics["fo_acc"] == 0.5
    paper = replace(PAPER, locate=LocateSpec(change=False))
    r = evaluate_run(PlantedTopics(), scene, SPEC, paper, n_pictures=0)
    assert {x["box_source"] for x in r.detections if x["object_box"]} == {"superpixels"}
    assert r.metrics["fo_acc"] == 1.0


def test_missing_labels_are_reported():
    scene = make_scene()
    doc = scene.test.documents[0]
    bad = Document(doc.name, doc.human_words, doc.timestamps, frame_ranges=doc.frame_ranges,
                   frame_features=doc.frame_features)
    scene = SceneData("office", scene.train, Corpus((bad,), 3), scene.truth)
    with pytest.raises(ValueError, match="test_full.*labels"):
        evaluate_run(PlantedTopics(), scene, SPEC, PAPER)


def test_run_protocol_writes_the_run_directory(tmp_path):
    spec = EvalSpec(methods=("hmm", "catm", "wbtm"), seeds=(0, 1), n_action_topics_sweep=(3,),
                    n_pictures=1)

    def factory(method, seed, n_action_topics, scene):
        if method == "hmm":
            return OneTopic()
        return PlantedTopics(objects=method != "catm")

    # A method the factory declines (None) is left out with a log line.
    skipped = []
    run_protocol([make_scene()], lambda *a: None, EvalSpec(methods=("wbtm",), seeds=(0,)),
                 PAPER, tmp_path / "none", skipped.append)
    assert skipped == ["office wbtm: not applicable to this scene, skipped"]
    assert json.loads((tmp_path / "none" / "results.json").read_text()) == {}

    logged = []
    results = run_protocol([make_scene(red_book_frames)], factory, spec, PAPER, tmp_path,
                           logged.append)
    on_disk = json.loads((tmp_path / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(results))
    w = on_disk["wbtm"]["office"]
    assert w["seeds"] == 2 and w["frame_acc"] == 1.0 and w["std"]["frame_acc"] == 0.0
    assert on_disk["catm"]["office"]["fo_acc"] is None
    assert on_disk["hmm"]["office"]["fa_acc"] == pytest.approx(1 / 3)
    assert set(w) == {"seg_acc", "seg_ap", "frame_acc", "fa_acc", "fo_acc", "std", "seeds"}
    table = (tmp_path / "table.md").read_text()
    assert "| WBTM | 100.0 ± 0.0 (35.2)" in table and "| CaTM |" in table
    lines = (tmp_path / "detections.jsonl").read_text().splitlines()
    assert len(lines) == 3 * 2 * 3  # methods x seeds x test videos
    runs = [json.loads(x) for x in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert len(runs) == 3 * 2 * 2  # + sweep
    assert {r["train_frame_acc"] for r in runs if r["method"] == "wbtm"} == {1.0}
    # one topic: one segment per video; the truth's count from the labels themselves
    assert {r["segments_per_video"] for r in runs if r["method"] == "hmm"} == {1.0}
    truth = np.mean([1 + np.sum(np.diff(d.labels[d.labels > 0]) != 0)
                     for d in make_scene(red_book_frames).test.documents])
    assert truth > 1
    assert all(r["true_segments_per_video"] == pytest.approx(truth) for r in runs)
    npz = np.load(tmp_path / "predictions" / "office" / "test_forgot0.npz")
    assert npz["methods"].tolist() == ["hmm", "catm", "wbtm"] and npz["seeds"].tolist() == [0, 1]
    assert npz["topic"].shape == (3, 2, 20) and npz["class"].shape == (3, 2, 20)
    np.testing.assert_array_equal(npz["class"][2, 1], npz["labels"])  # planted: perfect
    np.testing.assert_array_equal(npz["class"][0, 0], np.ones(20))  # one topic -> class 1
    assert str(npz["frame_rule"]) == "centre"
    assert (tmp_path / "plots" / "office_segmentation.png").stat().st_size > 0
    assert (tmp_path / "plots" / "office_forgotten.png").stat().st_size > 0
    assert (tmp_path / "pictures" / "office" / "wbtm_test_forgot0.png").exists()
    runs_logged = [x for x in logged if " K " in x]
    assert len(runs_logged) == 12 and runs_logged[0].startswith("office hmm seed 0 K 3")
    pictures = [x for x in logged if "reminded of" in x]
    assert pictures and all(x.endswith(".png") and "put-back-book" in x for x in pictures)


def test_each_seed_can_read_the_words_of_its_own_dictionaries(tmp_path):
    """reseed gives every seed, K sweep included, the scene it trains and scores on; a seed
    whose dictionary gave classes 2 and 3 one word (so one planted topic) scores lower."""
    scene = make_scene()

    def drawn(seed):
        docs = [replace(d, human_words=np.minimum(d.human_words, 2 - seed))
                for d in scene.train.documents + scene.test.documents]
        return Corpus(tuple(reversed(docs)), 3, 1)   # another order: documents go by name

    seen = []

    class Recording(PlantedTopics):
        def fit(self, corpus):
            seen.append((self.seed, max(int(d.human_words.max()) for d in corpus.documents)))
            return self

    def factory(method, seed, n_action_topics, scene):
        est = Recording()
        est.seed = seed
        return est

    def reseed(scene, seed):
        return with_corpus(scene, drawn(seed))

    spec = EvalSpec(methods=("wbtm",), seeds=(0, 1), n_action_topics_sweep=(3,), n_pictures=0,
                    write_predictions=False)
    run_protocol([scene], factory, spec, PAPER, tmp_path, None, reseed)
    assert seen == [(0, 2), (1, 1), (0, 2), (1, 1)]  # the highest word: 2 - seed
    runs = [json.loads(x) for x in (tmp_path / "runs.jsonl").read_text().splitlines()]
    acc = {r["seed"]: r["metrics"]["frame_acc"] for r in runs if r["n_action_topics"] is None}
    assert acc[0] == 1.0 and acc[1] < 1.0
    with pytest.raises(ValueError, match="lacks 1 of its videos"):
        with_corpus(scene, Corpus(scene.train.documents + scene.test.documents[1:], 3, 1))
    # oracle segments read the labels, not the words: no reseed
    seen.clear()
    run_protocol([scene], factory, EvalSpec(oracle="labels", n_pictures=0, write_predictions=False),
                 ONE_STRUCTURE, tmp_path / "oracle", None,
                 lambda *a: pytest.fail("reseed called for oracle segments"))


def test_aggregate_mean_std_and_nulls():
    runs = [{"method": "m", "scene": "s", "seed": i,
             "metrics": {"seg_acc": v, "seg_ap": 0.5, "frame_acc": 0.5, "fa_acc": 0.5,
                         "fo_acc": None}} for i, v in enumerate([0.2, 0.4, 0.9])]
    r = aggregate(runs)["m"]["s"]
    # mean (0.2 + 0.4 + 0.9)/3 = 0.5; sample std sqrt(((-.3)^2 + (-.1)^2 + .4^2)/2) = sqrt(.13)
    assert r["seg_acc"] == pytest.approx(0.5) and r["std"]["seg_acc"] == pytest.approx(0.13 ** 0.5)
    assert r["fo_acc"] is None and r["std"]["fo_acc"] is None and r["seeds"] == 3


def test_scene_data_from_a_dataset_on_disk(tmp_path):
    from wbtm.data import (
        Annotations,
        Forgotten,
        Intrinsics,
        KinectCamera,
        Video,
        open_dataset,
        write_class_names,
        write_dataset_meta,
        write_split,
        write_video,
    )
    from wbtm.eval.protocol import scene_data

    t = 6
    rng = np.random.default_rng(0)
    bodies = np.zeros((t, 6, 25, 3), np.float32)
    bodies[:, 0] = rng.normal(0, 0.1, (t, 25, 3)) + [0, 0, 2]
    tracked = np.zeros((t, 6), bool)
    tracked[:, 0] = True
    labels = np.array([1, 1, 1, 3, 3, 3])
    forgot = Annotations(forgotten=Forgotten(2, 1, "book", (1.0, 2.0, 5.0, 6.0)))
    frames = [(np.full((8, 10, 3), i * 20, np.uint8), np.full((8, 10), 1000, np.uint16))
              for i in range(t)]
    left_out = frames[:-1] + [(frames[-1][0], frames[-1][1].copy())]
    left_out[-1][1][2:6, 3:7] = 500  # something put down half a metre nearer, in the last frame
    lens = Intrinsics(10.0, 10.0, 4.5, 3.5, 10, 8)  # depth pixel (u, v) -> colour pixel (u, v)
    write_dataset_meta(tmp_path, KinectCamera(depth=lens, color=lens, translation=(0, 0, 0)))
    for name, ann, f in (("data_01", None, frames), ("data_02", forgot, frames),
                         ("data_03", forgot, left_out)):
        video = Video.from_arrays(name, "office", bodies, tracked, labels=labels, annotations=ann)
        write_video(tmp_path, video, frames=f)
    write_class_names(tmp_path, "office", ["fetch-book", "put-back-book", "leave-office"])
    write_split(tmp_path, "office", ["data_01", "data_02"], ["data_03"])
    dataset = open_dataset(tmp_path)
    docs = tuple(Document(n, np.zeros(2, np.int64), np.array([0.25, 0.75])) for n in
                 ("data_01", "data_02", "data_03"))
    scene = scene_data(dataset, "office", Corpus(docs, 1, meta={"train": ["data_01", "data_02"],
                                                              "test": ["data_03"]}))
    assert [d.name for d in scene.train.documents] == ["data_01", "data_02"]
    assert [d.name for d in scene.test.documents] == ["data_03"]
    assert scene.truth_of("data_01") == VideoTruth()
    assert scene.truth_of("data_03") == VideoTruth(2, (1.0, 2.0, 5.0, 6.0))
    assert scene.class_names == ("fetch-book", "put-back-book", "leave-office")
    img = scene.frames("data_02", 3)
    assert img.shape == (8, 10, 3) and abs(int(img.mean()) - 60) <= 2  # JPEG of value 60
    assert scene.frames("data_02", 99) is None
    assert scene.appeared("data_03", LocateSpec()) == [((3.0, 2.0, 7.0, 6.0), 16)]
    assert scene.appeared("data_01", LocateSpec()) == []


def test_depth_frames_that_do_not_fit_the_calibration_name_the_recording(tmp_path):
    from wbtm.data import Video, open_dataset, write_class_names, write_split, write_video
    from wbtm.eval.protocol import scene_data

    t = 4
    bodies = np.zeros((t, 6, 25, 3), np.float32)
    bodies[:, 0] = 0.1
    tracked = np.zeros((t, 6), bool)
    tracked[:, 0] = True
    frames = [(np.zeros((8, 10, 3), np.uint8), np.full((8, 10), 1000, np.uint16))] * t
    for name in ("data_01", "data_02"):  # no wbtm_dataset.json: the published 512 x 424 camera
        write_video(tmp_path, Video.from_arrays(name, "office", bodies, tracked,
                                                labels=np.ones(t, np.int16)), frames=frames)
    write_class_names(tmp_path, "office", ["a"])
    write_split(tmp_path, "office", ["data_01"], ["data_02"])
    docs = tuple(Document(n, np.zeros(2, np.int64), np.array([0.25, 0.75]))
                 for n in ("data_01", "data_02"))
    scene = scene_data(open_dataset(tmp_path), "office", Corpus(docs, 1))
    with pytest.raises(ValueError, match=r"data_02: appeared_regions: .*camera expects"):
        scene.appeared("data_02", LocateSpec())


def test_default_detection_learns_from_normal_videos_and_calibrates_without_labels():
    # Presence: topics 0 and 2 (classes 1, 3) in all 5 training videos, topic 1 (class 2) in 3.
    # Pseudo-forgotten queries: topic 1 cut from each full training video (3); untouched: the
    # 5 training videos, of which the 2 "forgot" ones miss topic 1 and score like the pseudo
    # queries. Claiming at that score: 3/3 pseudo queries right, 3/5 untouched right (the full
    # ones claim nothing) -> 0.5 + 0.3 = 0.8 against 0.5 for claiming nothing: claim.
    r = evaluate_run(PlantedTopics(), make_scene(), SPEC, ONE_STRUCTURE, "wbtm", 0)
    assert (r.calibration.rule, r.calibration.n_positive, r.calibration.n_negative) == \
        ("pseudo", 3, 5)
    assert r.calibration.recall == 1.0 and r.calibration.false_alarms == pytest.approx(0.4)
    assert r.metrics["fa_acc"] == 1.0 and r.metrics["fo_acc"] == 1.0
    d = {x["query"]: x for x in r.detections}
    assert d["test_forgot0"]["forgotten"] and d["test_forgot0"]["action_class"] == 2
    assert d["test_forgot0"]["top_classes"][0] == 2 and d["test_forgot0"]["missing_classes"] == [2]
    assert d["test_forgot0"]["score"] == d["test_forgot0"]["expectation"]
    assert d["test_full"]["reason"] == "all_topics_present"
    # the two labelled forgotten training videos check the pseudo calibration: both right
    assert r.labelled_check == 1.0


def test_oracle_segments_need_no_model():
    # eval.oracle=labels: topics are the classes (0..3; class 0 never occurs), mapping the
    # identity, detection as above
    r = evaluate_run(None, make_scene(), SPEC, ONE_STRUCTURE, "oracle", 0)
    np.testing.assert_array_equal(r.topic_classes, [0, 1, 2, 3])
    assert r.metrics == pytest.approx(
        {"seg_acc": 1.0, "seg_ap": 1.0, "frame_acc": 1.0, "fa_acc": 1.0, "fo_acc": None})
    assert {x["action_class"] for x in r.detections if x["forgotten"]} == {2}


def test_run_protocol_writes_the_attribution_beside_its_controls(tmp_path):
    spec = EvalSpec(methods=("wbtm",), seeds=(0,), n_pictures=0, write_predictions=False)
    run_protocol([make_scene()], lambda *a: PlantedTopics(), spec, ONE_STRUCTURE, tmp_path)
    att = json.loads((tmp_path / "attribution.json").read_text())["office"]
    assert set(att) == {"wbtm", "none", "position"}
    assert att["wbtm"] == pytest.approx({
        "class_has_topic": 1.0, "topic_missing": 1.0, "ranked_first": 1.0, "ranked_top3": 1.0,
        "retrieved_right": 1.0, "recall": 1.0, "object_found": 1.0, "full_no_claim": 1.0,
        "fa_acc": 1.0, "auc": 1.0})
    # always "none": only the full video right; position-only: class 2 is the one absent class
    assert att["none"]["fa_acc"] == pytest.approx(1 / 3) and att["none"]["recall"] == 0.0
    assert att["position"]["recall"] == 1.0 and att["position"]["full_no_claim"] == 1.0
    assert '| always "none" |  |  |  | 33.3 |  |' in (tmp_path / "table.md").read_text()
    # the position prior's frame labels, scored on the test videos: the training videos make
    # it the full video's labels (class 1, 2, 3 by thirds) up to its 20 bins (one frame of 30)
    scene = make_scene()
    prior = position_prior([d.labels for d in scene.train.documents], 4)
    labels = [np.asarray(d.labels, np.int64) for d in scene.test.documents]
    z = [position_labels(y.size, prior)[0] for y in labels]
    assert (z[0] != labels[0]).sum() == 1
    assert att["position"]["frame_acc"] == pytest.approx(frame_accuracy(labels, z).mean)
    assert 0 < att["position"]["frame_acc"] < 1
    row = [x for x in (tmp_path / "table.md").read_text().splitlines() if "position only" in x]
    assert row == [f"| position only (no model) | {100 * att['position']['seg_acc']:.1f} | "
                   f"{100 * att['position']['seg_ap']:.1f} | "
                   f"{100 * att['position']['frame_acc']:.1f} | 100.0 |  |"]
    table = (tmp_path / "attribution.md").read_text()
    assert "| ranked_first | 100.0 | - | 100.0 |" in table
    assert "| class_has_topic | 100.0 | - | - |" in table
    oracle = EvalSpec(methods=("wbtm",), seeds=(0, 1), oracle="labels", n_pictures=0)
    out = run_protocol([make_scene()], lambda *a: None, oracle, DetectSpec(), tmp_path / "o")
    assert list(out) == ["oracle"] and out["oracle"]["office"]["seeds"] == 1


def test_oracle_segments_are_counted_as_the_truth_is(tmp_path):
    # no-action frames (class 0) between two actions: 2 true segments, and the oracle's 2 too
    # (its topic-0 run is not an action); a model's topic-0 run would count
    scene = make_scene()
    gap = make_doc("test_full", [1, 0, 2])
    scene = replace(scene, test=replace(scene.test, documents=(gap,) + scene.test.documents[1:]))
    oracle = EvalSpec(methods=("wbtm",), seeds=(0,), oracle="labels", n_pictures=0,
                      write_predictions=False)
    run_protocol([scene], lambda *a: None, oracle, DetectSpec(), tmp_path)
    (run,) = [json.loads(x) for x in (tmp_path / "runs.jsonl").read_text().splitlines()]
    assert run["segments_per_video"] == run["true_segments_per_video"] == pytest.approx(2)
