"""Several explicit FE steps in one compiled call: the FE sub-steps of a coupled step.

``advance(model, state, dt, count, external_force)`` does what ``count`` calls of
:func:`rutlab.fem.solver.step` do, in the same order and with the same kernels (element forces,
the checks, follower pressure, assembly, rigid bodies, the central-difference update, the energy
accounting), but inside one Numba function: no Python, no record building and no per-stage
timers between the stages and the sub-steps.  The results are the same bits as the stage by
stage step.  The parallel stage kernels stay parallel; the loop between them is serial.

A failed check (non-finite node, inverted element, dt above the Courant limit) stops the loop at
the sub-step that failed, before anything of that sub-step is written but the element outputs
and ``time_step_limit``, and raises the same :class:`NumericalError` as ``step`` would (its
diagnosis built by :mod:`rutlab.fem.health` from the state as it is then).  The wall time of the
call goes to ``state.stage_seconds["substeps"]``.
"""

from __future__ import annotations

import time as _time

import numpy as np
from numba import njit

from rutlab.core.errors import InputError
from rutlab.core.threads import serial_below
from rutlab.fem import health as H
from rutlab.fem.health import first_non_finite_node
from rutlab.fem.kernels import assemble_forces, element_forces, integrate_nodes, pressure_forces, reduce_elements
from rutlab.fem.records import (Assembly, BodyState, ElementOutputs, FaceLoads, Loads, NodeUpdate, StepRecords,
                                Viscosity)
from rutlab.fem.rigid_bodies import rigid_body_update

OK, NON_FINITE_NODE, INVERTED_ELEMENT, UNSTABLE_TIME_STEP = 0, 1, 2, 3
"""Status codes of :func:`advance_kernel`."""

CLOCK = ("time", "dt_prev", "step_count")
ENERGY = ("energy_time", "energy_kinetic", "energy_internal", "energy_hourglass", "energy_damping",
          "work_external_force", "work_pressure", "work_constraint", "work_body_load", "energy_initial",
          "energy_scale", "balance_error", "time_step_limit")
"""The FemState scalars the kernel advances, in the order of its ``clock`` and ``energy`` arrays."""


@njit(cache=True)
def _energies(block_sums, body_energy, has_bodies, acc, clock, energy, dt, u, h, pw):
    """``rutlab.fem.solver.stage_energy`` on the arrays: energies at t_n, the accumulators
    ``acc`` (external, pressure, constraint, body load, damping work) advanced by the forward
    half interval, the balance error."""
    s = np.zeros(block_sums.shape[1])
    for b in range(block_sums.shape[0]):
        for j in range(block_sums.shape[1]):
            s[j] += block_sums[b, j]
    be = np.zeros(5)
    if has_bodies:
        for b in range(body_energy.shape[0]):
            for j in range(5):
                be[j] += body_energy[b, j]
    dt_prev = clock[1]
    back = (s[1], s[3], s[7] + be[1], be[3], -s[5] + 0.5 * dt_prev * pw)
    fwd = (s[2], s[4], s[8] + be[2], be[4], -s[6] + 0.5 * dt * pw)
    now = np.empty(5)
    for j in range(5):
        now[j] = acc[j] + back[j]
        acc[j] = now[j] + fwd[j]
    energy[0] = clock[0]
    energy[1] = s[0] + be[0]
    energy[2] = u
    energy[3] = h
    energy[5] = now[0]; energy[6] = now[1]; energy[7] = now[2]; energy[8] = now[3]
    energy[4] = now[4]
    stored = energy[1] + energy[2] + energy[3]
    if clock[2] == 0:
        energy[9] = stored
    work = energy[5] + energy[6] + energy[7] + energy[8]
    energy[10] = max(energy[10], stored, abs(work), energy[4])
    bal = stored + energy[4] - work - energy[9]
    energy[11] = abs(bal) / energy[10] if energy[10] > 0.0 else 0.0


