"""The corpus: the documents the topic models and the HMM learn from.

One :class:`Document` per video: a word per clip for the human side and (optionally) the object
side, the clip timestamps, and what later stages need to go back from clips to frames and boxes.
This module defines the in-memory types and :func:`corpus_from_words`, which builds them from
plain per-video arrays; it reads no video and runs no model.

Shapes: C clips, T frames, F frame-feature dims.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

__all__ = ["Document", "Corpus", "MISSING_WORD", "corpus_from_words", "check_timestamps"]

MISSING_WORD = -1
"""Object-word id of a clip whose object could not be found (no object near the hands)."""


@dataclass(frozen=True, eq=False)
class Document:
    """One video as a document.

    Attributes
    ----------
    name : str
        The video's name (folder name).
    human_words : (C,) int64
        Human-word id of each clip, in ``[0, n_human_words)``.
    timestamps : (C,) float64
        Normalised time of each clip, strictly inside (0, 1), non-decreasing.
    object_words : (C,) int64 or None
        Object-word id of each clip in ``[0, n_object_words)``, ``MISSING_WORD`` where the clip
        has no object; None when the video has no object features at all (skeleton-only).
    frame_ranges : (C, 2) int64
        Frames ``[start, end)`` of each clip.
    object_boxes : (C, 4) float32 or None
        Colour-image box ``(x0, y0, x1, y1)`` of the clip's tracked object in its last frame,
        NaN where there is none.
    frame_features : (T, F) float32 or None
        Per-frame features used by the forgotten-action score (distances between frames).
    labels : (T,) int16 or None
        Ground-truth class ids per frame, for evaluation only; models never read them.
    """

    name: str
    human_words: np.ndarray
    timestamps: np.ndarray
    object_words: np.ndarray | None = None
    frame_ranges: np.ndarray | None = None
    object_boxes: np.ndarray | None = None
    frame_features: np.ndarray | None = None
    labels: np.ndarray | None = None

    @property
    def num_clips(self) -> int:
        return int(self.human_words.shape[0])

    @property
    def num_frames(self) -> int:
        """T: from the per-frame labels or features, else the end of the last clip."""
        if self.labels is not None:
            return int(len(self.labels))
        if self.frame_features is not None:
            return int(np.shape(self.frame_features)[0])
        if self.frame_ranges is None or not self.num_clips:
            return 0
        return int(np.asarray(self.frame_ranges)[:, 1].max())


@dataclass(frozen=True, eq=False)
class Corpus:
    """Documents of one scene with their vocabulary sizes (``n_object_words`` 0 when none)."""

    documents: tuple[Document, ...]
    n_human_words: int
    n_object_words: int = 0
    scene: str = ""
    meta: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.documents)

    @property
    def has_objects(self) -> bool:
        return self.n_object_words > 0 and any(d.object_words is not None for d in self.documents)

    def training_part(self) -> Corpus:
        """The training documents when the corpus records its split (``meta["train"]``, as
        :func:`wbtm.features.pipeline.run_features` writes it), else all of them."""
        names = set(self.meta.get("train", []))
        if not names:
            return self
        return replace(self, documents=tuple(d for d in self.documents if d.name in names))


def check_timestamps(t: object, n_clips: int, where: str) -> np.ndarray:
    """``t`` as (C,) float64 if it is ``n_clips`` non-decreasing values strictly inside (0, 1),
    else ValueError naming ``where``."""
    a = np.asarray(t, dtype=np.float64)
    if a.shape != (n_clips,) or not np.all(np.isfinite(a)) or a.min() <= 0 or a.max() >= 1 \
            or np.any(np.diff(a) < 0):
        raise ValueError(f"{where}: expected {n_clips} non-decreasing values strictly inside "
                         f"(0, 1), found shape {a.shape}")
    return a


def _ids(x: object, where: str, low: int) -> np.ndarray:
    """A 1-D array of whole numbers >= ``low`` (int64), or ValueError naming ``where``."""
    a = np.asarray(x)
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{where}: expected a non-empty 1-D array of word ids, found shape "
                         f"{a.shape}")
    if a.dtype.kind == "f" and np.all(np.isfinite(a)) and np.all(a == np.round(a)):
        a = a.astype(np.int64)
    if a.dtype.kind not in "iu":
        raise ValueError(f"{where}: expected whole-number word ids, found dtype {a.dtype}")
    a = a.astype(np.int64)
    if a.min() < low:
        raise ValueError(f"{where}: expected ids >= {low}, found {a.min()}")
    return a


def _vocab(given: int | None, words: list[np.ndarray], where: str) -> int:
    top = max((int(w.max()) for w in words), default=-1) + 1
    if given is None:
        return top
    if given < top:
        raise ValueError(f"{where}: {given} words, but the word ids go up to {top - 1}")
    return int(given)


def corpus_from_words(human_words: Sequence[Sequence[int]],
                      object_words: Sequence[Sequence[int] | None] | None = None,
                      timestamps: Sequence[Sequence[float]] | None = None, *,
                      names: Sequence[str] | None = None, n_human_words: int | None = None,
                      n_object_words: int | None = None, scene: str = "") -> Corpus:
    """A :class:`Corpus` from one's own per-video word arrays (one word per clip).

    Parameters
    ----------
    human_words : V arrays of (C_v,) int
        Human-word id of each clip of each video, ids >= 0.
    object_words : V arrays of (C_v,) int (or None per video), optional
        Object-word id of each clip, ``MISSING_WORD`` (-1) where a clip has no object; None
        for a corpus without objects (CaTM, LDA, HMM).
    timestamps : V arrays of (C_v,) float, optional
        Normalised time of each clip, non-decreasing and strictly inside (0, 1). Default:
        evenly spaced, clip i of C at (i + 0.5) / C.
    names : V str, optional
        Document names (default ``video000``, ``video001``...); must be unique.
    n_human_words, n_object_words : int, optional
        Vocabulary sizes (default: the largest id + 1).
    scene : str
        Recorded as ``Corpus.scene``.

    Raises
    ------
    ValueError
        Naming the argument and video of the first bad input (shape, ids, lengths, times).
    """
    human = [_ids(w, f"human_words[{v}]", 0) for v, w in enumerate(human_words)]
    if not human:
        raise ValueError("human_words: expected at least one video, found none")
    n_videos = len(human)

    def per_video(arg: Sequence | None, name: str) -> list:
        if arg is None:
            return [None] * n_videos
        arg = list(arg)
        if len(arg) != n_videos:
            raise ValueError(f"{name}: expected one entry per video ({n_videos}), found "
                             f"{len(arg)}")
        return arg

    names = [f"video{v:03d}" for v in range(n_videos)] if names is None \
        else [str(n) for n in per_video(names, "names")]
    if len(set(names)) != n_videos:
        raise ValueError("names: expected unique document names, found repeats")
    objects = []
    for v, w in enumerate(per_video(object_words, "object_words")):
        if w is not None:
            w = _ids(w, f"object_words[{v}]", MISSING_WORD)
            if w.shape != human[v].shape:
                raise ValueError(f"object_words[{v}]: expected {human[v].size} ids (one per "
                                 f"clip, as human_words[{v}]), found {w.size}")
        objects.append(w)
    times = []
    for v, t in enumerate(per_video(timestamps, "timestamps")):
        c = human[v].size
        times.append(check_timestamps((np.arange(c) + 0.5) / c if t is None else t, c,
                                      f"timestamps[{v}]"))
    has_objects = [w for w in objects if w is not None]
    n_human = _vocab(n_human_words, human, "n_human_words")
    n_object = _vocab(n_object_words, has_objects, "n_object_words") if has_objects else 0
    docs = tuple(Document(name=n, human_words=h, timestamps=t, object_words=o)
                 for n, h, t, o in zip(names, human, times, objects, strict=True))
    return Corpus(docs, n_human, n_object, scene)
