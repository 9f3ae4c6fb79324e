"""Direct shear box (``rutlab.rigs.calibration.shear_box``): the geometry and fits against closed
forms, one small shear test against physical checks and bands measured over seeds, and the
``rutlab shear`` command's files.

Bands (spheres, D = 6 d, sigma_n = 50 kPa, I = 2.5e-4, u_max = 0.06 D, E 1 GPa, mu 0.8; seeds
0-3 measured on the development machine, 1 thread):
    phi_peak (c = 0)      55.9, 50.9, 43.9, 42.1 deg    mean 48.2, sd 5.6
    phi_residual (c = 0)  38.0, 42.2, 31.9, 37.4 deg    mean 37.4, sd 3.7
    K (Janosi-Hanamoto)   0.30, 0.30, 0.34, 0.35 mm     mean 0.32, sd 0.02
    sigma mean error      2.1, 1.6, 1.5, 1.4 %;  force balance error 0.32, 0.54, 0.48, 0.26 %
The test asserts mean +- 3 sd for the granular figures (chaotic: another machine gives another
trajectory of the same statistics), and physics bounds for the checks.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rutlab.cli.main import main
from rutlab.core.errors import InputError
from rutlab.rigs.calibration.shear_box import ShearBoxTest, janosi_hanamoto, mohr_coulomb, overlap_area, run_test


def test_overlap_area_of_two_circles():
    """A(0) = pi R^2; A(R) = R^2 (2 pi/3 - sqrt(3)/2) (two 120-degree segments); A(2R) = 0."""
    r = 0.05
    assert overlap_area(r, 0.0) == pytest.approx(math.pi * r * r, rel=1e-15)
    assert overlap_area(r, r) == pytest.approx(r * r * (2.0 * math.pi / 3.0 - math.sqrt(3.0) / 2.0), rel=1e-14)
    assert overlap_area(r, 2.0 * r) == 0.0
    # small offsets: dA/du = -2R (the lens loses a strip of width u across the diameter)
    assert (math.pi * r * r - overlap_area(r, 1e-6)) / 1e-6 == pytest.approx(2.0 * r, rel=1e-4)


def test_janosi_hanamoto_fit_recovers_k():
    j = np.linspace(0.0, 0.01, 200)
    for k in (2e-4, 1e-3, 4e-3):
        assert janosi_hanamoto(j, 7e4 * (1.0 - np.exp(-j / k)), 7e4) == pytest.approx(k, rel=1e-6)


def test_mohr_coulomb_fit_recovers_the_line():
    sigma = np.array([25e3, 50e3, 100e3])
    c, phi = mohr_coulomb(sigma, 3e3 + sigma * math.tan(math.radians(38.0)))
    assert (c, phi) == pytest.approx((3e3, 38.0), rel=1e-9)
    assert mohr_coulomb([50e3], [50e3]) == pytest.approx((0.0, 45.0))


def test_bad_input_names_the_field():
    with pytest.raises(InputError) as err:
        ShearBoxTest(shape="disc")
    assert err.value.field == "shear.shape"
    with pytest.raises(InputError) as err:
        ShearBoxTest(displacement_ratio=0.6)
    assert err.value.field == "shear.displacement_ratio"
    with pytest.raises(InputError) as err:
        ShearBoxTest(normal_stress=-1.0)
    assert err.value.field == "shear.normal_stress"


def test_small_dense_specimen_shear():
    r = run_test(ShearBoxTest(shape="sphere", diameter_ratio=6.0, inertial_number=2.5e-4, displacement_ratio=0.06))
    # checks of the rig: quasi-static force balance of the specimen, the dead-load platen
    assert r["consolidated"]
    assert r["balance_error"] < 0.02
    assert r["sigma_mean_error"] < 0.05
    assert r["inertial_number"] == pytest.approx(2.5e-4, rel=1e-12)
    tau, u = np.array(r["tau_Pa"]), np.array(r["u_m"])
    assert abs(tau[0]) < 0.1 * r["tau_peak_Pa"] and u[0] < 0.01 * u[-1]
    # a dense specimen: dilates, peak above residual
    assert r["dilation_end_m"] > 0.0
    assert r["tau_peak_Pa"] / r["sigma_peak_Pa"] > r["tau_residual_Pa"] / r["sigma_residual_Pa"]
    # bands over seeds (module docstring)
    assert 48.2 - 3 * 5.6 < r["phi_peak_c0_deg"] < 48.2 + 3 * 5.6
    assert 37.4 - 3 * 3.7 < r["phi_residual_c0_deg"] < 37.4 + 3 * 3.7
    assert 0.32e-3 - 3 * 0.02e-3 < r["K_m"] < 0.32e-3 + 3 * 0.02e-3


def test_shear_command_writes_the_series(tmp_path, capsys):
    """Two normal stresses, a tiny fast specimen (a try of the command, not a calibration): the
    files, and the Mohr-Coulomb line through the two peak points."""
    out = tmp_path / "shear"
    assert main(["shear", "--shape", "sphere", "--normal-stresses", "25e3,50e3", "--diameter-ratio", "4",
                 "--displacement-ratio", "0.03", "--inertial-number", "1e-3", "--out", str(out), "--json"]) == 0
    flat = json.loads(capsys.readouterr().out)
    for name in ("shear.csv", "curves.csv", "summary.json", "shear.png"):
        assert (out / name).is_file()
    summary = json.loads((out / "summary.json").read_text())
    runs = summary["runs"]
    assert [r["normal_stress_Pa"] for r in runs] == [25e3, 50e3]
    c, phi = summary["peak"]["cohesion_Pa"], summary["peak"]["phi_deg"]
    for r in runs:
        assert c + r["sigma_peak_Pa"] * math.tan(math.radians(phi)) == pytest.approx(r["tau_peak_Pa"], rel=1e-9)
    assert flat["peak_phi_deg"] == phi and flat["out"] == str(out)
