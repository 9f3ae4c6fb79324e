"""The one dispatcher of the particle contact laws: every sphere contact (sphere-sphere,
sphere-wall, sphere-segment) calls :func:`pair_response` with its pair's law kind
(``rutlab.contact.laws.PAIR_LAWS``) and pair coefficients."""

from __future__ import annotations

from numba import njit

from rutlab.contact.laws import HOOKE, hertz_mindlin, hooke


@njit(cache=True, inline="always")
def pair_response(law, delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, e_star, g_star, k_n, k_t,
                  r_star, m_star, damping, mu, dt):
    """Force on body i, new tangential history, normal force and tangential stiffness of one
    contact under law ``law`` (conventions of :mod:`rutlab.contact.laws.hertz_mindlin`).

    E*, G* (Pa) serve the Hertz-Mindlin law, k_n, k_t (N/m) the linear one; ``damping`` is the
    law's own damping parameter.  Returns (fx, fy, fz, hx, hy, hz, fn, s_t); s_t (N/m) sets the
    EPSD2 rolling stiffness k_r = s_t R*^2.
    """
    if law == HOOKE:
        return hooke.contact_response(delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, k_n, k_t,
                                      m_star, damping, mu, dt)
    return hertz_mindlin.contact_response(delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, e_star,
                                          g_star, r_star, m_star, damping, mu, dt)
