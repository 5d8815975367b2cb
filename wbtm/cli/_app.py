"""What every wbtm Hydra app shares, in one place: the shipped config tree, schema registration,
the job name, ``--help`` text and logging set-up, checking the chosen config-group options, the
run directory, ``summary.json``, the process's malloc setting (:mod:`wbtm._malloc`), and
turning the errors a user can cause into one line on stderr and exit status 2 (never a
traceback).

An app is ``@hydra_app(name, Schema, HELP)`` on ``body(cfg) -> exit status``; its primary config
``conf/<name>.yaml`` lists ``<name>_schema`` and ``<name>_app`` (stored here) first in its
defaults. Progress goes through :mod:`logging` (stderr and ``<run dir>/<name>.log``); what the
user asked for (a table, JSON events) goes to stdout.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["hydra_app", "output_dir", "user_errors", "write_summary", "group_choices"]

CONFIG_PATH = "pkg://wbtm.conf"
_HELP: dict[str, str] = {}
log = logging.getLogger("wbtm.cli")

_FLAGS = """\
Flags:
  --cfg job        print the composed config and stop (add --resolve to resolve it)
  -m, --multirun   run a sweep: key=a,b,c (one job per value)
  --hydra-help     Hydra's own options
Outputs go to the run directory: outputs/<date>/<time>/ (hydra.run.dir=DIR to choose it),
with {name}.log (the log) and summary.json (what ran, on what, headline figures, outputs)."""


def user_errors() -> tuple[type[BaseException], ...]:
    """The exceptions a user can cause (a bad value, file, folder, checkpoint or device): each
    is reported as one line on stderr and exit status 2."""
    from wbtm.config import ConfigError
    from wbtm.data.errors import DataError
    from wbtm.features.store import CorpusFormatError
    from wbtm.models.base import CorpusMismatchError
    from wbtm.models.checkpoint import CheckpointError
    from wbtm.runtime.errors import DeviceError, ProtocolError, SafetyError
    from wbtm.sim.scene import SceneError

    return (ConfigError, DataError, CorpusFormatError, CorpusMismatchError, CheckpointError,
            DeviceError, ProtocolError, SafetyError, SceneError)


def output_dir() -> Path:
    """The Hydra run (or multirun job) directory, where every app writes its outputs."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def group_choices(choices: Any) -> list[tuple[str, str | None, list[str]]]:
    """``(group key, chosen option, valid options)`` of every config group the app accepts
    (Hydra's own ``hydra/...`` groups left out), from the composed ``hydra.runtime.choices``."""
    from hydra.core.global_hydra import GlobalHydra

    loader = GlobalHydra.instance().config_loader()
    return [(key, option, sorted(loader.get_group_options(key.split("@")[0])))
            for key, option in sorted(choices.items()) if not key.startswith("hydra/")]


def _check_choices() -> None:
    """Fail on a chosen option that is not in its group: Hydra skips an unknown name of an
    ``optional`` group (``preset=tiny``, ``experiment=demoo``) without a word."""
    from hydra.core.hydra_config import HydraConfig

    from wbtm.config import ConfigError

    for key, option, valid in group_choices(HydraConfig.get().runtime.choices):
        if option is not None and option not in valid:
            raise ConfigError(f"{key}={option}: no such option in conf/{key.split('@')[0]}/; "
                              f"valid: {', '.join(valid)}")


def _help_text(name: str, _root_: Any) -> str:
    """The app's ``--help``: what it does, the options that matter, an example, the config
    groups it accepts with their options (default marked *), the useful flags."""
    rows = []
    for key, option, valid in group_choices(_root_.hydra.runtime.choices):
        shown = ", ".join(f"{v}*" if v == option else v for v in valid)
        rows.append(f"  {key:<18} {shown}" + ("   (optional)" if option is None else ""))
    text = "\n\n".join([_HELP[name].strip("\n"),
                        "Config groups (group=option, * = default):\n" + "\n".join(rows),
                        _FLAGS.format(name=name)])
    return text.replace("$", "$$") + "\n"  # Hydra fills the template with string.Template


