"""FE blow-up diagnosis: the structured NumericalError of the solver's checks.

``rutlab.fem.solver.stage_check`` runs, every step, before anything is advanced:

1. **non-finite** ("non-finite"): NaN or inf in a node position ``state.x`` or half-step
   velocity ``state.v`` (:func:`first_non_finite_node`, one serial pass over the nodes: the
   Jacobian check below sees a NaN position only through its elements and a NaN velocity not at
   all until it has moved the node).  The diagnosis names the node, its elements and, if the
   force of the previous step or the external force given to this step is non-finite there,
   says so.
2. **inverted element** ("inverted element"): J = det F <= 0 (or NaN) in an element (the
   element kernel computes it anyway; ``reduce_elements`` finds the worst).  Named: the
   element, its centroid, J, its nodes and material set; the likely cause is the time step if
   dt exceeds the Courant limit of the last good step, else the loads: prescribed motion of
   its nodes, contact or pressure forces, too soft a material.
3. **unstable time step** ("unstable time step"): with ``options.check_time_step``, dt above
   the un-factored Courant limit of the worst element, L_e / (Q + sqrt(Q^2 + c^2)).

The state is left at t_n (nothing has been integrated yet) in all three cases.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rutlab.core.errors import NumericalError


@njit(cache=True)
def first_non_finite_node(x, v):
    """(node, what) of the first node with a non-finite position (what 0) or velocity (what 1),
    (-1, -1) if all are finite.  x, v (N, 3)."""
    for n in range(x.shape[0]):
        zx = x[n, 0] * 0.0 + x[n, 1] * 0.0 + x[n, 2] * 0.0   # NaN for NaN and inf
        zv = v[n, 0] * 0.0 + v[n, 1] * 0.0 + v[n, 2] * 0.0
        if zx != 0.0:
            return n, 0
        if zv != 0.0:
            return n, 1
    return -1, -1


def _elements_of(model, node) -> list[int]:
    lo, hi = model.node_elem_ptr[node], model.node_elem_ptr[node + 1]
    return sorted({int(e) // 8 for e in model.node_elem_entry[lo:hi]})


def _base(state) -> dict:
    return {"solver": "fem", "time": float(state.time), "step": int(state.step_count)}


def _courant_cause(model, state, dt) -> tuple[str, str] | None:
    """The time step as the cause, if dt exceeds the Courant limit of the last good step."""
    est = state.time_step_limit
    if np.isfinite(est) and est > 0.0:
        raw = est / model.options.time_step_safety
        if dt > raw * (1.0 + 1e-12):
            return (f"time step {dt:.3g} s is {dt / raw:.3g}x the FE Courant limit {raw:.3g} s of the last good step",
                    f"reduce dt to at most {est:.3g} s (state.time_step_limit), or use mass scaling")
    return None


def non_finite_node(model, state, node: int, what: int, dt: float, external, has_external: bool) -> NumericalError:
    field = "position x" if what == 0 else "velocity v"
    nx = int(np.count_nonzero(~np.all(np.isfinite(state.x), axis=1)))
    nv = int(np.count_nonzero(~np.all(np.isfinite(state.v), axis=1)))
    elements = _elements_of(model, node)
    prev_force = state.node_force[node]
    if has_external and not np.all(np.isfinite(external[node])):
        cause = (f"the external (contact) force given to this step is non-finite on node {node}",
                 "check the forces passed as external_force (the coupling's node_force)")
    elif not np.all(np.isfinite(prev_force)):
        cause = (f"the total force on node {node} at the previous step was non-finite "
                 f"({prev_force.tolist()} N): a non-finite external, pressure or element force",
                 "check the external forces and loads of the previous step")
    else:
        cause = _courant_cause(model, state, dt) or (
            f"a non-finite {field.split()[0]} was set on node {node} (not produced by the forces of the "
            "last step, which were finite)", f"check what set state.{field.split()[1]} of node {node}")
    pos = state.x[node].copy()
    return NumericalError(
        f"fem non-finite: node {node} has a non-finite {field} at t = {state.time:.9g} s",
        what="non-finite", entity="node", index=int(node), position=pos, quantity=field,
        value=(state.x[node] if what == 0 else state.v[node]).copy(), cause=cause[0], hint=cause[1],
        related={"elements": elements, "non_finite_positions": nx, "non_finite_velocities": nv,
                 "reference_position": model.node_reference[node].copy()}, **_base(state))


def inverted_element(model, state, e: int, jac: float, dt: float) -> NumericalError:
    nodes = model.element_nodes[e]
    xe = state.x[nodes]
    centroid = xe.mean(axis=0)
    mat = model.material_names[model.element_material[e]]
    table = model.node_dof_table[nodes]
    driven = [int(n) for n, row in zip(nodes, table) if np.any(row > 0)]
    fixed = [int(n) for n, row in zip(nodes, table) if np.any(row == 0) and not np.any(row > 0)]
    ve = state.v[nodes]
    speed = float(np.sqrt((ve * ve).sum(axis=1)).max())
    courant = _courant_cause(model, state, dt)
    size = float(model.element_volume[e]) ** (1.0 / 3.0)
    if driven:
        vd = state.v[driven]
        vmax = float(np.sqrt((vd * vd).sum(axis=1)).max())
        per_step = f", {vmax * dt / size:.3g} of the element size per step" if dt > 0.0 else ""
        cause = (f"the element is crushed by the prescribed motion of its nodes {driven} ({vmax:.3g} m/s"
                 f"{per_step})"
                 + (f"; the time step {dt:.3g} s is also above the Courant limit of the last good step "
                    f"{state.time_step_limit / model.options.time_step_safety:.3g} s, which shrinks as the "
                    "element collapses" if courant else ""),
                 "check the prescribed velocity tables of these nodes (magnitude, units, duration)")
    elif courant:
        cause = courant
    else:
        cause = (f"the element is crushed by its loads (contact, pressure, applied forces): dt {dt:.3g} s is "
                 f"within the Courant limit; fastest node {speed:.3g} m/s",
                 f"check the loads on it, stiffen material set {mat!r} or refine the mesh; hourglass "
                 "modes show as inversion of soft, coarse elements")
    summary = (f"element {e} inverted or non-finite at t = {state.time:.9g} s (J = {jac!r}, nodes "
               f"{nodes.tolist()}, material set {mat!r}); reduce the time step or check loads")
    return NumericalError(
        summary, what="inverted element", entity="element", index=int(e), position=centroid,
        quantity="J = det F", value=float(jac), bound=0.0, cause=cause[0], hint=cause[1],
        related={"nodes": nodes.tolist(), "material_set": mat, "prescribed_nodes": driven, "fixed_nodes": fixed,
                 "fastest_node_speed": speed}, **_base(state))


def unstable_time_step(model, state, e: int, dt: float, limit: float) -> NumericalError:
    nodes = model.element_nodes[e]
    centroid = state.x[nodes].mean(axis=0)
    mat = model.material_names[model.element_material[e]]
    safe = model.options.time_step_safety * limit
    summary = (f"time step {dt:.6g} s exceeds the stability limit {limit:.6g} s of element {e} at "
               f"t = {state.time:.9g} s (stable estimate x{model.options.time_step_safety} = {safe:.6g} s); use "
               f"state.time_step_limit, or mass scaling")
    return NumericalError(
        summary, what="unstable time step", entity="element", index=int(e), position=centroid,
        quantity="dt (s)", value=float(dt), bound=float(limit),
        cause=(f"time step {dt:.3g} s is {dt / limit:.3g}x the Courant limit {limit:.3g} s of element {e} "
               f"(material set {mat!r}: element size over its dilatational wave speed)"),
        hint=(f"use dt <= {safe:.3g} s (state.time_step_limit), or set_mass_scaling on set {mat!r}"),
        related={"nodes": nodes.tolist(), "material_set": mat, "J": float(state.element_jacobian[e])},
        **_base(state))
