"""Seeds as independent replications of a soil-bin test (rutlab.rigs.soil_bin.replicates):
the across-seed t intervals of the window means and of the trends against their closed forms,
the pooled interval's coverage on synthetic runs whose trend is known, and the sweep's
``replicates.csv`` and plots.

References: the replication/deletion interval, Law & Kelton, Simulation Modeling and Analysis,
3rd ed. 2000, section 9.5.2."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from synthetic import ar1 as _ar1

from rutlab.rigs.soil_bin.replicates import across_seeds, pooled_trend, replicate
from rutlab.rigs.soil_bin.steadiness import FORCE_TREND, steadiness

LOAD = 10163.0


def _history(rng, dp_slope=0.0, dp_sigma=0.01, rho=0.5, n=120, travel=0.6):
    """Rows every 5 mm of travel at 1 m/s: sinkage 40 mm + 0.5 mm noise, vertical force the load
    + 1 % noise, drawbar pull 500 N + ``dp_slope`` N/m + ``dp_sigma`` of the load in noise."""
    x = 0.2 + np.linspace(0.0, travel, n)
    return {"time_s": x - 0.2, "rim_x_m": x,
            "sinkage_m": 0.04 + _ar1(rng, n, 5e-4, rho),
            "vertical_force_N": LOAD + _ar1(rng, n, 0.01 * LOAD, rho),
            "tractive_force_N": 500.0 + dp_slope * (x - x[0]) + _ar1(rng, n, dp_sigma * LOAD, rho)}


def _summary(h, contact=0.2):
    """A run's summary.json as far as the replication reads it."""
    steady = {k: {"mean": float(np.mean(h[k])), "std": float(np.std(h[k]))}
              for k in ("vertical_force_N", "tractive_force_N", "sinkage_m")}
    steady["torque_Nm"] = {"mean": 1000.0, "std": 100.0}
    return {"steady": steady, "steadiness": steadiness(h, (0.0, 1.0), LOAD, contact),
            "traction": {"net_traction_ratio": steady["tractive_force_N"]["mean"] / LOAD}}


def test_across_seed_interval_is_the_t_interval_of_the_mean():
    """Four window means 1, 2, 3, 4: mean 2.5, s = sqrt(5/3) = 1.2910, half-width
    t_{0.975, 3} s / 2 = 3.18245 x 0.64550 = 2.05426."""
    m = across_seeds([1.0, 2.0, 3.0, 4.0])
    assert m["mean"] == 2.5 and m["n"] == 4
    assert m["sd"] == pytest.approx(math.sqrt(5.0 / 3.0), rel=1e-12)
    assert m["ci95"] == pytest.approx(2.05426, rel=1e-5)
    one = across_seeds([7.0, None])
    assert one == {"mean": 7.0, "sd": None, "ci95": None, "n": 1}


def _criterion(value, threshold=100.0):
    return {"value": value, "ci95": [value - 1.0, value + 1.0], "n_eff": 3.0, "threshold": threshold}


def test_pooled_trend_is_the_mean_slope_with_its_across_run_t_interval():
    """Slopes 10, 20, 60 per 0.1 m: mean 30, s = sqrt(700) = 26.458, half-width
    t_{0.975, 2} s / sqrt(3) = 4.30265 x 15.275 = 65.725: 30 + 65.7 <= 100 holds, <= 90 does not.
    The runs' own intervals do not enter; one run alone has no interval and is not steady."""
    p = pooled_trend([_criterion(10.0), _criterion(20.0), _criterion(60.0)])
    assert p["value"] == pytest.approx(30.0, rel=1e-12) and p["runs"] == 3
    assert p["ci95"][1] - p["value"] == pytest.approx(65.725, rel=1e-4) and p["ok"]
    assert not pooled_trend([_criterion(v, 90.0) for v in (10.0, 20.0, 60.0)])["ok"]
    one = pooled_trend([_criterion(0.0)])
    assert one["ci95"] is None and not one["ok"]


def test_pooled_interval_covers_the_true_trend_at_its_nominal_rate():
    """300 replicated points of three runs each (AR(1) rows, lag-1 correlation 0.9, 120 rows
    over 0.6 m, the drawbar pull rising 0.5 % of the load per 0.1 m): the pooled 95 % interval
    holds the true trend at the rate measured over 1,000 other seeds (0.954), within 3 binomial
    standard deviations of 300 draws (3.6 %).  Inverse-variance pooling of the same runs' own
    intervals covered it in 0.80 (module docstring)."""
    rng = np.random.default_rng(21)
    true = 0.005 * LOAD                               # N per 0.1 m
    hits = 0
    for _ in range(300):
        runs = [_summary(_history(rng, dp_slope=10.0 * true, rho=0.9))["steadiness"]["criteria"]["drawbar_pull_trend"]
                for _ in range(3)]
        p = pooled_trend(runs)
        hits += p["ci95"][0] <= true <= p["ci95"][1]
    rate = 0.954
    assert abs(hits / 300 - rate) <= 3 * math.sqrt(rate * (1 - rate) / 300)


