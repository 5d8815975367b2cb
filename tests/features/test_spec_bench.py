"""The features config group, the spec's cache keys, and the quick benchmark."""

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from wbtm.config import to_spec
from wbtm.features.spec import FeaturesSpec, ObjectSpec, spec_hash

CONF = Path(__file__).resolve().parents[2] / "conf" / "features"


def test_default_yaml_is_the_spec():
    spec = to_spec(OmegaConf.load(CONF / "default.yaml"), FeaturesSpec, "features")
    assert spec == FeaturesSpec()
    assert spec.clip_length == 20 and spec.n_human_words == 500 and spec.n_object_words == 500


def test_skeleton_only_yaml_disables_objects():
    cfg = OmegaConf.load(CONF / "skeleton_only.yaml")
    assert list(cfg.defaults) == ["default", "_self_"]
    merged = OmegaConf.merge(OmegaConf.load(CONF / "default.yaml"),
                             {k: v for k, v in cfg.items() if k != "defaults"})
    assert to_spec(merged, FeaturesSpec, "features").objects.enabled is False


def test_spec_hash_parts():
    a = FeaturesSpec()
    assert spec_hash(a) == spec_hash(FeaturesSpec(n_jobs=4, device="cuda"))
    assert spec_hash(a) != spec_hash(FeaturesSpec(n_human_words=10))
    assert spec_hash(a, "video") == spec_hash(FeaturesSpec(n_human_words=10), "video")
    assert spec_hash(a, "video") != spec_hash(FeaturesSpec(objects=ObjectSpec(hand_reach_m=0.5)),
                                              "video")
    assert FeaturesSpec.from_dict(a.to_dict()) == a


def test_spec_hash_changes_with_the_algorithm_version(monkeypatch):
    import wbtm.features.spec as spec_module

    before = spec_hash(FeaturesSpec()), spec_hash(FeaturesSpec(), "video")
    monkeypatch.setattr(spec_module, "ALGORITHM_VERSION", spec_module.ALGORITHM_VERSION + 1)
    after = spec_hash(FeaturesSpec()), spec_hash(FeaturesSpec(), "video")
    assert before[0] != after[0] and before[1] != after[1]


def test_spec_validation_names_the_field():
    with pytest.raises(ValueError, match="features.clip_length"):
        FeaturesSpec(clip_length=1)
    with pytest.raises(ValueError, match="features.objects.superpixel"):
        FeaturesSpec(objects=ObjectSpec(superpixel="watershed"))


@pytest.mark.slow
def test_quick_benchmark_rows():
    from wbtm.features.bench import benchmark

    rows = benchmark(quick=True)
    names = {r["name"] for r in rows}
    assert {"features.end_to_end_reduced", "features.end_to_end_full"} <= names
    assert all(set(r) == {"name", "value", "unit", "note"} and r["value"] > 0 for r in rows)
