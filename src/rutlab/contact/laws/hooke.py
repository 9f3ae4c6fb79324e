"""Linear spring-dashpot (Hooke) contact law with the Coulomb-capped tangential spring.

The LAMMPS ``pair granular hooke`` / ``tangential linear_history`` and LIGGGHTS
``hooke/stiffness`` family, with rutlab's clipped normal force.  Conventions (n, delta, v, forces
on body i) as in :mod:`rutlab.contact.laws.hertz_mindlin`.

Normal:      F_n = max(0, k_n delta - gamma_n v_n),   gamma_n = 2 zeta sqrt(k_n m*)
Tangential:  the spring of :mod:`rutlab.contact.laws.tangential` with S_t = k_t and
             gamma_t = 2 zeta sqrt(k_t m*) (the same damping ratio zeta), limit mu F_n.
Rolling:     EPSD2 with k_r = k_t R*^2 (:func:`rutlab.contact.laws.hertz_mindlin.epsd2_rolling`).

k_n and k_t (N/m) are pair constants (``rutlab.contact.materials.PairTable``).  The damping
ratio zeta is set from the requested restitution e through the clipped law's exact restitution
(Schwager & Poeschel, "Coefficient of restitution and linear-dashpot model revisited", Granular
Matter 9 (2007) 465).  In the time unit 1/omega_0, omega_0 = sqrt(k_n/m*), a head-on impact obeys
u'' + 2 zeta u' + u = 0, u(0) = 0, u'(0) = 1, and the contact ends when the force vanishes,
u + 2 zeta u' = 0 (before u = 0: the clipped law never pulls).  Solving that condition:

    zeta < 1:  omega = sqrt(1 - zeta^2),  tau = atan2(2 zeta omega, 2 zeta^2 - 1) / omega
    zeta = 1:  tau = 2
    zeta > 1:  Omega = sqrt(zeta^2 - 1), tau = ln((zeta + Omega)/(zeta - Omega)) / Omega

and at that instant u' = -exp(-zeta tau) exactly, so e(zeta) = exp(-zeta tau(zeta)) and the
contact lasts t_c = tau(zeta) / omega_0 (pi / omega_0 undamped).  ``damping_ratio(e)`` inverts
e(zeta), which falls monotonically from 1 (zeta = 0) to 0 (zeta -> inf, e ~ 1/(4 zeta^2)).
"""

from __future__ import annotations

import functools
import math

from numba import njit
from scipy.optimize import brentq

from rutlab.contact.laws.tangential import carry_history, coulomb_spring
from rutlab.core.errors import require


@njit(cache=True, inline="always")
def contact_response(delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, k_n, k_t, m_star, zeta, mu, dt):
    """Full linear response of one contact: force on body i and the new history.

    Arguments as in :func:`rutlab.contact.laws.hertz_mindlin.contact_response`, with the pair
    stiffnesses ``k_n``, ``k_t`` (N/m) and damping ratio ``zeta``.
    Returns (fx, fy, fz, hx, hy, hz, fn, s_t) with s_t = k_t the tangential stiffness.
    """
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    fn = k_n * delta - 2.0 * zeta * math.sqrt(k_n * m_star) * vn
    if fn < 0.0:
        fn = 0.0
    hx, hy, hz = carry_history(hx, hy, hz, nx, ny, nz, 0.5 * dt * spin_n)
    ftx, fty, ftz, hx, hy, hz = coulomb_spring(hx, hy, hz, vtx, vty, vtz, k_t,
                                               2.0 * zeta * math.sqrt(k_t * m_star), mu * fn, dt)
    return fn * nx + ftx, fn * ny + fty, fn * nz + ftz, hx, hy, hz, fn, k_t


def contact_duration(zeta: float) -> float:
    """tau(zeta): duration of the clipped damped impact in units of 1/omega_0 (module docstring)."""
    require(zeta >= 0.0 and math.isfinite(zeta), "damping ratio", zeta, "zeta >= 0")
    if zeta < 1.0:
        omega = math.sqrt(1.0 - zeta * zeta)
        return math.atan2(2.0 * zeta * omega, 2.0 * zeta * zeta - 1.0) / omega
    if zeta == 1.0:
        return 2.0
    big = math.sqrt(zeta * zeta - 1.0)
    return math.log((zeta + big) / (zeta - big)) / big


def clipped_restitution(zeta: float) -> float:
    """e(zeta) = exp(-zeta tau(zeta)), the restitution the clipped linear law returns."""
    return math.exp(-zeta * contact_duration(zeta))


@functools.lru_cache(maxsize=256)
def damping_ratio(restitution: float) -> float:
    """Damping ratio zeta >= 0 for which the clipped linear law returns ``restitution`` in (0, 1]."""
    require(0.0 < restitution <= 1.0, "restitution", restitution, "a number in (0, 1]")
    if restitution == 1.0:
        return 0.0
    hi = 1.0
    while clipped_restitution(hi) > restitution:
        hi *= 2.0
    return float(brentq(lambda z: clipped_restitution(z) - restitution, 0.0, hi, xtol=1e-14, rtol=1e-14))


def collision_time(m_star: float, k_n: float) -> float:
    """Duration of an undamped linear impact, pi sqrt(m*/k_n) (s): independent of the speed."""
    return math.pi * math.sqrt(m_star / k_n)
