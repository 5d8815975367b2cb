"""Config schema of the ``data`` group: where the recordings are and which scenes to use."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["DataSpec"]


@dataclass(frozen=True)
class DataSpec:
    """``root``: dataset folder in the Watch-n-Patch layout ('' = the app's default data);
    ``scenes``: scene names to use (empty = every scene found)."""

    root: str = ""
    scenes: list[str] = field(default_factory=list)
