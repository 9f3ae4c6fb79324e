"""The soil-bin tire test end to end on a small case: every output file, the protocol, and the
steady-state acceptance properties of issue 5.

The case is :mod:`small_case` (the built-in scenario made cheaper, with the built-in gravel's
rolling friction), run once per worker by the ``small_case_run`` fixture.  Reference values: in
a steady state the rim's vertical momentum balance gives vertical reaction = applied load (the
damper force and the rim's acceleration average out); the paper's Fig. 7 shows a rut below the
track and berms beside it.
"""

import csv
import json
import math
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from small_case import CASE, GROUP

from rutlab.core.checkpoint import load_checkpoint
from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.run import run_scenario
from rutlab.rigs.soil_bin.tire_test import HISTORY_COLUMNS

pytestmark = pytest.mark.xdist_group(GROUP)     # one worker computes the small case's run once

DAMPER_SHARE = 0.015
"""Bound on the rig damper's window mean over the load.  Its mean is -c (sinkage rate): over
seeds 0-3 of this case (``run.seed``, 2026-12-24, internal tire damping, rolling friction 0.45)
-0.57, +0.18, +0.30 and +0.06 % of the load (mean -0.01 %, standard deviation 0.39 %; |mean| + 3
standard deviations = 1.2 %): the sinkage no longer drifts, so the damper carries next to
nothing (2.7 % on average without rolling friction, when the tire kept digging in).  The case
keeps the damper: released at 0.04 s (``test.damper_release``, seed 0) the loaded tire bounces
through the window (vertical force 10,790 +- 1,905 N against 10,305 +- 179 N with it)."""

X_MOMENTUM_CHANGE = 20.0
"""Bound (N) on the change of the tire's x momentum over the steady window divided by the
window's duration, the gap between the window means of the drawbar pull and of the terrain's x
force.  Seeds 0-3 of this case (2026-12-24): -4.2, -8.4, -1.4, -1.9 N (mean -4.0 N, standard
deviation 3.2 N; |mean| + 3 standard deviations = 13.6 N)."""


@pytest.fixture(scope="module")
def run(small_case_run):
    return small_case_run


