"""The installed commands find the shipped config tree, in an editable install and in a wheel."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
APPS = ("simulate", "features", "train", "eval", "watch", "bench")


def test_config_tree_is_importable_as_package_data():
    from importlib.resources import files

    conf = files("wbtm.conf")
    for app in APPS:
        assert conf.joinpath(f"{app}.yaml").is_file(), f"conf/{app}.yaml missing"


def test_wheel_ships_every_config_file(tmp_path):
    if shutil.which("git") is None:
        pytest.skip("git not available")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                           "--no-build-isolation", "-q", "-w", str(tmp_path), str(ROOT)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    (wheel,) = tmp_path.glob("wbtm-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {n[len("wbtm/conf/"):] for n in names if n.startswith("wbtm/conf/")}
    on_disk = {str(p.relative_to(ROOT / "conf")) for p in (ROOT / "conf").rglob("*.yaml")}
    assert on_disk and on_disk <= shipped, sorted(on_disk - shipped)
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry).decode()
    for app in APPS:
        assert f"wbtm-{app} = " in text
