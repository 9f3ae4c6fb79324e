"""Virtual triaxial test (servo-controlled cylinder and platens), verification.md 6.3.

What is checked here is the control: the isotropic consolidation reaches the confining stress
on both servo walls (within the 1 % stress tolerance, verification.md 6.3 "sigma_3 held within
1 %" for the consolidation), the lateral stress stays on target during the shear, and the
deviator starts from zero and peaks.  The specimen is tiny (D about 3 d, 72 spheres) so the
friction angle is only required to be plausible; the acceptance runs (D >= 10 d, three
confinements, three seeds; spheres phi_peak about 22-28 deg, clumps higher) are still to be made
(issue 7).
"""

import math

import numpy as np
import pytest

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.rigs.calibration.triaxial import TriaxialTest, run_test


def test_one_default_material_for_every_calibration_test():
    """The single-test API, the series, the CLI and the repose test default to one material:
    the scenario's gravel (it used to be E = 50 MPa here and 1 GPa elsewhere)."""
    from rutlab.rigs.calibration.repose import ReposeTest
    from rutlab.rigs.scenario import GravelSection
    from rutlab.rigs.calibration.triaxial_series import gravel_test

    gravel = GravelSection().material("grain")
    assert TriaxialTest().material == gravel == ReposeTest().material == gravel_test().material


SERVO_SEEDS = {
    "mean_error": [0.0017, 0.0014, 0.0011, 0.0007, 0.0023, 0.0011, 0.0009, 0.0010],
    "rms_error": [0.0063, 0.0067, 0.0056, 0.0080, 0.0052, 0.0038, 0.0037, 0.0040],
    "max_error": [0.032, 0.028, 0.021, 0.039, 0.023, 0.018, 0.011, 0.014],
}
"""sigma_3 / target - 1 over the shear of the case below, seeds 0-7 (2026-12-24, the PI servo of
rutlab.rigs.calibration.servo): the mean, the rms and the largest deviation.  With the
proportional servo alone the mean was +4.0 % (seeds 0, 1), rms 4.4-4.9 %, max 10 %."""


def test_servo_consolidates_and_holds_the_confinement():
    """verification.md 6.3: sigma_3 held within 1 %.  The physical tolerance is on the mean over
    the shear (1 %; measured 0.07-0.23 % over 8 seeds).  A 72-sphere specimen's lateral stress
    fluctuates with its particle rearrangements, so the rms and the largest deviation are held
    to regression bands of the measured mean + 3 standard deviations over the 8 seeds of
    SERVO_SEEDS (rms 1.0 %, asserted at 1.5 %; max 5.1 %, asserted at 6 %).  The consolidation
    ends with both walls within its 1 % tolerance, so the shear starts isotropic (deviator under
    2 % of sigma_3)."""
    # soft grains (E 50 MPa) keep the stable step, and so the test, short
    soft = Material("grain", young=50e6, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
    r = run_test(TriaxialTest(diameter_ratio=6.0, axial_strain=0.1, max_time=1.0, material=soft))
    target = r["confinement_Pa"]
    assert r["consolidated"]
    s1, s3 = r["consolidation_sigma_Pa"]
    assert abs(s1 / target - 1.0) < 0.01 and abs(s3 / target - 1.0) < 0.01 and abs(s1 - s3) < 0.02 * target
    q = np.array(r["q_Pa"])
    err = np.array(r["sigma3_Pa"]) / target - 1.0
    assert abs(err.mean()) < 0.01                                 # the servo holds sigma_3 within 1 %
    assert np.sqrt(np.mean(err**2)) < 0.015 and r["sigma3_max_error"] < 0.06
    assert math.isclose(r["sigma3_max_error"], np.abs(err).max(), rel_tol=1e-12)
    assert q.max() > 0.5 * target                                 # the specimen carries a deviator
    assert 15.0 < r["phi_peak_deg"] < 45.0 and r["phi_residual_deg"] <= r["phi_peak_deg"]
    assert math.isclose(r["inertial_number"], 1e-3, rel_tol=1e-12)


def test_the_servo_learns_a_steady_drift():
    """The servo against a linear specimen whose stress drifts at a steady rate (a dilating
    specimen), sigma_{k+1} = sigma_k - (K/A) dx_k + D: the proportional servo alone would stand
    off by D / alpha (rutlab.rigs.calibration.servo); with the carried move the error goes to zero
    (poles 0.89 and 0.56 for alpha 0.5, so within 1e-6 after 150 intervals), and the carried move
    equals the drift's displacement per interval, D A / K."""
    from rutlab.rigs.calibration.servo import WallServo

    target, area, k, drift = 50e3, 0.01, 2e6, 400.0           # Pa, m^2, N/m, Pa per interval
    servo = WallServo(0.5)
    sigma = target
    for _ in range(150):
        sigma += -k / area * servo.displacement(sigma, target, area, k, cap=1.0) + drift
    assert abs(sigma - target) < 1e-6 * target
    assert servo.carried == pytest.approx(drift * area / k, rel=1e-6)


@pytest.mark.parametrize("kwargs, field", [(dict(shape="pyramid"), "triaxial.shape"),
                                           (dict(confinement=-1.0), "triaxial.confinement"),
                                           (dict(servo_gain=2.0), "triaxial.servo_gain"),
                                           (dict(axial_strain=1.5), "triaxial.axial_strain")])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        TriaxialTest(**kwargs)
    assert err.value.field == field
