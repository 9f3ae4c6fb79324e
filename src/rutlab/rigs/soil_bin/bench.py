"""The soil-bin job itself as a benchmark (``rutlab bench soil-bin``): what one step of the
tire test costs, where the time goes, and what the same bed costs without the tire.

Start state (made once per scenario and kept in ``workdir``): the scenario is run with
:func:`rutlab.rigs.soil_bin.run.run_scenario` up to ``test.load_end`` (inflated, loaded, the
drive about to start) into ``workdir/<name>-<hash of the scenario>/``; its bed and checkpoint
are what every later call starts from.  A scenario whose ``bed.file`` names a prepared bed
skips the preparation.  ``from_run`` (``--from RUN_DIR``) starts instead from the last
checkpoint of a run directory written by ``rutlab run``, with that run's scenario: the cost of a
long run where it stands (its active region, bin length and contacts), without changing the run.

Timed, in one process on the same start state:

* ``steps`` steps of the test loop's own work: the rig's damping forces, the coupled step
  with the run's health bounds, a history row and the moving active region's update
  (``rutlab.rigs.soil_bin.active_region``) every ``run.output_interval``;
* ``steps`` DEM-only steps of the same bed (the checkpoint's DEM model and state, the same
  dt, no tire): the figure the coupled step is measured against.

Reported (one JSON object with ``--json``): ``ms_per_step``, ``coupled_sphere_steps_per_s``,
``dem_only_ms_per_step``, ``coupled_over_dem``, and ``shares``: the fraction of the coupled
step in each stage (``dem_*`` from the DEM state's stage timers, ``fe_*`` from the FE state's:
``fe_substeps`` for the sub-steps of a coupled step, one compiled call (``rutlab.fem.substeps``),
``coupling_*`` from the coupling's timers,
``rig_and_outputs`` for damping, history rows and the active region's updates, ``python_and_launch`` for the rest: Python
between the timed stages, kernel launches, health records).  The stage timers are
``time.perf_counter`` around each stage, so a share below about a microsecond per call is
noise.
"""

from __future__ import annotations

import hashlib
import os
import resource
import time
from pathlib import Path

import numba
import numpy as np

from rutlab.core.checkpoint import load_checkpoint
from rutlab.core.config import dump_toml
from rutlab.core.errors import InputError, RunStopped
from rutlab.core.threads import set_threads
from rutlab.coupling import step
from rutlab.dem import active as dem_active
from rutlab.dem.simulation import step as dem_step
from rutlab.rigs.soil_bin import active_region, tire_test
from rutlab.rigs.soil_bin.run import health_bounds, run_scenario

START_STATE = "checkpoint.h5"


def start_directory(scenario, workdir: Path) -> Path:
    """The cached run directory of ``scenario``'s start state (``workdir/<name>-<hash>``); the hash
    is of the scenario and of the content of its ``tire.mesh`` file."""
    neutral = scenario.run.model_copy(update={"progress": False, "threads": 1})    # same state at any count
    text = dump_toml(scenario.model_copy(update={"run": neutral})) + tire_test.mesh_digest(scenario)
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    return Path(workdir) / f"{scenario.run.name}-{digest}"


def start_state(scenario, workdir: Path) -> tuple[dict, bool]:
    """The checkpoint of ``scenario`` at ``test.load_end`` (computed and cached on first use);
    returns (checkpoint contents, whether it was computed now)."""
    run_dir = start_directory(scenario, workdir)
    path = run_dir / START_STATE
    t_start = scenario.test.load_end
    if path.is_file():
        saved = load_checkpoint(path)
        if saved["state"].time >= t_start - 0.5 * saved["rig"].dt:
            return saved, False
    run_dir.mkdir(parents=True, exist_ok=True)
    quiet = scenario.model_copy(update={"run": scenario.run.model_copy(update={"progress": False})})
    try:
        run_scenario(quiet, run_dir, stop_at=t_start, overwrite=True)
    except RunStopped:
        pass
    saved = load_checkpoint(path)
    if saved["state"].time < t_start - 0.5 * saved["rig"].dt:
        raise InputError("test.load_end", t_start, f"<= the scenario's end time {scenario.end_time:g} s "
                                                   f"(the benchmark starts after the load ramp)")
    return saved, True


def _reset(*timers: dict) -> None:
    for t in timers:
        for k in t:
            t[k] = 0.0


def run_checkpoint(run_dir) -> tuple[object, dict]:
    """(scenario, checkpoint contents) of the run directory ``run_dir`` (``rutlab run``)."""
    from rutlab.rigs.scenario import scenario_from_dict

    path = Path(run_dir) / START_STATE
    if not path.is_file():
        raise InputError("--from", str(run_dir), "a run directory of rutlab run with a checkpoint.h5")
    saved = load_checkpoint(path)
    if "session" not in saved or "scenario" not in saved:
        raise InputError("--from", str(run_dir), "a run directory whose checkpoint.h5 was written by rutlab run")
    return scenario_from_dict(saved["scenario"]), saved


