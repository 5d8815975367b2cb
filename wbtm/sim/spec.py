"""The simulator's configuration: :class:`SimSpec` (also the schema of ``conf/sim/*.yaml``).

Plain frozen dataclasses; no I/O except :func:`preset`, which reads a packaged preset file, and
:func:`validate_spec`, which checks that a scene file exists.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import yaml

__all__ = ["SceneSplit", "SimSpec", "preset", "PRESETS", "validate_spec"]

PRESETS = ("small", "demo", "bench", "paper")


@dataclass(frozen=True)
class SceneSplit:
    """How many videos of one scene go to each part of the protocol split."""

    scene: str = "office"
    train_full: int = 87
    train_forgotten: int = 10
    test_full: int = 10
    test_forgotten: int = 89

    @property
    def total(self) -> int:
        return self.train_full + self.train_forgotten + self.test_full + self.test_forgotten


@dataclass(frozen=True)
class SimSpec:
    """Everything that decides a simulated dataset (same spec and seed: byte-identical files).

    Sizes and resolution
        ``splits`` per scene; ``duration_scale`` multiplies action durations (1.0: real-life
        pace, videos of about 20-40 s); ``render`` False writes skeletons and ground truth only.
        ``color_size`` / ``depth_size`` (width, height): the full Kinect sizes are 1920x1080
        and 512x424. ``jpeg_quality`` of the colour frames.
    Difficulty knobs (recorded in the dataset metadata)
        ``noise_scale`` multiplies all skeleton tracking errors (1.0: the levels of a real
        recording, docs/data-format.md, *A real recording, measured*); ``inferred_rate`` base share
        of inferred joints before occlusion; ``subject_variation`` spread of body sizes, tempo,
        handedness; ``view_jitter`` camera placement spread around the scene's views;
        ``motion_variation`` keyframe timing/target spread; ``fidget_prob`` chance of an unlabelled
        action-like movement between actions (ambiguity); ``depth_noise_mm`` depth noise sd at 1 m;
        ``color_noise`` colour pixel noise sd.
    Execution
        ``n_jobs`` worker processes (videos in parallel), ``progress`` shows a tqdm bar.
    """

    preset: str = "small"
    seed: int = 0
    splits: list[SceneSplit] = field(default_factory=lambda: [
        SceneSplit("office", 12, 4, 2, 6), SceneSplit("kitchen", 12, 4, 2, 6)])
    duration_scale: float = 0.4
    max_actions: int = 0
    render: bool = True
    color_size: tuple[int, int] = (480, 270)
    depth_size: tuple[int, int] = (256, 212)
    jpeg_quality: int = 90
    noise_scale: float = 1.0
    inferred_rate: float = 0.04
    subject_variation: float = 1.0
    view_jitter: float = 1.0
    motion_variation: float = 1.0
    fidget_prob: float = 0.3
    depth_noise_mm: float = 1.5
    color_noise: float = 3.0
    n_jobs: int = 2
    progress: bool = True


def validate_spec(spec: SimSpec) -> SimSpec:
    """Check a spec at the edge; raise :class:`~wbtm.config.ConfigError` (a ValueError) naming
    the parameter."""
    from wbtm.config import ConfigError
    from wbtm.sim.scene import BUILTIN_SCENES

    def need(ok: bool, name: str, expected: str, found) -> None:
        if not ok:
            raise ConfigError(f"sim.{name}: expected {expected}, found {found!r}")

    need(len(spec.splits) > 0, "splits", "at least one scene", spec.splits)
    seen = set()
    for i, s in enumerate(spec.splits):
        for f in ("train_full", "train_forgotten", "test_full", "test_forgotten"):
            need(int(getattr(s, f)) >= 0, f"splits[{i}].{f}", "a count >= 0", getattr(s, f))
        need(s.total > 0, f"splits[{i}]", "at least one video", s.total)
        need(s.scene in BUILTIN_SCENES or Path(s.scene).is_file(), f"splits[{i}].scene",
             f"a built-in scene ({', '.join(BUILTIN_SCENES)}) or a scene file", s.scene)
        need(s.scene not in seen, f"splits[{i}].scene", "a scene listed once", s.scene)
        seen.add(s.scene)
    need(spec.duration_scale > 0, "duration_scale", "> 0", spec.duration_scale)
    need(spec.max_actions == 0 or spec.max_actions >= 2, "max_actions", "0 or >= 2",
         spec.max_actions)
    for name in ("color_size", "depth_size"):
        v = tuple(getattr(spec, name))
        need(len(v) == 2 and all(int(x) >= 16 for x in v), name, "(width, height) >= 16", v)
    need(1 <= spec.jpeg_quality <= 100, "jpeg_quality", "1..100", spec.jpeg_quality)
    for name in ("noise_scale", "subject_variation", "view_jitter", "motion_variation",
                 "depth_noise_mm", "color_noise"):
        need(getattr(spec, name) >= 0, name, ">= 0", getattr(spec, name))
    for name in ("inferred_rate", "fidget_prob"):
        need(0 <= getattr(spec, name) <= 1, name, "a probability in [0, 1]", getattr(spec, name))
    need(spec.n_jobs >= 1, "n_jobs", ">= 1", spec.n_jobs)
    return spec


def preset(name: str, **overrides) -> SimSpec:
    """The spec of a packaged preset (``conf/sim/<name>.yaml``), with field overrides."""
    path = Path(__file__).resolve().parents[2] / "conf" / "sim" / f"{name}.yaml"
    if not path.is_file():
        try:
            from importlib.resources import files

            path = Path(str(files("wbtm.conf") / "sim" / f"{name}.yaml"))
        except (ModuleNotFoundError, TypeError):
            pass
    if not path.is_file():
        raise ValueError(f"sim preset {name!r}: no file conf/sim/{name}.yaml "
                         f"(presets: {', '.join(PRESETS)})")
    doc = yaml.safe_load(path.read_text()) or {}
    doc.update(overrides)
    return spec_from_dict(doc, str(path))


def spec_from_dict(doc: dict, where: str = "sim") -> SimSpec:
    """Build a SimSpec from a plain mapping (unknown keys are an error)."""
    known = {f.name for f in fields(SimSpec)}
    bad = set(doc) - known
    if bad:
        raise ValueError(f"{where}: unknown sim keys {sorted(bad)} (known: {sorted(known)})")
    d = dict(doc)
    if "splits" in d:
        d["splits"] = [s if isinstance(s, SceneSplit) else SceneSplit(**s) for s in d["splits"]]
    for k in ("color_size", "depth_size"):
        if k in d:
            d[k] = tuple(int(x) for x in d[k])
    return validate_spec(SimSpec(**d))
