"""Triaxial series and Mohr-Coulomb envelope (``rutlab.rigs.calibration.triaxial_series``), verification.md 6.3.

The envelope fit is checked against its closed form: Mohr circles that touch the line
tau = c + sigma tan(phi) have sigma_1 = sigma_3 (1 + sin phi)/(1 - sin phi) + 2 c cos phi /
(1 - sin phi), and must give c and phi back to round-off.  The series bookkeeping, files and
plots are checked with a stand-in runner that returns closed-form curves; the CLI with one tiny
real test; the physics with one slow verification run (spheres against clumps).
"""

import csv
import json
import math

import numpy as np
import pytest

from rutlab.cli.main import main
from rutlab.core.errors import InputError
from rutlab.rigs.calibration.triaxial_series import (TriaxialSeries, fit_envelope, gravel_test, run_series, secant_angle,
                                         write_series)


def mc_sigma1(sigma3, phi_deg, c):
    """sigma_1 at Mohr-Coulomb failure (tau = c + sigma tan phi), compression positive."""
    s = math.sin(math.radians(phi_deg))
    return sigma3 * (1 + s) / (1 - s) + 2 * c * math.cos(math.radians(phi_deg)) / (1 - s)


@pytest.mark.parametrize("phi, c", [(38.0, 0.0), (42.5, 7.5e3), (25.0, -3e3), (55.0, 20e3)])
def test_envelope_fit_recovers_c_and_phi_of_tangent_circles(phi, c):
    s3 = np.array([25e3, 50e3, 100e3, 200e3])
    s1 = np.array([mc_sigma1(v, phi, c) for v in s3])
    env = fit_envelope(s1, s3)
    assert env.phi_deg == pytest.approx(phi, rel=1e-12)
    assert env.cohesion == pytest.approx(c, rel=1e-9, abs=1e-7)
    assert env.points == 4 and env.rms < 1e-9 * s1.max()
    # every circle touches the line: distance from its centre to the line = its radius
    t, s = 0.5 * (s1 - s3), 0.5 * (s1 + s3)
    tan = math.tan(math.radians(phi))
    assert np.allclose(np.abs(s * tan + c) / math.sqrt(1 + tan * tan), t, rtol=1e-12)
    if c == 0.0:
        assert np.allclose(secant_angle(s1, s3), phi, rtol=1e-12)


def test_envelope_is_the_least_squares_line_in_s_t():
    """Scattered circles: the fit is the ordinary least-squares line of t on s."""
    rng = np.random.default_rng(1)
    s3 = np.repeat([25e3, 50e3, 100e3], 3)
    s1 = np.array([mc_sigma1(v, 40.0, 2e3) for v in s3]) * (1 + 0.03 * rng.standard_normal(9))
    env = fit_envelope(s1, s3)
    s, t = 0.5 * (s1 + s3), 0.5 * (s1 - s3)
    b, a = np.polyfit(s, t, 1)
    assert math.sin(math.radians(env.phi_deg)) == pytest.approx(b, rel=1e-12)
    assert env.cohesion * math.cos(math.radians(env.phi_deg)) == pytest.approx(a, rel=1e-9)


@pytest.mark.parametrize("s1, s3, field", [([1e5, 1e5], [5e4, 5e4], "envelope.sigma3"),
                                           ([1e5], [5e4, 6e4], "envelope.sigma1"),
                                           ([1e5, np.nan], [5e4, 6e4], "envelope.sigma"),
                                           ([1e5, 3e5], [5e4, 2e4], "envelope slope sin(phi)")])
def test_envelope_bad_input_names_the_field(s1, s3, field):
    with pytest.raises(InputError) as err:
        fit_envelope(s1, s3)
    assert err.value.field == field


@pytest.mark.parametrize("kwargs, field", [(dict(confinements=(25e3, -1.0)), "triaxial_series.confinements"),
                                           (dict(confinements=()), "triaxial_series.confinements"),
                                           (dict(confinements=(5e4, 5e4)), "triaxial_series.confinements"),
                                           (dict(seeds=(0, -1)), "triaxial_series.seeds"),
                                           (dict(seeds=(1, 1)), "triaxial_series.seeds"),
                                           (dict(test="cube"), "triaxial_series.test")])
def test_series_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        TriaxialSeries(**kwargs)
    assert err.value.field == field


def test_gravel_test_takes_the_scenario_material_and_checks_the_shape():
    t = gravel_test("cube", friction=0.4, rolling_friction=0.1)
    assert (t.material.young, t.material.density, t.material.restitution) == (1e9, 2600.0, 0.3)
    assert (t.material.friction, t.material.rolling_friction) == (0.4, 0.1)
    assert t.inertial_number == 2.5e-4 and t.diameter_ratio == 10.0
    assert gravel_test("sphere", diameter_ratio=None, axial_strain=0.1).diameter_ratio == 8.0
    with pytest.raises(InputError) as err:
        gravel_test("pyramid")
    assert err.value.field == "triaxial.shape"


