"""Effective contact properties of a pair of bodies (Hertz-Mindlin).

Equations (``reference/verification.md`` section 2.1, LIGGGHTS ``createYeff``/``createGeff``):

    E* = [ (1 - nu1^2)/E1 + (1 - nu2^2)/E2 ]^-1
    G* = [ (2 - nu1)/G1 + (2 - nu2)/G2 ]^-1,      G = E / (2 (1 + nu))
    R* = R1 R2 / (R1 + R2)       (R* = R1 against a plane)
    m* = m1 m2 / (m1 + m2)       (m* = m1 against a wall or fixed body)

Hertz collision time of an elastic impact at the normal speed v (Johnson, Contact Mechanics,
1985, eq. 11.24; verification.md section 1, closed form):

    t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5)

A rigid body is given ``E = inf``; its compliance term then drops out.  The seed paper's
equations (15)-(17) are garbled and are not used.
"""

from __future__ import annotations

import math

from numba import njit


def shear_modulus(young: float, poisson: float) -> float:
    """G = E / (2 (1 + nu)), Pa."""
    return young / (2.0 * (1.0 + poisson))


def hertz_collision_time(m_star: float, r_star: float, e_star: float, speed: float) -> float:
    """t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5), s (module docstring); m* kg, R* m, E* Pa, v m/s."""
    return 2.868 * (m_star**2 / (r_star * e_star**2 * speed)) ** 0.2


def effective_young(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """E* in Pa; ``inf`` for a rigid body drops its term."""
    c = 0.0
    if math.isfinite(e1):
        c += (1.0 - nu1 * nu1) / e1
    if math.isfinite(e2):
        c += (1.0 - nu2 * nu2) / e2
    if c == 0.0:
        raise ValueError("both bodies are rigid: E* is infinite")
    return 1.0 / c


def effective_shear(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """G* in Pa (Mindlin), with G_i = E_i / (2 (1 + nu_i)); rigid bodies drop their term."""
    c = 0.0
    if math.isfinite(e1):
        c += (2.0 - nu1) / shear_modulus(e1, nu1)
    if math.isfinite(e2):
        c += (2.0 - nu2) / shear_modulus(e2, nu2)
    if c == 0.0:
        raise ValueError("both bodies are rigid: G* is infinite")
    return 1.0 / c


@njit(cache=True, inline="always")
def reduced(a: float, b: float) -> float:
    """a b / (a + b): R* of two spheres or m* of two bodies."""
    return a * b / (a + b)
