"""Tire test (issue 3 part 5): inflation to 0.35 MPa and pressing onto a rigid flat ground to
10,163 N (seed paper protocol, paper-data.md §2), coarse mesh, rutlab.rigs.flat_ground.rig.inflate_and_load.

Reference values and where they come from
* Equilibrium and hourglass limits: verification.md §5.3 (E_hg/E_int < 10 % hard limit; LS-DYNA
  rule of thumb) and §5.7 (energy balance drift < 1-2 %).
* Static equilibrium of the loaded tire: the ground reaction equals the force transmitted to the
  rigid rim (Newton; the net follower pressure on the closed cavity is zero).
* Vertical stiffness.  The converged figure is the built-in tire's own at 10,050 elements:
  secant stiffness at 10,163 N 428-438 kN/m (FE issue; measured again on 2026-12-24 with this
  protocol: 436.9 kN/m, deflection 23.26 mm).  Mesh study, same protocol (docs/fem-api.md):
  24 x 2 x 2 (this test, 1,680 elements) 475.5 kN/m (+8.8 %), for_element_count(2500) (2,520,
  the scenarios' tire) 506.3 (+15.9 %), 36 x 4 x 2 (3,240) 530.3 (+21.4 %), 10,050: 436.9.  The
  coarser meshes are stiffer and not monotone in the count (the section and the round are
  refined together), so the physical band is the largest measured mesh deviation, +-25 %
  (MESH_BAND) around 437 kN/m; since the FE run is deterministic, the regression band is 2 % of
  this mesh's own value (COARSE_STIFFNESS).  For comparison, published stiffnesses of
  37x12.5R16.5 (HMMWV) tires (Chrono vehicle models, projectchrono/chrono data/vehicle/hmmwv/tire):
  Pac89 326 kN/m, TMeasy 411 kN/m, Pac02 442 kN/m, at an unstated pressure (HMMWV service
  pressures 0.14-0.2 MPa, the paper's 0.35 MPa is higher).

Run time: one shared run (~17 s on one core; 85 s before the cord layers got their
eigenvalue-bound step).  Numba runs on one thread here: results do not
depend on the thread count (deterministic gathers), and the suite runs under pytest-xdist -n 2 on
two cores, where two threads per process would oversubscribe the machine.
"""

from dataclasses import replace

import numba
import numpy as np
import pytest

from rutlab.fem.tire import TireParameters
from rutlab.rigs.flat_ground.rig import inflate_and_load

pytestmark = pytest.mark.xdist_group("flat_ground")     # one worker builds the module fixture once

FINE_STIFFNESS = 437e3
"""Secant vertical stiffness (N/m) of the built-in tire at 10,050 elements (module docstring)."""
MESH_BAND = 0.25
"""Largest measured deviation of a coarser mesh from FINE_STIFFNESS (+21.4 %), rounded up."""
COARSE_STIFFNESS = 475.47e3
"""This test's mesh, measured on 2026-12-24 (regression value)."""

COARSE = TireParameters(circumferential_elements=24, crown_elements=2, shoulder_elements=2,
                        lower_sidewall_elements=2, bead_elements=1, rubber_layers=2)


@pytest.fixture(scope="module")
def result():
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return inflate_and_load(COARSE, hold_time=0.004, load_speed=0.5, acceleration_time=0.004,
                                overshoot=1.05, final_hold=0.010, mass_scaling_time_step=5.5e-6)
    finally:
        numba.set_num_threads(threads)


@pytest.mark.slow
def test_inflation_equilibrium(result):
    s = result["summary"]
    print({k: s[k] for k in ("crown_growth", "crown_growth_change_last_half_hold", "section_width_inflated",
                             "hourglass_ratio_inflated", "inflated_kinetic", "inflated_internal", "mass_scaling")})
    # radial growth of the crown: outward, a few mm (reported), and converged in the hold
    assert 0.0 < s["crown_growth"] < 0.02
    assert abs(s["crown_growth_change_last_half_hold"]) < 0.05 * s["crown_growth"]
    # at rest: kinetic energy negligible against the stored energy
    assert s["inflated_kinetic"] < 1e-3 * s["inflated_internal"]
    # hourglass energy below the hard limit and not growing during the hold
    assert s["hourglass_ratio_inflated"] < 0.10
    assert s["hourglass_ratio_inflated"] < 1.05 * s["hourglass_ratio_end_of_ramp"]
    assert s["energy_balance_error"] < 0.01
    # the added (selective) mass is reported
    assert s["mass_scaling"]["added_mass_percent"] > 0.0


