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


def test_servo_consolidates_and_holds_the_confinement():
    # soft grains (E 50 MPa) keep the stable step, and so the test, short
    soft = Material("grain", young=50e6, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
    r = run_test(TriaxialTest(diameter_ratio=6.0, axial_strain=0.1, max_time=1.0, material=soft))
    assert r["consolidated"]
    q = np.array(r["q_Pa"])
    s3 = np.array(r["sigma3_Pa"])
    assert abs(q[0]) < 0.05 * r["confinement_Pa"]               # isotropic at the start of the shear
    assert abs(s3.mean() / r["confinement_Pa"] - 1.0) < 0.05     # the servo holds sigma_3 on average
    assert r["sigma3_max_error"] < 0.15
    assert q.max() > 0.5 * r["confinement_Pa"]                  # the specimen carries a deviator
    assert 15.0 < r["phi_peak_deg"] < 45.0 and r["phi_residual_deg"] <= r["phi_peak_deg"]
    assert math.isclose(r["inertial_number"], 1e-3, rel_tol=1e-12)


@pytest.mark.parametrize("kwargs, field", [(dict(shape="pyramid"), "triaxial.shape"),
                                           (dict(confinement=-1.0), "triaxial.confinement"),
                                           (dict(servo_gain=2.0), "triaxial.servo_gain"),
                                           (dict(axial_strain=1.5), "triaxial.axial_strain")])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        TriaxialTest(**kwargs)
    assert err.value.field == field
