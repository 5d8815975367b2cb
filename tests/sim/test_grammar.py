"""Grammar sampling: fixed orders hold, forgetting removes exactly one forgettable action, and
interleavings are uniform (checked against enumeration)."""

from __future__ import annotations

import itertools
from collections import Counter

import numpy as np

from wbtm.sim.grammar import interleave, sample_activity
from wbtm.sim.scene import load_scene


def test_interleave_is_uniform_over_all_order_preserving_merges():
    rng = np.random.default_rng(0)
    chains = [("a1", "a2"), ("b1",), ("c1",)]
    # brute force: all permutations of the 4 items keeping a1 before a2 -> 4!/2 = 12
    items = ["a1", "a2", "b1", "c1"]
    valid = {p for p in itertools.permutations(items) if p.index("a1") < p.index("a2")}
    assert len(valid) == 12
    n = 6000
    counts = Counter(tuple(interleave(chains, rng)) for _ in range(n))
    assert set(counts) == valid
    expected = n / 12
    chi2 = sum((c - expected) ** 2 / expected for c in counts.values())
    assert chi2 < 35, chi2        # 11 dof: p ~ 2.5e-4


def test_fixed_orders_and_lengths_hold():
    for name in ("office", "kitchen"):
        sc = load_scene(name)
        g = sc.grammar
        rng = np.random.default_rng(1)
        for i in range(300):
            a = sample_activity(g, rng, forget=bool(i % 2))
            assert g.min_actions <= len(a.full) <= g.max_actions
            for x, y in g.fixed_orders():
                if x in a.full and y in a.full:
                    assert a.full.index(x) < a.full.index(y), (a.full, x, y)
            for fin, _ in g.final:
                if fin in a.full:
                    assert a.full[-1] == fin


def test_forgetting_removes_exactly_the_annotated_action():
    g = load_scene("kitchen").grammar
    rng = np.random.default_rng(2)
    seen = set()
    for _ in range(400):
        a = sample_activity(g, rng, forget=True)
        assert a.forgotten in g.forgettable
        assert len(a.actions) == len(a.full) - 1
        assert a.full[a.position] == a.forgotten
        assert a.actions[:a.position] + (a.forgotten,) + a.actions[a.position:] == a.full
        seen.add(a.forgotten)
    assert seen == set(g.forgettable)   # every forgettable kind occurs


def test_max_actions_override():
    g = load_scene("office").grammar
    rng = np.random.default_rng(3)
    assert all(len(sample_activity(g, rng, max_actions=4).full) <= 4 for _ in range(100))
