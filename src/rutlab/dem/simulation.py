"""Advancing a DEM State: ``step(model, state, dt)`` and ``run(model, state, t_end, dt)``.

One step (velocity Verlet, see ``rutlab.dem.integrate``), in named, timed stages:

1-3. ``integrate`` (one kernel): v += dt/2 F/m, L += dt/2 T (forces of the previous step);
                  x += dt v, q <- free rotation(dt); sphere positions from the clump poses;
                  walls move with their velocity
4. ``neighbours`` rebuild the lists if a sphere (or wall) moved more than skin/2
5. ``contacts``   sphere-sphere and sphere-wall Hertz-Mindlin forces (history advanced by dt)
6. ``gather``     per clump: force, torque about the COM, gravity; wall reactions
7. ``kick``       v += dt/2 F/m,  L += dt/2 T

Health checks (``rutlab.dem.health``): ``step`` and ``run`` check the State for non-finite
values, overlaps beyond ``health.overlap`` (default 0.2 of the smaller radius) and kinetic
energy beyond ``health.energy_factor`` x the energy budget of each clump, every ``check_every``
steps (default ``rutlab.dem.health.CHECK_EVERY`` = 20, counted on ``state.step_count``;
0 switches them off) and ``run`` also after its last step.  A failed check raises
:class:`rutlab.core.errors.NumericalError` with the diagnosis (``error.diagnostic``); the State
then holds the step that failed, nothing else is modified, and the caller (the run layer)
keeps its last good checkpoint.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from rutlab.core.threads import serial_below
from rutlab.dem import forces, records, timestep
from rutlab.dem import health as dem_health
from rutlab.dem.health import CHECK_EVERY, HealthBounds
from rutlab.dem.integrate import kick, kick_drift_place


def _tic(state, name, t0):
    t1 = time.perf_counter()
    state.stage_seconds[name] = state.stage_seconds.get(name, 0.0) + (t1 - t0)
    return t1


def compute_forces(model, state, dt_history: float) -> None:
    """Contact forces and clump forces/torques at the current positions and velocities.

    ``dt_history`` is the time over which the tangential history advances (0 for an evaluation
    that must not change it, e.g. at start-up).  Small models run on one thread, as in ``step``.
    """
    with serial_below(model.sphere_count, model.parallel_threshold):
        stage_forces(model, state, dt_history)


def stage_forces(model, state, dt_history: float) -> None:
    """Stages 5-6 (contacts, gather) on the caller's thread count; see ``compute_forces``."""
    t0 = time.perf_counter()
    if state.wall_reaction_blocks.shape[0] != forces.block_count(model.body_count):
        # a State from a checkpoint written with another reduction block size
        state.wall_reaction_blocks = np.zeros((forces.block_count(model.body_count), model.wall_count, 3))
    rolling = model.rolling_enabled
    spheres = records.spheres(model, state)
    bodies = records.bodies(model, state)
    pairs = model.pairs.coefficients()
    pair_contacts = records.pair_contacts(state)
    wall_contacts = records.wall_contacts(state)
    walls = records.walls(model, state)
    forces.pair_forces(spheres, bodies, pairs, pair_contacts, dt_history, rolling)
    if model.wall_count:
        forces.wall_forces(spheres, bodies, pairs, walls, wall_contacts, dt_history, rolling)
    t0 = _tic(state, "contacts", t0)
    forces.gather(spheres, records.clumps(model, state), model.gravity, pair_contacts, wall_contacts, walls,
                  rolling, state.wall_reaction_blocks)
    state.wall_reaction[:] = state.wall_reaction_blocks.sum(axis=0)
    _tic(state, "gather", t0)
    state.forces_current = True


