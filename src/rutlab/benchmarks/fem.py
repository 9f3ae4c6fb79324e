"""FE benchmark: explicit steps of the generated 37x12.5R16.5 tire under inflation pressure.

Problem: ``rutlab.fem.tire`` mesh at a resolution giving about ``elements`` hexahedra
(``TireParameters.for_element_count``), default materials (Mooney-Rivlin rubber, orthotropic
cord layers with fibre frames), follower pressure on the inner surface ramped 0 -> 0.35 MPa over
10 ms (seed paper), rim fixed (rigid body on the bead nodes, all DOFs prescribed), no mass
scaling, automatic stable step (0.9 x Courant limit of the worst element).
Timed: exactly ``steps`` steps after ``WARMUP`` warm-up steps (JIT compilation excluded).
Reported: element_steps_per_s = elements x steps / wall_s, and the share of every solver stage
(``state.stage_seconds``) so that one sees where the time goes.
"""

from __future__ import annotations

import os
import resource
import time

import numba
import numpy as np

WARMUP = 5
DEFAULT_ELEMENTS = (5000, 40000)
"""Resolutions run when ``elements`` is None (coarse test-like mesh and a production mesh)."""


def _one(elements: int, steps: int) -> dict:
    from rutlab.fem import init_state, stable_time_step, step
    from rutlab.fem.tire import TireParameters, build_tire_model, generate_tire

    params = TireParameters.for_element_count(int(elements))
    t_build = time.perf_counter()
    tire = generate_tire(params)
    model = build_tire_model(tire, pressure_table=[(0.0, 0.0), (0.010, 0.35e6)])
    state = init_state(model)
    build_s = time.perf_counter() - t_build
    dt = stable_time_step(model, state)
    for _ in range(WARMUP):
        step(model, state, dt)
    for k in state.stage_seconds:
        state.stage_seconds[k] = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        step(model, state, dt)
    wall = time.perf_counter() - t0
    stages = dict(state.stage_seconds)
    total = sum(stages.values())
    return {
        "code": "rutlab",
        "problem": "tire_inflation",
        "elements": model.element_count,
        "nodes": model.node_count,
        "steps": steps,
        "dt": dt,
        "threads": numba.get_num_threads(),
        "wall_s": wall,
        "element_steps_per_s": model.element_count * steps / wall,
        "us_per_step": 1e6 * wall / steps,
        "stage_seconds": {k: round(v, 4) for k, v in stages.items()},
        "stage_share": {k: round(v / total, 3) for k, v in stages.items()} if total > 0 else {},
        "python_overhead_share": round(max(wall - total, 0.0) / wall, 3),
        "build_s": build_s,
        "mesh": {"circumferential": params.circumferential_elements, "section": params.section_count,
                 "layers": params.layer_count},
        "crown_growth_m": float(np.mean(np.hypot(*state.x[tire.mesh.node_sets["crown_line"]][:, [0, 2]].T))
                                - params.outer_radius),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "pid": os.getpid(),
    }


def run(elements: int | None = None, steps: int = 200, threads: int | None = None) -> dict:
    """Time ``steps`` explicit steps of the tire at about ``elements`` hexahedra.

    ``elements=None`` runs the two resolutions of ``DEFAULT_ELEMENTS``; the returned dict then
    holds the figures of the finer one at top level and both under ``"resolutions"``.
    ``threads``: Numba thread count (None: Numba's default)."""
    if threads is not None:
        numba.set_num_threads(int(threads))
    if steps < 1:
        from rutlab.core.errors import InputError

        raise InputError("steps", steps, "integer >= 1")
    if elements is not None:
        return _one(int(elements), int(steps))
    runs = [_one(n, int(steps)) for n in DEFAULT_ELEMENTS]
    out = dict(runs[-1])
    out["resolutions"] = runs
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out
