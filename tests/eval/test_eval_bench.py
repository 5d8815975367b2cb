"""Smoke test of the benchmark rows (no timing assertions)."""

import math

from wbtm.eval.bench import benchmark


def test_quick_benchmark_rows():
    rows = benchmark(quick=True)
    names = {r["name"] for r in rows}
    assert {"eval.frame_predictions.start", "detection.detect_paper",
            "detection.detect_structure", "eval.segment_scores",
            "locate.locate_object.max_side_480"} <= names
    for r in rows:
        assert set(r) == {"name", "value", "unit", "note"}
        assert math.isfinite(r["value"]) and r["value"] > 0
