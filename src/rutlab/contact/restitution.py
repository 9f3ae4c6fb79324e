"""Viscous normal damping from a coefficient of restitution, with a clipped normal force.

Damping law (EDEM/LIGGGHTS ``normal_model_hertz.h``, ``reference/verification.md`` 2.4):

    F_n = (4/3) E* sqrt(R*) delta^(3/2)  -  gamma_n v_n,       gamma_n = 2 sqrt(5/6) b sqrt(S_n m*)
    F_t (damping part)                   =  -gamma_t v_t,      gamma_t = 2 sqrt(5/6) b sqrt(S_t m*)

with S_n = 2 E* sqrt(R* delta), S_t = 8 G* sqrt(R* delta) and b >= 0 a damping factor.

**Clipping convention (rutlab):** the total normal force is clipped at zero (no attraction at
the end of a contact).  With the EDEM mapping ``b = -ln e / sqrt(ln^2 e + pi^2)`` this clipping
makes the realised restitution too high (e = 0.5 gives 0.550, verification.md 2.4 table).
rutlab therefore solves for the factor ``b`` that makes the *clipped* law return the requested
e exactly.  The law is self-similar (damping ~ delta^(1/4)), so the realised restitution is a
universal function of b alone: with delta = L u, t = T tau (T^2 = m*/(K L^(1/2)),
L = v0 T, K = (4/3) E* sqrt(R*)) the impact obeys

    u'' = -u^(3/2) - sqrt(5) b u^(1/4) u',    u(0) = 0, u'(0) = 1,

and e(b) = -u'(tau_end) where tau_end is the first instant the total force reaches zero (from then
on the bodies separate freely).  ``damping_factor(e)`` inverts e(b) by Brent's method; e does
not depend on impact speed, masses or stiffness.
"""

from __future__ import annotations

import functools
import math

from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from rutlab.core.errors import require

SQRT5 = math.sqrt(5.0)


def edem_factor(restitution: float) -> float:
    """b = -ln e / sqrt(ln^2 e + pi^2), the EDEM/LIGGGHTS value (exact only with attraction)."""
    if restitution >= 1.0:
        return 0.0
    lne = math.log(restitution)
    return -lne / math.sqrt(lne * lne + math.pi * math.pi)


def clipped_restitution(b: float) -> float:
    """Realised restitution of the clipped damped Hertz impact with damping factor ``b``."""
    if b == 0.0:
        return 1.0
    c = SQRT5 * b

    def rhs(_t, y):
        u = max(y[0], 0.0)
        return [y[1], -(u**1.5) - c * u**0.25 * y[1]]

    def force_zero(_t, y):
        u = max(y[0], 0.0)
        return u**1.5 + c * u**0.25 * y[1]

    force_zero.terminal = True
    force_zero.direction = -1.0
    # start just inside contact (u ~ tau) so the event is not triggered at tau = 0
    u0 = 1e-9
    sol = solve_ivp(rhs, (0.0, 50.0), [u0, 1.0], events=force_zero, rtol=1e-11, atol=1e-14,
                    method="DOP853", dense_output=False)
    if sol.t_events[0].size:
        return float(-sol.y_events[0][0][1])
    # never reached zero force before u = 0 (cannot happen for b > 0); fall back to end state
    return float(-sol.y[1, -1])


@functools.lru_cache(maxsize=256)
def damping_factor(restitution: float) -> float:
    """Damping factor b >= 0 such that the clipped Hertz law gives restitution ``restitution``.

    ``restitution`` in (0, 1]; e = 1 gives b = 0.
    """
    require(0.0 < restitution <= 1.0, "restitution", restitution, "a number in (0, 1]")
    if restitution == 1.0:
        return 0.0
    f = lambda b: clipped_restitution(b) - restitution  # noqa: E731
    lo, hi = 0.0, max(1.0, 4.0 * edem_factor(restitution))
    while f(hi) > 0.0:
        hi *= 2.0
    return float(brentq(f, lo, hi, xtol=1e-12, rtol=1e-12))

