"""The Watch-n-Patch-style activity simulator: scene files (places, objects, action classes with
keyframed motions, activity grammar), people and their motion, Kinect v2 tracking noise, RGB-D
rendering and ground truth, written only through ``wbtm.data``.

Main entry point: :func:`simulate` ``(spec: SimSpec, out) -> Path``; presets in ``conf/sim/``
(:func:`preset`). Nothing is imported eagerly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wbtm._lazy import lazy_attributes

__all__ = ["simulate", "generate_video", "plan_dataset", "SimSpec", "SceneSplit", "preset",
           "load_scene", "SceneDef", "sample_activity", "Activity"]

_WHERE = {
    "simulate": "wbtm.sim.generate", "generate_video": "wbtm.sim.generate",
    "plan_dataset": "wbtm.sim.generate", "SimSpec": "wbtm.sim.spec",
    "SceneSplit": "wbtm.sim.spec", "preset": "wbtm.sim.spec", "load_scene": "wbtm.sim.scene",
    "SceneDef": "wbtm.sim.scene", "sample_activity": "wbtm.sim.grammar",
    "Activity": "wbtm.sim.grammar",
}

if TYPE_CHECKING:  # pragma: no cover
    from wbtm.sim.generate import generate_video, plan_dataset, simulate
    from wbtm.sim.grammar import Activity, sample_activity
    from wbtm.sim.scene import SceneDef, load_scene
    from wbtm.sim.spec import SceneSplit, SimSpec, preset


__getattr__ = lazy_attributes(__name__, _WHERE)
