"""Relative (deformation) damping: mass-proportional damping of the motion relative to a rigid body,
as an internal force between the mesh and the body.

    f_a = -alpha m_a (v_a - V - Omega x (x_a - X))                               (N)

for every node a not tied to the body, with m_a the lumped nodal mass (kg), v_a, x_a the node
velocity and position, and V, Omega, X the body's velocity, angular velocity and reference
point.  Unlike Rayleigh mass damping (-alpha m v) it leaves rigid motion of the whole mesh with
the body (a tire rolling with its rim) undamped and removes only the deformation velocities:
the same idea as LS-DYNA's ``*DAMPING_RELATIVE`` (LS-DYNA Keyword User's Manual, Vol. I).

**Reaction on the body.** It stands for the dissipation inside the part (rubber hysteresis), so
it must not push the part and body as a whole: by Newton's third law the body takes the opposite
resultant, F = sum_a f_a and M = sum_a (x_a - X) x f_a, on its tied nodes.  Their forces are the
rigid-link field g_k = c + d x r_k (r_k = x_k - X) with sum_k g_k = -F and sum_k r_k x g_k = -M:

    n c - [S]x d = -F,   [S]x c + J d = -M,   S = sum_k r_k,   J = sum_k (|r_k|^2 I - r_k r_k^T),

six equations for c and d.  Eliminating c, J_c d = -M + S x F / n and c = (-F + S x d) / n, with
J_c = J + [S]x [S]x / n the same sum about the tied nodes' centroid: regular unless the tied
nodes lie on one line (an input error).  The
mesh and body then keep their momentum and angular momentum about X exactly, and the damping's
power, sum_a f_a . (v_a - V - Omega x r_a), is never positive: the force is dissipative for every
motion.  Without the reaction the deformation momentum of a rolling, flattened tire (its contact
patch slower than the rigid rotation) made the damping a net external force on the tire, about
100 N forward on the suite's small soil-bin case, and it fed the loaded tire's vertical bounce
(the patch nodes, held by the ground, were pushed along with the rim's vertical velocity).

The force is returned for the caller to apply as an external nodal force; its work is then
counted in the FE energy balance as external work.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rutlab.core.errors import InputError, require


def relative_damping_force(model, state, body: str, alpha: float, out: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) damping force f_a (module docstring) relative to rigid body ``body``; ``alpha``
    (1/s) >= 0.  The nodes tied to the body carry the reaction (module docstring).  Uses the
    state's half-step velocities."""
    require(np.isfinite(alpha) and alpha >= 0.0, "relative_damping.alpha", alpha, ">= 0 (1/s)")
    b = model.body_index(body)
    tied = model.body_node[model.body_node_ptr[b]:model.body_node_ptr[b + 1]]
    f = out if out is not None else np.empty_like(state.x)
    if not _damping_kernel(state.x, state.v, model.node_mass, tied, state.body_position[b], state.body_velocity[b],
                           state.body_omega[b], alpha, f):
        raise InputError(f"rigid_body[{body}] tied nodes", int(tied.size),
                         "nodes not all on one line (they take the relative damping's reaction moment)")
    return f


@njit(cache=True)
def _damping_kernel(x, v, mass, tied, center, velocity, omega, alpha, f):
    """f (written) for every node: -alpha m (v - V - Omega x r) on the free nodes, the rigid-link
    reaction c + d x r on the tied ones (module docstring).  False if the 6 x 6 system is
    singular (tied nodes on one line)."""
    n = x.shape[0]
    is_tied = np.zeros(n, np.bool_)
    for k in range(tied.shape[0]):
        is_tied[tied[k]] = True
    fx = fy = fz = mx = my = mz = 0.0
    for a in range(n):
        if is_tied[a]:
            continue
        rx = x[a, 0] - center[0]
        ry = x[a, 1] - center[1]
        rz = x[a, 2] - center[2]
        c = -alpha * mass[a]
        gx = c * (v[a, 0] - velocity[0] - (omega[1] * rz - omega[2] * ry))
        gy = c * (v[a, 1] - velocity[1] - (omega[2] * rx - omega[0] * rz))
        gz = c * (v[a, 2] - velocity[2] - (omega[0] * ry - omega[1] * rx))
        f[a, 0] = gx
        f[a, 1] = gy
        f[a, 2] = gz
        fx += gx
        fy += gy
        fz += gz
        mx += ry * gz - rz * gy
        my += rz * gx - rx * gz
        mz += rx * gy - ry * gx
    # rigid-link field on the tied nodes: n c - [S]x d = -F, [S]x c + J d = -M; eliminating c,
    # J_c d = -M + S x F / n with J_c = J + [S]x[S]x / n (J about the tied nodes' centroid), then
    # c = (-F + S x d) / n.  J_c is singular exactly when the tied nodes lie on one line.
    nt = tied.shape[0]
    if nt == 0:
        return False
    s = np.zeros(3)
    J = np.zeros((3, 3))
    rr = 0.0
    for k in range(nt):
        a = tied[k]
        r0 = x[a, 0] - center[0]
        r1 = x[a, 1] - center[1]
        r2 = x[a, 2] - center[2]
        s[0] += r0
        s[1] += r1
        s[2] += r2
        rr += r0 * r0 + r1 * r1 + r2 * r2
        J[0, 0] -= r0 * r0
        J[0, 1] -= r0 * r1
        J[0, 2] -= r0 * r2
        J[1, 1] -= r1 * r1
        J[1, 2] -= r1 * r2
        J[2, 2] -= r2 * r2
    ss = s[0] * s[0] + s[1] * s[1] + s[2] * s[2]
    for i in range(3):
        J[i, i] += rr - ss / nt
        for j in range(i, 3):
            J[i, j] += s[i] * s[j] / nt
            J[j, i] = J[i, j]
    if not np.isfinite(J).all() or not np.isfinite(fx + fy + fz + mx + my + mz):
        for k in range(nt):               # a blown-up state: NaN onward, for the solver's health check
            f[tied[k], 0] = np.nan
            f[tied[k], 1] = np.nan
            f[tied[k], 2] = np.nan
        return True
    w = np.linalg.eigvalsh(J)
    if w[2] <= 0.0 or w[0] <= 1e-12 * w[2]:
        return False
    rhs = np.array([-mx + (s[1] * fz - s[2] * fy) / nt,
                    -my + (s[2] * fx - s[0] * fz) / nt,
                    -mz + (s[0] * fy - s[1] * fx) / nt])
    d = np.linalg.solve(J, rhs)
    c0 = (-fx + s[1] * d[2] - s[2] * d[1]) / nt
    c1 = (-fy + s[2] * d[0] - s[0] * d[2]) / nt
    c2 = (-fz + s[0] * d[1] - s[1] * d[0]) / nt
    cd = np.array([c0, c1, c2, d[0], d[1], d[2]])
    for k in range(tied.shape[0]):
        a = tied[k]
        rx = x[a, 0] - center[0]
        ry = x[a, 1] - center[1]
        rz = x[a, 2] - center[2]
        f[a, 0] = cd[0] + cd[4] * rz - cd[5] * ry
        f[a, 1] = cd[1] + cd[5] * rx - cd[3] * rz
        f[a, 2] = cd[2] + cd[3] * ry - cd[4] * rx
    return True
