"""The topic-model benchmark runs in quick mode and returns well-formed rows (no timing
assertions)."""

from wbtm.models.bench import benchmark


def test_quick_benchmark_rows_are_well_formed():
    rows = benchmark(quick=True)
    names = {r["name"] for r in rows}
    assert {"wbtm_sweep", "wbtm_paper_sweep", "wbtm_coherent_vs_paper", "wbtm_sweep_naive_time",
            "wbtm_time_term_speedup", "lda_sweep", "wbtm_sweep_growth",
            "wbtm_transitions_sweep", "wbtm_transitions_vs_default", "wbtm_window_start",
            "wbtm_window_start_in_sweeps"} <= names
    for r in rows:
        assert set(r) == {"name", "value", "unit", "note"}
        assert isinstance(r["value"], float) and r["value"] > 0
