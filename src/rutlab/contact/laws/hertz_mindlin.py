"""Hertz-Mindlin contact law with tangential history, restitution damping and Coulomb friction.

Scalar Numba functions of one contact; the loop kernels of ``dem`` (sphere-sphere, sphere-wall)
and ``coupling`` (sphere-segment) call :func:`contact_response` through the dispatcher
:func:`rutlab.contact.laws.pair.pair_response`.  Sources: ``reference/verification.md``
sections 2.2-2.4, LIGGGHTS ``normal_model_hertz.h`` and ``tangential_model_history.h``, LAMMPS
``gran_sub_mod_tangential.cpp`` (``rotate_rescale_vec``, Luding 2008 Gran. Matter 10:235 eq. 17), Yade ``ScGeom::rotate`` (twist of the history).

Conventions.  ``n`` is the unit normal pointing from body j to body i; ``delta > 0`` the overlap;
``v`` = (v_i + w_i x r_ic) - (v_j + w_j x r_jc) the relative velocity of the contact point, with
lever arms r from each body's centre of mass; v_n = v . n (< 0 when approaching).  Forces are
those acting on body i (body j receives the opposite).

Normal:      a = sqrt(R* delta),  S_n = 2 E* a,
             F_n = max(0, (4/3) E* a delta - gamma_n v_n),   gamma_n = 2 sqrt(5/6) b sqrt(S_n m*)
             (clipped at zero; ``b`` is mapped so that the clipped law returns the requested
             restitution, see ``rutlab.contact.restitution``).
Tangential:  "total spring" history xi (m), S_t = 8 G* a, gamma_t = 2 sqrt(5/6) b sqrt(S_t m*):
             1. carry xi to the current tangent plane: project, rotate by the mean twist
                (dt/2) n.(w_i + w_j) about n, and rescale to its previous length;
             2. xi += v_t dt;
             3. F_el = -S_t xi; if |F_el| > mu F_n (sliding): F_t = mu F_n F_el/|F_el|,
                xi <- -F_t/S_t, no damping (LIGGGHTS);
             4. otherwise F_t = F_el - gamma_t v_t, capped at mu F_n.
Rolling (EPSD2, LIGGGHTS ``rolling_model_epsd2.h``, Ai et al. 2011): M_r (on i) incremental,
             M_r <- P_n(M_r) - k_r w_r dt,  k_r = S_t R*^2,  w_r = tangential part of (w_i - w_j),
             |M_r| <= mu_r R* F_n.
"""

from __future__ import annotations

import math

from numba import njit

from rutlab.contact.laws.tangential import carry_history, coulomb_spring

DAMPING_SCALE = 2.0 * math.sqrt(5.0 / 6.0)


@njit(cache=True, inline="always")
def hertz_normal(delta, vn, e_star, r_star, m_star, b):
    """Normal force magnitude (clipped >= 0) and the tangential stiffness inputs.

    Returns (F_n, a) with a = sqrt(R* delta) the contact radius.  Units: N, m.
    """
    a = math.sqrt(r_star * delta)
    s_n = 2.0 * e_star * a
    gamma_n = DAMPING_SCALE * b * math.sqrt(s_n * m_star)
    fn = (4.0 / 3.0) * e_star * a * delta - gamma_n * vn
    if fn < 0.0:
        fn = 0.0
    return fn, a


@njit(cache=True, inline="always")
def mindlin_tangential(hx, hy, hz, vtx, vty, vtz, a, fn, g_star, m_star, b, mu, dt):
    """Tangential force on body i and the updated history (already carried to the plane):
    the Coulomb-capped spring :func:`rutlab.contact.laws.tangential.coulomb_spring` with the
    Mindlin stiffness S_t = 8 G* a and the damping gamma_t = 2 sqrt(5/6) b sqrt(S_t m*).
    Returns (ftx, fty, ftz, hx, hy, hz).
    """
    s_t = 8.0 * g_star * a
    return coulomb_spring(hx, hy, hz, vtx, vty, vtz, s_t, DAMPING_SCALE * b * math.sqrt(s_t * m_star), mu * fn, dt)


@njit(cache=True, inline="always")
def epsd2_rolling(mx, my, mz, wrx, wry, wrz, nx, ny, nz, s_t, fn, r_star, mu_r, dt):
    """EPSD2 rolling-resistance torque on body i (N m), incremental and capped.

    ``(mx, my, mz)`` is the previous torque (the history); ``w_r`` the relative angular velocity
    w_i - w_j.  Both are reduced to their parts perpendicular to n (no twisting resistance).
    ``s_t`` is the contact's tangential stiffness (N/m, the last result of
    :func:`rutlab.contact.laws.pair.pair_response`): k_r = s_t R*^2.
    """
    dot = mx * nx + my * ny + mz * nz
    mx -= dot * nx
    my -= dot * ny
    mz -= dot * nz
    dw = wrx * nx + wry * ny + wrz * nz
    wrx -= dw * nx
    wry -= dw * ny
    wrz -= dw * nz
    k_r = s_t * r_star * r_star
    mx -= k_r * wrx * dt
    my -= k_r * wry * dt
    mz -= k_r * wrz * dt
    m2 = mx * mx + my * my + mz * mz
    mmax = mu_r * r_star * fn
    if m2 > mmax * mmax:
        if m2 > 0.0:
            s = mmax / math.sqrt(m2)
            mx *= s
            my *= s
            mz *= s
    return mx, my, mz


@njit(cache=True, inline="always")
def contact_response(delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, e_star, g_star, r_star,
                     m_star, b, mu, dt):
    """Full Hertz-Mindlin response of one contact: force on body i and the new history.

    ``v`` is the relative contact-point velocity (i minus j), ``spin_n`` = n.(w_i + w_j) (for
    the twist of the history).  Returns (fx, fy, fz, hx, hy, hz, fn, s_t) with
    s_t = 8 G* a the tangential stiffness (N/m).
    """
    vn = vx * nx + vy * ny + vz * nz
    vtx = vx - vn * nx
    vty = vy - vn * ny
    vtz = vz - vn * nz
    fn, a = hertz_normal(delta, vn, e_star, r_star, m_star, b)
    hx, hy, hz = carry_history(hx, hy, hz, nx, ny, nz, 0.5 * dt * spin_n)
    ftx, fty, ftz, hx, hy, hz = mindlin_tangential(hx, hy, hz, vtx, vty, vtz, a, fn, g_star,
                                                   m_star, b, mu, dt)
    return fn * nx + ftx, fn * ny + fty, fn * nz + ftz, hx, hy, hz, fn, 8.0 * g_star * a
