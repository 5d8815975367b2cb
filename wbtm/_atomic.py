"""Atomic file writes: write to a temporary file in the target's folder, flush, rename over.

A crash leaves the old file or the new one, never half a file. Used by every writer in wbtm
(recordings, corpora, checkpoints).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_write", "atomic_write_bytes", "replace_dir"]


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], object],
                 fsync: bool = False) -> Path:
    """Call ``write(fh)`` on a temporary binary file, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            if fsync:
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    return atomic_write(path, lambda fh: fh.write(data))


def replace_dir(tmp: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Move the finished folder ``tmp`` to ``dst``, replacing any folder there by renames only
    (readers see the old folder or the new one), then delete the old one."""
    tmp, dst = Path(tmp), Path(dst)
    old = None
    if dst.exists():
        old = dst.with_name(f"{dst.name}.old-{os.getpid()}-{id(tmp)}")
        shutil.rmtree(old, ignore_errors=True)
        os.replace(dst, old)
    os.replace(tmp, dst)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return dst
