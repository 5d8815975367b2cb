"""The sim config files convert 1:1 into SimSpec, the paper preset has the published counts,
and bad values are refused with the parameter's name."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf

from wbtm.sim.spec import SceneSplit, SimSpec, preset, spec_from_dict, validate_spec

CONF = Path(__file__).resolve().parents[2] / "conf" / "sim"


@pytest.mark.parametrize("name", ["small", "paper"])
def test_config_converts_one_to_one(name):
    doc = yaml.safe_load((CONF / f"{name}.yaml").read_text())
    assert set(doc) == set(SimSpec.__dataclass_fields__)
    merged = OmegaConf.merge(OmegaConf.structured(SimSpec), OmegaConf.create(doc))
    spec = OmegaConf.to_object(merged)
    assert isinstance(spec, SimSpec) and isinstance(spec.splits[0], SceneSplit)
    validate_spec(spec)
    assert preset(name).splits == spec.splits


def test_paper_preset_counts():
    s = {sp.scene: sp for sp in preset("paper").splits}
    assert (s["office"].train_full, s["office"].train_forgotten) == (87, 10)
    assert (s["office"].test_full, s["office"].test_forgotten) == (10, 89)
    assert (s["kitchen"].train_full, s["kitchen"].train_forgotten) == (119, 10)
    assert (s["kitchen"].test_full, s["kitchen"].test_forgotten) == (20, 113)


def test_small_preset_is_small():
    sp = preset("small")
    assert sum(s.total for s in sp.splits) <= 60
    assert tuple(sp.color_size) == (480, 270) and tuple(sp.depth_size) == (256, 212)


def test_bad_values_name_the_parameter():
    with pytest.raises(ValueError, match="sim.fidget_prob"):
        validate_spec(SimSpec(fidget_prob=2.0))
    with pytest.raises(ValueError, match=r"sim.splits\[0\].train_full"):
        validate_spec(SimSpec(splits=[SceneSplit("office", -1, 0, 0, 0)]))
    with pytest.raises(ValueError, match="unknown sim keys"):
        spec_from_dict({"nosie_scale": 1.0})
    with pytest.raises(ValueError, match="preset 'huge'"):
        preset("huge")


@pytest.mark.parametrize("name", ["bench", "paper", "demo"])
def test_benchmark_presets_give_forgettable_actions_at_least_one_clip(name):
    """A forgettable action shorter than one 20-frame clip can get no clip topic, so no model
    could detect it forgotten (measured at the small preset's pace, 0.25: 7 to 14 frames)."""
    from wbtm.features.spec import FeaturesSpec
    from wbtm.sim.generate import generate_video, plan_dataset
    from wbtm.sim.scene import load_scene

    spec = replace(preset(name), render=False)
    clip = FeaturesSpec().clip_length
    seen = set()
    for scene in ("office", "kitchen"):
        geometry = load_scene(scene)
        forgettable = {geometry.action(a).id for a in geometry.grammar.forgettable}
        plans = [p for p in plan_dataset(spec) if p.scene == scene and not p.forget][:6]
        for plan in plans:
            labels = np.asarray(generate_video(spec, plan).video.labels)
            cuts = np.flatnonzero(np.diff(labels)) + 1
            for run in np.split(labels, cuts):
                if int(run[0]) in forgettable:
                    seen.add((scene, int(run[0])))
                    assert len(run) >= clip, (scene, plan.name, int(run[0]), len(run))
    assert {s for s, _ in seen} == {"office", "kitchen"}
