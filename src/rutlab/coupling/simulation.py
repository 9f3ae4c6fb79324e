"""The coupled DE-FE step: ``step(model, state, dt)`` and ``run(model, state, t_end, dt)``.

Both solvers are explicit and second order with velocities at half steps (DEM velocity Verlet,
FE central difference), so they are advanced side by side and the contact force is evaluated
once per step, at the common configuration t_{n+1}::

    1. DEM: v_{n+1/2} = v_n + dt/2 F_n/m,  x_{n+1} = x_n + dt v_{n+1/2}   (stage_drift)
    2. FE:  fe_substeps steps of dt/k with the nodal contact force f_n (plus the rig's
            ``state.fe_applied_force``, if any) held constant
    3. DEM contacts and walls at x_{n+1}                                     (stage_forces)
    4. coupling: candidate lists (rebuilt if needed), sphere-segment forces at x_{n+1} with the
       half-step velocities of both sides, added to the clumps; f_{n+1} = nodal reactions
    5. DEM: v_{n+1} = v_{n+1/2} + dt/2 F_{n+1}/m                            (stage_kick)

The clump receives F_{n+1} dt in total (two half kicks) and the FE nodes -F_{n+1} dt (over the
next step's sub-steps), so linear momentum is exchanged exactly; angular momentum too when
fe_substeps = 1 (with sub-steps the nodal forces are held while the nodes move: an O(dt) error
in the moment, tested).  The time step
must satisfy the DEM limits (``rutlab.dem.timestep``), the FE Courant limit for dt/k (checked by
the FE step) and t_c/10 of the stiffest sphere-surface contact (``rutlab.coupling.timestep``).

Health checks (``rutlab.coupling.health``): every step a cheap finiteness test of the clumps
(``rutlab.dem.health.finite_motion``, the full check at once if it fails); every ``check_every`` coupled steps (default
``rutlab.dem.health.CHECK_EVERY``, counted on ``state.step_count``; 0 switches them off) and
after the last step of ``run``: sphere-segment overlap beyond ``health.overlap`` (default 0.2 of
the sphere radius), then the DEM checks (non-finite, sphere-sphere / sphere-wall overlap, energy
growth).  The FE step checks its own state at every sub-step (non-finite node, inverted element,
Courant limit).  A failed check raises :class:`rutlab.core.errors.NumericalError` with the
diagnosis; the coupled State then holds the step that failed (an FE failure: the DEM drifted,
the FE at the failing sub-step), and the caller keeps its last good checkpoint.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from rutlab.core.errors import InputError
from rutlab.core.threads import serial_below
from rutlab.coupling import health as coupling_health
from rutlab.coupling.forces import (gather, local_search, local_search_serial, segment_contacts,
                                    segment_contacts_serial)
from rutlab.coupling.timestep import time_step_estimates
from rutlab.dem import health as dem_health
from rutlab.dem import simulation as dem_sim
from rutlab.coupling.health import CouplingHealthBounds
from rutlab.coupling.records import FeNodes, Surface
from rutlab.dem import records as dem_records
from rutlab.dem.health import CHECK_EVERY
from rutlab.dem import timestep as dem_timestep
from rutlab.fem.substeps import advance as fem_advance


def _tic(cs, name, t0):
    t1 = time.perf_counter()
    cs.stage_seconds[name] = cs.stage_seconds.get(name, 0.0) + (t1 - t0)
    return t1


def coupling_forces(model, state, dt_history: float) -> None:
    """Sphere-segment contact forces at the current positions, added to the DEM clump forces
    (which must hold this step's DEM forces) and stored as ``state.coupling.node_force``."""
    dm, cm, cs = model.dem, model.coupling, state.coupling
    ds, fs = state.dem, state.fem
    t0 = time.perf_counter()
    if cs.needs_rebuild(cm, ds, fs):
        cs.rebuild(cm, dm, ds, fs)
    t0 = _tic(cs, "search", t0)
    cs.previous, cs.slots = cs.slots, cs.previous
    spheres = dem_records.spheres(dm, ds)
    bodies = dem_records.bodies(dm, ds)
    fe = FeNodes(fs.x, fs.v, cm.node_inverse_mass)
    surface = Surface(cm.topology.segment_nodes, cm.topology.segment_edges, cm.segment_layer)
    cand = cs.candidates()
    parallel = cs.cand_segment.shape[0] >= cm.parallel_threshold
    (local_search if parallel else local_search_serial)(spheres, fe, surface, cand)
    kernel = segment_contacts if parallel else segment_contacts_serial
    while True:
        kernel(spheres, bodies, fe, surface, cm.pairs(), cand, cs.previous, cs.slots, dt_history,
               math.cos(cm.crease_angle))
        if cs.domain.shape[0] == 0 or int(cs.slots.count.max()) <= cs.capacity:
            break
        cs.grow()
    t0 = _tic(cs, "contacts", t0)
    cs.node_force[cm.topology.node_ids] = 0.0
    gather(cs.domain, dm.sphere_body, ds.body_position, cm.topology.segment_nodes, cs.slots, ds.body_force,
           ds.body_torque, cs.node_force, cs.surface_force)
    _tic(cs, "gather", t0)


def _check(model, state, dt, allow_unsafe_dt):
    if getattr(state, "_checked_dt", None) == dt:
        return
    est = time_step_estimates(model)
    if dt > est["surface_collision"] / dem_timestep.COLLISION_STEPS and not allow_unsafe_dt:
        raise InputError("dt", dt, f"<= {est['surface_collision'] / dem_timestep.COLLISION_STEPS:.3g} s "
                         f"(a tenth of the sphere-surface collision time "
                         f"{est['surface_collision']:.3g} s; allow_unsafe_dt=True overrides)")
    state._checked_dt = dt


def current_forces(model, state) -> None:
    """Make the state hold the forces at its positions that the next ``step`` applies (DEM,
    ``state.coupling.node_force``): computed (without advancing any contact history) unless
    already there, as before the first step of a run.  The next step is the same either way."""
    if state.forces_current:
        return
    dem_sim.stage_forces(model.dem, state.dem, 0.0)
    coupling_forces(model, state, 0.0)
    state.forces_current = True


def step(model, state, dt: float, *, allow_unsafe_dt: bool = False, check_every: int = CHECK_EVERY,
         health: CouplingHealthBounds | None = None, peaks: np.ndarray | None = None) -> None:
    """Advance the coupled state by dt (s) in place (see the module docstring); health check
    (bounds ``health``) after the step when ``state.step_count`` is a multiple of
    ``check_every``, raising ``peaks`` (``rutlab.coupling.health.check``) to the overlaps it saw."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "a time step > 0 s")
    check_every = dem_health.check_every_value(check_every)
    _check(model, state, dt, allow_unsafe_dt)
    dm = model.dem
    with serial_below(dm.sphere_count, dm.parallel_threshold):
        if check_every:
            coupling_health.record(model, state, health)
        _step(model, state, dt, allow_unsafe_dt)
        if check_every and state.step_count % check_every == 0:
            coupling_health.check(model, state, dt, health, peaks=peaks)
        elif check_every and not dem_health.finite_motion(state.dem):
            coupling_health.check(model, state, dt, health, update=False)


def _step(model, state, dt, allow_unsafe_dt):
    dm, ds = model.dem, state.dem
    current_forces(model, state)
    dem_sim.stage_drift(dm, ds, dt, allow_unsafe_dt)
    sub = dt / model.fe_substeps
    force = state.coupling.node_force
    if state.fe_applied_force is not None:
        force = force + state.fe_applied_force
    fem_advance(model.fem, state.fem, sub, model.fe_substeps, force)
    dem_sim.stage_forces(dm, ds, dt)
    coupling_forces(model, state, dt)
    dem_sim.stage_kick(dm, ds, dt)
    state.time = ds.time
    state.step_count += 1


def run(model, state, t_end: float, dt: float, callback: Callable | None = None, every: int = 1,
        *, allow_unsafe_dt: bool = False, check_every: int = CHECK_EVERY, health: CouplingHealthBounds | None = None) -> None:
    """Step until ``state.time`` reaches ``t_end``; ``callback(model, state)`` every ``every``
    steps may return False to stop early.  Health checks as in ``step`` and always after the
    last step."""
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "a time step > 0 s")
    check_every = dem_health.check_every_value(check_every)
    _check(model, state, dt, allow_unsafe_dt)
    n = int(np.ceil((t_end - state.time) / dt - 1e-9))
    dm = model.dem
    with serial_below(dm.sphere_count, dm.parallel_threshold):
        if check_every:
            coupling_health.record(model, state, health)
        checked = True
        for k in range(n):
            _step(model, state, dt, allow_unsafe_dt)
            checked = False
            if check_every and state.step_count % check_every == 0:
                coupling_health.check(model, state, dt, health)
                checked = True
            elif check_every and not dem_health.finite_motion(state.dem):
                coupling_health.check(model, state, dt, health, update=False)
            if callback is not None and (k + 1) % every == 0:
                if callback(model, state) is False:
                    break
        if check_every and not checked:
            coupling_health.check(model, state, dt, health, update=False)
