"""Shared fixtures of the simulator tests: one tiny rendered dataset, generated once."""

from __future__ import annotations

import pytest

from wbtm.sim.spec import SceneSplit, SimSpec


def tiny_spec(**kw) -> SimSpec:
    base = dict(
        preset="test", seed=3,
        splits=[SceneSplit("office", 1, 1, 1, 1), SceneSplit("kitchen", 2, 1, 0, 1)],
        duration_scale=0.15, max_actions=4, color_size=(96, 54), depth_size=(64, 53),
        n_jobs=1, progress=False)
    base.update(kw)
    return SimSpec(**base)


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    from wbtm.sim.generate import simulate

    out = tmp_path_factory.mktemp("sim") / "ds"
    spec = tiny_spec()
    simulate(spec, out)
    return spec, out


@pytest.fixture(scope="session")
def make_spec():
    """A factory of tiny specs (keyword overrides)."""
    return tiny_spec
