"""Traction ratios of the soil-bin summary (rutlab.rigs.soil_bin.tire_test.traction_ratios)
against closed forms on constructed histories.

Definitions (ASAE/ASABE D497, Brixius 1987; Wong, Theory of Ground Vehicles, 4th ed. 2008):
NTR = DP / W, GTR = T / (R W), MRR = GTR - NTR, TE = DP v / (T omega); at constant v and omega
with s = 1 - v / (omega R), TE = (NTR / GTR)(1 - s) exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.tire_test import traction_ratios


def _history(n: int = 400, dp=3000.0, fz=10000.0, torque=1500.0, v=1.0, omega=2.5, rng=None):
    """A history over 1 m of travel at v; constant signals, or with zero-mean noise where rng."""
    t = np.linspace(0.0, 1.0 / v, n)
    noise = (lambda s: rng.normal(0.0, s, n)) if rng is not None else (lambda s: np.zeros(n))
    return {"time_s": t, "rim_x_m": v * t, "rim_vx_m_s": np.full(n, v), "spin_rad_s": np.full(n, omega),
            "vertical_force_N": fz + noise(300.0), "tractive_force_N": dp + noise(800.0),
            "torque_Nm": torque + noise(200.0)}


def test_ratios_of_a_steady_drive_are_the_closed_forms():
    sc = scenario_from_dict({"test": {"steady_window": 0.5, "reference_radius": 0.5, "slip": 0.2}})
    r = traction_ratios(sc, _history())
    # DP 3,000 N, W 10,000 N, T 1,500 N m, R 0.5 m: NTR 0.3, GTR 0.3, MRR 0
    assert r["net_traction_ratio"] == pytest.approx(0.3, rel=1e-12)
    assert r["gross_traction_ratio"] == pytest.approx(0.3, rel=1e-12)
    assert r["motion_resistance_ratio"] == pytest.approx(0.0, abs=1e-12)
    # v = 1 m/s, omega = 2.5 rad/s, R = 0.5 m: s = 1 - 1 / 1.25 = 0.2, TE = (0.3 / 0.3) (1 - 0.2)
    assert r["tractive_efficiency"] == pytest.approx(0.8, rel=1e-12)
    assert r["radius_m"] == 0.5 and r["load_N"] == pytest.approx(10000.0)


def test_the_window_alone_counts_and_the_powers_are_row_means():
    """Rows before the steady window (the last 0.5 m) do not count; TE is the ratio of the mean
    powers, so with uncorrelated noise on DP and T it stays (NTR / GTR)(1 - s) of the means."""
    sc = scenario_from_dict({"test": {"steady_window": 0.5, "reference_radius": 0.5}})
    h = _history(rng=np.random.default_rng(3))
    first = h["time_s"] < 0.5
    for k in ("tractive_force_N", "torque_Nm", "vertical_force_N"):
        h[k][first] = -1e6                            # would wreck every ratio if it counted
    r = traction_ratios(sc, h)
    win = ~first
    dp, w, tq = (h[k][win].mean() for k in ("tractive_force_N", "vertical_force_N", "torque_Nm"))
    assert r["net_traction_ratio"] == pytest.approx(dp / w, rel=1e-12)
    assert r["gross_traction_ratio"] == pytest.approx(tq / (0.5 * w), rel=1e-12)
    assert r["tractive_efficiency"] == pytest.approx(dp * 1.0 / (tq * 2.5), rel=1e-12)


def test_a_towed_wheel_has_no_efficiency():
    """Zero or negative input power (a towed wheel, T omega <= 0): TE is undefined (None), and
    the motion resistance ratio is then -NTR + GTR with the towing force's sign kept."""
    sc = scenario_from_dict({"test": {"steady_window": 0.5, "reference_radius": 0.5, "slip": 0.0}})
    r = traction_ratios(sc, _history(dp=-500.0, torque=-20.0, omega=2.0))
    assert r["tractive_efficiency"] is None
    assert r["net_traction_ratio"] == pytest.approx(-0.05)
    assert r["motion_resistance_ratio"] == pytest.approx(-20.0 / 5000.0 + 0.05)
