"""Named records the DEM kernels take: flat NamedTuples of arrays whose field names are the
Model and State names (MuJoCo style: ``sphere_radius`` is ``sphere_radius`` from the Model to
the kernel).  Numba compiles a NamedTuple argument like a tuple (no copy, no boxing per call);
its parallel loops take no nested tuples, so every record is flat.

Built per call from the Model and State (``spheres(model, state)``, ...): the records hold
references to the live arrays, never copies, and are not stored (the State is what a checkpoint
saves).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rutlab.dem import active


class Spheres(NamedTuple):
    """Member spheres: centre (ns, 3) m, radius (ns,) m, clump (ns,), material (ns,), and the
    domain's period (3,) m (``rutlab.dem.periodic``: vectors between spheres in the minimum
    image; 0 along a non-periodic axis); whether each sphere is active and whether its row of
    the neighbour list holds an active sphere (ns,) bool, and the index lists of both
    (``rutlab.dem.active``)."""

    sphere_position: np.ndarray
    sphere_radius: np.ndarray
    sphere_body: np.ndarray
    sphere_material: np.ndarray
    domain_period: np.ndarray
    sphere_active: np.ndarray
    sphere_live: np.ndarray
    sphere_active_list: np.ndarray
    sphere_live_list: np.ndarray


class Bodies(NamedTuple):
    """Clump motion seen by the contact kernels: centre of mass (nb, 3) m, velocity (nb, 3) m/s,
    angular velocity (nb, 3) rad/s, mass (nb,) kg."""

    body_position: np.ndarray
    body_velocity: np.ndarray
    body_angular_velocity: np.ndarray
    body_mass: np.ndarray


class Walls(NamedTuple):
    """Walls: kind (nw,) (``rutlab.dem.walls``), point (nw, 3) m, normal or axis (nw, 3), radius
    (nw,) m, axial extent (nw, 2) m, velocity (nw, 3) m/s, radial velocity (nw,) m/s, material
    (nw,)."""

    wall_kind: np.ndarray
    wall_point: np.ndarray
    wall_normal: np.ndarray
    wall_radius: np.ndarray
    wall_extent: np.ndarray
    wall_velocity: np.ndarray
    wall_radial_velocity: np.ndarray
    wall_material: np.ndarray


class PairContacts(NamedTuple):
    """Sphere-sphere contact list (CSR half list ``pair_start``/``pair_col`` and its reverse
    index ``pair_rstart``/``pair_rk``/``pair_ri``) with per-contact tangential history (p, 3) m,
    rolling torque (p, 3) N m and force on the first sphere (p, 3) N, and per sphere the sum
    over its row of the force and the torque about its centre (ns, 6) (``rutlab.dem.forces``)."""

    pair_start: np.ndarray
    pair_col: np.ndarray
    pair_rstart: np.ndarray
    pair_rk: np.ndarray
    pair_ri: np.ndarray
    pair_history: np.ndarray
    pair_rolling: np.ndarray
    pair_force: np.ndarray
    pair_row_sum: np.ndarray


class WallContacts(NamedTuple):
    """Sphere-wall contact list (CSR ``wall_start``/``wall_col``) with tangential history, rolling
    torque and force on the sphere, each (p, 3)."""

    wall_start: np.ndarray
    wall_col: np.ndarray
    wall_history: np.ndarray
    wall_rolling: np.ndarray
    wall_force: np.ndarray


class Clumps(NamedTuple):
    """What the velocity-Verlet kernels read and write per clump (``rutlab.dem.integrate``):
    pose, momenta, forces, mass properties, and which clumps move: the free ones (Model) that
    are active (State, ``rutlab.dem.active``: flags and the index list of the active ones)."""

    body_position: np.ndarray
    body_quaternion: np.ndarray
    body_velocity: np.ndarray
    body_angular_momentum: np.ndarray
    body_angular_velocity: np.ndarray
    body_force: np.ndarray
    body_torque: np.ndarray
    body_mass: np.ndarray
    body_inertia: np.ndarray
    body_isotropic: np.ndarray
    body_free: np.ndarray
    body_active: np.ndarray
    body_active_list: np.ndarray
    body_sphere_start: np.ndarray


class Placement(NamedTuple):
    """Member sphere placement: offset in the clump frame (ns, 3) m, centre (ns, 3) m, centre at
    the last neighbour build (ns, 3) m, squared displacement since then (ns,) m^2."""

    sphere_offset: np.ndarray
    sphere_position: np.ndarray
    sphere_build_position: np.ndarray
    sphere_displacement2: np.ndarray


def spheres(model, state) -> Spheres:
    active.ensure(model, state)
    return Spheres(state.sphere_position, model.sphere_radius, model.sphere_body, model.sphere_material,
                   np.asarray(model.domain_period, dtype=np.float64), state.sphere_active, state.sphere_live,
                   state.sphere_active_list, state.sphere_live_list)


def bodies(model, state) -> Bodies:
    return Bodies(state.body_position, state.body_velocity, state.body_angular_velocity, model.body_mass)


def walls(model, state) -> Walls:
    return Walls(model.wall_kind, state.wall_point, state.wall_normal, state.wall_radius, model.wall_extent,
                 state.wall_velocity, state.wall_radial_velocity, model.wall_material)


def pair_contacts(state) -> PairContacts:
    n = state.sphere_position.shape[0]
    if state.pair_row_sum is None or state.pair_row_sum.shape[0] != n:
        state.pair_row_sum = np.zeros((n, 6))   # a State from a checkpoint written before it existed
    return PairContacts(state.pair_start, state.pair_col, state.pair_rstart, state.pair_rk, state.pair_ri,
                        state.pair_history, state.pair_rolling, state.pair_force, state.pair_row_sum)


def wall_contacts(state) -> WallContacts:
    return WallContacts(state.wall_start, state.wall_col, state.wall_history, state.wall_rolling, state.wall_force)


def clumps(model, state) -> Clumps:
    active.ensure(model, state)
    return Clumps(state.body_position, state.body_quaternion, state.body_velocity, state.body_angular_momentum,
                  state.body_angular_velocity, state.body_force, state.body_torque, model.body_mass,
                  model.body_inertia, model.body_isotropic, model.body_free, state.body_active,
                  state.body_active_list, model.body_sphere_start)


def placement(model, state) -> Placement:
    return Placement(model.sphere_offset, state.sphere_position, state.sphere_build_position,
                     state.sphere_displacement2)
