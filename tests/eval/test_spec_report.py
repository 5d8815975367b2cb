"""The eval and detect config groups, the specs' validation, and the report writers."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import DictConfig, OmegaConf

from wbtm.data.video import Annotations, Forgotten
from wbtm.detection.calibration import VideoTruth
from wbtm.detection.locate import LocateSpec
from wbtm.detection.spec import DetectSpec
from wbtm.eval.protocol import truth_from_annotations
from wbtm.eval.report import (
    PAPER_TABLE_I,
    collect_results,
    detection_picture,
    line_chart,
    markdown_table,
    results_table,
    sweep_plots,
    sweep_summary,
    to_jsonable,
    write_json,
    write_png,
)
from wbtm.eval.spec import EvalSpec

CONF = Path(__file__).resolve().parents[2] / "conf"


def compose(node, cls=EvalSpec):
    """OmegaConf.structured + merge + to_object, as wbtm.config.to_spec does, with the read-only
    flag that frozen nested dataclasses put on their nodes cleared first."""
    base = OmegaConf.structured(cls)

    def unfreeze(n):
        OmegaConf.set_readonly(n, False)
        for key in n:
            child = n._get_node(key)
            if isinstance(child, DictConfig):
                unfreeze(child)

    unfreeze(base)
    return OmegaConf.to_object(OmegaConf.merge(base, node))


def test_default_yaml_is_the_spec_default():
    spec = compose(yaml.safe_load((CONF / "eval" / "default.yaml").read_text()))
    assert spec == EvalSpec()
    assert isinstance(spec.seeds, tuple) and hash(spec)
    assert spec.methods == ("hmm", "lda", "catm", "wbtm") and spec.oracle == "none"
    detect = compose(yaml.safe_load((CONF / "detect" / "default.yaml").read_text()), DetectSpec)
    assert detect == DetectSpec() and hash(detect)
    assert (detect.ranking, detect.presence, detect.calibration) == \
        ("structure", "evidence", "pseudo")


def test_overrides_and_validation():
    spec = compose({"seeds": [3, 4], "n_action_topics_sweep": [10, 20], "oracle": "labels"})
    assert spec.seeds == (3, 4) and spec.oracle == "labels"
    detect = compose({"locate": {"method": "felzenszwalb"}, "time_weights": [1, 2]}, DetectSpec)
    assert detect.locate == LocateSpec(method="felzenszwalb") and detect.time_weights == (1, 2)
    with pytest.raises(ValueError, match="eval.methods"):
        EvalSpec(methods=("svm",))
    with pytest.raises(ValueError, match="eval.oracle"):
        EvalSpec(oracle="truth")
    with pytest.raises(ValueError, match="eval.seeds"):
        EvalSpec(seeds=(1, 1))
    with pytest.raises(ValueError, match="n_action_topics_sweep"):
        EvalSpec(n_action_topics_sweep=(1,))
    with pytest.raises(ValueError, match="detect.frame_rule"):
        DetectSpec(frame_rule="middle")
    with pytest.raises(ValueError, match="detect.threshold_videos"):
        DetectSpec(threshold_videos="test")
    with pytest.raises(ValueError, match="detect.top_tuples / min_run_clips"):
        DetectSpec(min_run_clips=0)
    with pytest.raises(ValueError, match="needs detect.ranking='structure'"):
        DetectSpec(ranking="paper")  # claim_score presence needs the structure
    with pytest.raises(ValueError, match="detect.forgotten_share"):
        DetectSpec(forgotten_share=1.0)
    with pytest.raises(ValueError, match="detect.train_forgotten_share"):
        DetectSpec(train_forgotten_share=1.0)
    with pytest.raises(ValueError, match="detect.presence_range"):
        DetectSpec(presence_range=(0.9, 0.1))
    for folds in (-1, 1):
        with pytest.raises(ValueError, match="detect.calibration_folds"):
            DetectSpec(calibration_folds=folds)
    with pytest.raises(Exception, match="unknown_key"):
        compose({"unknown_key": 1})


def test_truth_from_annotations():
    ann = Annotations(forgotten=Forgotten(19, 2, "book", (1.0, 2.0, 3.0, 4.0)))
    assert truth_from_annotations(ann) == VideoTruth(19, (1.0, 2.0, 3.0, 4.0))
    assert truth_from_annotations(Annotations()) == VideoTruth()
    assert truth_from_annotations(None) == VideoTruth()
    nan_box = Annotations(forgotten=Forgotten(19, 2, "book", (math.nan,) * 4))
    assert truth_from_annotations(nan_box) == VideoTruth(19, None)


RESULTS = {
    "wbtm": {"office": {"seg_acc": 0.5, "seg_ap": 0.25, "frame_acc": 0.123, "fa_acc": 1.0,
                        "fo_acc": None, "std": {"seg_acc": 0.01, "seg_ap": 0.0,
                                                "frame_acc": 0.0, "fa_acc": 0.0,
                                                "fo_acc": None}, "seeds": 3},
             "lab": {"seg_acc": 0.5, "seg_ap": 0.5, "frame_acc": 0.5, "fa_acc": 0.5,
                     "fo_acc": 0.5, "std": {}, "seeds": 1}},
}


def test_markdown_table():
    text = markdown_table(RESULTS)
    # Percent with one decimal, std after ±, the paper's WBTM office figures in brackets.
    assert "| WBTM | 50.0 ± 1.0 (35.2) | 25.0 ± 0.0 (36.0) | 12.3 ± 0.0 (41.2) |" in text
    assert "| - (36.4) |" in text  # fo_acc null here, 36.4 in the paper
    assert "### lab (%, mean ± std over 1 seeds)" in text  # no paper figures for this scene
    assert "| WBTM | 50.0 | 50.0 |" in text
    assert PAPER_TABLE_I["kitchen"]["catm"]["fo_acc"] is None
    with_controls = markdown_table(RESULTS, none={"office": 0.25}, position={
        "office": {"seg_acc": 0.1, "seg_ap": 0.02, "frame_acc": 0.275, "fa_acc": 0.15,
                   "recall": 0.2}})
    assert ("| position only (no model) | 10.0 | 2.0 | 27.5 | 15.0 |  |\n"
            '| always "none" |  |  |  | 25.0 |  |') in with_controls
    assert with_controls.count("position only") == 1  # no control given for "lab"
    assert PAPER_TABLE_I["kitchen"]["hmm"]["seg_acc"] == pytest.approx(0.172)


def test_sweep_summary_and_plots():
    runs = [{"method": m, "scene": "office", "seed": s, "n_action_topics": k,
             "metrics": {"seg_acc": v, "seg_ap": v, "frame_acc": v, "fa_acc": v,
                         "fo_acc": None if m == "catm" else v}}
            for m, v in (("catm", 0.3), ("wbtm", 0.6)) for k in (10, 5) for s in (0, 1)]
    sweep = sweep_summary(runs)
    assert list(sweep["wbtm"]["office"]) == [5, 10]  # sorted by K
    assert sweep["wbtm"]["office"][10]["fa_acc"] == pytest.approx(0.6)
    assert sweep["wbtm"]["office"][10]["seeds"] == 2
    plots = sweep_plots(sweep)
    assert set(plots) == {"office_segmentation", "office_forgotten"}
    img = plots["office_forgotten"]
    assert img.shape == (360, 960, 3) and img.dtype == np.uint8
    assert (img != 255).any(axis=2).mean() > 0.01  # something was drawn


def test_line_chart_draws_series_in_their_colours():
    img = line_chart([1, 2, 3], {"A": [0, 50, 100], "B": [None, 20, 20]}, "t",
                     colours={"A": (255, 0, 0), "B": (0, 0, 255)})
    red = np.all(img == (255, 0, 0), axis=2).sum()
    blue = np.all(img == (0, 0, 255), axis=2).sum()
    assert red > 100 and blue > 50


def test_detection_picture():
    q = np.zeros((120, 160, 3), np.uint8)
    seg = [np.full((60, 80, 3), 90, np.uint8)] * 2
    pic = detection_picture(q, (40, 40, 80, 80), seg, height=240)
    # 160x120 -> 320x240; two 80x60 -> 320x240 each; two 6-pixel gaps.
    assert pic.shape == (240, 320 + 2 * (6 + 320), 3)
    assert np.all(pic[80, 100] == (0, 255, 0))  # the box's top edge, scaled by 2


def test_json_and_png_writers(tmp_path):
    obj = {"a": np.float32(0.5), "b": [np.int64(3), math.inf, math.nan], "c": np.array([1, 2]),
           "d": np.bool_(True), "e": (1.0, None)}
    assert to_jsonable(obj) == {"a": 0.5, "b": [3, None, None], "c": [1, 2], "d": True,
                                "e": [1.0, None]}
    path = write_json(tmp_path / "x" / "r.json", obj)
    assert json.loads(path.read_text())["b"] == [3, None, None]
    img = np.zeros((4, 5, 3), np.uint8)
    img[..., 0] = 255
    import cv2

    back = cv2.imread(str(write_png(tmp_path / "p.png", img)))
    assert back.shape == (4, 5, 3) and back[0, 0].tolist() == [0, 0, 255]  # BGR on disk


def test_collect_results_from_a_multirun_tree(tmp_path):
    for job, k in (("0", 10), ("1", 20)):
        run = tmp_path / job
        write_json(run / "results.json", {"wbtm": {"office": dict(RESULTS["wbtm"]["office"],
                                                                  seg_acc=k / 100)}})
        (run / ".hydra").mkdir()
        (run / ".hydra" / "overrides.yaml").write_text(f"- model.n_action_topics={k}\n- seed=1\n")
    rows = collect_results(tmp_path)
    assert [(r["run"], r["overrides"], r["seg_acc"]) for r in rows] == [
        ("0", "model.n_action_topics=10 seed=1", 0.1),
        ("1", "model.n_action_topics=20 seed=1", 0.2)]
    table = results_table(rows)
    assert "| 1 | model.n_action_topics=20 seed=1 | WBTM | office | 20.0 ± 1.0 |" in table
    (tmp_path / "2").mkdir()
    (tmp_path / "2" / "results.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        collect_results(tmp_path)