def step(model, state, dt: float, *, allow_unsafe_dt: bool = False, check_every: int = CHECK_EVERY,
         health: HealthBounds | None = None) -> None:
    """Advance ``state`` by one time step ``dt`` (s) in place.

    Models with fewer than ``model.parallel_threshold`` spheres run on one thread (same result).
    After the step the State is checked (``rutlab.dem.health.check``, bounds ``health``) when
    ``state.step_count`` is a multiple of ``check_every`` (0: never), and at once when the cheap
    per-step test ``rutlab.dem.health.finite_motion`` fails; a failed check raises
    NumericalError and leaves the State at the step that failed.
    """
    check_every = dem_health.check_every_value(check_every)
    with serial_below(model.sphere_count, model.parallel_threshold):
        if check_every:
            dem_health.record(model, state)
        _step(model, state, dt, allow_unsafe_dt)
        if check_every and state.step_count % check_every == 0:
            dem_health.check(model, state, dt, health)
        elif check_every and not dem_health.finite_motion(state):
            dem_health.check(model, state, dt, health, update=False)


def _step(model, state, dt, allow_unsafe_dt):
    stage_drift(model, state, dt, allow_unsafe_dt)
    stage_forces(model, state, dt)
    stage_kick(model, state, dt)


def stage_drift(model, state, dt: float, allow_unsafe_dt: bool = False) -> None:
    """Stages 1-4: half kick with the current forces, drift, sphere placement, walls, neighbours.

    Leaves velocities at the half step t + dt/2 and positions at t + dt.  Exposed (with
    ``compute_forces`` and ``stage_kick``) for drivers that add forces of their own between the
    drift and the final kick (``rutlab.coupling``); callers must run this on the model's thread
    count (``serial_below``), as ``step`` does.
    """
    if getattr(state, "_checked_dt", None) != dt:
        timestep.check(model, dt, allow_unsafe_dt)
        state._checked_dt = dt
    if not state.forces_current:
        stage_forces(model, state, 0.0)
    clumps = records.clumps(model, state)
    placement = records.placement(model, state)
    t0 = time.perf_counter()
    kick_drift_place(clumps, placement, 0.5 * dt, dt)
    if model.wall_count:
        state.move_walls(dt)
    t0 = _tic(state, "integrate", t0)
    if state.needs_rebuild(model):
        state.rebuild_neighbours(model)
    _tic(state, "neighbours", t0)


def stage_kick(model, state, dt: float) -> None:
    """Stage 7: v += dt/2 F/m, L += dt/2 T with the forces at t + dt; advance the clock."""
    t0 = time.perf_counter()
    kick(records.clumps(model, state), 0.5 * dt)
    _tic(state, "integrate", t0)
    state.time += dt
    state.step_count += 1


def run(model, state, t_end: float, dt: float, callback: Callable | None = None, every: int = 1,
        *, allow_unsafe_dt: bool = False, check_every: int = CHECK_EVERY, health: HealthBounds | None = None) -> None:
    """Step until ``state.time`` reaches ``t_end``; ``callback(model, state)`` every ``every`` steps.

    The callback may return ``False`` to stop early.  Health checks as in ``step`` (every
    ``check_every`` steps, bounds ``health``) and always after the last step (also when the
    callback stopped the run); a failed check raises NumericalError.
    """
    check_every = dem_health.check_every_value(check_every)
    n = int(np.ceil((t_end - state.time) / dt - 1e-9))
    with serial_below(model.sphere_count, model.parallel_threshold):
        if check_every:
            dem_health.record(model, state)
        checked = True
        for k in range(n):
            _step(model, state, dt, allow_unsafe_dt)
            checked = False
            if check_every and state.step_count % check_every == 0:
                dem_health.check(model, state, dt, health)
                checked = True
            elif check_every and not dem_health.finite_motion(state):
                dem_health.check(model, state, dt, health, update=False)
            if callback is not None and (k + 1) % every == 0:
                if callback(model, state) is False:
                    break
        if check_every and not checked:
            dem_health.check(model, state, dt, health, update=False)


def run_until(model, state, dt: float, done: Callable, *, every_steps: int, limit: float,
              t0: float | None = None) -> bool:
    """Step in chunks of ``every_steps`` steps (each chunk a health-checked :func:`run`) until
    ``done(model, state)`` holds after a chunk (returns True) or ``limit`` s have passed since
    ``t0`` (default: now; returns False).  The rigs' settle, compaction and rest criteria
    are such ``done`` functions; they may also report progress or checkpoint."""
    t0 = state.time if t0 is None else t0
    while state.time - t0 < limit:
        run(model, state, state.time + every_steps * dt, dt)
        if done(model, state):
            return True
    return False
