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

from rutlab.core.errors import InputError
from rutlab.rigs.triaxial import TriaxialTest, run_test


def test_servo_consolidates_and_holds_the_confinement():
    r = run_test(TriaxialTest(diameter_ratio=6.0, axial_strain=0.1, max_time=1.0))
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
