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

six equations for c and d (solved; J is regular unless the tied nodes lie on one line).  The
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

from rutlab.core.errors import InputError, require


def relative_damping_force(model, state, body: str, alpha: float, out: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) damping force f_a (module docstring) relative to rigid body ``body``; ``alpha``
    (1/s) >= 0.  The nodes tied to the body carry the reaction (module docstring).  Uses the
    state's half-step velocities."""
    require(np.isfinite(alpha) and alpha >= 0.0, "relative_damping.alpha", alpha, ">= 0 (1/s)")
    b = model.body_index(body)
    center = state.body_position[b]
    rel = np.subtract(state.x, center, out=np.empty_like(state.x))
    v_rigid = np.cross(state.body_omega[b], rel)
    v_rigid += state.body_velocity[b]
    f = np.subtract(state.v, v_rigid, out=out if out is not None else np.empty_like(state.x))
    f *= (-alpha * model.node_mass)[:, None]
    tied = model.body_node[model.body_node_ptr[b]:model.body_node_ptr[b + 1]]
    f[tied] = 0.0
    force = f.sum(axis=0)
    moment = np.cross(rel, f).sum(axis=0)
    try:
        f[tied] = _rigid_link_forces(rel[tied], -force, -moment)
    except np.linalg.LinAlgError:
        raise InputError(f"rigid_body[{body}] tied nodes", int(tied.size),
                         "nodes not all on one line (they take the relative damping's reaction moment)") from None
    return f


def _rigid_link_forces(r: np.ndarray, force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """Forces g_k = c + d x r_k on points r (k, 3) (about the body's reference point) whose
    resultant is ``force`` and whose moment is ``moment`` (module docstring)."""
    s = r.sum(axis=0)
    skew = np.array([[0.0, -s[2], s[1]], [s[2], 0.0, -s[0]], [-s[1], s[0], 0.0]])
    j = np.eye(3) * np.einsum("ki,ki->", r, r) - r.T @ r
    a = np.block([[r.shape[0] * np.eye(3), -skew], [skew, j]])
    cd = np.linalg.solve(a, np.concatenate([force, moment]))
    return cd[:3] + np.cross(cd[3:], r)
