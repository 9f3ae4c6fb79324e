"""The steadiness report of a soil-bin run (rutlab.rigs.soil_bin.steadiness) on synthetic
histories whose trends are known: a drifting one, a steady one, a short window; the trend's
and the window mean's confidence intervals against their nominal coverage on correlated noise."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import ar1 as _ar1

from rutlab.rigs.soil_bin.steadiness import (FORCE_TREND, SINKAGE_TREND, contact_length, failed, mean_interval,
                                             steadiness, trend)

LOAD = 10163.0


def _history(rng, sink_slope=0.0, fz_slope=0.0, dp_slope=0.0, n=120, travel=0.6, rho=0.5):
    """Rows every 5 mm of travel, 1 m/s; sinkage 40 mm + slope x + 0.5 mm noise, forces
    LOAD (vertical) and 500 N (drawbar pull) + slopes + 1 % of the load noise."""
    x = 0.2 + np.linspace(0.0, travel, n)
    return {"time_s": x - 0.2, "rim_x_m": x,
            "sinkage_m": 0.04 + sink_slope * (x - x[0]) + _ar1(rng, n, 5e-4, rho),
            "vertical_force_N": LOAD + fz_slope * (x - x[0]) + _ar1(rng, n, 0.01 * LOAD, rho),
            "tractive_force_N": 500.0 + dp_slope * (x - x[0]) + _ar1(rng, n, 0.01 * LOAD, rho)}


def test_exact_line_gives_its_slope_with_a_vanishing_interval():
    x = np.linspace(0.0, 1.0, 50)
    t = trend(x, 3.0 - 0.25 * x)
    assert t["slope"] == pytest.approx(-0.25, rel=1e-12) and t["half_width"] < 1e-12


@pytest.mark.parametrize("rho, rate", [(0.0, 0.956), (0.6, 0.927)])
def test_interval_covers_the_true_slope_at_its_nominal_rate(rho, rate):
    """Over 400 seeds of a known line plus AR(1) noise (lag-1 correlation 0 and 0.6, 60 rows),
    the 95 % interval holds the true slope at the rate measured over 1000 other seeds (0.956
    and 0.927, the batch-means fit of rutlab.rigs.soil_bin.steadiness: the AR(1) correction is a
    large-sample one, slightly liberal for correlated short windows), within 3 binomial standard
    deviations of 400 draws (about 1.3 %)."""
    rng = np.random.default_rng(1)
    x = np.linspace(0.0, 0.3, 60)
    hits = 0
    for _ in range(400):
        y = 1.0 + 0.2 * x + _ar1(rng, x.size, 0.01, rho)
        t = trend(x, y)
        hits += abs(t["slope"] - 0.2) <= t["half_width"]
    assert abs(hits / 400 - rate) <= 3 * np.sqrt(rate * (1 - rate) / 400)


def _moving_average(rng, n, width, sigma):
    """Noise smooth over ``width`` rows and uncorrelated beyond: the mean of ``width``
    consecutive white-noise values of standard deviation sigma sqrt(width)."""
    e = rng.normal(0.0, sigma * np.sqrt(width), n + width - 1)
    return np.convolve(e, np.ones(width) / width, mode="valid")


def test_smooth_rows_get_the_interval_of_their_correlation_length():
    """Rows smooth over 40 of 480 (lag-1 correlation 0.975, none beyond 40 rows: the shape of a
    soil-bin history, smooth over milliseconds and decorrelated over about 0.1 m of travel).  The
    AR(1) model fitted to the rows extrapolates a much longer correlation; the batch means do not:
    the interval holds the true slope at the rate measured over 1000 other seeds (0.943), within
    3 binomial standard deviations of 400 draws, with blocks of 32 or more rows, and it is
    narrower than the AR(1)-on-rows interval (the one of blocks of one row) on average."""
    from rutlab.rigs.soil_bin.steadiness import _line_fit

    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 2.4, 480)
    hits, narrower = 0, []
    for _ in range(400):
        y = 1.0 + 0.2 * x + _moving_average(rng, x.size, 40, 0.01)
        t = trend(x, y)
        hits += abs(t["slope"] - 0.2) <= t["half_width"]
        assert t["block"] >= 32
        narrower.append(t["half_width"] / _line_fit(x, y, 0.95)["half_width"])
    assert abs(hits / 400 - 0.943) <= 3 * np.sqrt(0.943 * 0.057 / 400)
    assert np.median(narrower) < 0.8


def test_drifting_sinkage_is_not_steady_and_says_why():
    """5 mm of sinkage per 0.1 m of travel (2.5 x the 2 mm threshold): sinkage_trend fails with
    its value near 5 mm, the force trends (zero here) hold."""
    report = steadiness(_history(np.random.default_rng(2), sink_slope=0.05), (0.0, 1.0), LOAD, 0.2)
    c = report["criteria"]
    assert not report["steady"] and not c["sinkage_trend"]["ok"]
    assert c["sinkage_trend"]["ci95"][0] <= 0.005 <= c["sinkage_trend"]["ci95"][1]
    assert c["sinkage_trend"]["threshold"] == SINKAGE_TREND
    assert c["window_travel"]["ok"] and c["vertical_force_trend"]["ok"] and c["drawbar_pull_trend"]["ok"]
    assert any(line.startswith("sinkage_trend") for line in failed(report))


def test_drifting_drawbar_pull_is_not_steady():
    """The drawbar pull rising by 5 % of the load per 0.1 m (threshold 2 %)."""
    report = steadiness(_history(np.random.default_rng(3), dp_slope=0.5 * LOAD), (0.0, 1.0), LOAD, 0.2)
    assert not report["steady"] and not report["criteria"]["drawbar_pull_trend"]["ok"]
    assert report["criteria"]["drawbar_pull_trend"]["threshold"] == FORCE_TREND * LOAD


def test_steady_history_is_steady():
    report = steadiness(_history(np.random.default_rng(4)), (0.0, 1.0), LOAD, 0.2)
    assert report["steady"], failed(report)


def test_window_shorter_than_two_contact_lengths_is_not_steady():
    """0.6 m of window against a 0.35 m contact length: 2 x 0.35 = 0.7 m needed."""
    report = steadiness(_history(np.random.default_rng(4)), (0.0, 1.0), LOAD, 0.35)
    assert not report["steady"] and not report["criteria"]["window_travel"]["ok"]
    assert report["criteria"]["window_travel"]["threshold"] == pytest.approx(0.7)


def test_contact_length_is_the_extent_of_the_loaded_contacts():
    points = np.array([[0.10, 0, 0], [0.31, 0, 0], [0.2, 0, 0], [0.9, 0, 0]])
    forces = np.array([[0, 0, 1.0], [0, 0, 2.0], [1.0, 0, 0], [0, 0, 0]])   # the last carries nothing
    assert contact_length(points, forces) == pytest.approx(0.21)
    assert contact_length(points[:1], forces[:1]) == 0.0


def test_a_run_until_steady_waits_for_a_complete_window_after_the_drive_ramp():
    """``test.until_steady`` ends a run only once its last ``steady_window`` m of travel all lie
    after the drive ramp (rutlab.rigs.soil_bin.steadiness.window_complete) and are steady."""
    from rutlab.rigs.soil_bin.steadiness import window_complete

    h = _history(np.random.default_rng(0))          # 0.6 m of travel from t = 0, x from 0.2 m
    assert window_complete(h, 0.5, drive_end=0.0) and window_complete(h, 0.6, drive_end=0.0)
    assert not window_complete(h, 0.61, drive_end=0.0)
    assert not window_complete(h, 0.5, drive_end=0.2)          # only 0.4 m after the ramp
    assert not window_complete({"time_s": [0.0, 0.1], "rim_x_m": [0.0, 0.1]}, 0.05, drive_end=0.2)


def test_window_needs_one_contact_length_of_travel_after_the_drive_ramp():
    """Lead-in (issue 16: a run until steady passed with its window 7 mm after the drive ramp):
    with the drive ramp ending at t = 0 (x = 0.2 m) and a 0.2 m contact length the window must
    start at least 0.2 m further on.  The same steady history, windows from x = 0.3 and 0.45 m."""
    h = _history(np.random.default_rng(4))                     # x = 0.2 + t, t from 0 to 0.6 s
    short = steadiness(h, (0.1, 0.6), LOAD, 0.2, drive_end=0.0)
    c = short["criteria"]["lead_in_travel"]
    assert not short["steady"] and not c["ok"]
    assert c["value"] == pytest.approx(0.1) and c["threshold"] == pytest.approx(0.2)
    assert any(line.startswith("lead_in_travel: the window starts 0.1 m after") for line in failed(short))
    long = steadiness(h, (0.25, 0.6), LOAD, 0.2, drive_end=0.0)
    assert long["criteria"]["lead_in_travel"]["ok"] and long["criteria"]["lead_in_travel"]["value"] == pytest.approx(0.25)
    assert "lead_in_travel" not in steadiness(h, (0.0, 0.6), LOAD, 0.2)["criteria"]   # no drive ramp given


def test_window_mean_of_a_constant_is_exact():
    m = mean_interval(np.full(50, 2.5))
    assert m["mean"] == 2.5 and m["half_width"] == 0.0


def test_white_noise_mean_interval_is_the_t_interval():
    """Uncorrelated rows: no blocks are formed and the half-width is the textbook t interval
    t_{0.975, n-1} s / sqrt(n) (Student), up to the small-sample AR(1) inflation of a lag-1
    estimate near zero (Kendall's bias term (1 + 3 rho) / n, about 1 % here)."""
    from scipy import stats

    y = np.random.default_rng(3).normal(0.0, 1.0, 400)
    m = mean_interval(y)
    textbook = stats.t.ppf(0.975, 399) * y.std(ddof=1) / np.sqrt(400)
    assert m["block"] == 1 and m["mean"] == pytest.approx(y.mean(), rel=1e-12)
    assert m["half_width"] == pytest.approx(textbook, rel=0.05)


@pytest.mark.parametrize("noise, rate, block", [
    (lambda rng: _ar1(rng, 120, 1.0, 0.6), 0.935, 2),
    (lambda rng: _moving_average(rng, 480, 40, 1.0), 0.945, 32),
])
def test_window_mean_interval_covers_the_true_mean_at_its_nominal_rate(noise, rate, block):
    """Over 400 seeds of a known mean plus correlated noise (AR(1) at rho 0.6 on 120 rows; rows
    smooth over 40 of 480, the shape of a soil-bin history), the 95 % interval of the window mean
    holds the true mean at the rate measured over 1000 other seeds (0.935 and 0.945), within 3
    binomial standard deviations of 400 draws, on batch means of at least ``block`` rows.  The
    row standard deviation would not do: it does not shrink with the window length."""
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(400):
        m = mean_interval(5.0 + noise(rng))
        hits += abs(m["mean"] - 5.0) <= m["half_width"]
        assert m["block"] >= block
    assert abs(hits / 400 - rate) <= 3 * np.sqrt(rate * (1 - rate) / 400)


def test_a_window_of_one_or_two_correlation_lengths_has_no_finite_mean_interval():
    """Rows smooth over 40 of 60 (the suite's small case: a 0.08 m window against a correlation
    length of about 0.1 m of travel): fewer than MIN_EFFECTIVE_SAMPLES effective samples, so the
    interval of the mean is unknown (infinite, null in summary.json), not a number tens of times
    the rows' standard deviation."""
    from rutlab.rigs.soil_bin.steadiness import MIN_EFFECTIVE_SAMPLES

    m = mean_interval(5.0 + _moving_average(np.random.default_rng(5), 60, 40, 1.0))
    assert m["n_eff"] < MIN_EFFECTIVE_SAMPLES and m["half_width"] == np.inf
