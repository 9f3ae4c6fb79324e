"""Direct shear test of the gravel in a circular split box, at several normal stresses, with the
Mohr-Coulomb strength and the Janosi-Hanamoto shear-deformation modulus K (issue 17 section 1).

Apparatus (ASTM D3080 with a circular specimen; the box at least 10 d_max wide):

* two stacked rigid rings of inner radius R (DEM cylinders with axial extents), separated at the
  split plane z_s by a gap of ``gap_ratio`` mean grain diameters, as the halves of a real box are
  (the upper half must not ride on the lower); beyond its end a ring acts with its rim circle,
  so a grain in the gap meets the two edges.  Two ring ends meeting in one plane would give a
  grain at the seam a face contact and the other ring's rim contact at once (measured: the
  platen stress jumped from 50 to 300 kPa when the seam was moved under the grains);
* the split plane at half the target height (``height_ratio`` D), fixed from the fill on, so
  the rings never move under the grains before the shear (its ratio to the consolidated height
  is reported);
* a rough floor (z = 0, fixed) and a rough top platen (servo-controlled to the normal stress,
  moving sideways with the upper ring, as a loading cap does); the rings are smooth
  (``ring_friction``), the floor and the platen have the particle friction.

Protocol:

1. **Fill.** Particles on a loose lattice inside the rings, no gravity (the normal stress
   dominates the specimen's weight, as in ``rutlab.rigs.calibration.triaxial``).
2. **Consolidation** under the platen servo (``rutlab.rigs.calibration.servo``) to sigma_n,
   with the particle friction ``consolidation_friction`` (0: a dense specimen), until sigma is
   within ``stress_tolerance`` and the particles are calm.
3. **Shear.** The upper ring and the platen move in +x at the speed v of an inertial number
   I = gamma_dot d sqrt(rho / sigma_n) with gamma_dot = v / (10 d) (a shear zone of about ten
   grain diameters, Oda & Kazama, Geotechnique 48 (1998) 465), i.e. v = 10 I sqrt(sigma_n / rho),
   to ``displacement_ratio`` x D.  The platen is now a dead-loaded cap: a rigid body of the
   specimen's mass M, loaded by sigma_n A(u) and damped critically on the specimen,

       M dv/dt = R_z - sigma_n A(u) - c v,     c = 2 sqrt(K M),

   with R_z the particles' force on it and K their contact stiffness on it (updated every
   ``SERVO_INTERVAL`` steps), so that it follows the dilation at any rate (the servo's capped
   move, right for the consolidation, lagged behind a dilating specimen: measured, spheres,
   D = 6 d, I = 1e-3: sigma averaged 3.2 x the target).

Measured, from the walls' reactions (force of the particles on each wall), with the contact
area of the two offset circles A(u) = 2 R^2 acos(u / 2R) - (u / 2) sqrt(4 R^2 - u^2):

    sigma = R_z(platen) / A(u),   tau = -(R_x(upper ring) + R_x(platen)) / A(u),

the shear force the actuator applies; the lower half's reaction -(R_x(lower ring) + R_x(floor))
is reported beside it (equal in a quasi-static test).  Dilation dh = platen height - its height
at the start of the shear.

Fits:

* Janosi & Hanamoto (1961), in Wong, Theory of Ground Vehicles (2008) eq. 2.56:
  tau(j) = tau_max (1 - exp(-j / K)) on the curve up to the peak, tau_max = the peak stress,
  K by least squares (m);
* Mohr-Coulomb tau_peak = c + sigma tan(phi) by least squares over the tests, sigma the measured
  normal stress at the peak (the servo holds it within a few per cent on average, not exactly:
  ``sigma_mean_error``); also the residual strength, the means over the last 20 % of the
  displacement; and per test the c = 0 angle atan(tau / sigma).

The loop is the rig protocol's (``rutlab.rigs.protocol``): a test of minutes, it writes no
checkpoint (the rig's ``checkpoint`` does nothing).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError, require
from rutlab.dem import timestep
from rutlab.dem.model import ModelBuilder
from rutlab.dem.quaternion import random_unit
from rutlab.dem.simulation import step as dem_step
from rutlab.rigs.calibration.repose import SHAPES, column_lattice, shape_distribution
from rutlab.rigs.calibration.servo import (
    APPROACH,
    SERVO_INTERVAL,
    ContactStiffness,
    WallServo,
    wall_contacts,
)
from rutlab.rigs.calibration.triaxial import with_particle_friction
from rutlab.rigs.protocol import InMemoryRig, Schedule, run_loop
from rutlab.rigs.scenario import GravelSection

SHEAR_ZONE = 10.0
"""Thickness of the shear zone in mean grain diameters, for the shear rate of the inertial number."""
OUTPUT_STEPS = 20
"""Steps between the rows of the shear curve."""
PLATEN_DAMPING = 0.2
"""Damping ratio of the dead-loaded platen on the specimen during the shear: its damping force
c v at the dilation speed v adds to the measured normal stress (critical damping added 100 % at
I = 1e-3, measured), while 0.2 still damps an oscillation of the platen within a few periods."""
FILL_PACKING = 0.6
"""Solid fraction assumed for the consolidated specimen when the number of particles is chosen
for its height (``height_ratio``)."""


@dataclass(frozen=True)
class ShearBoxTest:
    """Parameters (SI units; defaults in brackets).

    shape [mix: the scenario's GPM mix] and radius_min / radius_max [5 / 7 mm] as in
    ``rutlab.rigs.calibration.repose``; material [the scenario's gravel]; normal_stress sigma_n
    [50 kPa]; diameter_ratio D / d_mean [12: D >= 10 d_max for the 5-7 mm gravel];
    height_ratio H / D of the consolidated specimen, for the particle count and the split [0.6];
    gap_ratio: gap between the rings / d_mean [0.5]; displacement_ratio u_max / D [0.1];
    inertial_number I of the shear [2.5e-4] (or shear_speed, m/s); ring_friction [0];
    consolidation_friction [0: dense]; servo_gain [0.5]; stress_tolerance [0.01]; max_time of
    the consolidation [2 s]; dt [0.8 x the DEM limit]; seed [0].
    """

    shape: str = "mix"
    radius_min: float = 5e-3
    radius_max: float = 7e-3
    material: Material = field(default_factory=lambda: GravelSection().material("grain"))
    normal_stress: float = 50e3
    diameter_ratio: float = 12.0
    height_ratio: float = 0.6
    gap_ratio: float = 0.5
    displacement_ratio: float = 0.1
    inertial_number: float = 2.5e-4
    shear_speed: float | None = None
    ring_friction: float = 0.0
    consolidation_friction: float = 0.0
    servo_gain: float = 0.5
    stress_tolerance: float = 0.01
    max_time: float = 2.0
    dt: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.shape in SHAPES, "shear.shape", self.shape, f"one of {', '.join(SHAPES)}")
        for key, lo in (("radius_min", 0.0), ("normal_stress", 0.0), ("diameter_ratio", 3.0), ("height_ratio", 0.1),
                        ("displacement_ratio", 0.0), ("inertial_number", 0.0), ("stress_tolerance", 0.0),
                        ("max_time", 0.0)):
            val = getattr(self, key)
            require(isinstance(val, (int, float)) and math.isfinite(val) and val > lo, f"shear.{key}", val,
                    f"a number > {lo:g}")
        require(self.radius_max >= self.radius_min, "shear.radius_max", self.radius_max,
                f">= radius_min = {self.radius_min} m")
        require(self.displacement_ratio < 0.5, "shear.displacement_ratio", self.displacement_ratio,
                "< 0.5 (the two halves must still overlap)")
        require(0.0 < self.servo_gain <= 1.0, "shear.servo_gain", self.servo_gain, "in (0, 1]")
        for key in ("ring_friction", "consolidation_friction", "gap_ratio"):
            require(getattr(self, key) >= 0.0, f"shear.{key}", getattr(self, key), ">= 0")
        require(self.shear_speed is None or self.shear_speed > 0, "shear.shear_speed", self.shear_speed,
                "None (from the inertial number) or > 0 m/s")
        require(self.dt is None or self.dt > 0, "shear.dt", self.dt, "None or > 0 s")

    @property
    def speed(self) -> float:
        """Shear speed v (m/s): given, or 10 I sqrt(sigma_n / rho) (module docstring)."""
        return self.shear_speed or SHEAR_ZONE * self.inertial_number * math.sqrt(self.normal_stress
                                                                                 / self.material.density)


def overlap_area(radius: float, offset: float) -> float:
    """Area common to two circles of ``radius`` whose centres are ``offset`` apart (m^2)."""
    u = min(abs(offset), 2.0 * radius)
    return 2.0 * radius * radius * math.acos(u / (2.0 * radius)) - 0.5 * u * math.sqrt(4.0 * radius * radius - u * u)


@dataclass
class Box:
    """The walls of the box (indices) and the platen servo."""

    model: object
    floor: int
    platen: int
    lower: int
    upper: int
    radius: float
    approach: float

    def __post_init__(self):
        self.stiffness = ContactStiffness(self.model, self.platen)
        self.platen_servo = None

    def normal_stress(self, state, area: float) -> tuple[float, float]:
        """(sigma, K): the platen's normal stress (Pa) and contact stiffness (N/m)."""
        s, f = wall_contacts(self.model, state, self.platen)
        k = self.stiffness.total(s, state.wall_point[self.platen, 2] - state.sphere_position[s, 2])
        return -float(f[:, 2].sum()) / area, k

    def servo(self, state, target: float, area: float, dt: float, gain: float) -> float:
        """Platen velocity for the next SERVO_INTERVAL steps towards sigma = target; returns sigma."""
        sigma, k = self.normal_stress(state, area)
        if self.platen_servo is None:
            self.platen_servo = WallServo(gain)
        dz = self.platen_servo.displacement(sigma, target, area, k, self.approach * SERVO_INTERVAL)
        state.wall_velocity[self.platen, 2] = dz / (SERVO_INTERVAL * dt)
        return sigma


class _Consolidation(InMemoryRig):
    """Stage 2 as a :class:`rutlab.rigs.protocol.Rig`: servo and step; ``calm`` once sigma is
    within tolerance and the particles are at rest."""

    def __init__(self, test, model, box, dt):
        self.test, self.model, self.box, self.dt = test, model, box, dt
        self.area = math.pi * box.radius**2
        self.sigma = math.nan
        self.calm = False

    def advance(self, state):
        if state.step_count % SERVO_INTERVAL == 0:
            self.sigma = self.box.servo(state, self.test.normal_stress, self.area, self.dt, self.test.servo_gain)
        dem_step(self.model, state, self.dt)

    def output(self, state, k):
        t = self.test
        rest = 1e-3 * math.sqrt(t.normal_stress / t.material.density)
        self.calm = (abs(self.sigma - t.normal_stress) < t.stress_tolerance * t.normal_stress
                     and float(np.abs(state.body_velocity).max()) < rest)


class _Shear(InMemoryRig):
    """Stage 3 as a :class:`rutlab.rigs.protocol.Rig`: the upper half moves at v, the platen a
    dead-loaded cap (module docstring); a row of the curve (u, sigma, tau, tau of the lower half,
    dh) every output."""

    def __init__(self, test, model, box, dt, x0, z0):
        self.test, self.model, self.box, self.dt, self.x0, self.z0 = test, model, box, dt, x0, z0
        self.mass = float(model.body_mass.sum())
        self.damping = 0.0
        self.rows = []

    def _area(self, state) -> float:
        return overlap_area(self.box.radius, state.wall_point[self.box.upper, 0] - self.x0)

    def advance(self, state):
        b = self.box
        if state.step_count % SERVO_INTERVAL == 0:
            _, k = b.normal_stress(state, self._area(state))
            self.damping = 2.0 * PLATEN_DAMPING * math.sqrt(k * self.mass)
        v = state.wall_velocity[b.platen, 2]
        net = state.wall_reaction[b.platen, 2] - self.test.normal_stress * self._area(state) - self.damping * v
        state.wall_velocity[b.platen, 2] = v + self.dt * net / self.mass
        dem_step(self.model, state, self.dt)

    def output(self, state, k):
        b, area = self.box, self._area(state)
        r = state.wall_reaction
        self.rows.append((float(state.wall_point[b.upper, 0] - self.x0), float(r[b.platen, 2]) / area,
                          -float(r[b.upper, 0] + r[b.platen, 0]) / area, float(r[b.lower, 0] + r[b.floor, 0]) / area,
                          float(state.wall_point[b.platen, 2] - self.z0)))


def _specimen(test: ShearBoxTest):
    """Model and state of the filled box (stage 1) and its walls."""
    rng = np.random.default_rng(test.seed)
    dist = shape_distribution(test.shape, test.radius_min, test.radius_max)
    d = test.radius_min + test.radius_max
    radius = 0.5 * test.diameter_ratio * d
    elongation = max(t.bounding_radius / t.equivalent_radius for t in dist.particle_templates(dist.sample(64, 0)))
    bound = max(elongation, 1.0) * test.radius_max
    spacing = 2.05 * bound
    inner = radius - 1.05 * bound
    k = int(inner // spacing) if inner > 0.0 else -1
    g = np.arange(-k, k + 1) * spacing
    per_layer = int(np.count_nonzero(g[:, None] ** 2 + g[None, :] ** 2 <= inner**2))
    if per_layer == 0:
        raise InputError("shear.diameter_ratio", test.diameter_ratio, "a box wide enough for a particle")
    # as many particles as fill the target height at the packing FILL_PACKING
    v_mean = 4.0 / 3.0 * math.pi * (0.5 * d) ** 3
    n = max(2 * per_layer, int(round(FILL_PACKING * math.pi * radius**2 * test.height_ratio * 2.0 * radius / v_mean)))
    tpls = dist.particle_templates(dist.sample(n, rng))
    pos = column_lattice(n, spacing, inner, 1.05 * bound)
    pos[:, :2] += rng.uniform(-0.02, 0.02, (n, 2)) * bound
    quat = random_unit(n, rng) if test.shape != "sphere" else np.tile([1.0, 0, 0, 0], (n, 1))
    top = float(pos[:, 2].max()) + 1.2 * bound
    mat = test.material
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0), characteristic_speed=max(test.speed, math.sqrt(test.normal_stress
                                                                                              / mat.density)))
    b.add_material(mat)
    b.add_material(replace(mat, name="ring", friction=test.ring_friction, rolling_friction=0.0))
    b.add_material(replace(mat, name="cap"))
    b.set_pair(mat.name, "ring", friction=test.ring_friction, rolling_friction=0.0)
    floor = b.add_wall((0, 0, 0), (0, 0, 1), "cap", name="floor")
    platen = b.add_wall((0, 0, top), (0, 0, -1), "cap", name="platen")
    split, half_gap = test.height_ratio * radius, 0.5 * test.gap_ratio * d
    lower = b.add_cylinder((0, 0, split), (0, 0, 1), radius, "ring", inside=True,
                           extent=(-split - 1.0, -half_gap), name="lower_ring")
    upper = b.add_cylinder((0, 0, split), (0, 0, 1), radius, "ring", inside=True,
                           extent=(half_gap, top + 1.0), name="upper_ring")
    for p, q, tpl in zip(pos, quat, tpls):
        b.add_particle(tpl, mat.name, p, quaternion=q)
    model, state = b.build()
    return model, state, Box(model, floor, platen, lower, upper, radius, APPROACH * d)


def janosi_hanamoto(displacement, tau, tau_max: float) -> float:
    """K (m) of tau = tau_max (1 - exp(-j / K)) fitted by least squares to the curve (module docstring)."""
    j = np.asarray(displacement, float)
    t = np.asarray(tau, float)
    scale = max(float(j.max()), 1e-12)
    fit = least_squares(lambda p: tau_max * (1.0 - np.exp(-j / (p[0] * scale))) - t, x0=[0.1], bounds=([1e-6], [1e3]))
    return float(fit.x[0] * scale)


def run_test(test: ShearBoxTest) -> dict:
    """Fill, consolidate and shear one specimen at one normal stress; returns its curve and fits."""
    t_wall = time.perf_counter()
    model, state, box = _specimen(test)
    dt = test.dt or 0.8 * timestep.estimates(model)["max_stable"]
    # 2. consolidation (dense: particle friction off)
    model_c = with_particle_friction(model, test.material.name, test.consolidation_friction)
    cons = _Consolidation(test, model_c, replace(box, model=model_c), dt)
    n_max = int(math.ceil(test.max_time / dt))
    run_loop(cons, state, Schedule(n_max, 5 * SERVO_INTERVAL, None, n_max + 1),
             lambda s, k: "calm" if cons.calm else None)
    consolidated = cons.calm
    height = float(state.wall_point[box.platen, 2])
    state.wall_velocity[:] = 0.0
    # 3. shear
    v = test.speed
    state.wall_velocity[[box.upper, box.platen], 0] = v
    shear = _Shear(test, model, box, dt, float(state.wall_point[box.upper, 0]), height)
    n_shear = int(math.ceil(test.displacement_ratio * 2.0 * box.radius / (v * dt)))
    run_loop(shear, state, Schedule(state.step_count + n_shear, OUTPUT_STEPS, None, n_shear + 1), lambda s, k: None)
    u, sigma, tau, tau_lower, dh = (np.array(c) for c in zip(*shear.rows))
    k = int(np.argmax(tau))
    tail = u >= 0.8 * u[-1]
    tau_peak, tau_res = float(tau[k]), float(tau[tail].mean())
    sigma_peak, sigma_res = float(sigma[k]), float(sigma[tail].mean())
    d = test.radius_min + test.radius_max
    return {
        "shape": test.shape, "seed": test.seed, "normal_stress_Pa": test.normal_stress,
        "tau_peak_Pa": tau_peak, "sigma_peak_Pa": sigma_peak, "u_peak_m": float(u[k]),
        "tau_residual_Pa": tau_res, "sigma_residual_Pa": sigma_res,
        "phi_peak_c0_deg": math.degrees(math.atan(tau_peak / sigma_peak)),
        "phi_residual_c0_deg": math.degrees(math.atan(tau_res / sigma_res)),
        "K_m": janosi_hanamoto(u[:k + 1], tau[:k + 1], tau_peak) if k > 0 else math.nan,
        "dilation_at_peak_m": float(dh[k]), "dilation_end_m": float(dh[-1]),
        "sigma_max_error": float(np.abs(sigma[u > 0.1 * u[-1]] / test.normal_stress - 1.0).max()),
        "sigma_mean_error": float(np.abs(sigma[u > 0.1 * u[-1]] / test.normal_stress - 1.0).mean()),
        "balance_error": float(np.abs(tau - tau_lower)[tail].mean() / max(tau_res, 1e-300)),
        "consolidated": consolidated, "box_diameter_m": 2.0 * box.radius, "specimen_height_m": height,
        "split_height_ratio": float(state.wall_point[box.lower, 2]) / height,
        "box_diameter_ratio": 2.0 * box.radius / d, "shear_speed_m_s": v,
        "inertial_number": v / (SHEAR_ZONE * d) * d * math.sqrt(test.material.density / test.normal_stress),
        "particles": model.body_count, "spheres": model.sphere_count, "dt_s": dt, "steps": state.step_count,
        "wall_s": time.perf_counter() - t_wall,
        "u_m": u.tolist(), "sigma_Pa": sigma.tolist(), "tau_Pa": tau.tolist(), "dh_m": dh.tolist(),
    }


def mohr_coulomb(sigma, tau) -> tuple[float, float]:
    """(c Pa, phi deg) of tau = c + sigma tan(phi) by least squares; (0, atan) for one stress."""
    s, t = np.asarray(sigma, float), np.asarray(tau, float)
    if s.size == 1 or np.ptp(s) == 0.0:
        return 0.0, math.degrees(math.atan(float(t.mean() / s.mean())))
    slope, c = np.polyfit(s, t, 1)
    return float(c), math.degrees(math.atan(slope))


def run_series(test: ShearBoxTest, normal_stresses, seeds=(0,), report=None) -> dict:
    """:func:`run_test` at every normal stress and seed; Mohr-Coulomb fits of the peak and residual
    strengths over all tests, K per stress (mean and standard deviation over the seeds)."""
    stresses = [float(s) for s in normal_stresses]
    require(len(stresses) >= 1 and all(s > 0 for s in stresses), "--normal-stresses", normal_stresses,
            "one or more stresses > 0 Pa")
    runs = []
    jobs = [(s, seed) for s in stresses for seed in seeds]
    for i, (s, seed) in enumerate(jobs):
        runs.append(run_test(replace(test, normal_stress=s, seed=seed)))
        if report is not None:
            report(i + 1, len(jobs), runs[-1])
    out = {"shape": test.shape, "friction": test.material.friction,
           "rolling_friction": test.material.rolling_friction, "runs": runs, "by_normal_stress": []}
    for state in ("peak", "residual"):
        c, phi = mohr_coulomb([r[f"sigma_{state}_Pa"] for r in runs], [r[f"tau_{state}_Pa"] for r in runs])
        out[state] = {"cohesion_Pa": c, "phi_deg": phi}
    for s in stresses:
        rs = [r for r in runs if r["normal_stress_Pa"] == s]
        row = {"normal_stress_Pa": s}
        for key in ("tau_peak_Pa", "tau_residual_Pa", "K_m", "phi_peak_c0_deg"):
            vals = np.array([r[key] for r in rs])
            row[f"{key}_mean"], row[f"{key}_std"] = float(np.mean(vals)), float(np.std(vals))
        out["by_normal_stress"].append(row)
    out["wall_s"] = float(sum(r["wall_s"] for r in runs))
    return out
