"""Saving and loading corpora, dictionaries and per-video features, and the feature cache.

Everything on disk is ``.npz`` (read with ``allow_pickle=False``) plus JSON; no pickle. Writes
are atomic: a corpus folder is written under a temporary name and renamed into place; single
files go through a temporary file and ``os.replace``.

Cache keys: per video, a hash of the per-video part of the spec (``spec_hash(spec, "video")``)
and the recording's files (relative paths, sizes, modification times); per scene, a hash of
the whole spec and the keys of all its videos and the split. Changing a dictionary setting
therefore refits dictionaries from cached per-video features without re-extracting; changing
a clip, skeleton or object setting, or touching a file, re-extracts that video.

This module computes no features; it only moves arrays between memory and disk.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from wbtm._atomic import atomic_write, atomic_write_bytes, replace_dir
from wbtm.features.corpus import Corpus, Document
from wbtm.features.dictionary import Dictionary

__all__ = ["FORMAT_VERSION", "save_corpus", "load_corpus", "files_signature", "hash_strings",
           "atomic_savez", "load_npz", "CorpusFormatError"]

FORMAT_VERSION = 1
_DOC_FIELDS = ("human_words", "timestamps", "object_words", "frame_ranges", "object_boxes",
               "frame_features", "labels")


class CorpusFormatError(ValueError):
    """A saved corpus is missing, truncated, from another format version, or inconsistent."""


def hash_strings(*parts: str) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p.encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def files_signature(folder: Path, extra: tuple[Path, ...] = ()) -> str:
    """Hash of every file under ``folder`` (relative path, size, mtime) and of ``extra`` files."""
    folder = Path(folder)
    rows = []
    stack = [folder]
    while stack:
        d = stack.pop()
        try:
            entries = list(os.scandir(d))
        except FileNotFoundError:
            continue
        for e in entries:
            if e.is_dir(follow_symlinks=False):
                stack.append(Path(e.path))
            elif e.is_file():
                st = e.stat()
                rows.append(f"{Path(e.path).relative_to(folder)}|{st.st_size}|{st.st_mtime_ns}")
    for p in extra:
        if p.is_file():
            st = p.stat()
            rows.append(f"@{p.name}|{st.st_size}|{st.st_mtime_ns}")
    rows.sort()
    return hash_strings(str(folder.resolve()), *rows)


def atomic_savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write ``arrays`` to ``path`` (.npz, uncompressed) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for k, v in arrays.items():
        if np.asarray(v).dtype == object:
            raise TypeError(f"{path}: array {k!r} has dtype object; refusing to pickle it")
    atomic_write(path, lambda fh: np.savez(fh, **arrays))


def load_npz(path: Path) -> dict[str, np.ndarray]:
    """Read every array of an .npz written by :func:`atomic_savez` (no pickle)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise
    except Exception as exc:
        raise CorpusFormatError(f"{path}: unreadable npz ({type(exc).__name__}: {exc})") from exc


def _atomic_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def save_corpus(folder: Path, corpus: Corpus, dictionaries: dict[str, Dictionary] | None = None,
                spec: dict | None = None) -> Path:
    """Write ``corpus`` (and its dictionaries and spec) into ``folder``, replacing it atomically.

    Files: ``corpus.json`` (format version, scene, vocabulary sizes, document names, which
    optional fields each document has, ``corpus.meta``, the spec), ``corpus.npz`` (arrays
    ``d{i}.{field}``) and ``dictionaries.npz`` (arrays ``{name}.{field}``).
    """
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    docs = []
    for i, d in enumerate(corpus.documents):
        present = []
        for f in _DOC_FIELDS:
            v = getattr(d, f)
            if v is not None:
                arrays[f"d{i}.{f}"] = np.asarray(v)
                present.append(f)
        docs.append({"name": d.name, "fields": present})
    dict_arrays: dict[str, np.ndarray] = {}
    for name, dic in (dictionaries or {}).items():
        for k, v in dic.to_arrays().items():
            dict_arrays[f"{name}.{k}"] = v
    doc = {"format": "wbtm-corpus", "version": FORMAT_VERSION, "scene": corpus.scene,
           "n_human_words": corpus.n_human_words, "n_object_words": corpus.n_object_words,
           "documents": docs, "meta": corpus.meta, "spec": spec,
           "dictionaries": sorted(dictionaries or {})}
    text = json.dumps(doc, indent=1, sort_keys=True, default=_json_default)
    tmp = Path(tempfile.mkdtemp(prefix=folder.name + ".", suffix=".tmp", dir=folder.parent))
    try:
        np.savez(tmp / "corpus.npz", **arrays)
        np.savez(tmp / "dictionaries.npz", **dict_arrays)
        (tmp / "corpus.json").write_text(text)
        replace_dir(tmp, folder)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _json_default(o):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"corpus meta holds a {type(o).__name__}, which JSON cannot store")


def load_corpus(folder: Path) -> tuple[Corpus, dict[str, Dictionary], dict | None]:
    """Read a corpus written by :func:`save_corpus`: (corpus, dictionaries, spec dict).

    Raises
    ------
    CorpusFormatError
        No ``corpus.json`` in ``folder``, wrong format or version, missing arrays, inconsistent
        lengths.
    """
    folder = Path(folder)
    jpath = folder / "corpus.json"
    if not jpath.is_file():
        raise CorpusFormatError(f"{jpath}: no saved corpus here; pass a corpus folder written by "
                                "wbtm-features or wbtm-train (<run>/corpus/<scene>)")
    try:
        doc = json.loads(jpath.read_text())
    except ValueError as exc:
        raise CorpusFormatError(f"{jpath}: not valid JSON ({exc})") from None
    if doc.get("format") != "wbtm-corpus" or doc.get("version") != FORMAT_VERSION:
        raise CorpusFormatError(f"{jpath}: expected wbtm-corpus version {FORMAT_VERSION}, found "
                                f"{doc.get('format')!r} version {doc.get('version')!r}")
    arrays = load_npz(folder / "corpus.npz")
    documents = []
    for i, d in enumerate(doc["documents"]):
        kw = {}
        for f in d["fields"]:
            key = f"d{i}.{f}"
            if key not in arrays:
                raise CorpusFormatError(f"{folder / 'corpus.npz'}: array {key!r} missing")
            kw[f] = arrays[key]
        if "human_words" not in kw or "timestamps" not in kw:
            raise CorpusFormatError(f"{folder}: document {d['name']!r} lacks words or timestamps")
        c = kw["human_words"].shape[0]
        for f in ("timestamps", "object_words", "frame_ranges", "object_boxes"):
            if f in kw and kw[f].shape[0] != c:
                raise CorpusFormatError(f"{folder}: document {d['name']!r} has {c} clips but "
                                        f"{kw[f].shape[0]} rows of {f}")
        documents.append(Document(name=d["name"], **kw))
    dic_arrays = load_npz(folder / "dictionaries.npz")
    dictionaries = {}
    for name in doc.get("dictionaries", []):
        sub = {k.split(".", 1)[1]: v for k, v in dic_arrays.items() if k.startswith(name + ".")}
        dictionaries[name] = Dictionary.from_arrays(sub)
    corpus = Corpus(tuple(documents), int(doc["n_human_words"]), int(doc["n_object_words"]),
                    doc.get("scene", ""), doc.get("meta") or {})
    return corpus, dictionaries, doc.get("spec")
