"""verification.md 6.4 on a slip sweep of the soil-bin test: drawbar pull negative at zero slip
(motion resistance) and rising with slip, torque rising with slip, sinkage rising with slip
(slip sinkage).  Reference: Wong & Reece (1967) and verification.md 6.4's quadrature of the
rigid driven wheel on LETE sand (DP/W -0.083 at s = 0, +0.304 at s = 0.4; torque 13 -> 133 N m;
sinkage 10.3 -> 11.2 mm): a trend check, not a level check, on coarse gravel.

The case is the small case of test_soil_bin_run.py (1,500-element tire, 16-20 mm gravel, 0.2 m
of travel) with the built-in gravel's rolling friction 0.45 (without it the bodies of revolution
roll under the tread and the tire digs in: docs/soil-bin.md §4), swept over slip 0 and 0.4 by
``rutlab sweep`` on two workers.  Outcomes of granular runs differ between machines within their
seed scatter, so every assertion is a difference between the two slips with a margin of at
least three standard deviations of that difference over the seeds of :data:`TREND_SEEDS`.
"""

import csv

import numpy as np
import pytest

from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.sweep import parse_param, run_sweep

CASE = {
    "run": {"name": "trend", "output_interval": 2.5e-3, "vtk_interval": 0.0, "checkpoint_interval": 0.05,
            "progress": False},
    "gravel": {"radius_min": 0.016, "radius_max": 0.020, "rolling_friction": 0.45},
    "bin": {"length": 0.8, "width": 0.48},
    "bed": {"height": 0.15, "rest_energy": 5e-4, "deposition_friction": 0.1},
    "tire": {"elements": 1500, "mass_scaling_time_step": 5.5e-6},
    "test": {"velocity": 1.0, "slip": 0.2, "travel": 0.2, "vertical_damping": 3000.0, "steady_window": 0.08,
             "end_clearance": 0.05},
}
LOAD = 10163.0
"""The built-in load, N (the case's test.load default)."""
TREND_SEEDS = {                                    # seeds 0, 1, 3
    "dp_slip0_N": [-22.4, -542.9, -202.7],
    "dp_slip04_N": [2995.2, 4616.7, 3844.9],
    "torque_slip0_Nm": [44.6, -206.4, -106.9],
    "torque_slip04_Nm": [1355.4, 1937.6, 1642.1],
    "sinkage_slip0_mm": [20.8, 17.9, 15.5],
    "sinkage_slip04_mm": [22.1, 17.4, 19.7],
}
"""Window means of this case at slip 0 and 0.4 (2026-12-24, this machine, one run per seed and
slip).  Differences 0.4 - 0: drawbar pull 3,018 / 5,160 / 4,048 N (mean 4,075, std 1,071),
torque 1,311 / 2,144 / 1,749 N m (mean 1,735, std 417), sinkage +1.3 / -0.5 / +4.2 mm (mean
+1.7, std 2.4: slip sinkage is not resolved by a 0.08 m window, so it is not asserted)."""


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("trend") / "trend"
    run_sweep(scenario_from_dict(CASE), [parse_param("slip=0,0.4")], out, workers=2, report=lambda line: None)
    with (out / "sweep.csv").open() as fh:
        return {float(r["test.slip"]): r for r in csv.DictReader(fh)}


@pytest.mark.slow
@pytest.mark.xdist_group("slip_trends")
def test_drawbar_pull_and_torque_rise_with_slip(sweep):
    """Bounds (fractions of the load W): the rise of the drawbar pull from slip 0 to 0.4 above
    0.08 W (measured mean - 3 std: 0.085 W), the drawbar pull at 0.4 above 0.1 W (mean - 3 std:
    0.136 W; verification.md 6.4 expects DP/W to saturate at 0.3-0.6 on dry granular soil:
    measured 0.29-0.45), the torque's rise above 450 N m (mean - 3 std: 484 N m).  At zero slip
    the drawbar pull was negative on every seed (-0.002 to -0.053 W, the motion resistance), but
    its seed scatter (std 0.026 W) does not allow asserting the sign with a 3-std margin: the
    bound is the no-traction one, DP(0) under 0.06 W (mean + 3 std: 0.053 W)."""
    low, high = sweep[0.0], sweep[0.4]
    assert low["status"] == high["status"] == "finished"
    dp0, dp4 = float(low["tractive_force_N"]), float(high["tractive_force_N"])
    t0, t4 = float(low["torque_Nm"]), float(high["torque_Nm"])
    assert dp4 - dp0 > 0.08 * LOAD, (dp0, dp4)
    assert dp4 > 0.1 * LOAD, dp4
    assert dp0 < 0.06 * LOAD, dp0
    assert t4 - t0 > 450.0, (t0, t4)
    # the vertical balance holds at both slips (the load is carried by the gravel)
    for row in (low, high):
        assert abs(float(row["vertical_force_N"]) / LOAD - 1.0) < 0.05


def test_the_margins_are_three_standard_deviations_of_the_seeds():
    """The bounds above against TREND_SEEDS: each lies beyond mean -+ 3 std of its quantity."""
    m = {k: np.array(v) for k, v in TREND_SEEDS.items()}
    rise = m["dp_slip04_N"] - m["dp_slip0_N"]
    assert rise.mean() - 3 * rise.std(ddof=1) > 0.08 * LOAD
    assert m["dp_slip04_N"].mean() - 3 * m["dp_slip04_N"].std(ddof=1) > 0.1 * LOAD
    assert m["dp_slip0_N"].mean() + 3 * m["dp_slip0_N"].std(ddof=1) < 0.06 * LOAD
    torque = m["torque_slip04_Nm"] - m["torque_slip0_Nm"]
    assert torque.mean() - 3 * torque.std(ddof=1) > 450.0
