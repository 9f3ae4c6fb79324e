"""The tangential part shared by the contact laws: a history spring carried with the contact
and capped by Coulomb friction.

Conventions as in :mod:`rutlab.contact.laws.hertz_mindlin`: ``n`` the unit contact normal,
``xi`` the "total spring" history (m, in the tangent plane), ``v_t`` the tangential relative
velocity; forces act on body i.

Coulomb-capped spring (LIGGGHTS ``tangential_model_history.h``; the linear form is LAMMPS
``tangential linear_history``, Cundall & Strack, Geotechnique 29 (1979) 47):
    xi += v_t dt;  F_el = -S_t xi;
    |F_el| > F_c (sliding):  F_t = F_c F_el / |F_el|,  xi <- -F_t / S_t,  no damping;
    otherwise:              F_t = F_el - gamma_t v_t, scaled down to F_c if it exceeds it.
Checking the elastic part keeps sliding friction opposed to the slip even when S_t and gamma_t
change with the contact radius.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def carry_history(hx, hy, hz, nx, ny, nz, twist):
    """Carry a tangential vector to the current tangent plane (project, twist, rescale).

    ``twist`` is the rotation angle about n (rad), (dt/2) n.(w_i + w_j).  The length is kept
    (rotate-and-rescale, LAMMPS/Luding 2008), so a rigid rotation of the pair keeps |xi|.
    """
    old2 = hx * hx + hy * hy + hz * hz
    if old2 == 0.0:
        return 0.0, 0.0, 0.0
    dot = hx * nx + hy * ny + hz * nz
    px = hx - dot * nx
    py = hy - dot * ny
    pz = hz - dot * nz
    if twist != 0.0:
        # first-order rotation about n; the rescale below restores the length exactly
        cx = ny * pz - nz * py
        cy = nz * px - nx * pz
        cz = nx * py - ny * px
        px += twist * cx
        py += twist * cy
        pz += twist * cz
    new2 = px * px + py * py + pz * pz
    if new2 > 0.0 and (dot != 0.0 or twist != 0.0):
        s = math.sqrt(old2 / new2)
        px *= s
        py *= s
        pz *= s
    return px, py, pz


@njit(cache=True, inline="always")
def coulomb_spring(hx, hy, hz, vtx, vty, vtz, s_t, gamma_t, f_c, dt):
    """Tangential force on body i and the new history (module docstring), for the history
    ``(hx, hy, hz)`` already carried to the tangent plane: stiffness ``s_t`` (N/m), damping
    ``gamma_t`` (N s/m), Coulomb limit ``f_c`` = mu F_n (N), step ``dt`` (s).
    Returns (ftx, fty, ftz, hx, hy, hz).
    """
    hx += vtx * dt
    hy += vty * dt
    hz += vtz * dt
    ex = -s_t * hx
    ey = -s_t * hy
    ez = -s_t * hz
    e2 = ex * ex + ey * ey + ez * ez
    if e2 > f_c * f_c:
        # gross sliding: truncate the spring, no damping
        s = f_c / math.sqrt(e2)
        ftx = ex * s
        fty = ey * s
        ftz = ez * s
        if s_t > 0.0:
            hx = -ftx / s_t
            hy = -fty / s_t
            hz = -ftz / s_t
        return ftx, fty, ftz, hx, hy, hz
    ftx = ex - gamma_t * vtx
    fty = ey - gamma_t * vty
    ftz = ez - gamma_t * vtz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    if ft2 > f_c * f_c:
        s = f_c / math.sqrt(ft2)
        ftx *= s
        fty *= s
        ftz *= s
    return ftx, fty, ftz, hx, hy, hz