@pytest.mark.slow
def test_load_deflection(result):
    s = result["summary"]
    print({k: s[k] for k in ("deflection_at_target", "deflection_at_target_ground_force", "secant_stiffness",
                             "tangent_stiffness", "settled", "ramp_rim_force_at_settled_deflection",
                             "patch_settled", "steps", "wall_s")})
    settled = s["settled"]
    assert settled["vertical_force"] > s["target_load"]
    # static equilibrium: ground reaction = force on the rim (settled hold)
    assert abs(settled["rim_force"] - settled["vertical_force"]) < 0.03 * settled["vertical_force"]
    # the ramp is quasi-static: its rim force at the final deflection matches the settled value
    assert abs(s["ramp_rim_force_at_settled_deflection"] - settled["rim_force"]) < 0.05 * settled["rim_force"]
    # load-deflection curve: monotone (smoothed) and passing the target load
    c = result["curve"]
    f = np.convolve(c["rim_force"], np.ones(9) / 9, mode="valid")
    assert np.all(np.diff(f[::8]) > -0.02 * s["target_load"])
    # vertical stiffness (secant at 10,163 N) against the converged figure, FINE_STIFFNESS, with
    # the mesh band MESH_BAND (physical), and against this mesh's own value (regression)
    assert abs(s["secant_stiffness"] / FINE_STIFFNESS - 1.0) < MESH_BAND
    assert s["secant_stiffness"] == pytest.approx(COARSE_STIFFNESS, rel=0.02)
    # contact patch: mean pressure of the order of the inflation pressure (membrane limit p)
    patch = s["patch_settled"]
    assert 0.2 * 0.35e6 < patch["mean_pressure"] < 2.0 * 0.35e6
    assert patch["width"] < COARSE.section_width


# Lugged tread (issue 19 §1): the coarse tire with 12 lugs 15 mm high, one element (15 deg, 117 mm)
# wide, every other element column (land ratio 1/2), rutlab.fem.tire.lugs.
LUGGED = replace(COARSE, lug_count=12, lug_width=0.10, lug_height=0.015)


@pytest.fixture(scope="module")
def lugged():
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        return inflate_and_load(LUGGED, hold_time=0.004, load_speed=0.5, acceleration_time=0.004,
                                overshoot=1.05, final_hold=0.010, mass_scaling_time_step=5.5e-6)
    finally:
        numba.set_num_threads(threads)


@pytest.mark.slow
def test_lugged_tire_carries_the_load_like_the_smooth_one(result, lugged):
    """The lugged tire inflates and carries the load on rigid ground; its secant stiffness at
    10,163 N is the smooth tire's within [0.7, 1.3] x.

    Expectation, set before the run: the vertical stiffness of an inflated tire is set by the
    pressure and the carcass (membrane and sidewall), which the lugs do not change.  The lugs add
    (a) a series spring of the lug rubber in contact: one or two lugs of about 0.117 x 0.2 m,
    15 mm high, E = 3 mu = 4.5 MPa, k >= E A / h = 7.5 MN/m unconfined (and several times that for
    a bonded, nearly incompressible block, shape factor about 2.5), against the tire's 0.4-0.7 MN/m:
    under 10 % softer; (b) a stiffer tread band under each lug and bridging of the carcass between
    lugs, of either sign, a few per cent; (c) 15 mm more radius (3 %).  So 0.85-1.1 x is expected;
    the band is wider because on this 24-element mesh the patch holds only one or two lugs (which
    ones is set by the mesh, not by physics)."""
    s, ref = lugged["summary"], result["summary"]
    settled = s["settled"]
    print({"lugged": s["secant_stiffness"], "smooth": ref["secant_stiffness"], "ratio":
           s["secant_stiffness"] / ref["secant_stiffness"], "settled": settled, "patch": s["patch_settled"],
           "crown_growth": (s["crown_growth"], ref["crown_growth"]), "wall_s": s["wall_s"]})
    # inflated at rest, growth close to the smooth tire's (the lugs sit on the belt)
    assert 0.0 < s["crown_growth"] < 0.02 and s["inflated_kinetic"] < 1e-3 * s["inflated_internal"]
    assert s["hourglass_ratio_inflated"] < 0.10 and s["energy_balance_error"] < 0.01
    # carries the load: settled ground reaction above the target and equal to the rim force
    assert settled["vertical_force"] > s["target_load"]
    assert abs(settled["rim_force"] - settled["vertical_force"]) < 0.03 * settled["vertical_force"]
    assert 0.7 < s["secant_stiffness"] / ref["secant_stiffness"] < 1.3
    # the load goes through the lugs: the patch is their tops (and edges), a smaller area than the smooth tire's
    assert s["patch_settled"]["area"] < ref["patch_settled"]["area"]
