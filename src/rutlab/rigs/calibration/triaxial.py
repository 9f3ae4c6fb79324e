"""Virtual triaxial test: a cylindrical specimen in a servo-controlled rigid cylinder.

The specimen (``reference/verification.md`` 6.3) is a column of particles between two platens,
the planes z = 0 (fixed) and z = H (the top platen). It is held laterally by a DEM cylinder wall
whose radius is servo-controlled to the confining stress. A rigid servo wall was chosen over a
flexible membrane. It is what PFC and Yade's ``TriaxialStressController`` use, it keeps the
lateral stress exactly controlled, and it is cheap. A membrane would let shear bands form more
freely, and its stiffness would have to be corrected for. Platens and cell are frictionless.

Stresses (compression positive), from the wall contacts:
    sigma_1 = F_top,z / (pi R^2)
    sigma_3 = sum over cylinder contacts of F.rho_hat / (2 pi R H)
with rho_hat the outward radial unit vector at the contact.

Servo: the cylinder radius and the top platen are the servo walls of
``rutlab.rigs.calibration.servo`` (the PFC wall servo, verification.md 6.3), alpha =
``servo_gain``.

Protocol:
1. **Fill.** Particles are placed on a loose lattice in a cylinder of radius R0, without
   gravity (the confining stress dominates the specimen's weight).
2. **Isotropic consolidation** to sigma_3 = ``confinement``, with both the radius and the top
   platen on the servo. The particle friction is ``consolidation_friction`` (0 for a dense
   specimen), then restored.
3. **Shear.** The top platen moves down at the true strain rate ``strain_rate``, with
   v = -strain_rate H; the radius stays on the servo. The default rate keeps the inertial number
   I = strain_rate d sqrt(rho / sigma_3) at 1e-3 (quasi-static).
   - Outputs: axial strain eps_a = ln(H0/H), volumetric strain eps_v = -ln(V/V0), deviator
     q = sigma_1 - sigma_3, and the mobilised friction angle phi = asin(q/(sigma_1 + sigma_3))
     (Mohr-Coulomb, c = 0).
   - The peak angle is taken at the largest q; the residual angle is the mean over the last
     20 % of the strain.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from rutlab.contact.materials import Material
from rutlab.core.errors import require
from rutlab.dem import timestep
from rutlab.dem.model import ModelBuilder
from rutlab.dem.quaternion import random_unit
from rutlab.dem.simulation import step as dem_step
from rutlab.dem.size_distribution import SizeDistribution
from rutlab.rigs.calibration.repose import SHAPES, column_lattice, shape_distribution
from rutlab.rigs.calibration.servo import (
    APPROACH,
    SERVO_INTERVAL,
    ContactStiffness,
    WallServo,
    wall_contacts,
)
from rutlab.rigs.protocol import InMemoryRig, Schedule, run_loop
from rutlab.rigs.scenario import GravelSection

@dataclass(frozen=True)
class TriaxialTest:
    """Parameters (SI units; defaults in brackets).

    shape [sphere] and radius_min / radius_max [5 / 7 mm] as in ``rutlab.rigs.calibration.repose``;
    material [the scenario's gravel, ``GravelSection``: E 1 GPa, nu 0.3, rho 2600, mu 0.8, e 0.3,
    the default of the series, the CLI and the repose test too]; confinement sigma_3 [50 kPa];
    diameter_ratio D0/d of the lattice [8]; column_ratio: lattice height / D0 [1.5];
    axial_strain to reach [0.15]; inertial_number I of the shear [1e-3] (or strain_rate, 1/s);
    consolidation_friction [0.0: dense]; servo_gain alpha [0.5]; stress_tolerance of the
    consolidation [0.01]; max_time of the consolidation [2 s]; dt [0.8 x the DEM limit];
    seed [0].

    ``run_test`` returns, besides the curves and angles: ``sigma3_mean_Pa`` and
    ``sigma3_max_error`` over the shear, and ``consolidation_sigma_Pa`` (sigma_1, sigma_3 at the
    end of the consolidation).
    """

    shape: str = "sphere"
    radius_min: float = 5e-3
    radius_max: float = 7e-3
    material: Material = field(default_factory=lambda: GravelSection().material("grain"))
    confinement: float = 50e3
    diameter_ratio: float = 8.0
    column_ratio: float = 1.5
    axial_strain: float = 0.15
    inertial_number: float = 1e-3
    strain_rate: float | None = None
    consolidation_friction: float = 0.0
    servo_gain: float = 0.5
    stress_tolerance: float = 0.01
    max_time: float = 2.0
    dt: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.shape in SHAPES, "triaxial.shape", self.shape, f"one of {', '.join(SHAPES)}")
        for key, lo in (("radius_min", 0.0), ("confinement", 0.0), ("diameter_ratio", 3.0),
                        ("column_ratio", 0.2), ("axial_strain", 0.0), ("inertial_number", 0.0),
                        ("stress_tolerance", 0.0), ("max_time", 0.0)):
            val = getattr(self, key)
            require(isinstance(val, (int, float)) and math.isfinite(val) and val > lo, f"triaxial.{key}", val,
                    f"a number > {lo:g}")
        require(self.radius_max >= self.radius_min, "triaxial.radius_max", self.radius_max,
                f">= radius_min = {self.radius_min} m")
        require(self.axial_strain < 1.0, "triaxial.axial_strain", self.axial_strain, "< 1")
        require(0.0 < self.servo_gain <= 1.0, "triaxial.servo_gain", self.servo_gain, "in (0, 1]")
        require(self.consolidation_friction >= 0.0, "triaxial.consolidation_friction",
                self.consolidation_friction, ">= 0")
        require(self.strain_rate is None or self.strain_rate > 0, "triaxial.strain_rate", self.strain_rate,
                "None (from the inertial number) or > 0 1/s")
        require(self.dt is None or self.dt > 0, "triaxial.dt", self.dt, "None or > 0 s")

    def distribution(self) -> SizeDistribution:
        return shape_distribution(self.shape, self.radius_min, self.radius_max)


class Cell:
    """The walls of the cell: their stresses and servo control."""

    def __init__(self, model, state, floor: int, top: int, cylinder: int, approach: float, gain: float):
        self.model, self.state, self.approach = model, state, approach
        self.floor, self.top, self.cylinder = floor, top, cylinder
        self.stiffness = ContactStiffness(model, cylinder)
        self.radial_servo, self.axial_servo = WallServo(gain), WallServo(gain)

    def height(self) -> float:
        return float(self.state.wall_point[self.top, 2] - self.state.wall_point[self.floor, 2])

    def radius(self) -> float:
        return float(self.state.wall_radius[self.cylinder])

    def stresses(self):
        """(sigma_1, sigma_3, K_top, K_cylinder): stresses (Pa) and summed normal contact
        stiffnesses (N/m) of the top platen and the cylinder."""
        st = self.state
        r_c, h = self.radius(), self.height()
        s, f = wall_contacts(self.model, st, self.top)
        sigma1 = -float(f[:, 2].sum()) / (math.pi * r_c**2)
        k_top = self.stiffness.total(s, st.wall_point[self.top, 2] - st.sphere_position[s, 2])
        s, f = wall_contacts(self.model, st, self.cylinder)
        rho = st.sphere_position[s, :2]
        dist = np.linalg.norm(rho, axis=1)
        radial = (f[:, 0] * rho[:, 0] + f[:, 1] * rho[:, 1]) / np.where(dist > 0, dist, 1.0)
        sigma3 = -float(radial.sum()) / (2.0 * math.pi * r_c * h)
        return sigma1, sigma3, k_top, self.stiffness.total(s, r_c - dist)

    def servo(self, target, dt, axial: bool):
        """Set the servo velocities for the next SERVO_INTERVAL steps towards sigma = target;
        returns (s1, s3)."""
        sigma1, sigma3, k_top, k_cyl = self.stresses()
        r, h = self.radius(), self.height()
        span = SERVO_INTERVAL * dt
        cap = self.approach * SERVO_INTERVAL
        dr = self.radial_servo.displacement(sigma3, target, 2.0 * math.pi * r * h, k_cyl, cap)
        self.state.wall_radial_velocity[self.cylinder] = dr / span
        if axial:
            dz = self.axial_servo.displacement(sigma1, target, math.pi * r * r, k_top, cap)
            self.state.wall_velocity[self.top, 2] = dz / span
        return sigma1, sigma3


class _Consolidation(InMemoryRig):
    """Stages 1-2 as a :class:`rutlab.rigs.protocol.Rig`: both walls on the servo, and every
    output whether sigma_1 and sigma_3 are within the tolerance with the particles calm."""

    def __init__(self, test, model, cell, dt):
        self.test, self.model, self.cell, self.dt = test, model, cell, dt
        self.calm = 1e-3 * math.sqrt(test.confinement / test.material.density)
        self.consolidated = False

    def advance(self, state):
        if state.step_count % SERVO_INTERVAL == 0:
            self.s1, self.s3 = self.cell.servo(self.test.confinement, self.dt, axial=True)
        dem_step(self.model, state, self.dt)

    def output(self, state, k):
        target = self.test.confinement
        tol = self.test.stress_tolerance * target
        self.consolidated = bool(abs(self.s1 - target) < tol and abs(self.s3 - target) < tol
                                 and np.abs(state.body_velocity).max() < self.calm)


class _Shear(InMemoryRig):
    """Stage 3 as a :class:`rutlab.rigs.protocol.Rig`: the top platen at the strain rate, the
    radius on the servo; a curve row (eps_a, eps_v, sigma_1, sigma_3) every output."""

    def __init__(self, test, model, cell, dt, rate, h0):
        self.test, self.model, self.cell, self.dt, self.rate, self.h0 = test, model, cell, dt, rate, h0
        r0 = cell.radius()
        self.v0 = math.pi * r0 * r0 * h0
        self.curve = []

    def advance(self, state):
        if state.step_count % SERVO_INTERVAL == 0:
            self.cell.servo(self.test.confinement, self.dt, axial=False)
            state.wall_velocity[self.cell.top, 2] = -self.rate * self.cell.height()
        dem_step(self.model, state, self.dt)

    def output(self, state, k):
        s1, s3, _, _ = self.cell.stresses()
        h, r = self.cell.height(), self.cell.radius()
        self.curve.append((math.log(self.h0 / h), -math.log(math.pi * r * r * h / self.v0), s1, s3))


def with_particle_friction(model, name: str, friction: float):
    """A copy of ``model`` whose particle pair ``name``-``name`` has friction ``friction``."""
    k = model.material_index(name)
    mu = model.pairs.friction.copy()
    mu[k, k] = friction
    return replace(model, pairs=replace(model.pairs, friction=mu))


def run_test(test: TriaxialTest) -> dict:
    """Prepare, consolidate and shear one specimen; returns the curves and friction angles."""
    t_wall = time.perf_counter()
    rng = np.random.default_rng(test.seed)
    dist = test.distribution()
    r_mean = 0.5 * (test.radius_min + test.radius_max)
    d = 2.0 * r_mean
    radius0 = 0.5 * test.diameter_ratio * d
    tpl0 = dist.particle_templates(dist.sample(1, 0))[0]
    bound = max(test.radius_max / tpl0.equivalent_radius * tpl0.bounding_radius, test.radius_max)
    spacing = 2.05 * bound
    k = int((radius0 - 1.05 * bound) // spacing)
    g = np.arange(-k, k + 1) * spacing
    per_layer = int(np.count_nonzero(g[:, None] ** 2 + g[None, :] ** 2 <= (radius0 - 1.05 * bound) ** 2))
    layers = max(2, int(round(test.column_ratio * 2 * radius0 / spacing)))
    n = per_layer * layers
    sample = dist.sample(n, rng)
    tpls = dist.particle_templates(sample)
    pos = column_lattice(n, spacing, radius0 - 1.05 * bound, 1.05 * bound)
    pos[:, :2] += rng.uniform(-0.02, 0.02, (n, 2)) * bound
    quat = random_unit(n, rng) if test.shape != "sphere" else np.tile([1.0, 0, 0, 0], (n, 1))
    column = float(pos[:, 2].max()) + 1.2 * bound
    mat = test.material
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0), characteristic_speed=math.sqrt(test.confinement / mat.density))
    b.add_material(mat)
    b.add_material(replace(mat, name="cell", friction=0.0))
    b.set_pair(mat.name, "cell", friction=0.0)
    floor = b.add_wall((0, 0, 0), (0, 0, 1), "cell", name="floor")
    top = b.add_wall((0, 0, column), (0, 0, -1), "cell", name="top_platen")
    cyl = b.add_cylinder((0, 0, 0), (0, 0, 1), radius0, "cell", inside=True, name="cell")
    for p, q, tpl in zip(pos, quat, tpls):
        b.add_particle(tpl, mat.name, p, quaternion=q)
    model, state = b.build()
    dt = test.dt or 0.8 * timestep.estimates(model)["max_stable"]
    target = test.confinement
    # 1-2. the servo compresses the loose lattice to the confining stress
    model_c = with_particle_friction(model, mat.name, test.consolidation_friction)
    approach = APPROACH * d
    cell = Cell(model_c, state, floor, top, cyl, approach, test.servo_gain)
    cons = _Consolidation(test, model_c, cell, dt)
    run_loop(cons, state, Schedule(int(math.ceil(test.max_time / dt)) + 2, 5 * SERVO_INTERVAL, None, 1 << 62),
             lambda s, k: "consolidated" if cons.consolidated else ("max_time" if s.time >= test.max_time else None))
    consolidated = cons.consolidated
    # 3. shear at a constant true strain rate, sigma_3 on the servo
    cell = Cell(model, state, floor, top, cyl, approach, test.servo_gain)
    rate = test.strain_rate or test.inertial_number / (d * math.sqrt(mat.density / target))
    h0, r0 = cell.height(), cell.radius()
    shear = _Shear(test, model, cell, dt, rate, h0)
    run_loop(shear, state, Schedule(1 << 62, 20, None, 1 << 62),
             lambda s, k: "strain" if math.log(h0 / cell.height()) >= test.axial_strain else None)
    curve = shear.curve
    eps_a, eps_v, s1, s3 = np.array(curve).T
    q = s1 - s3
    phi = np.degrees(np.arcsin(np.clip(q / (s1 + s3), -1.0, 1.0)))
    k = int(np.argmax(q))
    tail = eps_a >= 0.8 * eps_a[-1]
    return {
        "shape": test.shape, "seed": test.seed, "confinement_Pa": target,
        "phi_peak_deg": float(phi[k]), "eps_a_peak": float(eps_a[k]), "phi_residual_deg": float(phi[tail].mean()),
        "sigma3_mean_Pa": float(s3.mean()), "sigma3_max_error": float(np.abs(s3 / target - 1.0).max()),
        "consolidated": consolidated, "consolidation_sigma_Pa": [float(cons.s1), float(cons.s3)],
        "specimen_height_m": h0, "specimen_radius_m": r0,
        "strain_rate": rate, "inertial_number": rate * d * math.sqrt(mat.density / target),
        "particles": model.body_count, "spheres": model.sphere_count, "dt": dt, "steps": state.step_count,
        "wall_s": time.perf_counter() - t_wall,
        "eps_a": eps_a.tolist(), "eps_v": eps_v.tolist(), "q_Pa": q.tolist(), "sigma3_Pa": s3.tolist(),
    }
