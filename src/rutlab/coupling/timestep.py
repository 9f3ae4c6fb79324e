"""Time-step limits of the coupled DE-FE step.

The coupled step must satisfy the DEM limits (``rutlab.dem.timestep``: Rayleigh and the
sphere-sphere Hertz collision time) and resolve the stiffest sphere-surface contact: the
Hertz collision time of the lightest clump's smallest sphere on the (rigid) FE surface,

    t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5),   m* = clump mass, R* = sphere radius,

at the DEM characteristic speed v (``rutlab.contact.effective.hertz_collision_time``), with
at least ``rutlab.dem.timestep.COLLISION_STEPS`` steps per contact.  The FE sub-step is
checked by the FE step itself.
"""

from __future__ import annotations

import math

import numpy as np

from rutlab.contact.effective import hertz_collision_time
from rutlab.dem import timestep as dem_timestep


def estimates(dem_model, pair_e_star) -> dict:
    """Time-step limits (s) of a DEM model against a surface whose effective modulus with DEM
    material k is ``pair_e_star[k]`` (Pa): the DEM estimates, ``surface_collision`` (t_c of the
    module docstring) and ``coupled_max_stable`` = min(DEM limit, t_c / COLLISION_STEPS)."""
    dm = dem_model
    est = dem_timestep.estimates(dm)
    t_c = math.inf
    if dm.body_count:
        b = int(np.argmin(dm.body_mass))
        s0, s1 = dm.body_sphere_start[b], dm.body_sphere_start[b + 1]
        s = s0 + int(np.argmin(dm.sphere_radius[s0:s1]))
        t_c = hertz_collision_time(float(dm.body_mass[b]), float(dm.sphere_radius[s]),
                                   float(pair_e_star[dm.sphere_material[s]]), dm.characteristic_speed)
    est["surface_collision"] = t_c
    est["coupled_max_stable"] = min(est["max_stable"], t_c / dem_timestep.COLLISION_STEPS)
    return est


def time_step_estimates(model) -> dict:
    """:func:`estimates` of a coupled model (its DEM model against its coupling surface)."""
    return estimates(model.dem, model.coupling.pair_e_star)
