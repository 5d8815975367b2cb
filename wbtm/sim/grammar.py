"""Activity grammar sampling: which actions a video holds, in which order, and which is forgotten.

Pure functions of a :class:`~wbtm.sim.scene.Grammar` and a numpy Generator; no motion, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from wbtm.sim.scene import Grammar

__all__ = ["Activity", "sample_activity", "interleave"]


@dataclass(frozen=True)
class Activity:
    """The planned activity of one video.

    ``full`` is the sequence the grammar produced; ``actions`` what is performed (``full``
    without the forgotten action); ``forgotten`` its name or ''; ``position`` the index in
    ``actions`` before which it is missing (-1 when nothing is forgotten).
    """

    full: tuple[str, ...]
    actions: tuple[str, ...]
    forgotten: str = ""
    position: int = -1


def interleave(chains: list[tuple[str, ...]], rng: np.random.Generator) -> list[str]:
    """A uniformly random interleaving of ``chains`` that keeps each chain's own order."""
    rest = [list(c) for c in chains if c]
    out: list[str] = []
    while rest:
        lengths = np.array([len(c) for c in rest], dtype=float)
        i = int(rng.choice(len(rest), p=lengths / lengths.sum()))
        out.append(rest[i].pop(0))
        rest = [c for c in rest if c]
    return out


def sample_activity(grammar: Grammar, rng: np.random.Generator, forget: bool = False,
                    max_tries: int = 1000, max_actions: int = 0) -> Activity:
    """Draw one activity; with ``forget`` one forgettable action present is left out.

    Chains are drawn independently with their probability (at least one), interleaved at random,
    free actions inserted at uniform positions, final actions appended. Draws whose length lies
    outside ``[min_actions, max_actions]`` (or that hold no forgettable action when ``forget``)
    are rejected. ``max_actions`` > 0 lowers the grammar's maximum.
    """
    hi = min(grammar.max_actions, max_actions) if max_actions > 0 else grammar.max_actions
    for _ in range(max_tries):
        chosen = [c.actions for c in grammar.chains if rng.random() < c.p]
        if not chosen:
            continue
        seq = interleave(chosen, rng)
        for name, p in grammar.free:
            if rng.random() < p:
                seq.insert(int(rng.integers(0, len(seq) + 1)), name)
        for name, p in grammar.final:
            if rng.random() < p:
                seq.append(name)
        if not grammar.min_actions <= len(seq) <= hi:
            continue
        if not forget:
            return Activity(tuple(seq), tuple(seq))
        cands = [i for i, a in enumerate(seq) if a in grammar.forgettable]
        if not cands:
            continue
        i = cands[int(rng.integers(0, len(cands)))]
        kept = tuple(a for j, a in enumerate(seq) if j != i)
        if len(kept) < 1:
            continue
        return Activity(tuple(seq), kept, seq[i], i)
    raise ValueError(f"grammar: no activity with {grammar.min_actions}..{hi} "
                     f"actions{' and a forgettable action' if forget else ''} after "
                     f"{max_tries} draws; check the chain probabilities and lengths")
