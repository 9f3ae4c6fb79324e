"""Shared set-up and measurement for the Chung & Ooi (2011) particle-impact tests.

Closed forms: ``/work/shared/reference/verification.md`` section 1 (Hertz impact) and 2.1
(effective properties).  Each impact is run through the public API (``ModelBuilder``, ``step``)
with gravity off, the bodies touching at t = 0, and stepped until the contact has ended
(contact force zero and overlap <= 0); rebound velocities are read after that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rutlab.dem import Material, ModelBuilder, step, templates

HERTZ_TC = 2.943275
"""t_c = 2.943275 delta_max / v, with 2.943275 = (4/5) Gamma(2/5) Gamma(1/2) / Gamma(9/10)
(verification.md section 1, "Hertz closed forms")."""


def hertz_closed_form(e_star: float, r_star: float, m_star: float, v: float) -> tuple[float, float, float]:
    """(delta_max, F_max, t_c) of an elastic Hertz impact at relative approach speed ``v``.

    delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5), F_max = (4/3) E* sqrt(R*) delta_max^(3/2),
    t_c = 2.943275 delta_max / v  (verification.md section 1).
    """
    dmax = (15.0 * m_star * v * v / (16.0 * e_star * math.sqrt(r_star))) ** 0.4
    fmax = 4.0 / 3.0 * e_star * math.sqrt(r_star) * dmax**1.5
    return dmax, fmax, HERTZ_TC * dmax / v


def e_star_of(e1: float, nu1: float, e2: float = math.inf, nu2: float = 0.0) -> float:
    """E* = [(1 - nu1^2)/E1 + (1 - nu2^2)/E2]^-1, a rigid body (E = inf) dropping its term."""
    c = (1.0 - nu1 * nu1) / e1
    if math.isfinite(e2):
        c += (1.0 - nu2 * nu2) / e2
    return 1.0 / c


def sphere_mass(radius: float, density: float) -> float:
    return density * 4.0 / 3.0 * math.pi * radius**3


@dataclass
class Impact:
    """What one impact run measured (SI units)."""

    dt: float
    overlap_max: float = 0.0
    force_max: float = 0.0          # largest normal contact force
    contact_steps: int = 0          # steps at whose end the contact force was non-zero
    steps: int = 0
    end_time: float = math.nan      # overlap zero crossing after the contact, linear interpolation
    overlaps: list = field(default_factory=list)
    forces: list = field(default_factory=list)

    @property
    def duration(self) -> float:
        """Contact duration for a contact starting at t = 0 (bodies touching): the time at which
        the overlap crosses zero again, interpolated linearly between the two steps that bracket
        it (the contact ended inside [contact_steps dt, (contact_steps + 1) dt])."""
        return self.end_time


def _pair_measure(model, state):
    x = state.sphere_position
    d = x[0] - x[1]
    dist = float(np.linalg.norm(d))
    n = d / dist
    overlap = model.sphere_radius[0] + model.sphere_radius[1] - dist
    f = state.pair_force
    fn = float(abs(f[0] @ n)) if f.shape[0] else 0.0
    active = bool(f.shape[0] and np.any(f[0] != 0.0))
    return overlap, fn, active


def _wall_measure(model, state):
    x = state.sphere_position[0]
    n = state.wall_normal[0]
    overlap = model.sphere_radius[0] - float((x - state.wall_point[0]) @ n)
    f = state.wall_force
    fn = float(abs(f[0] @ n)) if f.shape[0] else 0.0
    active = bool(f.shape[0] and np.any(f[0] != 0.0))
    return overlap, fn, active


def run_impact(model, state, dt: float, kind: str, max_steps: int = 100000, record: bool = False) -> Impact:
    """Step until the contact started and ended (force zero and overlap <= 0)."""
    measure = _pair_measure if kind == "pair" else _wall_measure
    res = Impact(dt)
    started = False
    prev = 0.0
    for k in range(max_steps):
        step(model, state, dt)
        overlap, fn, active = measure(model, state)
        res.steps = k + 1
        if record:
            res.overlaps.append(overlap)
            res.forces.append(fn)
        res.overlap_max = max(res.overlap_max, overlap)
        res.force_max = max(res.force_max, fn)
        if active:
            started = True
            res.contact_steps += 1
        elif started and overlap <= 0.0:
            res.end_time = state.time - dt + dt * prev / (prev - overlap) if prev > 0.0 else state.time
            return res
        prev = overlap
    raise AssertionError(f"impact did not finish in {max_steps} steps")


def sphere_wall_model(mat: Material, radius: float, velocity, angular_velocity=(0.0, 0.0, 0.0), *,
                      friction: float | None = None, restitution: float | None = None,
                      characteristic_speed: float = 1.0, wall_poisson: float = 0.3):
    """A sphere touching the rigid plane z = 0 (normal +z, E = inf) at t = 0."""
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0), characteristic_speed=characteristic_speed)
    b.add_material(mat)
    b.add_material(Material("rigid", young=math.inf, poisson=wall_poisson, density=1000.0,
                            friction=mat.friction, restitution=mat.restitution))
    b.set_pair(mat.name, "rigid", friction=friction, restitution=restitution)
    b.add_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "rigid")
    b.add_particle(templates.sphere(radius), mat.name, position=(0.0, 0.0, radius), velocity=velocity,
                   angular_velocity=angular_velocity)
    return b.build()


def two_sphere_model(mat: Material, radius: float, speed: float, omega=(0.0, 0.0, 0.0), *,
                     friction: float | None = None, restitution: float | None = None,
                     characteristic_speed: float = 1.0):
    """Two identical spheres touching at the origin, body 0 at x = -R moving +x at ``speed``,
    body 1 at x = +R moving -x; body 0 spins at ``omega``, body 1 at ``-omega``."""
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0), characteristic_speed=characteristic_speed)
    b.add_material(mat)
    b.set_pair(mat.name, mat.name, friction=friction, restitution=restitution)
    s = templates.sphere(radius)
    w = np.asarray(omega, float)
    b.add_particle(s, mat.name, position=(-radius, 0.0, 0.0), velocity=(speed, 0.0, 0.0), angular_velocity=w)
    b.add_particle(s, mat.name, position=(radius, 0.0, 0.0), velocity=(-speed, 0.0, 0.0), angular_velocity=-w)
    return b.build()