@pytest.mark.slow
def test_run_directory_contract(run):
    scenario, summary, out = run
    for name in ("scenario.toml", "history.csv", "summary.json", "checkpoint.h5", "bed.h5",
                 "plots/vertical_force.png", "plots/tractive_force.png", "plots/sinkage.png",
                 "plots/torque.png", "plots/displacement_map.png", "vtk/run.pvd"):
        assert (out / name).is_file(), name
    # the resolved scenario reads back to the same scenario
    resolved = scenario_from_dict(tomllib.loads((out / "scenario.toml").read_text()))
    assert resolved == scenario
    # history: the documented columns (units in the names), one row per output interval
    rows = list(csv.reader((out / "history.csv").open()))
    assert tuple(rows[0]) == HISTORY_COLUMNS
    data = np.array(rows[1:], dtype=float)
    n = int(math.ceil(scenario.end_time / summary["dt_s"] - 1e-9))
    every = max(1, round(scenario.run.output_interval / summary["dt_s"]))
    assert data.shape == (n // every + (n % every > 0), len(HISTORY_COLUMNS))
    t = data[:, 0]
    assert np.all(np.diff(t) > 0) and math.isclose(t[-1], summary["simulated_s"], rel_tol=1e-12)
    # summary: steady statistics and metadata
    js = json.loads((out / "summary.json").read_text())
    for key in ("vertical_force_N", "tractive_force_N", "torque_Nm", "sinkage_m"):
        assert set(js["steady"][key]) == {"mean", "std", "ci95"}
    for key in ("rutlab_version", "wall_s", "steps", "threads", "dt_s", "fe_substeps", "coupling_scheme",
                "mass_scaling", "bed"):
        assert key in js
    assert js["bed"]["particles"] == js["particles"]
    # ParaView series: particles (part 0) and tire (part 1) at every frame
    pvd = ET.parse(out / "vtk" / "run.pvd").getroot()
    sets = pvd.find("Collection").findall("DataSet")
    assert len(sets) >= 4 and {s.get("part") for s in sets} == {"0", "1"}
    for s in sets:
        assert (out / "vtk" / s.get("file")).is_file()
    # checkpoint: the coupled model and state at the end
    ck = load_checkpoint(out / "checkpoint.h5")
    assert ck["state"].step_count == js["steps"]
    # the tire surface's segment count and the run's segment count are two keys (one key
    # "segments" used to be written twice, and the second hid the first)
    assert js["tire_segments"] == ck["model"].coupling.topology.segment_count > 0
    assert js["run_segments"] == 1


@pytest.mark.slow
def test_overlap_peaks_in_history_and_summary(run):
    """history.csv's overlap peaks (the health checks' deepest overlaps per output interval) lie
    within the bounds the run held to (it finished), are recorded once the tire touches the
    gravel, and summary.json reports their largest, when, and its share of the bound."""
    scenario, summary, out = run
    h = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    tire, gravel = h["tire_overlap_peak"], h["overlap_peak"]
    touching = (h["contacts"] > 0)[1:] & (h["contacts"] > 0)[:-1]      # through the whole interval
    assert touching.sum() > 0.5 * h.size and np.isfinite(tire[1:][touching]).all() and np.isfinite(gravel).all()
    assert np.nanmax(tire) <= scenario.tire.overlap_bound and gravel.max() <= scenario.run.overlap_bound
    peaks = json.loads((out / "summary.json").read_text())["overlap_peaks"]
    for column, bound in (("tire_overlap_peak", scenario.tire.overlap_bound),
                          ("overlap_peak", scenario.run.overlap_bound)):
        p = peaks[column]
        i = int(np.nanargmax(h[column]))
        assert p["peak"] == h[column][i] and p["time_s"] == h["time_s"][i]
        assert p["bound"] == bound and p["share_of_bound"] == pytest.approx(p["peak"] / bound, rel=1e-12)


@pytest.mark.slow
def test_protocol_is_followed(run):
    scenario, summary, out = run
    rows = list(csv.DictReader((out / "history.csv").open()))
    col = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    t = col["time_s"]
    test = scenario.test
    # pressure table 0 -> 0.35 MPa over the inflation time, then held
    np.testing.assert_allclose(col["pressure_Pa"], test.pressure * np.minimum(1.0, t / test.inflation_time))
    # after the ramp the rim moves at the set velocity and spin: slip = 1 - v/(omega R) = 0.2
    after = t > test.drive_end + 1e-9
    np.testing.assert_allclose(col["rim_vx_m_s"][after], test.velocity, rtol=1e-9)
    np.testing.assert_allclose(col["slip"][after], test.slip, rtol=1e-9)
    # before the load the tire does not sink: it starts touching the bed (sinkage = -start_gap = 0)
    # and the inflation growth lifts the free rim
    assert np.all(col["sinkage_m"][t < test.load_start] < 1e-3)
    assert np.all(col["sinkage_m"][t > test.load_end + 0.02] > 0.0)
    assert col["contacts"][-1] > 0


@pytest.mark.slow
def test_steady_state_acceptance(run):
    """Steady window: vertical reaction = load within 5 %; sinkage positive; the rig damper
    carries less than DAMPER_SHARE of the load; the tire's lowest point below the undisturbed
    surface (penetration = sinkage - deflection > 0: seeds 0-3 gave 9.4, 8.9, 12.2, 6.9 mm, mean
    - 3 std = 2.7 mm).  That is a quarter of a grain diameter (36 mm) here, so no rut is resolved:
    the mean vertical displacement of the surface layer (two diameters deep) under the track was
    +1.9, +6.0, +4.6, +2.3 mm and beside it +2.5, +2.2, +2.7, +3.6 mm, the sheared dense bed
    dilating; without rolling friction, when the tire penetrated about 28 mm, it left a rut
    (negative under the track) and berms, as the paper's Fig. 7.  Steadiness is judged on the trend, not on the scatter: the report's
    sinkage trend is the least-squares slope of history.csv's sinkage against the rim's travel
    over the window, fitted to batch means of the rows (recomputed here with numpy.polyfit on
    the report's block length), and its verdict follows from its interval and threshold.  This small case is not required to be steady (0.08 m of window)."""
    scenario, summary, out = run
    st = summary["steady"]
    load = scenario.test.load
    assert abs(st["vertical_force_N"]["mean"] / load - 1.0) < 0.05
    assert st["sinkage_m"]["mean"] > 0.0
    assert abs(st["damper_force_N"]["mean"]) < DAMPER_SHARE * load
    assert st["sinkage_m"]["mean"] - st["deflection_m"]["mean"] > 0.0
    rows = list(csv.DictReader((out / "history.csv").read_text().splitlines()))
    t0, t1 = st["window_s"]
    win = [r for r in rows if t0 <= float(r["time_s"]) <= t1]
    x = np.array([float(r["rim_x_m"]) for r in win])
    z = np.array([float(r["sinkage_m"]) for r in win])
    report = summary["steadiness"]
    c = report["criteria"]["sinkage_trend"]
    m = c["block_rows"]                               # batch means of m rows, the latest whole blocks
    blocks = x.size // m
    xb, zb = (v[x.size - blocks * m:].reshape(blocks, m).mean(axis=1) for v in (x, z))
    assert blocks >= 8 or m == 1
    assert c["value"] == pytest.approx(0.1 * np.polyfit(xb, zb, 1)[0], rel=1e-9, abs=1e-12)
    assert c["ok"] == (abs(c["value"]) + 0.5 * (c["ci95"][1] - c["ci95"][0]) <= c["threshold"])
    assert report["steady"] == all(v["ok"] for v in report["criteria"].values())
    assert 0.1 < report["criteria"]["window_travel"]["contact_length_m"] < 0.6


def _window_columns(summary, out, names):
    rows = list(csv.DictReader((out / "history.csv").read_text().splitlines()))
    t0, t1 = summary["steady"]["window_s"]
    win = [r for r in rows if t0 <= float(r["time_s"]) <= t1]
    return {n: np.array([float(r[n]) for r in win]) for n in names}


def _standard_error(d):
    """Standard error of the mean of a serially correlated series: s / sqrt(n_eff),
    n_eff = n (1 - rho) / (1 + rho) with rho its lag-1 autocorrelation (rho >= 0; the effective
    sample of rutlab.rigs.soil_bin.steadiness)."""
    r = d - d.mean()
    rho = max(0.0, float(np.dot(r[1:], r[:-1]) / np.dot(r, r)))
    n_eff = max(3.0, d.size * (1.0 - rho) / (1.0 + rho))
    return float(d.std(ddof=1) / math.sqrt(n_eff))


@pytest.mark.slow
def test_the_drawbar_pull_is_the_terrain_force_up_to_the_tires_momentum(run):
    """Issue 18 §1, x momentum of the tire and rim (verification.md 5.7: the axle reaction equals
    the sum of the contact forces).  Every history row holds interval averages: of the rim's
    reaction (the drawbar pull, from the constraint impulse) and of the spheres' x force on the
    tire (from its running impulse).  The pressure, the element forces and the tire's relative
    damping (whose reaction acts on the rim, ``rutlab.fem.damping``) have no net force.  Newton's
    second law over the interval is then
    drawbar pull = terrain x - (P_x(t) - P_x(t - span)) / span,
    P_x the momentum of tire and rim (``tire_momentum_x_Ns``, central differences: exact, no
    truncation).  The residual must be round-off: below 1e-9 of the largest term.  It shows that
    the reported drawbar pull is the force the terrain puts on the tire, not a force of the
    numerics: with the damping an external force (before 2026-12-24) the balance stood about
    100 N off.  Over the steady window the momentum change divided by the window's duration stays
    below :data:`X_MOMENTUM_CHANGE`."""
    scenario, summary, out = run
    rows = list(csv.DictReader((out / "history.csv").read_text().splitlines()))
    c = {k: np.array([float(r[k]) for r in rows]) for k in ("time_s", "tractive_force_N", "terrain_force_x_N",
                                                           "tire_momentum_x_Ns")}
    span = np.diff(c["time_s"], prepend=0.0)
    dp = np.diff(c["tire_momentum_x_Ns"], prepend=0.0)            # at rest at t = 0
    terms = np.abs(np.c_[c["tractive_force_N"], c["terrain_force_x_N"], dp / span])
    residual = c["tractive_force_N"] - c["terrain_force_x_N"] + dp / span
    print("x residual", np.abs(residual).max(), "largest term", terms.max())
    assert np.abs(residual).max() <= 1e-9 * terms.max()
    # over the steady window the momentum change is small: the drawbar pull is the terrain's force
    t0, t1 = summary["steady"]["window_s"]
    first = int(np.argmax(c["time_s"] >= t0)) - 1                 # the row before the window's first interval
    change = (c["tire_momentum_x_Ns"][-1] - c["tire_momentum_x_Ns"][first]) / (t1 - c["time_s"][first])
    print("window x momentum change / duration", change)
    assert abs(change) < X_MOMENTUM_CHANGE


@pytest.mark.slow
def test_the_rim_reactions_balance_the_terrain(run):
    """Issue 18 §1, the torque and vertical balances of the tire over the steady window
    (verification.md 5.7: the axle torque balances the moment of the contact forces).  Per row d =
    rim reaction - what it balances (interval averages, as in the x test above); its window mean
    must vanish within 3 standard errors of the mean (serial correlation counted; the tire's
    angular and vertical momentum change only through its deformation and its bounce):
    * y moment: driving torque against the moment of the spheres' forces about the axle;
    * z: load against the spheres' vertical force plus the rig damper's force.
    Measured on seeds 0-3 (2026-12-24, rolling friction 0.45): moment -0.0, +6.9, +4.6, +3.9 N m
    (standard errors 12-21 N m), z -84, -46, -11, -17 N (64-140 N).  The values are printed."""
    scenario, summary, out = run
    c = _window_columns(summary, out, ("torque_Nm", "terrain_torque_Nm", "vertical_force_N", "damper_force_N"))
    checks = {
        "moment": c["torque_Nm"] - c["terrain_torque_Nm"],
        "z": scenario.test.load - c["vertical_force_N"] - c["damper_force_N"],
    }
    for name, d in checks.items():
        print(name, f"mean {d.mean():.4g}, standard error {_standard_error(d):.3g}")
        assert abs(d.mean()) <= 3.0 * _standard_error(d), (name, d.mean())


@pytest.mark.slow
def test_speed_and_slip_from_the_rim_kinematics(run):
    """Issue 18 §1: forward speed and slip measured from the motion, not read back from the
    prescribed tables.  The rim angle at the end is taken from the rim's tied (bead) nodes: the
    angle about y from their reference offsets r0 to their final offsets x - c,
    theta = atan2(z0 x1 - x0 z1, x0 x1 + z0 z1).  It must equal the spin history integrated in
    time by the trapezoidal rule, whose error on the two kinks of the linear spin ramp is at most
    2 (omega / T_ramp) dt_out^2 / 8 (plus omega dt: the spin is a half-step value).  Over the
    steady window the travel dx of the rim and its rotation dtheta give the forward speed
    dx / dt = 1 m/s and slip = 1 - dx / (R dtheta) = 0.2 (to round-off).  Measured when written:
    bead-node angle 0.56604 rad, integrated spin 0.56646 rad (difference 4.2e-4 rad, bound
    1.5e-3 rad)."""
    scenario, summary, out = run
    test = scenario.test
    rows = list(csv.DictReader((out / "history.csv").open()))
    t, x, spin = (np.array([float(r[k]) for r in rows]) for k in ("time_s", "rim_x_m", "spin_rad_s"))
    ck = load_checkpoint(out / "checkpoint.h5")
    fm, fs = ck["model"].fem, ck["state"].fem
    b = fm.body_index("rim")
    nodes = fm.body_node[fm.body_node_ptr[b]:fm.body_node_ptr[b + 1]]
    r0 = fm.body_r0[fm.body_node_ptr[b]:fm.body_node_ptr[b + 1]]
    r1 = fs.x[nodes] - fs.body_position[b]
    theta = np.arctan2(r0[:, 2] * r1[:, 0] - r0[:, 0] * r1[:, 2], r0[:, 0] * r1[:, 0] + r0[:, 2] * r1[:, 2])
    assert np.ptp(theta) < 1e-9                                   # a rigid rotation of all bead nodes
    integral = float(np.sum(0.5 * (spin[1:] + spin[:-1]) * np.diff(t)))     # spin = 0 before the first row
    omega = scenario.spin
    dt_out = float(np.diff(t).max())
    bound = 2.0 * omega / (test.drive_end - test.drive_start) * dt_out ** 2 / 8.0 + omega * summary["dt_s"]
    assert abs(theta.mean() - integral) < bound, (theta.mean(), integral, bound)
    w = (t >= summary["steady"]["window_s"][0] - 1e-12)
    dx = x[w][-1] - x[w][0]
    dtheta = float(np.sum(0.5 * (spin[w][1:] + spin[w][:-1]) * np.diff(t[w])))
    assert dx / (t[w][-1] - t[w][0]) == pytest.approx(test.velocity, rel=1e-9)
    assert 1.0 - dx / (scenario.reference_radius * dtheta) == pytest.approx(test.slip, rel=1e-9)


ACTIVE_BOX = {"enabled": True, "ahead": 0.46, "behind": 0.33}
"""A moving active region for the small case, as large as ``rutlab check`` asks for: 0.46 m ahead
of the axle (front contact half-length + passive zone, 0.453 m) and 0.33 m behind it (rear
contact half-length + two particle diameters)."""

@pytest.fixture(scope="module")
def boxed(run, tmp_path_factory):
    """The small case again on the same bed (its bed.h5), with only the particles in
    :data:`ACTIVE_BOX` integrated."""
    _, _, out = run
    case = {k: dict(v) for k, v in CASE.items()}
    case["bed"]["file"] = str(out / "bed.h5")
    case["active"] = ACTIVE_BOX
    summary = run_scenario(scenario_from_dict(case), tmp_path_factory.mktemp("boxed"))
    return summary


@pytest.mark.slow
def test_a_large_enough_active_region_gives_the_same_steady_means(run, boxed):
    """Issue 16 §2: with the moving active region the window means of vertical force, drawbar
    pull, torque and sinkage are the fully active bed's within their standard deviations,
    |m_box - m_full| <= sqrt(s_box^2 + s_full^2).  Measured box minus full over seeds 0-3
    (2026-12-24, internal tire damping, rolling friction 0.45), and as fractions of that bound:
    vertical force +21, +57, +4, +20 N (0.08, 0.19, 0.01, 0.05); drawbar pull +152, +95, +119,
    +190 N (0.39, 0.15, 0.28, 0.79); torque +53, +17, +29, +62 N m (0.26, 0.08, 0.14, 0.44);
    sinkage -0.23, -0.23, -0.36, -0.66 mm (0.20, 0.32, 0.40, 0.77); window standard deviations
    130-230 N, 220-440 N, 100-160 N m and 0.4-0.9 mm.  The differences have one sign on every seed
    (drawbar pull +139 +- 40 N, 3 % of it; sinkage -0.37 +- 0.20 mm, 2 %): the frozen bed one passive zone ahead of the
    contact (``rutlab check`` asks for two; this 0.8 m bin is too short for them) holds back a
    little of the gravel the tire pushes.  That bias is within the window fluctuation here, as
    the issue asks; without rolling friction, when the tire dug in to 38 mm, it was -3.6 mm of
    sinkage (0.8-1.8 of the bound, docs/soil-bin.md §2).  The region did freeze particles (about
    1,215 of 1,435 active on average over the window) and the tire never touched a frozen one."""
    _, full, _ = run
    for key in ("vertical_force_N", "tractive_force_N", "torque_Nm", "sinkage_m"):
        a, b = full["steady"][key], boxed["steady"][key]
        assert abs(a["mean"] - b["mean"]) <= math.hypot(a["std"], b["std"]), (key, a, b)
    region = boxed["active_region"]
    assert region["enabled"] and region["active_particles_window_max"] < region["particles"] == full["particles"]
    assert region["frozen_tire_contacts_max"] == 0
