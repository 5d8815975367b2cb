"""Every config group option and every app's primary config composes and converts 1:1 into its
spec dataclass; bad overrides fail before any work with a readable message."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_module

from wbtm.config import ConfigError, to_spec

CONF = Path(__file__).resolve().parents[1] / "conf"


def _group_specs():
    from wbtm.data.spec import DataSpec
    from wbtm.detection.spec import DetectSpec
    from wbtm.eval.spec import EvalSpec
    from wbtm.features.spec import FeaturesSpec
    from wbtm.models.registry import model_spec, train_spec
    from wbtm.runtime.spec import RuntimeSpec
    from wbtm.sim.spec import SimSpec

    return {
        "data": lambda n: to_spec(n, DataSpec, "data"),
        "sim": lambda n: to_spec(n, SimSpec, "sim"),
        "features": lambda n: to_spec(n, FeaturesSpec, "features"),
        "model": model_spec,
        "train": train_spec,
        "eval": lambda n: to_spec(n, EvalSpec, "eval"),
        "detect": lambda n: to_spec(n, DetectSpec, "detect"),
        "runtime": lambda n: to_spec(n, RuntimeSpec, "runtime"),
    }


OPTIONS = sorted((g, p.stem) for g in ("data", "sim", "features", "model", "train", "eval",
                                       "detect", "runtime") for p in (CONF / g).glob("*.yaml"))


@pytest.mark.parametrize("group, option", OPTIONS)
def test_every_group_option_converts_to_its_spec(group, option):
    from omegaconf import OmegaConf

    def load(name):  # an option that extends a sibling (defaults: [sibling, _self_]) on it
        node = OmegaConf.load(CONF / group / f"{name}.yaml")
        bases = [load(d) for d in node.pop("defaults", []) if d != "_self_"]
        return OmegaConf.merge(*bases, node)

    spec = _group_specs()[group](load(option))
    assert spec is not None


APPS = {
    "simulate": ["preset=paper"],
    "features": [],
    "train": ["model=hmm"],
    "eval": ["experiment=demo"],
    "bench": [],
    "watch": [],
}


@pytest.mark.parametrize("app", sorted(APPS))
def test_every_app_config_composes(app):
    import importlib

    importlib.import_module(f"wbtm.cli.{'evaluate' if app == 'eval' else app}")  # schemas
    with initialize_config_module("wbtm.conf", version_base="1.3"):
        cfg = compose(app, overrides=APPS[app])
    assert cfg is not None


def test_experiment_configs_compose():
    import wbtm.cli.evaluate  # noqa: F401  (registers the schema)

    for exp in sorted(p.stem for p in (CONF / "experiment").glob("*.yaml")):
        with initialize_config_module("wbtm.conf", version_base="1.3"):
            cfg = compose("eval", overrides=[f"experiment={exp}"])
        assert set(cfg.models) >= set(cfg.eval.methods)


def test_misspelt_and_mistyped_values_are_clear_errors():
    from wbtm.models.registry import model_spec

    with pytest.raises(ConfigError, match=r"model\.n_action_topicz"):
        model_spec({"name": "wbtm", "n_action_topicz": 3})
    with pytest.raises(ConfigError, match=r"model\.n_action_topics"):
        model_spec({"name": "wbtm", "n_action_topics": "many"})
    with pytest.raises(ConfigError, match="model.name: expected one of"):
        model_spec({"name": "lsa"})


def test_out_of_range_values_are_config_errors_naming_the_key():
    """What fit() or simulate() would reject is a ConfigError when the config is converted."""
    from wbtm.eval.spec import EvalSpec
    from wbtm.models.registry import model_spec, train_spec
    from wbtm.sim.spec import SceneSplit, SimSpec, validate_spec

    with pytest.raises(ConfigError, match=r"^model\.n_action_topics: expected >= 2, found 1"):
        model_spec({"name": "wbtm", "n_action_topics": 1})
    with pytest.raises(ConfigError, match=r"^model\.n_iter: expected >= 0"):
        model_spec({"name": "hmm", "n_iter": -1})
    with pytest.raises(ConfigError, match=r"^train\.burn_in: expected in \[0, n_sweeps=10\)"):
        train_spec({"n_sweeps": 10, "burn_in": 10})
    with pytest.raises(ConfigError, match=r"^eval\.seeds: expected distinct seeds"):
        to_spec({"seeds": []}, EvalSpec, "eval")  # named once, not "eval: eval.seeds"
    with pytest.raises(ConfigError, match=r"sim\.splits\[0\]\.scene: expected a built-in "
                                          r"scene \(office, kitchen\) or a scene file, found "
                                          r"'garage'"):
        validate_spec(SimSpec(splits=[SceneSplit("garage")]))


@pytest.mark.skipif(__import__("torch").cuda.is_available(), reason="needs no CUDA")
def test_a_device_torch_cannot_use_is_a_config_error_with_the_fix():
    from wbtm.config import check_device
    from wbtm.models.registry import train_spec

    with pytest.raises(ConfigError, match=r"train\.device: 'cuda' requested, but this torch "
                                          r".* sees no CUDA device; .* pass train\.device=cpu"):
        train_spec({"device": "cuda"})
    with pytest.raises(ConfigError, match=r"^device: expected a torch device"):
        check_device("gpu0", "device")
    assert check_device("cpu", "device") == "cpu"


def _run(*args, cwd):
    return subprocess.run([sys.executable, "-c", "import sys; from wbtm.cli.train import main; "
                           "sys.argv[0] = 'wbtm-train'; main()", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=120)


def test_train_prints_config_and_bad_overrides_fail_fast(tmp_path):
    ok = _run("--cfg", "job", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "n_action_topics" in ok.stdout and "n_sweeps" in ok.stdout
    bad = _run("model.n_action_topicz=3", f"hydra.run.dir={tmp_path}/r1", cwd=tmp_path)
    assert bad.returncode != 0
    assert "n_action_topicz" in bad.stderr and "Traceback" not in bad.stderr
    typo = _run("train.n_sweeps=lots", f"hydra.run.dir={tmp_path}/r2", cwd=tmp_path)
    assert typo.returncode != 0 and "n_sweeps" in typo.stderr


def test_package_errors_are_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from wbtm.cli.features import main; "
         "sys.argv[0] = 'wbtm-features'; main()", f"data.root={tmp_path}/missing",
         f"hydra.run.dir={tmp_path}/run"], capture_output=True, text=True, cwd=tmp_path,
        timeout=120)
    assert proc.returncode == 2
    assert "wbtm-features: error:" in proc.stderr and "dataset folder not found" in proc.stderr
    assert "Traceback" not in proc.stderr
