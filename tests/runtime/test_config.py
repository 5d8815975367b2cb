"""Every runtime config composes and converts 1:1 into RuntimeSpec."""

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from wbtm.config import to_spec
from wbtm.runtime.sources import ReplaySource, make_source
from wbtm.runtime.spec import RuntimeSpec

CONF = Path(__file__).resolve().parents[2] / "conf" / "runtime"


def to_runtime_spec(cfg) -> RuntimeSpec:
    return to_spec(cfg, RuntimeSpec, "runtime")


@pytest.mark.parametrize("name", sorted(p.stem for p in CONF.glob("*.yaml")))
def test_runtime_config_composes(name):
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose(name)
    spec = to_runtime_spec(cfg)
    assert isinstance(spec, RuntimeSpec)
    spec.validate()
    if name == "sim":
        assert spec.simulated and spec.camera_source() == "sim"
    if name == "maestro":
        assert spec.device_spec().protocol == "maestro" and spec.camera_source() == "0"


def test_runtime_spec_defaults_match_default_yaml():
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("default")
    spec = to_runtime_spec(cfg)
    d = RuntimeSpec()
    assert spec.pointing == d.pointing.__class__(**{**vars(d.pointing), "settle_s": 0.1})
    assert spec.watch == d.watch and spec.sim == d.sim
    assert spec.safety == d.safety.__class__(**{**vars(d.safety), "require_fresh_bodies": True})
    assert hash(spec.sim) and hash(spec.safety)


def test_one_switch_between_hardware_and_simulator():
    with initialize_config_dir(str(CONF), version_base="1.3"):
        cfg = compose("default", overrides=["serial_url=ptsim://", "protocol=maestro"])
    spec = to_runtime_spec(cfg).validate()
    assert spec.device_spec().serial_url == "ptsim://"
    assert spec.device_spec().protocol == "maestro" and spec.camera_source() == "sim"


def test_validation_names_the_parameter():
    from dataclasses import replace

    bad = replace(RuntimeSpec(), serial_url="ptsim://", camera="0")
    with pytest.raises(ValueError, match="runtime.camera"):
        bad.validate()
    with pytest.raises(ValueError, match="protocol"):
        replace(RuntimeSpec(), protocol="dynamixel").validate()


def test_source_configs(tmp_path):
    cfg = OmegaConf.load(CONF.parent / "source" / "replay.yaml")
    cfg.path = str(tmp_path)
    assert isinstance(make_source(cfg), ReplaySource)
    with pytest.raises(ValueError):
        make_source(OmegaConf.load(CONF.parent / "source" / "kinect_bridge.yaml"))
