"""Time-step estimates for Hertz-Mindlin DEM.

Rayleigh time step (Li, Xu & Thornton 2005; ``reference/verification.md`` section 0), per
material over its smallest sphere:

    dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766)

Hertz collision time of the lightest, smallest body against itself at the model's
characteristic impact speed v (verification.md 1, closed form):

    t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)

``check`` refuses a step above ``RAYLEIGH_FRACTION`` dt_R or above t_c / ``COLLISION_STEPS``
(the Hertz peak is resolved to better than 1 % with at least 10 steps per contact, table in
verification.md 0) unless the caller overrides it.
"""

from __future__ import annotations

import math

import numpy as np

from rutlab.contact.effective import hertz_collision_time
from rutlab.core.errors import InputError

RAYLEIGH_FRACTION = 0.3
COLLISION_STEPS = 10.0


def rayleigh(model) -> float:
    """Smallest Rayleigh time step over all materials in use (s)."""
    best = math.inf
    for k, mat in enumerate(model.materials):
        sel = model.sphere_material == k
        if not np.any(sel):
            continue
        r = float(model.sphere_radius[sel].min())
        dt = math.pi * r * math.sqrt(mat.density / mat.shear) / (0.1631 * mat.poisson + 0.8766)
        best = min(best, dt)
    return best


def hertz_collision(model) -> float:
    """Hertz contact duration of the lightest clump's smallest sphere against a like one (s)."""
    if model.body_count == 0:
        return math.inf
    b = int(np.argmin(model.body_mass))
    s = model.body_sphere_start[b] + int(np.argmin(
        model.sphere_radius[model.body_sphere_start[b]:model.body_sphere_start[b + 1]]))
    m = int(model.sphere_material[s])
    e_star = float(model.pairs.e_star[m, m])
    m_star = 0.5 * float(model.body_mass[b])
    r_star = 0.5 * float(model.sphere_radius[s])
    v = model.characteristic_speed
    return hertz_collision_time(m_star, r_star, e_star, v)


def estimates(model) -> dict:
    """Both estimates and the largest step ``check`` accepts (s)."""
    r = rayleigh(model)
    c = hertz_collision(model)
    return {"rayleigh": r, "hertz_collision": c,
            "max_stable": min(RAYLEIGH_FRACTION * r, c / COLLISION_STEPS)}


def check(model, dt: float, allow_unsafe: bool = False) -> None:
    """Raise :class:`InputError` when ``dt`` exceeds the safe step (unless ``allow_unsafe``)."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "a time step > 0 s")
    if allow_unsafe:
        return
    est = estimates(model)
    if dt > est["max_stable"]:
        raise InputError(
            "dt", dt,
            f"dt <= {est['max_stable']:.3e} s ({RAYLEIGH_FRACTION} x Rayleigh {est['rayleigh']:.3e} s, "
            f"Hertz collision time {est['hertz_collision']:.3e} s / {COLLISION_STEPS:g} at "
            f"{model.characteristic_speed:g} m/s); pass allow_unsafe_dt=True to override")
