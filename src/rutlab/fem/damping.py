"""Relative (deformation) damping: mass-proportional damping of the motion relative to a rigid body.

    f_a = -alpha m_a (v_a - V - Omega x (x_a - X))                               (N)

for every node a not tied to the body, with m_a the lumped nodal mass (kg), v_a, x_a the node
velocity and position, and V, Omega, X the body's velocity, angular velocity and reference
point.  Unlike Rayleigh mass damping (-alpha m v) it leaves rigid motion of the whole mesh with
the body (a tire rolling with its rim) undamped and removes only the deformation velocities:
the same idea as LS-DYNA's ``*DAMPING_RELATIVE`` (LS-DYNA Keyword User's Manual, Vol. I).
The force is returned for the caller to apply as an external nodal force; its work is then
counted in the FE energy balance as external work.
"""

from __future__ import annotations

import numpy as np

from rutlab.core.errors import require


def relative_damping_force(model, state, body: str, alpha: float, out: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) damping force f_a (module docstring) relative to rigid body ``body``; ``alpha``
    (1/s) >= 0.  Nodes tied to the body get 0.  Uses the state's half-step velocities."""
    require(np.isfinite(alpha) and alpha >= 0.0, "relative_damping.alpha", alpha, ">= 0 (1/s)")
    b = model.body_index(body)
    rel = np.subtract(state.x, state.body_position[b], out=np.empty_like(state.x))
    v_rigid = np.cross(state.body_omega[b], rel)
    v_rigid += state.body_velocity[b]
    f = np.subtract(state.v, v_rigid, out=out if out is not None else np.empty_like(state.x))
    f *= (-alpha * model.node_mass)[:, None]
    tied = model.body_node[model.body_node_ptr[b]:model.body_node_ptr[b + 1]]
    f[tied] = 0.0
    return f
