"""The sim config files convert 1:1 into SimSpec, the paper preset has the published counts,
and bad values are refused with the parameter's name."""

from __future__ import annotations

from pathlib import Path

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