PEAK = (41.0, 6e3)       # (phi deg, c Pa) of the stand-in's peak states
RESIDUAL = (33.0, 1e3)


def standin_runner(test):
    """A run_test stand-in: q rises to the Mohr-Coulomb peak of PEAK at 4 % strain, falls to the
    residual of RESIDUAL by 70 % of the strain and stays there; sigma_3 = the confinement."""
    s3 = test.confinement
    q_pk = mc_sigma1(s3, *PEAK) - s3
    q_res = mc_sigma1(s3, *RESIDUAL) - s3
    eps = np.linspace(0.0, test.axial_strain, 301)
    ep, e_end = 0.04, 0.7 * test.axial_strain
    q = np.where(eps < ep, q_pk * np.sin(0.5 * np.pi * eps / ep),
                 q_pk + (q_res - q_pk) * np.clip((eps - ep) / (e_end - ep), 0.0, 1.0))
    phi = np.degrees(np.arcsin(q / (q + 2 * s3)))
    return {"eps_a": eps.tolist(), "eps_v": (-0.2 * eps + 0.01 * np.sin(eps)).tolist(), "q_Pa": q.tolist(),
            "sigma3_Pa": np.full(eps.size, s3).tolist(), "phi_residual_deg": float(phi[eps >= 0.8 * eps[-1]].mean()),
            "sigma3_max_error": 0.0, "strain_rate": 0.1, "inertial_number": 2.5e-4, "consolidated": True,
            "particles": 40, "spheres": 40, "specimen_radius_m": 0.03, "specimen_height_m": 0.1, "dt": 1e-5,
            "steps": 1000, "wall_s": 0.01}


