import itertools

import pytest

from wbtm.runtime.sim import RigSim, register_rig, synthetic_scene, unregister_rig

_names = itertools.count()


@pytest.fixture(scope="session")
def scene0():
    return synthetic_scene(0)


@pytest.fixture
def rig(scene0):
    """A fresh simulated rig registered as ``ptsim://<rig.name>``."""
    name = f"test{next(_names)}"
    r = register_rig(name, RigSim(scene0, seed=0))
    r.name = name
    yield r
    unregister_rig(name)