def run(scenario, steps: int = 200, workdir: str | os.PathLike = "bench-work", threads: int | None = None,
        from_run: str | os.PathLike | None = None) -> dict:
    """Time ``steps`` test steps of ``scenario`` and ``steps`` DEM-only steps of its bed (module
    docstring); with ``from_run``, of that run directory's checkpoint and scenario (``scenario``
    is then ignored); returns the figures."""
    if not (isinstance(steps, int) and steps >= 1):
        raise InputError("steps", steps, "an integer >= 1")
    t_setup = time.perf_counter()
    if from_run is not None:
        scenario, saved = run_checkpoint(from_run)
        computed = False
    set_threads(threads if threads is not None else scenario.run.threads)
    if from_run is None:
        saved, computed = start_state(scenario, Path(workdir))
    setup_s = time.perf_counter() - t_setup
    model, state, rig = saved["model"], saved["state"], saved["rig"]
    state.upgrade()
    start_time = state.time
    dt = rig.dt
    bounds = health_bounds(scenario)
    every = max(1, int(round(scenario.run.output_interval / dt)))
    for _ in range(2):                                  # compile and warm the kernels, untimed
        tire_test.apply_damping(scenario, model, state)
        step(model, state, dt, health=bounds)
    ds, fs, cs = state.dem, state.fem, state.coupling
    _reset(ds.stage_seconds, fs.stage_seconds, cs.stage_seconds)
    rig_s = 0.0
    impulses = np.array(saved["session"].get("tire_impulses", np.zeros(len(tire_test.IMPULSE_COLUMNS))))
    active_region.update(scenario, model, state, rig.surface_height)
    previous = None                                     # the first row a sample, then interval averages
    t0 = time.perf_counter()
    for k in range(1, steps + 1):
        t1 = time.perf_counter()
        tire_test.apply_damping(scenario, model, state)
        tire_test.add_impulses(scenario, model, state, dt, impulses)
        rig_s += time.perf_counter() - t1
        step(model, state, dt, health=bounds)
        if k % every == 0:
            t1 = time.perf_counter()
            previous = tire_test.measure(scenario, model, state, rig, previous, impulses)
            active_region.update(scenario, model, state, rig.surface_height)
            rig_s += time.perf_counter() - t1
    wall = time.perf_counter() - t0
    dem_stages, fe_stages, cpl_stages = dict(ds.stage_seconds), dict(fs.stage_seconds), dict(cs.stage_seconds)
    # the same bed without the tire: the checkpoint's DEM model and state, read again
    dm = saved["model"].dem
    source = Path(from_run) if from_run is not None else start_directory(scenario, Path(workdir))
    ds_alone = load_checkpoint(source / START_STATE)["state"].dem
    for _ in range(2):
        dem_step(dm, ds_alone, dt)
    t0 = time.perf_counter()
    for _ in range(steps):
        dem_step(dm, ds_alone, dt)
    dem_alone = time.perf_counter() - t0
    shares = {f"dem_{k}": v / wall for k, v in dem_stages.items()}
    shares.update({f"fe_{k}": v / wall for k, v in fe_stages.items() if v > 0.0})
    shares.update({f"coupling_{k}": v / wall for k, v in cpl_stages.items()})
    shares["rig_and_outputs"] = rig_s / wall
    shares["python_and_launch"] = 1.0 - sum(shares.values())
    return {
        "code": "rutlab", "problem": "soil_bin", "scenario": scenario.run.name,
        "spheres": model.dem.sphere_count, "particles": model.dem.body_count,
        "active_spheres_at_end": dem_active.counts(model.dem, state.dem)["active_spheres"],
        "elements": model.fem.element_count, "fe_substeps": model.fe_substeps,
        "steps": steps, "dt": dt, "start_time_s": start_time, "threads": numba.get_num_threads(),
        "wall_s": wall, "ms_per_step": 1e3 * wall / steps,
        "coupled_sphere_steps_per_s": model.dem.sphere_count * steps / wall,
        "dem_only_ms_per_step": 1e3 * dem_alone / steps,
        "dem_only_sphere_steps_per_s": model.dem.sphere_count * steps / dem_alone,
        "coupled_over_dem": wall / dem_alone,
        "shares": {k: round(v, 4) for k, v in shares.items()},
        "contacts_tire": int(cs.contact_count),
        "start_state_computed": computed, "setup_s": setup_s,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }


def format_report(result: dict) -> str:
    """The figures as a few readable lines (``rutlab bench soil-bin`` without ``--json``)."""
    lines = [f"soil-bin '{result['scenario']}': {result['spheres']} spheres, {result['elements']} elements, "
             f"{result['fe_substeps']} FE sub-steps, {result['threads']} threads, {result['steps']} steps",
             f"  coupled  {result['ms_per_step']:.2f} ms/step  "
             f"({result['coupled_sphere_steps_per_s'] / 1e6:.2f} M sphere-steps/s)",
             f"  DEM only {result['dem_only_ms_per_step']:.2f} ms/step  "
             f"coupled/DEM = {result['coupled_over_dem']:.2f}",
             "  shares: " + ", ".join(f"{k} {100 * v:.1f} %" for k, v in
                                      sorted(result["shares"].items(), key=lambda kv: -kv[1]))]
    return "\n".join(lines)