def _hydra_node(name: str) -> dict[str, Any]:
    """The ``hydra`` settings every app shares: the job name (the log is ``<name>.log``), the
    help text, and progress logged to stderr as plain lines (stdout keeps the results)."""
    return {"hydra": {
        "job": {"name": name},
        "help": {"app_name": f"wbtm-{name}", "header": "", "footer": "",
                 "template": f"${{wbtm_help:{name}}}"},
        "job_logging": {
            "formatters": {"plain": {"format": "%(message)s"}},
            "handlers": {"console": {"formatter": "plain", "stream": "ext://sys.stderr"}}},
    }}


# the installed releases a run's figures can depend on (summary.json): simulated frames, object
# features and draws come from them, and a figure measured with others may not reproduce
# (docs/results.md, *The `bench` preset (test split)*)
_LIBRARIES = ("torch", "numpy", "scipy", "scikit-image", "opencv-python-headless")


def library_versions() -> dict[str, str | None]:
    """Python's and each of ``_LIBRARIES``' installed version (None: not installed)."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in _LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def write_summary(**fields: Any) -> Path:
    """Write ``summary.json`` in the run directory: the app, its command-line overrides, the
    run directory, the time, the wbtm version and the library versions
    (:func:`library_versions`), then ``fields`` (what it ran on, headline figures, where the
    outputs are). Returns its path."""
    from hydra.core.hydra_config import HydraConfig

    from wbtm import __version__
    from wbtm._atomic import atomic_write_bytes

    hc = HydraConfig.get()
    doc = {"app": f"wbtm-{hc.job.name}", "overrides": list(hc.overrides.task),
           "run_dir": str(output_dir()), "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
           "wbtm": __version__, "versions": library_versions(), **fields}
    path = output_dir() / "summary.json"
    atomic_write_bytes(path, (json.dumps(doc, indent=1, default=str) + "\n").encode())
    return path


def hydra_app(name: str, schema: type, help: str
              ) -> Callable[[Callable[[Any], int | None]], Callable[[], Any]]:
    """Decorate ``body(cfg) -> exit status`` into a console-script entry point ``wbtm-<name>``.

    ``schema`` is the app's top-level structured config: stored as ``<name>_schema`` so the
    primary config ``conf/<name>.yaml`` lists it first in its defaults and unknown top-level keys
    fail at composition; ``<name>_app`` (listed next) holds the shared ``hydra`` settings.
    ``help`` starts the app's ``--help``: what it does, the options that matter, an example.
    Before ``body`` runs, glibc is told to keep freed memory (:mod:`wbtm._malloc`) and every
    chosen config-group option is checked; a user error (see
    :func:`user_errors`) ends the run with one line and exit status 2, recorded in
    ``summary.json``.
    """

    def decorate(body: Callable[[Any], int | None]) -> Callable[[], Any]:
        import hydra
        from hydra.core.config_store import ConfigStore
        from omegaconf import OmegaConf

        from wbtm._malloc import keep_freed_memory

        store = ConfigStore.instance()
        store.store(name=f"{name}_schema", node=schema)
        store.store(name=f"{name}_app", node=_hydra_node(name))
        _HELP[name] = help
        if not OmegaConf.has_resolver("wbtm_help"):
            OmegaConf.register_new_resolver("wbtm_help", _help_text)

        @hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name=name)
        def main(cfg: Any) -> Any:
            keep_freed_memory()
            try:
                _check_choices()
                status = body(cfg)
            except user_errors() as exc:
                message = " ".join(str(exc).split())
                log.error("wbtm-%s: error: %s", name, message)
                write_summary(status="error", error=message)
                sys.exit(2)
            if status:
                sys.exit(status)
            return status

        main.__name__ = f"wbtm_{name}"
        return main

    return decorate
