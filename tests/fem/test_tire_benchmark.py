"""Smoke test of the FE benchmark behind ``rutlab bench fem`` (reports figures, asserts no time)."""

from rutlab.benchmarks import fem


def test_benchmark_reports_its_figures():
    r = fem.run(elements=1000, steps=3, threads=1)
    for key in ("element_steps_per_s", "elements", "nodes", "dt", "peak_rss_mb", "steps", "wall_s", "threads"):
        assert key in r
    assert r["steps"] == 3 and r["threads"] == 1
    assert 800 <= r["elements"] <= 1200  # "about" the requested count (TireParameters.for_element_count)
    assert r["element_steps_per_s"] > 0 and 0 < r["dt"] < 1e-5
    assert abs(sum(r["stage_share"].values()) - 1.0) < 0.01
