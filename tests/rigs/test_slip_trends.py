"""verification.md 6.4 on a slip sweep of the soil-bin test: drawbar pull negative at zero slip
(motion resistance) and rising with slip, torque rising with slip, sinkage rising with slip
(slip sinkage).  Reference: Wong & Reece (1967) and verification.md 6.4's quadrature of the
rigid driven wheel on LETE sand (DP/W -0.083 at s = 0, +0.304 at s = 0.4; torque 13 -> 133 N m;
sinkage 10.3 -> 11.2 mm): a trend check, not a level check, on coarse gravel.

The case is the small case of test_soil_bin_run.py (:mod:`small_case`: 1,500-element tire,
16-20 mm gravel with the built-in gravel's rolling friction 0.45, 0.2 m of travel), on that
run's bed (the modules share an xdist worker), swept over slip 0 and 0.4 by ``rutlab sweep`` on
two workers.  Outcomes of granular runs differ between machines within their
seed scatter, so every assertion is a difference between the two slips with a margin of at
least three standard deviations of that difference over the seeds of :data:`TREND_SEEDS`.
"""

import csv

import numpy as np
import pytest
from small_case import CASE, GROUP

from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.sweep import parse_param, run_sweep

LOAD = 10163.0
"""The built-in load, N (the case's test.load default)."""
TREND_SEEDS = {                                    # seeds 0, 1, 2, 3
    "dp_slip0_N": [-8.3, -621.9, -572.2, -244.6],
    "dp_slip04_N": [2720.9, 5120.5, 5540.4, 4919.1],
    "torque_slip0_Nm": [57.2, -214.4, -163.2, -119.6],
    "torque_slip04_Nm": [1354.0, 2085.6, 2331.2, 1981.7],
    "sinkage_slip0_mm": [20.8, 17.7, 18.9, 15.6],
    "sinkage_slip04_mm": [21.5, 15.6, 19.7, 15.2],
}
"""Window means of this case at slip 0 and 0.4 (2026-12-24, internal tire damping, this machine,
one run per seed and slip, each on the small case's bed of its seed).  Differences 0.4 - 0:
drawbar pull 2,729 / 5,742 / 6,113 / 5,164 N (mean 4,937, std 1,523), torque 1,297 / 2,300 /
2,494 / 2,101 N m (mean 2,048, std 526), sinkage +0.7 / -2.1 / +0.8 / -0.4 mm (mean -0.3, std
1.3: slip sinkage is not resolved by a 0.08 m window, so it is not asserted)."""


@pytest.fixture(scope="module")
def sweep(small_case_run, tmp_path_factory):
    """Slip 0 and 0.4 on the small case's bed, its history rows only (no VTK)."""
    case = {k: dict(v) for k, v in CASE.items()}
    case["run"].update(name="trend", vtk_interval=0.0)
    case["bed"]["file"] = str(small_case_run[2] / "bed.h5")
    out = tmp_path_factory.mktemp("trend") / "trend"
    run_sweep(scenario_from_dict(case), [parse_param("slip=0,0.4")], out, workers=2, report=lambda line: None)
    with (out / "sweep.csv").open() as fh:
        return {float(r["test.slip"]): r for r in csv.DictReader(fh)}


@pytest.mark.slow
@pytest.mark.xdist_group(GROUP)
def test_drawbar_pull_and_torque_rise_with_slip(sweep):
    """Bounds (fractions of the load W): the rise of the drawbar pull from slip 0 to 0.4 above
    0.035 W (measured mean - 3 std: 0.036 W), the drawbar pull at 0.4 above 0.075 W (mean - 3 std:
    0.077 W; verification.md 6.4 expects DP/W to saturate at 0.3-0.6 on dry granular soil:
    measured 0.27-0.55), the torque's rise above 450 N m (mean - 3 std: 470 N m).  At zero slip
    the drawbar pull was negative on every seed (-0.001 to -0.061 W, the motion resistance), but
    its seed scatter (std 0.028 W) does not allow asserting the sign with a 3-std margin: the
    bound is the no-traction one, DP(0) under 0.06 W (mean + 3 std: 0.050 W)."""
    low, high = sweep[0.0], sweep[0.4]
    assert low["status"] == high["status"] == "finished"
    dp0, dp4 = float(low["tractive_force_N"]), float(high["tractive_force_N"])
    t0, t4 = float(low["torque_Nm"]), float(high["torque_Nm"])
    assert dp4 - dp0 > 0.035 * LOAD, (dp0, dp4)
    assert dp4 > 0.075 * LOAD, dp4
    assert dp0 < 0.06 * LOAD, dp0
    assert t4 - t0 > 450.0, (t0, t4)
    # the vertical balance holds at both slips (the load is carried by the gravel)
    for row in (low, high):
        assert abs(float(row["vertical_force_N"]) / LOAD - 1.0) < 0.05


def test_the_margins_are_three_standard_deviations_of_the_seeds():
    """The bounds above against TREND_SEEDS: each lies beyond mean -+ 3 std of its quantity."""
    m = {k: np.array(v) for k, v in TREND_SEEDS.items()}
    rise = m["dp_slip04_N"] - m["dp_slip0_N"]
    assert rise.mean() - 3 * rise.std(ddof=1) > 0.035 * LOAD
    assert m["dp_slip04_N"].mean() - 3 * m["dp_slip04_N"].std(ddof=1) > 0.075 * LOAD
    assert m["dp_slip0_N"].mean() + 3 * m["dp_slip0_N"].std(ddof=1) < 0.06 * LOAD
    torque = m["torque_slip04_Nm"] - m["torque_slip0_Nm"]
    assert torque.mean() - 3 * torque.std(ddof=1) > 450.0
