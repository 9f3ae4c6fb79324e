"""Time-step estimates for DEM.

Rayleigh time step (Li, Xu & Thornton 2005; ``reference/verification.md`` section 0), per
Hertz-Mindlin material over its smallest sphere (the elastic-wave bound of Hertzian spheres; a
material of the linear law has no such bound, its spring sets the collision time):

    dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766)

Collision time of the lightest, smallest body against itself, under its pair's law
(``rutlab.contact.laws.PAIR_LAWS``): Hertz at the model's characteristic impact speed v
(verification.md 1, closed form), linear independent of the speed,

    t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)        or        t_c = pi sqrt(m* / k_n).

``check`` refuses a step above ``RAYLEIGH_FRACTION`` dt_R or above t_c / ``COLLISION_STEPS``
(the Hertz peak is resolved to better than 1 % with at least 10 steps per contact, table in
verification.md 0) unless the caller overrides it.  ``collision_speed_exponent`` says how t_c
scales with the impact speed (t_c ~ v^-exponent: 1/5 Hertz, 0 linear).
"""

from __future__ import annotations

import math

import numpy as np

from rutlab.core.errors import InputError

RAYLEIGH_FRACTION = 0.3
COLLISION_STEPS = 10.0


def rayleigh(model) -> float:
    """Smallest Rayleigh time step over all materials in use (s)."""
    best = math.inf
    for k, mat in enumerate(model.materials):
        sel = model.sphere_material == k
        if not np.any(sel) or model.pairs.law_of(k, k).uses_stiffness:
            continue
        r = float(model.sphere_radius[sel].min())
        dt = math.pi * r * math.sqrt(mat.density / mat.shear) / (0.1631 * mat.poisson + 0.8766)
        best = min(best, dt)
    return best


def lightest_sphere(model) -> tuple[int, int]:
    """(clump, sphere): the lightest clump and its smallest sphere."""
    b = int(np.argmin(model.body_mass))
    s0, s1 = model.body_sphere_start[b], model.body_sphere_start[b + 1]
    return b, int(s0 + np.argmin(model.sphere_radius[s0:s1]))


def collision(model) -> tuple[float, float]:
    """(t_c, speed exponent): contact duration of the lightest clump's smallest sphere against
    a like one under its pair's law (s), and how it scales with the speed (module docstring)."""
    if model.body_count == 0:
        return math.inf, 0.0
    b, s = lightest_sphere(model)
    m = int(model.sphere_material[s])
    law = model.pairs.law_of(m, m)
    k_n = model.pairs.coefficients().normal_stiffness[m, m]
    t_c = law.collision_time(0.5 * float(model.body_mass[b]), 0.5 * float(model.sphere_radius[s]),
                             float(model.pairs.e_star[m, m]), float(k_n), model.characteristic_speed)
    return t_c, law.collision_speed_exponent


def estimates(model) -> dict:
    """Both estimates and the largest step ``check`` accepts (s)."""
    r = rayleigh(model)
    c, exponent = collision(model)
    return {"rayleigh": r, "collision": c, "collision_speed_exponent": exponent,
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
            f"collision time {est['collision']:.3e} s / {COLLISION_STEPS:g} at "
            f"{model.characteristic_speed:g} m/s); pass allow_unsafe_dt=True to override")
