"""Angle of repose (lifting cylinder), ``reference/verification.md`` 6.1.

Expected [verification.md 6.1, Zhou et al. 2001]: frictional spheres without rolling resistance
form low heaps (about 20-25 deg on a large heap), 2-4-sphere clumps 30-40 deg; acceptance:
AoR(clumps) > AoR(spheres) at the same friction.  These tests cover the measurement (profile
and fit) and the input checks; the physical acceptance runs (D = 20 d, 3 seeds per shape) are
still to be made (issue 7).
"""

import math

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.rigs.calibration.repose import ReposeTest, fit_angle, surface_profile

def test_profile_fit_recovers_the_angle_of_a_cone():
    """Spheres on the surface of a 32-degree cone: the fitted angle is 32 degrees."""
    rng = np.random.default_rng(0)
    rho = rng.uniform(0.0, 0.2, 20000)
    phi = rng.uniform(0.0, 2 * np.pi, 20000)
    z = (0.2 - rho) * math.tan(math.radians(32.0)) * rng.uniform(0.0, 1.0, 20000) ** 0.05
    pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z])
    centres, heights = surface_profile(pos, np.zeros(20000), 0.01, 0.25)
    angle, h0, bins = fit_angle(centres, heights)
    assert angle == pytest.approx(32.0, abs=0.5)
    assert h0 == pytest.approx(0.2 * math.tan(math.radians(32.0)), rel=0.05)
    assert bins >= 8


@pytest.mark.parametrize("kwargs, field", [(dict(shape="pyramid"), "repose.shape"),
                                           (dict(diameter_ratio=2.0), "repose.diameter_ratio"),
                                           (dict(radius_max=1e-3), "repose.radius_max"),
                                           (dict(lift_speed=-1.0), "repose.lift_speed"),
                                           (dict(seed=-1), "repose.seed")])
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        ReposeTest(**kwargs)
    assert err.value.field == field
