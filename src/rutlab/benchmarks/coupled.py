"""Coupled DE-FE benchmark: the FE tire pressed into a settled bed of spheres.

Problem:
* bed: spheres r = 6 mm (the DEM benchmark's grain: E = 50 MPa, nu = 0.3, rho = 2600 kg/m^3,
  mu = 0.5, e = 0.3) on the peers' FCC lattice (``rutlab.benchmarks.dem.fcc_lattice`` rule,
  spacing 2 r 1.001) filling a box ``length`` x ``width`` under the tire, ``layers`` deep,
  settled under gravity for ``SETTLE_STEPS`` steps;
* tire: the generated 37x12.5R16.5 mesh at about ``elements`` hexahedra (default materials,
  not inflated), axle along y, its lowest point 1 mm above the bed; the rim is driven down at
  ``PRESS_SPEED`` until it has pressed ``press_depth`` into the bed;
* coupling: the tire's "outer" segments against the spheres, tread rubber E = 4.5 MPa
  (3 mu of the tread compound), nu = 0.49, mu = 0.8, e = 0.3;
* time step dt = 1e-5 s (DEM), FE sub-steps of dt / k with k the smallest integer that keeps
  the FE step under its stable limit.
Timed: ``steps`` coupled steps after the press (JIT compilation and set-up excluded).
Reported: seconds per step of each phase (DEM = integrate + neighbours + contacts + gather,
coupling = search + contacts + gather, FE sub-steps), the coupling cost as a fraction of the
DEM phase (target < 0.2), contact, domain and candidate counts.
"""

from __future__ import annotations

import math
import os
import resource
import time

import numba
import numpy as np

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.coupling import CouplingBuilder, step
from rutlab.dem import templates
from rutlab.dem.model import ModelBuilder
from rutlab.dem.simulation import step as dem_step

R = 0.006
SPACING = 1.001
DT = 1.0e-5
SETTLE_STEPS = 400
PRESS_SPEED = 2.0
GRAIN = Material("grain", young=50e6, poisson=0.3, density=2600.0, friction=0.5, restitution=0.3)
TREAD = Material("tread", young=4.5e6, poisson=0.49, friction=0.8, restitution=0.3)


def _bed(length: float, width: float, layers: int):
    h = math.sqrt(2.0) * R * SPACING
    nx, ny = int((length - 2 * R) / h) + 1, int((width - 2 * R) / h) + 1
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(layers), indexing="ij")
    m = ((i + j + k) % 2) == 0
    x0 = R + 1e-4
    pos = np.column_stack([x0 + i[m] * h, x0 + j[m] * h, x0 + k[m] * h])
    pos[:, 0] -= 0.5 * length
    pos[:, 1] -= 0.5 * width
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81), skin=0.2 * R)
    b.add_material(GRAIN)
    b.add_particles(templates.sphere(R), "grain", pos)
    b.add_box((-0.5 * length, -0.5 * width, 0.0), (0.5 * length, 0.5 * width, 10.0), "grain")
    return b.build()


def _tire(elements: int, drop: float, press_time: float):
    from rutlab.fem import init_state, stable_time_step
    from rutlab.fem.tire import TireParameters, build_tire_model, generate_tire

    tire = generate_tire(TireParameters.for_element_count(int(elements)))
    mesh = tire.mesh
    z_low = float(mesh.node_position[:, 2].min())
    mesh.node_position[:, 2] += drop - z_low
    velocity = {d: 0.0 for d in ("x", "y", "rx", "ry", "rz")}
    velocity["z"] = [(0.0, 0.0), (0.2 * press_time, -PRESS_SPEED), (press_time, -PRESS_SPEED),
                     (1.2 * press_time, 0.0)]
    model = build_tire_model(tire, pressure_table=0.0, rim_velocity=velocity)
    state = init_state(model)
    return model, state, stable_time_step(model, state)


def run(elements: int = 5000, steps: int = 200, threads: int | None = None, length: float = 0.8,
        width: float = 0.45, layers: int = 6, press_depth: float = 0.01) -> dict:
    """Build, settle, press and time ``steps`` coupled steps; returns the figures (dict)."""
    for name, val, ok in (("steps", steps, steps >= 1), ("layers", layers, layers >= 1),
                          ("elements", elements, elements >= 500),
                          ("press_depth", press_depth, 0.0 <= press_depth < 0.05)):
        if not ok:
            raise InputError(name, val, {"steps": "an integer >= 1", "layers": "an integer >= 1",
                                         "elements": "an integer >= 500",
                                         "press_depth": "0 <= depth < 0.05 m"}[name])
    if threads is not None:
        numba.set_num_threads(int(threads))
    t_setup = time.perf_counter()
    dm, ds = _bed(length, width, layers)
    for _ in range(SETTLE_STEPS):
        dem_step(dm, ds, DT)
    bed_top = float((ds.sphere_position[:, 2] + dm.sphere_radius).max())
    # pressing over 0..T moves the rim PRESS_SPEED (0.9 T) (ramps of 0.2 T at both ends)
    press_time = (press_depth + 1e-3) / (0.9 * PRESS_SPEED)
    fm, fs, dt_fe = _tire(elements, bed_top + 1e-3, press_time)
    ds.time = 0.0  # the rim's velocity table starts now
    substeps = max(1, math.ceil(DT / dt_fe))
    model, state = CouplingBuilder(dm, fm, surface="outer", material=TREAD,
                                   fe_substeps=substeps).build(ds, fs)
    press_steps = int(math.ceil(1.2 * press_time / DT))
    for _ in range(press_steps):
        step(model, state, DT)
    setup_s = time.perf_counter() - t_setup
    for st in (state.dem.stage_seconds, state.fem.stage_seconds, state.coupling.stage_seconds):
        for k in st:
            st[k] = 0.0
    contacts = []
    t0 = time.perf_counter()
    for _ in range(steps):
        step(model, state, DT)
        contacts.append(state.coupling.contact_count)
    wall = time.perf_counter() - t0
    dem_s = sum(state.dem.stage_seconds.values())
    cpl_s = sum(state.coupling.stage_seconds.values())
    fem_s = sum(state.fem.stage_seconds.values())
    cs = state.coupling
    return {
        "code": "rutlab",
        "problem": "tire_pressed_into_bed",
        "spheres": dm.sphere_count,
        "elements": fm.element_count,
        "segments": model.coupling.topology.segment_count,
        "steps": steps,
        "dt": DT,
        "fe_substeps": substeps,
        "threads": numba.get_num_threads(),
        "wall_s": wall,
        "ms_per_step": 1e3 * wall / steps,
        "dem_ms_per_step": 1e3 * dem_s / steps,
        "coupling_ms_per_step": 1e3 * cpl_s / steps,
        "fem_ms_per_step": 1e3 * fem_s / steps,
        "coupling_over_dem": cpl_s / dem_s if dem_s > 0 else math.nan,
        "coupling_share_of_step": cpl_s / wall,
        "coupling_stage_seconds": {k: round(v, 4) for k, v in cs.stage_seconds.items()},
        "contacts_mean": float(np.mean(contacts)),
        "domain_spheres": int(cs.domain.shape[0]),
        "candidate_pairs": int(cs.cand_segment.shape[0]),
        "coupling_builds": cs.builds,
        "press_depth_m": press_depth,
        "terrain_force_z_N": float(cs.surface_force[2]),
        "setup_s": setup_s,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "pid": os.getpid(),
    }
