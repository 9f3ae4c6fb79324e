"""Angle of repose by the lifting-cylinder test (``reference/verification.md`` 6.1).

Protocol:
1. **Fill.** A vertical cylinder of diameter D (``diameter_ratio`` x the mean particle
   diameter d) stands on a rough base, the plane z = 0. Particles are placed on a loose lattice
   in a column inside it, with random orientations and a small jitter, and fall under gravity.
   The number of particles is the one that fills the cylinder to ``height_ratio`` x D at a
   packing fraction of 0.6.
2. **Settle** until the mean kinetic energy per particle is below ``rest_energy`` m g d.
3. **Lift** the cylinder at ``lift_speed``. Its lower, open end releases the particles, which
   flow out into a heap. The run continues until the end is above the heap and the heap is at
   rest again (the same criterion).
4. **Measure.** The heap is axisymmetric. The free-surface profile is the highest sphere top
   in radial bins of width d. The slope comes from a least-squares line through the bins
   between 20 % and 80 % of the heap height, and the angle of repose is atan(-slope).

The base is rough: particle-base friction ``base_friction`` and rolling resistance
``base_rolling_friction``, so the toe of the heap stops instead of rolling away on a smooth
floor. The slope is set by the particle-particle contacts (the particle material), which is
what the test calibrates. All lengths are in m and times in s.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError, require
from rutlab.dem import timestep
from rutlab.dem.model import ModelBuilder
from rutlab.dem.quaternion import random_unit
from rutlab.dem.simulation import run_until
from rutlab.dem.size_distribution import SizeClass, SizeDistribution, paper_default
from rutlab.rigs.scenario import GravelSection

SHAPES = ("sphere", "cylinder", "cone", "cube", "mix")


@dataclass(frozen=True)
class ReposeTest:
    """Parameters of one lifting-cylinder test (SI units; defaults in brackets).

    shape: sphere | cylinder | cone | cube | mix (the paper's equal-number mix of cylinder, cone
    and cube) ["sphere"]; radius_min, radius_max: equivalent radius range [5 mm, 7 mm];
    material: the particles' contact material [the scenario's gravel, ``GravelSection``: E 1 GPa,
    nu 0.3, rho 2600 kg/m^3, mu 0.8, e 0.3, no rolling resistance; the triaxial series uses the
    same, so that a calibration fits one material to both tests];
    diameter_ratio: D / d [20]; height_ratio: fill height / D [1]; lift_speed [0.05 m/s];
    base_friction [0.8], base_rolling_friction [0.5]; rest_energy: settling criterion, mean
    kinetic energy per particle / (m g d) [1e-4]; max_time: limit per phase [3 s];
    dt: time step (None: 0.8 x the DEM stable limit); seed [0].
    """

    shape: str = "sphere"
    radius_min: float = 5e-3
    radius_max: float = 7e-3
    material: Material = field(default_factory=lambda: GravelSection().material("grain"))
    diameter_ratio: float = 20.0
    height_ratio: float = 1.0
    lift_speed: float = 0.05
    base_friction: float = 0.8
    base_rolling_friction: float = 0.5
    rest_energy: float = 1e-4
    max_time: float = 3.0
    dt: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        require(self.shape in SHAPES, "repose.shape", self.shape, f"one of {', '.join(SHAPES)}")
        require(isinstance(self.material, Material), "repose.material", type(self.material).__name__,
                "a rutlab Material")
        for key, lo in (("radius_min", 0.0), ("diameter_ratio", 4.0), ("height_ratio", 0.1), ("lift_speed", 0.0),
                        ("rest_energy", 0.0), ("max_time", 0.0)):
            val = getattr(self, key)
            require(isinstance(val, (int, float)) and math.isfinite(val) and val > lo, f"repose.{key}", val,
                    f"a number > {lo:g}")
        require(isinstance(self.radius_max, (int, float)) and self.radius_max >= self.radius_min,
                "repose.radius_max", self.radius_max, f">= radius_min = {self.radius_min} m")
        for key in ("base_friction", "base_rolling_friction"):
            val = getattr(self, key)
            require(isinstance(val, (int, float)) and math.isfinite(val) and val >= 0, f"repose.{key}", val, ">= 0")
        require(self.dt is None or (isinstance(self.dt, (int, float)) and self.dt > 0), "repose.dt", self.dt,
                "None (automatic) or a time step > 0 s")
        require(isinstance(self.seed, int) and self.seed >= 0, "repose.seed", self.seed, "an integer >= 0")

    def distribution(self) -> SizeDistribution:
        return shape_distribution(self.shape, self.radius_min, self.radius_max)


def shape_distribution(shape: str, radius_min: float, radius_max: float) -> SizeDistribution:
    """One GPM shape (or the paper's "mix") with r_eq uniform in [radius_min, radius_max]."""
    if shape == "mix":
        return paper_default(radius_min, radius_max)
    return SizeDistribution([SizeClass(1.0, shape, radius_min, radius_max)])


def column_lattice(n: int, spacing: float, column_radius: float, z0: float) -> np.ndarray:
    """n points of a square lattice (pitch ``spacing``) inside a disc, layer after layer upwards."""
    k = int(column_radius // spacing)
    g = np.arange(-k, k + 1) * spacing
    gx, gy = np.meshgrid(g, g, indexing="ij")
    keep = gx**2 + gy**2 <= column_radius**2
    layer = np.column_stack([gx[keep], gy[keep]])
    if layer.shape[0] == 0:
        raise InputError("repose.diameter_ratio", column_radius, "a cylinder wide enough for one particle")
    layers = -(-n // layer.shape[0])
    pts = np.vstack([np.column_stack([layer, np.full(layer.shape[0], z0 + j * spacing)]) for j in range(layers)])
    return pts[:n]


def surface_profile(sphere_position, sphere_radius, bin_width: float, r_max: float):
    """Highest sphere top (m) in radial bins about the z axis: (bin centres, heights; NaN empty)."""
    rho = np.hypot(sphere_position[:, 0], sphere_position[:, 1])
    top = sphere_position[:, 2] + sphere_radius
    nbin = max(1, int(math.ceil(r_max / bin_width)))
    idx = np.minimum((rho / bin_width).astype(np.int64), nbin - 1)
    height = np.full(nbin, -np.inf)
    np.maximum.at(height, idx, top)
    height[~np.isfinite(height)] = np.nan
    return (np.arange(nbin) + 0.5) * bin_width, height


def fit_line(centres, heights, lo: float = 0.2, hi: float = 0.8) -> tuple[float, float, np.ndarray]:
    """Least-squares line z = intercept + slope r through the profile bins outside the summit
    whose height is between lo and hi of the heap height: (slope, intercept (m), the bins used as
    a boolean mask); slope and intercept are NaN with fewer than 3 bins."""
    ok = np.isfinite(heights)
    if not np.any(ok):
        raise InputError("repose profile", "empty", "a heap with particles")
    h0 = float(np.nanmax(heights))
    peak = int(np.nanargmax(heights))
    sel = ok & (heights >= lo * h0) & (heights <= hi * h0) & (np.arange(heights.size) >= peak)
    if np.count_nonzero(sel) < 3:
        return math.nan, math.nan, sel
    slope, intercept = np.polyfit(centres[sel], heights[sel], 1)
    return float(slope), float(intercept), sel


def fit_angle(centres, heights, lo: float = 0.2, hi: float = 0.8) -> tuple[float, float, int]:
    """Angle (deg) of the line of :func:`fit_line`, atan(-slope), the heap height (m) and the
    number of bins used."""
    slope, _, sel = fit_line(centres, heights, lo, hi)
    return math.degrees(math.atan(-slope)), float(np.nanmax(heights)), int(np.count_nonzero(sel))


def run_test(test: ReposeTest, progress=None) -> dict:
    """Run one lifting-cylinder test; returns the angle, the profile and the run figures."""
    t_wall = time.perf_counter()
    dist = test.distribution()
    rng = np.random.default_rng(test.seed)
    r_mean = 0.5 * (test.radius_min + test.radius_max)
    d = 2.0 * r_mean
    radius_c = 0.5 * test.diameter_ratio * d
    fill = test.height_ratio * 2.0 * radius_c
    v_mean = 4.0 / 3.0 * math.pi * r_mean**3
    n = max(1, int(round(0.6 * math.pi * radius_c**2 * fill / v_mean)))
    sample = dist.sample(n, rng)
    tpls = dist.particle_templates(sample)
    bound = max(t.bounding_radius for t in tpls)
    pos = column_lattice(n, 2.05 * bound, radius_c - 1.05 * bound, 1.05 * bound)
    pos[:, :2] += rng.uniform(-0.02, 0.02, (n, 2)) * bound
    quat = random_unit(n, rng) if test.shape != "sphere" else np.tile([1.0, 0, 0, 0], (n, 1))
    column = float(pos[:, 2].max()) + 2.0 * bound
    g = 9.81
    b = ModelBuilder(gravity=(0.0, 0.0, -g), characteristic_speed=math.sqrt(2 * g * column))
    mat = test.material
    b.add_material(mat)
    base = replace(mat, name="base", friction=test.base_friction, rolling_friction=0.0)
    b.add_material(base)
    b.set_pair(mat.name, "base", friction=test.base_friction, rolling_friction=test.base_rolling_friction)
    b.add_wall((0, 0, 0), (0, 0, 1), "base", name="base")
    cyl = b.add_cylinder((0, 0, 0), (0, 0, 1), radius_c, mat.name, inside=True, extent=(0.0, column), name="cylinder")
    for p, q, tpl in zip(pos, quat, tpls):
        b.add_particle(tpl, mat.name, p, quaternion=q)
    model, state = b.build()
    dt = test.dt or 0.8 * timestep.estimates(model)["max_stable"]
    m_mean = float(model.body_mass.mean())
    e_rest = test.rest_energy * m_mean * g * d
    interval = max(1, int(round(0.01 / dt)))

    def settle(t_limit, extra_stop=lambda: True):
        t0 = state.time

        def rested(model, state) -> bool:
            if progress is not None:
                progress(state)
            return bool(state.time - t0 > 0.05 and extra_stop()
                        and float(state.body_kinetic_energy(model)[model.body_free].mean()) < e_rest)

        return run_until(model, state, dt, rested, every_steps=interval, limit=t_limit, t0=t0)

    settled = settle(test.max_time)
    fill_height = float((state.sphere_position[:, 2] + model.sphere_radius).max())
    state.wall_velocity[cyl] = (0.0, 0.0, test.lift_speed)

    def clear():
        return state.wall_point[cyl, 2] > float((state.sphere_position[:, 2] + model.sphere_radius).max()) + d

    rested = settle(test.max_time + fill_height / test.lift_speed, clear)
    centres, heights = surface_profile(state.sphere_position, model.sphere_radius, d, 6.0 * radius_c)
    slope, intercept, sel = fit_line(centres, heights)
    bins = int(np.count_nonzero(sel))
    return {
        "shape": test.shape, "seed": test.seed, "angle_deg": math.degrees(math.atan(-slope)),
        "heap_height_m": float(np.nanmax(heights)), "fit_bins": bins,
        "fit_intercept_m": intercept, "fit_r_min_m": float(centres[sel].min()) if bins else math.nan,
        "fit_r_max_m": float(centres[sel].max()) if bins else math.nan,
        "particles": model.body_count, "spheres": model.sphere_count, "cylinder_radius_m": radius_c,
        "fill_height_m": fill_height, "settled": settled, "rested": rested, "dt": dt,
        "simulated_s": state.time, "steps": state.step_count, "wall_s": time.perf_counter() - t_wall,
        "profile_r_m": centres.tolist(), "profile_z_m": heights.tolist(),
    }


def run_seeds(test: ReposeTest, seeds=(0, 1, 2), progress=None, report=None) -> dict:
    """The test over several seeds: per-seed results, mean and sample standard deviation of the
    angles of the seeds whose heap could be fitted (``seeds_fitted`` of them; NaN when none).
    ``progress(state)`` is passed to :func:`run_test`; ``report(i, n, run)`` is called after each
    seed."""
    runs = []
    for s in seeds:
        runs.append(run_test(replace(test, seed=int(s)), progress))
        if report is not None:
            report(len(runs), len(seeds), runs[-1])
    angles = np.array([r["angle_deg"] for r in runs])
    fitted = angles[np.isfinite(angles)]          # a heap too low for 3 profile bins has no angle
    return {"shape": test.shape, "friction": test.material.friction,
            "rolling_friction": test.material.rolling_friction, "young_Pa": test.material.young,
            "diameter_ratio": test.diameter_ratio,
            "angle_deg_mean": float(np.mean(fitted)) if fitted.size else math.nan,
            "angle_deg_std": float(np.std(fitted, ddof=1)) if fitted.size > 1 else 0.0 if fitted.size else math.nan,
            "seeds_fitted": int(fitted.size), "angles_deg": angles.tolist(), "runs": runs}
