"""DEM State: everything that changes during a run (struct-of-arrays, SI units).

bodies:   body_position (nb,3) m (centre of mass);  body_quaternion (nb,4) (w,x,y,z), principal
          frame -> world;  body_velocity (nb,3) m/s;  body_angular_momentum (nb,3) kg m^2/s,
          world frame (the rotational state variable);  body_angular_velocity (nb,3) rad/s;
          body_force (nb,3) N and body_torque (nb,3) N m (contacts + gravity, about the COM).
spheres:  sphere_position (nb,3) m (derived from the body pose);  sphere_build_position (ns,3)
          positions at the last neighbour build.
walls:    wall_point (nw,3) (plane point or cylinder axis point), wall_normal (nw,3) (plane normal
          or cylinder axis), wall_velocity (nw,3) m/s, wall_radius (nw,) m and
          wall_radial_velocity (nw,) m/s (cylinders; a rig may change the velocities between
          steps);  wall_reaction (nw,3) N, force of the particles on each wall;
          wall_build_point (nw,3), wall_build_radius (nw,).
contacts: the sphere-sphere half list (pair_start, pair_col, reverse index pair_rstart, pair_rk,
          pair_ri), pair_history (p,3) m, pair_rolling (p,3) N m, pair_force (p,3) N (on the
          first sphere), pair_row_sum (ns,6) (per sphere, the force and torque of its row's
          pairs, a buffer of ``rutlab.dem.forces``); the sphere-wall list (wall_start, wall_col) with wall_history,
          wall_rolling, wall_force.
time (s), step_count, neighbour_builds, stage_seconds (wall time per stage), health_record (the
reference of the blow-up checks, ``rutlab.dem.health``; None until the first check).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rutlab.core.errors import InputError
from rutlab.dem import active, forces, neighbours, periodic, records, walls
from rutlab.dem.integrate import place_spheres
from rutlab.dem.quaternion import to_matrix


@dataclass(eq=False)
class State:
    time: float
    step_count: int
    body_position: np.ndarray
    body_quaternion: np.ndarray
    body_velocity: np.ndarray
    body_angular_momentum: np.ndarray
    body_angular_velocity: np.ndarray
    body_force: np.ndarray
    body_torque: np.ndarray
    sphere_position: np.ndarray
    sphere_build_position: np.ndarray
    sphere_displacement2: np.ndarray
    wall_point: np.ndarray
    wall_normal: np.ndarray
    wall_velocity: np.ndarray
    wall_build_point: np.ndarray
    wall_radius: np.ndarray
    wall_radial_velocity: np.ndarray
    wall_build_radius: np.ndarray
    wall_reaction: np.ndarray
    wall_reaction_blocks: np.ndarray
    pair_start: np.ndarray = None
    pair_col: np.ndarray = None
    pair_rstart: np.ndarray = None
    pair_rk: np.ndarray = None
    pair_ri: np.ndarray = None
    pair_history: np.ndarray = None
    pair_rolling: np.ndarray = None
    pair_force: np.ndarray = None
    pair_row_sum: np.ndarray = None
    wall_start: np.ndarray = None
    wall_col: np.ndarray = None
    wall_history: np.ndarray = None
    wall_rolling: np.ndarray = None
    wall_force: np.ndarray = None
    body_active: np.ndarray = None
    sphere_active: np.ndarray = None
    sphere_live: np.ndarray = None
    body_active_list: np.ndarray = None
    sphere_active_list: np.ndarray = None
    sphere_live_list: np.ndarray = None
    neighbour_builds: int = 0
    health_record: object = None
    forces_current: bool = False
    stage_seconds: dict = field(default_factory=dict)

    # ------------------------------------------------------------------------------------
    @staticmethod
    def create(model, position, quaternion, velocity, angular_velocity) -> "State":
        """Initial state from clump poses and velocities; checks overlaps and walls."""
        nb = model.body_count
        pos = np.ascontiguousarray(position, dtype=np.float64).reshape(nb, 3)
        quat = np.ascontiguousarray(quaternion, dtype=np.float64).reshape(nb, 4)
        vel = np.ascontiguousarray(velocity, dtype=np.float64).reshape(nb, 3)
        omg = np.ascontiguousarray(angular_velocity, dtype=np.float64).reshape(nb, 3)
        # L = R I R^T omega
        if nb and np.any(omg):
            rot = to_matrix(quat)
            wb = np.einsum("nji,nj->ni", rot, omg)
            angmom = np.einsum("nij,nj->ni", rot, wb * model.body_inertia)
        else:
            angmom = np.zeros((nb, 3))
        omg = omg * model.body_free[:, None]
        angmom = angmom * model.body_free[:, None]
        nw = model.wall_count
        wp = np.array([w.point for w in model.walls]).reshape(nw, 3)
        wn = np.array([w.normal for w in model.walls]).reshape(nw, 3)
        wv = np.array([w.velocity for w in model.walls]).reshape(nw, 3)
        ns = model.sphere_count
        st = State(
            time=0.0, step_count=0, body_position=pos.copy(), body_quaternion=quat.copy(),
            body_velocity=vel.copy(), body_angular_momentum=np.ascontiguousarray(angmom),
            body_angular_velocity=np.ascontiguousarray(omg), body_force=np.zeros((nb, 3)),
            body_torque=np.zeros((nb, 3)), sphere_position=np.zeros((ns, 3)),
            sphere_build_position=np.zeros((ns, 3)), sphere_displacement2=np.zeros(ns),
            wall_point=wp, wall_normal=wn, wall_velocity=wv, wall_build_point=wp.copy(),
            wall_radius=np.array([w.radius for w in model.walls], float),
            wall_radial_velocity=np.array([w.radial_velocity for w in model.walls], float),
            wall_build_radius=np.array([w.radius for w in model.walls], float),
            wall_reaction=np.zeros((nw, 3)),
            wall_reaction_blocks=np.zeros((forces.block_count(nb), nw, 3)),
        )
        st.place_spheres(model)
        st.rebuild_neighbours(model, inherit=False)
        st.check_initial(model)
        return st

    # ------------------------------------------------------------------------------------
    def place_spheres(self, model) -> None:
        place_spheres(model.sphere_body, model.sphere_offset, self.body_position,
                      self.body_quaternion, self.sphere_position, self.sphere_build_position,
                      self.sphere_displacement2)

    def move_walls(self, dt: float) -> None:
        """Advance the walls by dt: translation with their velocity, cylinder radius with its
        radial velocity."""
        if self.wall_point.size:
            self.wall_point += dt * self.wall_velocity
            self.wall_radius += dt * self.wall_radial_velocity

    def rebuild_neighbours(self, model, inherit: bool = True) -> None:
        """New sphere-sphere and sphere-wall lists; history carried over from the old ones.

        The contact forces are recomputed after a rebuild, so their buffers are released first
        (lower peak memory while old and new lists coexist).
        """
        periodic.wrap_bodies(model, self)
        x = self.sphere_position
        self.pair_force = None
        self.wall_force = None
        keep = inherit and self.pair_start is not None and self.sphere_active is not None
        start, col, rstart, rk, ri = neighbours.build_pairs(
            x, model.sphere_radius, model.sphere_body, model.skin, model.domain_origin, model.domain_period,
            sphere_active=self.sphere_active if keep else None, old_start=self.pair_start if keep else None,
            old_col=self.pair_col if keep else None)
        walls_still = (keep and self.wall_start is not None and np.array_equal(self.wall_point, self.wall_build_point)
                       and np.array_equal(self.wall_radius, self.wall_build_radius))
        wstart, wcol = neighbours.build_walls(
            x, model.sphere_radius, model.skin, records.walls(model, self),
            keep=~self.sphere_active if walls_still else None, old_start=self.wall_start if walls_still else None,
            old_col=self.wall_col if walls_still else None)
        width_r = 3 if model.rolling_enabled else 0
        if inherit:
            self.pair_history = neighbours.inherit(self.pair_start, self.pair_col, self.pair_history, start, col)
            self.wall_history = neighbours.inherit(self.wall_start, self.wall_col, self.wall_history, wstart, wcol)
            if width_r:
                self.pair_rolling = neighbours.inherit(self.pair_start, self.pair_col, self.pair_rolling, start, col)
                self.wall_rolling = neighbours.inherit(self.wall_start, self.wall_col, self.wall_rolling, wstart, wcol)
        else:
            self.pair_history = np.zeros((col.shape[0], 3))
            self.wall_history = np.zeros((wcol.shape[0], 3))
            if width_r:
                self.pair_rolling = np.zeros((col.shape[0], 3))
                self.wall_rolling = np.zeros((wcol.shape[0], 3))
        if not width_r:
            self.pair_rolling = np.zeros((0, 3))
            self.wall_rolling = np.zeros((0, 3))
        self.pair_start, self.pair_col, self.pair_rstart, self.pair_rk, self.pair_ri = start, col, rstart, rk, ri
        self.wall_start, self.wall_col = wstart, wcol
        self.pair_force = np.zeros((col.shape[0], 3))
        self.pair_row_sum = np.zeros((x.shape[0], 6))
        self.wall_force = np.zeros((wcol.shape[0], 3))
        self.sphere_build_position[:] = x
        self.sphere_displacement2[:] = 0.0
        active.update_live_rows(model, self)
        self.wall_build_point[:] = self.wall_point
        self.wall_build_radius[:] = self.wall_radius
        self.neighbour_builds += 1
        self.forces_current = False

    def needs_rebuild(self, model) -> bool:
        """Verlet criterion: largest sphere displacement + largest wall displacement (a cylinder's
        radius change counted with it) > skin/2."""
        dmax = float(np.sqrt(self.sphere_displacement2.max())) if self.sphere_displacement2.size else 0.0
        if self.wall_point.size:
            dw = self.wall_point - self.wall_build_point
            dmax += float((np.sqrt((dw * dw).sum(axis=1)) + np.abs(self.wall_radius - self.wall_build_radius)).max())
        return dmax > 0.5 * model.skin

    # ------------------------------------------------------------------------------------
    def check_initial(self, model) -> None:
        """Reject initially interpenetrating clumps and particles outside a wall."""
        tol = model.overlap_tolerance
        x, r = self.sphere_position, model.sphere_radius
        worst, i, j = neighbours.worst_overlap(x, r, self.pair_start, self.pair_col,
                                               np.asarray(model.domain_period, dtype=np.float64))
        if worst > tol:
            bi, bj = int(model.sphere_body[i]), int(model.sphere_body[j])
            raise InputError(f"particle[{bi}] and particle[{bj}]", f"overlap {worst:.3g} of the smaller radius",
                             f"initial overlaps up to overlap_tolerance = {tol:g} of the smaller sphere radius")
        geometry = records.walls(model, self)
        for w, wall in enumerate(model.walls):
            gap = walls.gaps(geometry, w, x)
            over = (r - gap) / r
            k = int(np.argmax(over)) if over.size else 0
            if over.size and over[k] > tol:
                b = int(model.sphere_body[k])
                raise InputError(f"particle[{b}]", f"sphere {k} penetrates wall {wall.name!r} by {over[k]:.3g} radius",
                                 f"particles inside the walls (overlap up to overlap_tolerance = {tol:g} radius)")
            if model.wall_kind[w] != walls.PLANE:
                side = walls.radial_side(geometry, w, x)
                wrong = np.flatnonzero(side == (1 if model.wall_kind[w] == walls.CYLINDER_INSIDE else -1))
                if wrong.size:
                    b = int(model.sphere_body[wrong[0]])
                    where = "inside" if model.wall_kind[w] == walls.CYLINDER_INSIDE else "outside"
                    raise InputError(f"particle[{b}]", f"sphere {int(wrong[0])} on the wrong side of cylinder "
                                     f"{wall.name!r}", f"particles {where} it, as it was declared, within its extent")

    # ------------------------------------------------------------------------------------
    def body_kinetic_energy(self, model) -> np.ndarray:
        """(P,) J kinetic energy of every clump, 1/2 m |v|^2 + 1/2 omega . L."""
        v, w, l = self.body_velocity, self.body_angular_velocity, self.body_angular_momentum
        return 0.5 * model.body_mass * (v * v).sum(axis=1) + 0.5 * (w * l).sum(axis=1)

    def contacts(self, model) -> dict:
        """Active contacts as arrays: sphere-sphere (i, j, force on i) and sphere-wall."""
        rows = np.repeat(np.arange(model.sphere_count), np.diff(self.pair_start))
        act = np.any(self.pair_force != 0.0, axis=1)
        wrows = np.repeat(np.arange(model.sphere_count), np.diff(self.wall_start))
        wact = np.any(self.wall_force != 0.0, axis=1)
        return {
            "sphere_i": rows[act], "sphere_j": self.pair_col[act].astype(np.int64),
            "force": self.pair_force[act].copy(),
            "wall_sphere": wrows[wact], "wall": self.wall_col[wact].astype(np.int64),
            "wall_force": self.wall_force[wact].copy(),
        }

    @property
    def contact_count(self) -> int:
        return int(np.count_nonzero(np.any(self.pair_force != 0.0, axis=1)))
