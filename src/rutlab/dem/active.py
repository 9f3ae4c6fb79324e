"""Active and frozen clumps: only the particles of an active region move (issue 16 §2).

A frozen clump (``State.body_active[b]`` False) is an immovable body at rest:

* it is not integrated (no kick, drift or sphere placement) and its velocity, angular momentum
  and force are zero;
* contacts between two frozen spheres are not computed: their tangential and rolling histories
  and their last force stay as they were, so a region frozen at rest and activated again later
  carries on with the contact state it had;
* a contact between a frozen and an active sphere is computed as any other (the frozen partner
  at rest), so frozen particles hold the active ones, and the active particle feels the full
  force while the frozen one ignores it;
* the sphere-sphere kernel skips whole rows of the neighbour list in which no sphere is active
  (``State.sphere_live``, recomputed at every rebuild and every change of the region), the
  sphere-wall kernel skips frozen spheres, the gather skips frozen clumps (wall reactions then
  count the active clumps only).

The kernels loop over index lists of the active clumps, active spheres and live rows
(``State.body_active_list``, ``sphere_active_list``, ``sphere_live_list``, ascending, made from
the flags whenever they change), not over the bed with a flag test.  What is left per step for
a frozen particle is nothing in the step itself; every ``check_every`` steps the health scan
reads it, and in a neighbour rebuild it is binned and its row copied
(``rutlab.dem.neighbours.build_pairs`` searches only the spheres near active ones): the cost of
a step follows the active particles.  A frozen clump's force and torque are zero from the
moment it is frozen and are not updated (a force another layer adds to a frozen clump, such as
a tire contact, is not integrated and is counted by the soil-bin rig's ``frozen_tire_contacts``).

:func:`set_active` changes the region between steps.  Freezing is for clumps at rest (the caller
tests :func:`at_rest`: their remaining velocity is set to zero); a clump activated starts from
rest with zero force (a clump at rest is in equilibrium) and gets its contact forces at the
next force evaluation.  With every clump active (the default) the kernels compute exactly what
they computed before this module existed.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rutlab.core.errors import InputError


def ensure(model, state) -> None:
    """Create the activity arrays of a State that has none (a new State or an older checkpoint):
    every clump active; and the index lists of a State that has flags but no lists."""
    if getattr(state, "body_active", None) is None or state.body_active.shape[0] != model.body_count:
        state.body_active = np.ones(model.body_count, dtype=np.bool_)
        state.sphere_active = np.ones(model.sphere_count, dtype=np.bool_)
        state.sphere_live = np.ones(model.sphere_count, dtype=np.bool_)
        _make_lists(state)
    elif getattr(state, "sphere_live_list", None) is None:
        _make_lists(state)


def _make_lists(state) -> None:
    """The index lists (ascending) of the active clumps, active spheres and live rows; unsigned,
    so that the kernels index with them without the negative-index test of a signed index."""
    state.body_active_list = np.flatnonzero(state.body_active).astype(np.uint32)
    state.sphere_active_list = np.flatnonzero(state.sphere_active).astype(np.uint32)
    state.sphere_live_list = np.flatnonzero(state.sphere_live).astype(np.uint32)


@njit(cache=True, parallel=True)
def _live_rows(start, col, sphere_active, out):
    """out[i]: sphere i is active or row i of the half list holds an active sphere."""
    n = start.shape[0] - 1
    for i in prange(n):
        live = sphere_active[i]
        if not live:
            for k in range(start[i], start[i + 1]):
                if sphere_active[col[k]]:
                    live = True
                    break
        out[i] = live


def update_live_rows(model, state) -> None:
    """``State.sphere_live`` from the current lists and flags (all True when all are active)."""
    ensure(model, state)
    if state.sphere_active.all():
        state.sphere_live[:] = True
    elif state.pair_start is not None:
        _live_rows(state.pair_start, state.pair_col, state.sphere_active, state.sphere_live)
    _make_lists(state)


def set_active(model, state, active: np.ndarray) -> tuple[int, int]:
    """Make the clumps ``active`` (nb,) bool the active set; returns (activated, frozen) counts.

    Newly frozen clumps lose their remaining velocity, angular momentum and force (call this
    only for clumps :func:`at_rest`); newly active ones start at rest with zero force."""
    ensure(model, state)
    active = np.asarray(active, dtype=np.bool_)
    if active.shape != (model.body_count,):
        raise InputError("active", f"shape {active.shape}", f"one flag per clump, shape ({model.body_count},)")
    was = state.body_active
    woken = active & ~was
    frozen = was & ~active
    for a in (state.body_velocity, state.body_angular_momentum, state.body_angular_velocity, state.body_force,
              state.body_torque):
        a[frozen | woken] = 0.0
    state.body_active[:] = active
    state.sphere_active[:] = active[model.sphere_body]
    if woken.any() and state.pair_start is not None:
        # a full search around the woken clumps: pairs of frozen spheres are not searched
        # while they are frozen (rutlab.dem.neighbours.build_pairs); it updates the live rows
        state.rebuild_neighbours(model)
    else:
        update_live_rows(model, state)
    return int(woken.sum()), int(frozen.sum())


def at_rest(model, state, energy: float) -> np.ndarray:
    """(nb,) bool: the clump's kinetic energy is below ``energy`` (J)."""
    return state.body_kinetic_energy(model) < energy


def counts(model, state) -> dict:
    """Active and frozen clumps and spheres."""
    ensure(model, state)
    nb = int(state.body_active.sum())
    ns = int(state.sphere_active.sum())
    return {"active_particles": nb, "frozen_particles": model.body_count - nb, "active_spheres": ns,
            "frozen_spheres": model.sphere_count - ns}
