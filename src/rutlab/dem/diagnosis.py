"""The diagnosis of a failed DEM health check (``rutlab.dem.health.check``): one
:class:`rutlab.core.errors.NumericalError` per failure kind, naming the clump, sphere or wall, the
measured value and the bound, the likely cause (a time step above the DEM limit, or above the
collision limit at the measured speed) and what to change.
"""

from __future__ import annotations

import math

import numpy as np

from rutlab.core.errors import NumericalError
from rutlab.dem import records, timestep
from rutlab.dem.periodic import minimum_image
from rutlab.dem.walls import wall_gap


def height_direction(model) -> tuple[np.ndarray, float]:
    """The unit "up" direction -g/|g| (zero without gravity) and |g|."""
    g = np.asarray(model.gravity, dtype=np.float64)
    gn = float(np.linalg.norm(g))
    return (-g / gn if gn > 0.0 else np.zeros(3)), gn


class Context:
    def __init__(self, model, state, dt):
        self.model, self.state, self.dt = model, state, float(dt)

    @property
    def est(self) -> dict:
        if not hasattr(self, "_est"):
            self._est = timestep.estimates(self.model)
        return self._est

    def base(self):
        return {"solver": "dem", "time": float(self.state.time), "step": int(self.state.step_count)}

    def speed(self, b) -> float:
        return float(np.linalg.norm(self.state.body_velocity[b]))

    def cause(self, speed: float | None, fallback: tuple[str, str]) -> tuple[str, str]:
        """(cause, hint): the time step if it is above the DEM limit (or above the collision limit at
        the measured speed), else ``fallback``."""
        dt, est, m = self.dt, self.est, self.model
        lim = est["max_stable"]
        if dt > lim:
            return (f"time step {dt:.3g} s is {dt / lim:.3g}x the DEM limit {lim:.3g} s (Rayleigh/collision: "
                    f"{timestep.RAYLEIGH_FRACTION:g} x Rayleigh {est['rayleigh']:.3g} s, collision time "
                    f"{est['collision']:.3g} s / {timestep.COLLISION_STEPS:g} at {m.characteristic_speed:g} m/s)",
                    f"reduce dt to at most {lim:.3g} s")
        vc = float(m.characteristic_speed)
        if speed is not None and math.isfinite(speed) and speed > vc:
            tc = est["collision"] * (vc / speed) ** est["collision_speed_exponent"]
            if dt > tc / timestep.COLLISION_STEPS:
                return (f"time step {dt:.3g} s is {dt * timestep.COLLISION_STEPS / tc:.3g}x a tenth of the "
                        f"collision time {tc:.3g} s at the measured speed {speed:.3g} m/s (the limit was set "
                        f"for characteristic_speed {vc:g} m/s)",
                        f"reduce dt to at most {tc / timestep.COLLISION_STEPS:.3g} s or set characteristic_speed "
                        f">= {speed:.3g} m/s")
        return fallback


def _material_name(model, s) -> str:
    return model.materials[int(model.sphere_material[s])].name


def non_finite(ctx, b, count) -> NumericalError:
    st = ctx.state
    fields = {"position": st.body_position, "quaternion": st.body_quaternion, "velocity": st.body_velocity,
              "angular_momentum": st.body_angular_momentum, "angular_velocity": st.body_angular_velocity,
              "force": st.body_force, "torque": st.body_torque}
    bad = [name for name, a in fields.items() if not np.all(np.isfinite(a[b]))]
    cause = ctx.cause(None, (
        f"a non-finite value entered clump {b} while dt {ctx.dt:.3g} s is within the DEM limit "
        f"{ctx.est['max_stable']:.3g} s: an input or a script set it (velocities, forces, a wall), or an "
        f"upstream force was non-finite",
        f"check what was set on clump {b} (its {', '.join(bad)}) before this step"))
    s0, s1 = int(ctx.model.body_sphere_start[b]), int(ctx.model.body_sphere_start[b + 1])
    return NumericalError(
        f"dem non-finite: clump {b} has a non-finite {', '.join(bad)} at t = {st.time:.9g} s",
        what="non-finite", entity="body", index=int(b), position=st.body_position[b].copy(), quantity=bad[0],
        value=fields[bad[0]][b].copy(), cause=cause[0], hint=cause[1],
        related={"fields": bad, "non_finite_bodies": count, "spheres": list(range(s0, s1))}, **ctx.base())


def check_walls_finite(ctx) -> None:
    st = ctx.state
    wp, wv = st.wall_point.reshape(-1, 3), st.wall_velocity.reshape(-1, 3)
    if not wp.size:
        return
    ok = (np.all(np.isfinite(wp), axis=1) & np.all(np.isfinite(wv), axis=1) & np.isfinite(st.wall_radius)
          & np.isfinite(st.wall_radial_velocity))
    if not np.all(ok):
        w = int(np.flatnonzero(~ok)[0])
        name = ctx.model.walls[w].name
        raise NumericalError(
            f"dem non-finite: wall {w} ({name!r}) has a non-finite point, velocity or radius",
            what="non-finite", entity="wall", index=w, position=wp[w].copy(), quantity="wall point",
            value=wp[w].copy(), cause="the wall's point, velocity, radius or radial velocity was set to a "
            "non-finite value", hint=f"check what drives wall {name!r}",
            related={"wall_name": name, "velocity": wv[w].copy(), "radius": float(st.wall_radius[w]),
                     "radial_velocity": float(st.wall_radial_velocity[w])}, **ctx.base())