def test_series_files_and_envelopes_with_a_standin_runner(tmp_path):
    series = TriaxialSeries(gravel_test("sphere", friction=0.5, axial_strain=0.15), seeds=(0, 1))
    seen = []
    result = run_series(series, progress=lambda i, n, row: seen.append((i, n)), runner=standin_runner)
    assert seen == [(i, 6) for i in range(1, 7)]
    for state, (phi, c) in (("peak", PEAK), ("residual", RESIDUAL)):
        e = result[state]
        assert e["phi_deg"] == pytest.approx(phi, rel=1e-9) and e["cohesion_Pa"] == pytest.approx(c, rel=1e-6)
        assert e["phi_deg_std"] == pytest.approx(0.0, abs=1e-9) and len(e["per_seed"]) == 2
        # the c = 0 angle of one circle: asin(t / s), larger than phi for c > 0
        for b in e["by_confinement"]:
            s1 = mc_sigma1(b["confinement_Pa"], phi, c)
            assert b["phi_c0_deg_mean"] == pytest.approx(secant_angle(s1, b["confinement_Pa"]), rel=1e-9)
    row = result["tests"][0]
    assert row["eps_a_peak"] == pytest.approx(0.04, abs=0.15 / 300)
    assert row["inertial_number_peak"] < row["inertial_number"]      # p > sigma_3 at the peak
    assert row["packing_fraction"] > 0 and row["specimen_diameter_ratio"] == pytest.approx(5.0)

    paths = write_series(result, tmp_path / "tx")
    names = sorted(p.name for p in (tmp_path / "tx").iterdir())
    assert names == sorted(["triaxial.csv", "curves.csv", "envelope.csv", "summary.json", "q_vs_strain.png",
                            "volumetric_strain.png", "mohr_envelope.png"])       # no temp files left
    assert {p.name for p in paths} == set(names)
    with open(tmp_path / "tx" / "triaxial.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6 and [float(r["confinement_Pa"]) for r in rows[::2]] == [25e3, 50e3, 100e3]
    assert float(rows[0]["phi_peak_deg"]) == row["phi_peak_deg"]                 # repr floats round-trip
    with open(tmp_path / "tx" / "curves.csv") as fh:
        curves = list(csv.DictReader(fh))
    assert len(curves) == 6 * 301 and set(curves[0]) == {"confinement_Pa", "seed", "eps_a", "eps_v", "q_Pa",
                                                         "sigma3_Pa"}
    with open(tmp_path / "tx" / "envelope.csv") as fh:
        env = list(csv.DictReader(fh))
    assert [(r["state"], r["seed"]) for r in env] == [("peak", "all"), ("peak", "0"), ("peak", "1"),
                                                      ("residual", "all"), ("residual", "0"), ("residual", "1")]
    summary = json.loads((tmp_path / "tx" / "summary.json").read_text())
    assert "curves" not in summary and summary["peak"]["phi_deg"] == pytest.approx(PEAK[0])
    for name in ("q_vs_strain.png", "volumetric_strain.png", "mohr_envelope.png"):
        assert (tmp_path / "tx" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_one_confinement_gives_angles_but_no_envelope(tmp_path):
    result = run_series(TriaxialSeries(gravel_test("sphere"), confinements=(50e3,), seeds=(0, 1, 2)),
                        runner=standin_runner)
    assert "phi_deg" not in result["peak"] and len(result["peak"]["by_confinement"]) == 1
    write_series(result, tmp_path)
    with open(tmp_path / "envelope.csv") as fh:
        assert list(csv.reader(fh)) == [["state", "seed", "phi_deg", "cohesion_Pa", "rms_Pa"]]


def test_cli_triaxial_runs_a_tiny_specimen(tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["triaxial", "--shape", "sphere", "--confinements", "100e3", "--seeds", "0", "--diameter-ratio", "6",
                 "--axial-strain", "0.02", "--inertial-number", "1e-3", "--friction", "0.5", "--out", str(out),
                 "--json"]) == 0
    cap = capsys.readouterr()
    result = json.loads(cap.out)
    assert result["out"] == str(out) and 10.0 < result["peak_phi_c0_deg_100kPa"] < 45.0
    assert "1/1 sigma_3 100 kPa, seed 0" in cap.err
    with open(out / "triaxial.csv") as fh:
        row = next(csv.DictReader(fh))
    assert float(row["inertial_number"]) == pytest.approx(1e-3) and row["consolidated"] == "True"
    assert 0.45 < float(row["packing_fraction"]) < 0.66


@pytest.mark.parametrize("argv, field", [(["--confinements", "25kPa"], "--confinements"),
                                         (["--seeds", "a"], "--seeds"),
                                         (["--shape", "pyramid"], "triaxial.shape"),
                                         (["--confinements", "0"], "triaxial_series.confinements")])
def test_cli_triaxial_bad_input_exits_2_naming_the_field(argv, field, tmp_path, capsys):
    assert main(["triaxial", *argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rutlab: error: {field} = ") and "Traceback" not in err


@pytest.mark.slow
@pytest.mark.xdist_group("triaxial")
def test_spheres_without_rolling_resistance_are_weaker_than_clumps():
    """verification.md 6.3: DEM spheres without rolling resistance reach only phi_peak about
    22-28 deg (phi_cs 18-24 deg) even at high friction, clumps about 40 deg, dense gravel in the
    lab 40-50 deg [M: from memory in verification.md, not re-read].  Acceptance: the trend
    (spheres lower than clumps at the same friction), beyond the scatter of the packings.

    Specimens: mu = 0.5 (the 6.3 protocol), frictionless consolidation (dense), the scenario's
    gravel (E 1 GPa), 100 kPa, I = 5e-4, 10 % axial strain; spheres D0 = 6 d (72 spheres, about
    3.6 d consolidated), 4-sphere cylinders D0 = 8 d (63 clumps, about 3 d), three packings each.
    Measured (seeds 0, 1, 2; 2026-12-24, the PI servo): spheres 27.27, 29.45, 25.08 deg (peaks at
    4.1, 3.1, 1.8 % strain), cylinders 38.85, 33.97, 41.60 deg (7.9, 1.6, 5.7 %); sigma_3 at the
    peak within 0.36 %; I at the peak 3.3-4.1e-4.  At I = 2.5e-4 the cylinders gave the same
    angles to 0.01 deg (quasi-static).  The gap of the means, 10.9 deg, has a standard error of
    2.6 deg (seed std 2.2 and 3.9 deg, three seeds each).  With the proportional servo the
    cylinders read 40.9-43.0 deg: the wall lagged the dilation (sigma_3 3-7 % high at the peak)
    and so confined them.

    Asserted: the cylinders' mean above the spheres' by more than 3 deg (3 standard errors below
    the measured gap, so that it holds within the seed scatter of other machines), sigma_3 within
    the 1 % of verification.md at every peak, I below the quasi-static bound 1e-3, and the
    spheres' peaks inside the run (3.0 +- 1.2 % against 10 %).  A cylinder may still harden at
    10 % (seed 0 peaks at 7.9 %): its angle is then a lower bound, which does not favour the
    claim.  Specimens this small (3-3.6 particles across, rigid frictionless walls) are not the
    published set-ups, so the 22-28 deg range is not asserted.  (On D0 = 8 d sphere specimens,
    5.6 d across, the series gives 27.9 deg, docs/calibration.md.)
    """
    peak = {}
    for shape, ratio in (("sphere", 6.0), ("cylinder", 8.0)):
        series = TriaxialSeries(gravel_test(shape, friction=0.5, diameter_ratio=ratio, axial_strain=0.1,
                                            inertial_number=5e-4), confinements=(100e3,), seeds=(0, 1, 2))
        result = run_series(series)
        for r in result["tests"]:
            assert abs(r["sigma3_error_peak"]) < 0.01 and r["inertial_number_peak"] < 1e-3
            if shape == "sphere":
                assert r["eps_a_peak"] < 0.095                      # the peak is inside the run
        peak[shape] = np.array([r["phi_peak_deg"] for r in result["tests"]])
    assert peak["cylinder"].mean() - peak["sphere"].mean() > 3.0
