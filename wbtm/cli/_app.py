"""What every wbtm Hydra app shares: the shipped config tree, schema registration, the run
directory, and turning the package's own errors into a one-line message and exit status 2."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["hydra_app", "output_dir", "known_errors"]

CONFIG_PATH = "pkg://wbtm.conf"


def known_errors() -> tuple[type[BaseException], ...]:
    """The package's own exceptions: reported as one line and exit status 2, no traceback."""
    from wbtm.config import ConfigError
    from wbtm.data.errors import DataError
    from wbtm.features.store import CorpusFormatError
    from wbtm.models.checkpoint import CheckpointError
    from wbtm.runtime.errors import DeviceError, ProtocolError, SafetyError

    return (ConfigError, DataError, CorpusFormatError, CheckpointError, DeviceError,
            ProtocolError, SafetyError)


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
            except known_errors() as exc:
                print(f"wbtm-{name}: error: {exc}", file=sys.stderr)
                sys.exit(2)
            if status:
                sys.exit(status)
            return status

        main.__name__ = f"wbtm_{name}"
        return main

    return decorate