def pair_overlap(ctx, res, bound) -> NumericalError:
    m, st = ctx.model, ctx.state
    i, j, o = res["overlap_i"], res["overlap_j"], res["overlap"]
    bi, bj = int(m.sphere_body[i]), int(m.sphere_body[j])
    xi, xj = st.sphere_position[i], st.sphere_position[j]
    ri, rj = float(m.sphere_radius[i]), float(m.sphere_radius[j])
    xj = xi - np.array(minimum_image(*(xi - xj), np.asarray(m.domain_period, float)))   # j's image next to i
    d = float(np.linalg.norm(xi - xj))
    n = (xj - xi) / d if d > 0 else np.zeros(3)
    point = xi + n * (ri - 0.5 * (ri + rj - d))   # middle of the overlap
    vrel = float(np.linalg.norm(st.body_velocity[bi] - st.body_velocity[bj]))
    speed = max(ctx.speed(bi), ctx.speed(bj), vrel)
    cause = ctx.cause(speed, (
        f"the contact is too soft for its load or impact speed ({vrel:.3g} m/s; dt {ctx.dt:.3g} s is within the "
        f"DEM limit {ctx.est['max_stable']:.3g} s; stiffness of {_material_name(m, i)!r} / {_material_name(m, j)!r})",
        "raise the Young's modulus (Hertz overlap ~ (F/E*)^(2/3)), reduce the load or the drive speed, or "
        "raise health.overlap if such overlaps are intended"))
    return NumericalError(
        f"dem overlap: clumps {bi} and {bj} overlap by {o:.3g} of the smaller radius at t = {st.time:.9g} s",
        what="overlap", entity="body", index=bi, position=point, quantity="overlap / smaller radius",
        value=o, bound=bound, cause=cause[0], hint=cause[1],
        related={"sphere": i, "other_body": bj, "other_sphere": j, "radius": ri, "other_radius": rj,
                 "relative_speed": vrel}, **ctx.base())


def wall_overlap(ctx, res, bound) -> NumericalError:
    m, st = ctx.model, ctx.state
    s, w, o = res["wall_sphere"], res["wall"], res["wall_overlap"]
    b = int(m.sphere_body[s])
    r = float(m.sphere_radius[s])
    x = st.sphere_position[s]
    _, gap, nx, ny, nz = wall_gap(w, records.walls(m, st), x[0], x[1], x[2])
    point = x - gap * np.array([nx, ny, nz])
    wall = m.walls[w]
    vrel = float(np.linalg.norm(st.body_velocity[b] - st.wall_velocity[w]))
    cause = ctx.cause(max(ctx.speed(b), vrel), (
        f"the contact is too soft for its load or impact speed ({vrel:.3g} m/s; dt {ctx.dt:.3g} s is within the "
        f"DEM limit {ctx.est['max_stable']:.3g} s; stiffness of {_material_name(m, s)!r} against wall {wall.name!r})",
        "raise the Young's modulus, slow the wall or the load, or raise health.overlap"))
    return NumericalError(
        f"dem overlap: clump {b} penetrates wall {w} ({wall.name!r}) by {o:.3g} of its radius at t = {st.time:.9g} s",
        what="overlap", entity="body", index=b, position=point, quantity="overlap / sphere radius",
        value=o, bound=bound, cause=cause[0], hint=cause[1],
        related={"sphere": s, "wall": int(w), "wall_name": wall.name, "radius": r, "relative_speed": vrel},
        **ctx.base())


def energy_runaway(ctx, res, bounds, rec, e_base, gnorm) -> NumericalError:
    m, st = ctx.model, ctx.state
    b = res["energy_body"]
    hdir, _ = height_direction(m)
    h = float(st.body_position[b] @ hdir)
    budget = e_base + gnorm * max(0.0, rec.h_top - h)
    e = res["energy_ratio"] * budget
    speed = ctx.speed(b)
    cause = ctx.cause(speed, (
        f"energy entered clump {b} from outside the contact model (dt {ctx.dt:.3g} s is within the DEM limit "
        f"{ctx.est['max_stable']:.3g} s): a drive faster than the {math.sqrt(2 * (e_base - rec.e_initial)):.3g} m/s "
        "allowed for, a force or velocity set by a script, or a contact law producing energy",
        "pass the speed of external drivers as extra_speed (coupled runs: CouplingHealthBounds.drive_speed) "
        "or raise characteristic_speed, "
        "and check what acts on this clump"))
    return NumericalError(
        f"dem energy growth: clump {b} moves at {speed:.3g} m/s, kinetic energy {e:.3g} J/kg is "
        f"{res['energy_ratio']:.3g}x its energy budget {budget:.3g} J/kg at t = {st.time:.9g} s",
        what="energy growth", entity="body", index=int(b), position=st.body_position[b].copy(),
        quantity="kinetic energy per unit mass (J/kg)", value=e, bound=bounds.energy_factor * budget,
        cause=cause[0], hint=cause[1],
        related={"speed": speed, "angular_speed": float(np.linalg.norm(st.body_angular_velocity[b])),
                 "budget": budget, "energy_factor": bounds.energy_factor, "e_initial": rec.e_initial,
                 "drive_energy": e_base - rec.e_initial, "fall_height": max(0.0, rec.h_top - h)},
        **ctx.base())
