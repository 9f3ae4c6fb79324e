"""Linear penalty contact of a node against a rigid plane, per unit area (the flat rigid ground
of the tire rig, ``rutlab.rigs.flat_ground.ground_contact``).

For a gap g < 0 (penetration), approach speed v_n and tangential velocity v_t:

    pressure   p = max(0, -k g - c v_n)                                    [Pa]
    traction   the Coulomb-capped spring of :mod:`rutlab.contact.laws.tangential` per unit
               area: history xi = -t / k_t (m), stiffness k_t (Pa/m), no damping, limit mu p;
               t = -k_t xi (stick) or mu p in the slip direction (slip)     [Pa]

k = penalty (Pa/m), c = damping (Pa s/m), k_t = tangential penalty (Pa/m), mu = friction.  The
pressure is clipped at zero (no adhesion), so the damping term never pulls; out of contact
(g >= 0) pressure and traction are zero and the history is forgotten.  This is LAMMPS's
``hooke`` normal model with ``linear_history`` tangential model, written per unit area.
"""

from __future__ import annotations

from numba import njit

from rutlab.contact.laws.tangential import carry_history, coulomb_spring


@njit(cache=True, inline="always")
def penalty_traction(gap, vn, vtx, vty, vtz, tx, ty, tz, nx, ny, nz, k, c, kt, mu, dt):
    """Pressure and traction of one node (module docstring): gap (m), approach speed vn (m/s),
    tangential velocity (m/s), previous traction (Pa), unit plane normal; k, c, kt, mu, dt.
    Returns (p, tx, ty, tz) in Pa."""
    if gap >= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    p = -k * gap - c * vn
    if p < 0.0:
        p = 0.0
    hx, hy, hz = carry_history(-tx / kt, -ty / kt, -tz / kt, nx, ny, nz, 0.0)
    tx, ty, tz, _, _, _ = coulomb_spring(hx, hy, hz, vtx, vty, vtz, kt, 0.0, mu * p, dt)
    return p, tx, ty, tz
