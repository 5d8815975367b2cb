"""What every wbtm Hydra app shares: the shipped config tree, schema registration, the run
directory, and turning the package's known errors into a one-line message and exit status 2."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["hydra_app", "NotImplementedYet", "output_dir", "KNOWN_ERRORS"]

CONFIG_PATH = "pkg://wbtm.conf"


class NotImplementedYet(RuntimeError):
    """The app's capability is not built yet: it says so and exits non-zero, never pretends."""


def _known_errors() -> tuple[type[BaseException], ...]:
    from wbtm.config import ConfigError
    from wbtm.data.errors import DataError
    from wbtm.models.checkpoint import CheckpointError

    errors: list[type[BaseException]] = [ConfigError, DataError, CheckpointError,
                                         NotImplementedYet]
    try:
        from wbtm.runtime.errors import RuntimeFault  # the runtime's device/protocol faults
        errors.append(RuntimeFault)
    except ImportError:
        pass
    return tuple(errors)


KNOWN_ERRORS = _known_errors


def output_dir() -> Path:
    """The Hydra run (or multirun job) directory, where every app writes its outputs."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def hydra_app(name: str, schema: type
              ) -> Callable[[Callable[[Any], int | None]], Callable[[], Any]]:
    """Decorate ``body(cfg) -> exit status`` into a console-script entry point ``wbtm-<name>``.

    ``schema`` is the app's top-level structured config: stored as ``<name>_schema`` so the
    primary config ``conf/<name>.yaml`` lists it first in its defaults and unknown top-level keys
    fail at composition.
    """

    def decorate(body: Callable[[Any], int | None]) -> Callable[[], Any]:
        import hydra
        from hydra.core.config_store import ConfigStore

        ConfigStore.instance().store(name=f"{name}_schema", node=schema)

        @hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name=name)
        def main(cfg: Any) -> Any:
            try:
                status = body(cfg)
            except KNOWN_ERRORS() as exc:
                print(f"wbtm-{name}: error: {exc}", file=sys.stderr)
                sys.exit(2)
            if status:
                sys.exit(status)
            return status

        main.__name__ = f"wbtm_{name}"
        return main

    return decorate