def test_seeds_show_steady_what_one_run_rarely_can_and_a_drift_stays_unsteady():
    """A noisy steady drawbar pull (4 % of the load in noise, lag-1 correlation 0.9, 0.6 m
    windows).  Measured over 100 replicated points of six seeds each (other seeds): one run is
    shown steady in 0.335 of the 600 runs, the six pooled in all 100 points, and the same runs
    with the drawbar pull rising by 5 % of the load per 0.1 m (threshold 2 %) in none.  Here
    over 30 points: single runs at most 0.335 + 3 binomial standard deviations of 180 runs
    (0.44), pooled at least 0.9, drifting at most 0.05."""
    rng = np.random.default_rng(5)
    single = pooled = drifting = 0
    for _ in range(30):
        runs = [_summary(_history(rng, dp_sigma=0.04, rho=0.9)) for _ in range(6)]
        single += sum(s["steadiness"]["criteria"]["drawbar_pull_trend"]["ok"] for s in runs)
        rep = replicate(runs)
        pooled += rep["steady"]
        drift = replicate([_summary(_history(rng, dp_slope=5.0 * LOAD, dp_sigma=0.04, rho=0.9)) for _ in range(6)])
        drifting += drift["steady"]
    assert single / 180 <= 0.44 and pooled / 30 >= 0.9 and drifting / 30 <= 0.05
    assert rep["criteria"]["drawbar_pull_trend"]["threshold"] == FORCE_TREND * LOAD
    assert rep["tractive_force_N"]["n"] == 6 and rep["runs"] == 6
    means = [s["steady"]["tractive_force_N"]["mean"] for s in runs]
    assert rep["tractive_force_N"]["mean"] == pytest.approx(np.mean(means), rel=1e-12)


def test_one_run_with_a_short_window_keeps_the_point_unsteady():
    """The window criteria hold in every run or the point is not steady: one of three runs with
    a contact length of 0.35 m (0.6 m window < 2 contact lengths)."""
    rng = np.random.default_rng(4)
    runs = [_summary(_history(rng)) for _ in range(2)] + [_summary(_history(rng), contact=0.35)]
    rep = replicate(runs)
    assert not rep["criteria"]["window_travel"]["ok"] and not rep["steady"]
    assert replicate(runs[:2])["steady"]


def test_a_sweep_over_seeds_writes_replicates_and_plots_the_seed_means(tmp_path):
    """sweep.csv's finished runs of slip x seed -> replicates.csv: one row per slip with the
    seeds' mean, sd and t interval, the pooled trends and flag; the DP plot draws the means."""
    from types import SimpleNamespace

    from rutlab.rigs.soil_bin.sweep import _replicate_lines, _write, parse_param

    params = [parse_param("slip=0,0.2"), parse_param("run.seed=0,1,2")]
    rng = np.random.default_rng(9)
    combos, rows, means = [], {}, {}
    for slip in (0.0, 0.2):
        for seed in (0, 1, 2):
            name = f"slip={slip:g}_seed={seed}"
            run = tmp_path / name
            run.mkdir()
            summary = _summary(_history(rng))
            (run / "summary.json").write_text(json.dumps(summary))
            combos.append(SimpleNamespace(name=name))
            rows[name] = {"name": name, "test.slip": slip, "run.seed": seed, "status": "finished",
                          "run_dir": str(run), "steady": summary["steadiness"]["steady"],
                          **{k: v["mean"] for k, v in summary["steady"].items()}}
            means.setdefault(slip, []).append(summary["steady"]["tractive_force_N"]["mean"])
    _write(tmp_path, params, combos, rows)
    with (tmp_path / "replicates.csv").open() as fh:
        rep = list(csv.DictReader(fh))
    assert [float(r["test.slip"]) for r in rep] == [0.0, 0.2]
    for r in rep:
        m = across_seeds(means[float(r["test.slip"])])
        assert r["seeds"] == "0;1;2" and r["runs"] == "3"
        assert float(r["tractive_force_N"]) == m["mean"] and float(r["tractive_force_N_ci95"]) == m["ci95"]
        assert float(r["tractive_force_N_sd"]) == m["sd"]
        assert r["steady"] in ("True", "False") and r["drawbar_pull_trend_ok"] in ("True", "False")
    assert (tmp_path / "plots" / "dp_slip.png").exists()
    lines = _replicate_lines(tmp_path / "replicates.csv", params[:1])
    m = across_seeds(means[0.2])
    assert lines[1].startswith(f"  slip=0.2: 3 seeds, drawbar pull {m['mean']:.4g} +- {m['ci95']:.3g} N, sinkage ")
