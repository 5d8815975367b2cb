"""Shared fixtures: everything is built in ``tmp_path`` with wbtm's own writers."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def load_script(name: str) -> ModuleType:
    """``scripts/<name>.py`` loaded as a module (the scripts are not a package)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def make_bodies(t: int, seed: int = 0, main_slot: int = 2, other_every: int = 0):
    """Random-walk 25-joint bodies: (bodies, tracked, states) with the main person in one slot."""
    rng = np.random.default_rng(seed)
    bodies = np.full((t, 6, 25, 3), np.nan, np.float32)
    tracked = np.zeros((t, 6), bool)
    base = np.array([0.0, 0.0, 2.0]) + rng.normal(0, 0.3, (25, 3)) * [1, 1, 0.1]
    walk = np.cumsum(rng.normal(0, 0.01, (t, 25, 3)), axis=0)
    bodies[:, main_slot] = base + walk
    tracked[:, main_slot] = True
    if other_every:
        tracked[::other_every, 0] = True
        bodies[::other_every, 0] = base + 0.5
    states = np.where(tracked[:, :, None], 2, 0).astype(np.int8) * np.ones((1, 1, 25), np.int8)
    inferred = rng.random((t, 25)) < 0.2
    states[:, main_slot][inferred] = 1
    return bodies, tracked, states


@pytest.fixture
def bodies_factory():
    return make_bodies