@njit(cache=True)
def advance_kernel(rec, loads, count, dt, safety, check_dt, clock, energy, acc):
    """``count`` FE steps of dt (s) on the records ``rec`` (``StepRecords``) and ``loads``;
    clock (time, dt_prev, step_count), energy (``ENERGY``) and acc (5,) updated in place.
    Returns (status, index, value): OK, or the failed check with the node / element and the
    detail (what was not finite: 0 position, 1 velocity; the Jacobian; the element's dt)."""
    x = rec.nodes.x
    v = rec.nodes.v
    has_faces = rec.faces.face_nodes.shape[0] > 0
    has_bodies = rec.body.body_mass.shape[0] > 0
    for _ in range(count):
        t = clock[0]
        dt_prev = clock[1]
        element_forces(x, v, rec.geom, rec.mat, rec.visc, rec.out)
        node, what = first_non_finite_node(x, v)
        if node >= 0:
            return NON_FINITE_NODE, node, float(what)
        o = rec.out
        u, h, pw, dmin, idt, jmin, ij = reduce_elements(o.element_internal_energy, o.element_hourglass_energy,
                                                        o.element_viscous_power, o.element_time_step,
                                                        o.element_jacobian, rec.element_rigid)
        if not jmin > 0.0:
            return INVERTED_ELEMENT, ij, jmin
        energy[12] = safety * dmin
        if check_dt and dt > dmin * (1.0 + 1e-12):
            return UNSTABLE_TIME_STEP, idt, dmin
        if has_faces:
            f = rec.faces
            pressure_forces(x, f.face_nodes, f.face_table, f.face_scale, t, rec.tables, f.face_force)
        assemble_forces(rec.assembly, loads)
        if has_bodies:
            rigid_body_update(rec.body, rec.body_state, rec.nodes.node_force, x, rec.tables, t, dt, dt_prev)
        integrate_nodes(rec.nodes, loads, rec.tables, t, dt, dt_prev)
        _energies(rec.nodes.node_block_sums, rec.body_state.body_energy, has_bodies, acc, clock, energy, dt,
                  u, h, pw)
        clock[0] = t + dt
        clock[1] = dt
        clock[2] += 1.0
    return OK, -1, 0.0


def step_records(model, state) -> StepRecords:
    """The kernel records of one FE step on ``model`` and ``state`` (live arrays)."""
    o = model.options
    return StepRecords(
        model.geom(), model.mat(), Viscosity(o.bulk_viscosity_quadratic, o.bulk_viscosity_linear),
        ElementOutputs(state.element_force, state.element_internal_energy, state.element_hourglass_energy,
                       state.element_viscous_power, state.element_time_step, state.element_jacobian),
        FaceLoads(model.face_nodes, model.face_table, model.face_scale, state.face_force),
        Assembly(state.element_force.reshape(-1, 3), model.node_elem_ptr, model.node_elem_entry,
                 state.face_force.reshape(-1, 3), model.node_face_ptr, model.node_face_entry,
                 model.node_mass, state.v, state.node_force, state.node_pressure_force),
        model.body(),
        BodyState(state.body_position, state.body_rotation, state.body_velocity, state.body_omega,
                  state.body_force, state.body_moment, state.body_constraint_force, state.body_constraint_moment,
                  state.body_constraint_impulse, state.body_constraint_angular_impulse,
                  state.slot_x, state.slot_v, state.body_energy),
        NodeUpdate(state.x, state.v, model.node_mass, state.node_force, state.node_pressure_force,
                   model.node_dof_table, model.node_slot, state.slot_x, state.slot_v, state.node_reaction,
                   state.node_block_sums),
        model.tables(), model.element_rigid)


def advance(model, state, dt: float, count: int, external_force: np.ndarray | None = None):
    """``count`` steps of dt (s) with the same external nodal force (N, 3) N (or None) held over
    them, as ``count`` calls of ``rutlab.fem.solver.step`` (module docstring); returns state."""
    if not (np.isfinite(dt) and dt > 0.0):
        raise InputError("dt", dt, "> 0 s")
    if not (isinstance(count, int) and count >= 1):
        raise InputError("count", count, "an integer >= 1 (FE steps)")
    if external_force is None:
        ext, has_ext = np.zeros((1, 3)), False
    else:
        ext = np.ascontiguousarray(external_force, dtype=np.float64)
        if ext.shape != (model.node_count, 3):
            raise InputError("external_force", ext.shape, f"shape ({model.node_count}, 3)")
        has_ext = True
    o = model.options
    clock = np.array([state.time, state.dt_prev, float(state.step_count)])
    energy = np.array([getattr(state, name) for name in ENERGY], dtype=np.float64)
    t0 = _time.perf_counter()
    with serial_below(model.element_count, o.parallel_min_elements):
        status, index, value = advance_kernel(step_records(model, state), Loads(ext, has_ext, o.mass_damping),
                                              count, float(dt), o.time_step_safety, o.check_time_step, clock,
                                              energy, state._acc)
    state.stage_seconds["substeps"] = state.stage_seconds.get("substeps", 0.0) + _time.perf_counter() - t0
    state.time, state.dt_prev, state.step_count = float(clock[0]), float(clock[1]), int(clock[2])
    for name, val in zip(ENERGY, energy):
        setattr(state, name, float(val))
    if status == NON_FINITE_NODE:
        raise H.non_finite_node(model, state, int(index), int(value), dt, ext, has_ext)
    if status == INVERTED_ELEMENT:
        raise H.inverted_element(model, state, int(index), value, dt)
    if status == UNSTABLE_TIME_STEP:
        raise H.unstable_time_step(model, state, int(index), dt, value)
    return state
