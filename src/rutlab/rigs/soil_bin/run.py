"""Run a soil-bin tire test end to end and write its run directory.

    summary = run_scenario(load_scenario("examples/paper.toml"), "runs/paper")

Run directory (``DESIGN.md`` contract; every file written atomically):

* ``scenario.toml``: the fully resolved scenario;
* ``bed.h5``: the prepared bed (unless ``bed.file`` named an existing one), and beside it
  ``bed-block.h5``, the periodic block a tiled bed was made of (``bed.block_length``, unless
  ``bed.block_file`` named one);
* ``history.csv``: one row per ``run.output_interval``, the columns
  :data:`rutlab.rigs.soil_bin.tire_test.HISTORY_COLUMNS` (units in the names); physics only, bit-identical
  between runs of the same scenario, whether resumed or not;
* ``timing.csv``: the wall time per step over each history interval;
* ``status.json``: preparing, running, stopped, failed or finished, the time reached and the
  time of the last checkpoint;
* ``summary.json``: steady-window means, standard deviations and 95 % intervals of the means,
  the window, the bed and the numerics (time steps, FE sub-steps, mass scaling) and run metadata;
* ``plots/``: vertical force, tractive force, torque and sinkage against time (the paper's
  Figs. 8-10) and ``displacement_map.png`` (Fig. 7: vertical displacement of the near-surface
  particles, rut and berms);
* ``vtk/``: ``particles_NNNNNN.vtp`` (spheres: clump id, shape, displacement, velocity, active
  (1) or frozen (0)),
  ``tire_NNNNNN.vtu`` (displacement, contact force and pressure, von Mises stress) and
  ``run.pvd`` (the series for ParaView), every ``run.vtk_interval``;
* ``checkpoint.h5``: the coupled Model and State, rig, history and output counters at the
  start of the test, every ``run.checkpoint_interval``, on a stop request and at the end
  (``resume_run`` continues from it, bit-identically);
* ``diagnostic.json``: only after a numerical failure (what, where, when, likely cause, the
  last good checkpoint).

Stops: SIGINT or SIGTERM (or ``stop_at``) end the run after the current step with a final
checkpoint (:class:`rutlab.core.errors.RunStopped`); a SIGKILL at any moment leaves every file
readable (atomic writes) and the previous checkpoint to resume from.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

import numba
import numpy as np

import rutlab
from rutlab.core.checkpoint import save_checkpoint
from rutlab.core.config import differences, dump_toml
from rutlab.core.errors import InputError, NumericalError, RunStopped
from rutlab.core.quad import diagonal_crosses
from rutlab.core.signals import StopRequests
from rutlab.core.threads import set_threads
from rutlab.core.output import finite_or_null, write_csv_atomic, write_json_atomic, write_text_atomic
from rutlab.core.vtk import PvdSeries, write_hex_vtu, write_spheres_vtp
from rutlab.coupling import health as coupling_health
from rutlab.coupling import step
from rutlab.coupling.health import CouplingHealthBounds
from rutlab.dem import active as dem_active
from rutlab.dem.health import HealthBounds
from rutlab.fem import element_stress
from rutlab.rigs.soil_bin import active_region, tire_test
from rutlab.rigs.soil_bin.bed import Bed, BedCheckpoints, load_bed, prepare_bed, save_bed
from rutlab.rigs.soil_bin.preflight import preflight
from rutlab.rigs.protocol import Schedule, run_loop
from rutlab.rigs.scenario import absolute_paths
from rutlab.rigs.soil_bin.plots import plot_displacement_map, plot_histories
from rutlab.rigs.soil_bin.steadiness import contact_length, steadiness, window_complete

PAPER_SINKAGE = 0.0536
"""Steady rim sinkage at 20 % slip reported by the seed paper (m)."""
SHAPE_CODES = {"sphere": 0, "cylinder": 1, "cone": 2, "cube": 3}
"""The ``shape`` array of the particle VTK files (-1: a user template)."""
SURFACE_LAYER = 2.0
"""Particles whose centre starts within this many mean diameters of the surface are mapped."""


def obtain_bed(scenario, run_dir: Path, progress=None, checkpoints: BedCheckpoints | None = None) -> tuple[Bed, str]:
    """Load ``bed.file`` if given (checked against the scenario; a bed settled again under other
    contact keys, ``bed.resettle``, is saved as the run's ``bed.h5``), else prepare (continuing an
    interrupted preparation found by ``checkpoints``) and save one."""
    if scenario.bed.file:
        path = Path(scenario.bed.file)
        if not path.is_file():
            raise InputError("bed.file", str(path), "an existing bed file (or empty to prepare a bed)")
        bed = load_bed(path, scenario, progress)
        if bed.report.get("resettled", {}).get("from_file") != str(path):
            return bed, str(path)
        path = run_dir / "bed.h5"
        save_bed(path, bed)
        return bed, str(path)
    bed = prepare_bed(scenario, progress, checkpoints)
    path = run_dir / "bed.h5"
    save_bed(path, bed)
    if checkpoints is not None:
        Path(checkpoints.path).unlink(missing_ok=True)
    return bed, str(path)


def bed_only(scenario, out_dir, *, scenario_dir: Path | None = None) -> dict:
    """``rutlab bed``: prepare the scenario's bed (or settle ``bed.file`` again, ``bed.resettle``)
    into ``out_dir/bed.h5`` (a tiled bed's block beside it) without running the test, so that
    many runs can name it as ``bed.file``.  An interrupted preparation continues from its
    checkpoint; a ``bed.h5`` already there that matches the scenario is kept.  Returns the bed's
    report with its ``file``."""
    scenario = absolute_paths(scenario, scenario_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "bed.h5"
    if path.is_file() and not scenario.bed.file:
        return dict(load_bed(path, scenario).report, file=str(path), prepared=False)
    set_threads(scenario.run.threads)
    progress = _Progress(scenario.run.progress, 1.0)
    with StopRequests() as stop:
        try:
            bed, bed_path = obtain_bed(scenario, out_dir, progress.bed_update,
                                       BedCheckpoints(out_dir / BED_CHECKPOINT, scenario.bed.checkpoint_interval,
                                                      out_dir, stop))
        finally:
            progress.stop()
    return dict(bed.report, file=bed_path, prepared=True)


def _node_area(model, state) -> np.ndarray:
    """Tributary area (m^2) of every node of the outer surface (current configuration)."""
    seg = model.fem.mesh.surfaces["outer"]
    a = 0.5 * np.linalg.norm(diagonal_crosses(state.fem.x, seg), axis=1)
    area = np.zeros(model.fem.node_count)
    np.add.at(area, seg.ravel(), np.repeat(a / 4.0, 4))
    return area


def write_vtk(model, state, rig, vtk_dir: Path, series: PvdSeries, frame: int) -> None:
    """One ParaView frame: particles (.vtp) and tire (.vtu), added to ``series``."""
    dm, ds, fm, fs = model.dem, state.dem, model.fem, state.fem
    dem_active.ensure(dm, ds)
    body = dm.sphere_body
    codes = np.array([SHAPE_CODES.get(t.name, -1) for t in dm.templates], dtype=np.int32)
    shape = codes[dm.body_template][body]
    disp = (ds.body_position - rig.body_start)[body]
    write_spheres_vtp(vtk_dir / f"particles_{frame:06d}.vtp", ds.sphere_position, dm.sphere_radius,
                      {"clump_id": body.astype(np.int64), "shape": shape, "displacement": disp,
                       "velocity": ds.body_velocity[body], "active": ds.sphere_active.astype(np.int8)})
    sigma, _ = element_stress(fm, fs)
    s = sigma - np.einsum("eii->e", sigma)[:, None, None] / 3.0 * np.eye(3)
    mises = np.sqrt(1.5 * np.einsum("eij,eij->e", s, s))
    area = _node_area(model, state)
    f = state.coupling.node_force
    pressure = np.divide(np.linalg.norm(f, axis=1), area, out=np.zeros(fm.node_count), where=area > 0)
    write_hex_vtu(vtk_dir / f"tire_{frame:06d}.vtu", fs.x, fm.element_nodes,
                  point_data={"displacement": fs.x - fm.node_reference, "velocity": fs.v, "contact_force": f,
                              "contact_pressure": pressure},
                  cell_data={"von_mises_stress": mises, "mean_stress": np.einsum("eii->e", sigma) / 3.0})
    series.add(state.time, f"particles_{frame:06d}.vtp", part=0)
    series.add(state.time, f"tire_{frame:06d}.vtu", part=1)


class _Progress:
    """rich progress bar with ETA and the live vertical force, traction and sinkage."""

    def __init__(self, enabled: bool, t_end: float):
        self.bar = None
        if not enabled:
            return
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                            TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                            TextColumn("{task.fields[live]}"))
        self.bar.start()
        self.bed = self.bar.add_task("bed", total=1.0, live="")
        self.task = None
        self.t_end = t_end

    def bed_update(self, phase, t, limit, ratio):
        if self.bar is not None:
            self.bar.update(self.bed, completed=min(t / limit, 1.0), description=f"bed: {phase}",
                            live=f"t {t:.2f} s, KE/rest {ratio:.3g}")

    def start_test(self, t0: float = 0.0):
        if self.bar is not None:
            self.bar.update(self.bed, completed=1.0)
            self.task = self.bar.add_task("tire test", total=self.t_end, completed=t0, live="")

    def update(self, row):
        if self.bar is not None and self.task is not None:
            self.bar.update(self.task, completed=row["time_s"],
                            live=f"Fz {row['vertical_force_N']:8.0f} N  DP {row['tractive_force_N']:7.0f} N  "
                                 f"sinkage {1e3 * row['sinkage_m']:6.1f} mm")

    def stop(self):
        if self.bar is not None:
            self.bar.stop()


BED_CHECKPOINT = "bed-checkpoint.h5"
"""The checkpoint of a bed preparation in progress (removed once bed.h5 is written)."""
TIMING_COLUMNS = ("time_s", "wall_s_per_step")
"""Columns of timing.csv: the wall time per coupled step over each history interval."""
RESUMABLE_KEYS = ("run.threads", "run.progress", "run.overlap_bound", "tire.overlap_bound")
"""Scenario keys that may differ between a checkpoint and the run directory's scenario.toml when a
run is resumed (they do not change the results): the thread count, the progress bar and the
health check's overlap bounds, which only decide when a run stops (a run that failed on one
continues from its last good checkpoint with a raised bound, bit for bit as a run started with
it)."""


def _write_status(run_dir: Path, status: str, state=None, **extra) -> None:
    """``status.json``: preparing, running, stopped, failed or finished, with the time reached."""
    info = {"status": status, "pid": os.getpid(), "host": socket.gethostname()}
    if state is not None:
        info.update(time_s=float(state.time), step=int(state.step_count))
    info.update(extra)
    write_json_atomic(run_dir / "status.json", info)


def _status(run_dir: Path) -> dict:
    try:
        return json.loads((run_dir / "status.json").read_text())
    except (OSError, ValueError):
        return {}


def _check_not_unfinished(run_dir: Path) -> None:
    """Refuse to start a new run over an unfinished one (see ``run_scenario``'s ``overwrite``)."""
    info = _status(run_dir)
    if info.get("status") in ("preparing", "running", "stopped"):
        raise InputError("run directory", str(run_dir), f"a directory without an unfinished run; this one holds a "
                         f"{info['status']} run (t = {info.get('time_s', 0.0):.4g} s); continue it with: rutlab resume "
                         f"{run_dir}, or start again with --overwrite")


def _check_not_running(run_dir: Path) -> None:
    """Refuse to resume a run directory that a live process on this host is still running."""
    info = _status(run_dir)
    pid = info.get("pid")
    if info.get("status") not in ("preparing", "running") or info.get("host") != socket.gethostname() \
            or not isinstance(pid, int) or pid == os.getpid():
        return
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return                       # the writer is gone (killed): safe to resume
    except PermissionError:
        pass
    raise InputError("RUN_DIR", str(run_dir), f"a run directory no process is running; process {pid} on this "
                     "host is still running it (stop it with Ctrl-C or kill -TERM first)")


def _write_tables(run_dir: Path, history: dict, session: dict) -> None:
    write_csv_atomic(run_dir / "history.csv", tire_test.HISTORY_COLUMNS,
                     list(zip(*(history[c] for c in tire_test.HISTORY_COLUMNS))))
    write_csv_atomic(run_dir / "timing.csv", TIMING_COLUMNS, session["timing"])


def _checkpoint(run_dir, model, state, rig, history, scenario, session) -> None:
    session.update(checkpoint_time_s=float(state.time), checkpoint_step=int(state.step_count))
    save_checkpoint(run_dir / "checkpoint.h5", model=model, state=state, rig=rig, history=history,
                    scenario=scenario.model_dump(mode="json"), session=session)


def run_scenario(scenario, run_dir, *, scenario_dir: Path | None = None, stop_at: float | None = None,
                 reuse_bed: bool = False, overwrite: bool = False) -> dict:
    """Prepare (or load) the bed, run the test, write the run directory; returns the summary.

    stop_at : stop after the step that reaches this simulated time (s), write the checkpoint and
        raise :class:`RunStopped` (``resume_run`` continues); SIGINT and SIGTERM do the same.
    reuse_bed : load the run directory's ``bed.h5`` if it exists (checked against the scenario)
        instead of preparing the bed again.
    overwrite : start again in a directory that holds an unfinished run (stopped, killed or
        running); without it that is an :class:`InputError` pointing to ``rutlab resume``, so
        that hours of work are not lost by a repeated command.  A finished or failed run is
        always overwritten (a finished one is computed again bit for bit).
    """
    t_wall = time.perf_counter()
    scenario = absolute_paths(scenario, scenario_dir)
    check = preflight(scenario)          # before any work or file: bad input loses nothing
    run_dir = Path(run_dir)
    if not overwrite and not reuse_bed:
        _check_not_unfinished(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    for sub in ("plots", "vtk"):
        (run_dir / sub).mkdir(exist_ok=True)
    write_text_atomic(run_dir / "scenario.toml", dump_toml(scenario))
    set_threads(scenario.run.threads)
    progress = _Progress(scenario.run.progress, scenario.end_time)
    with StopRequests() as stop:
        try:
            _write_status(run_dir, "preparing")
            if reuse_bed and not scenario.bed.file and (run_dir / "bed.h5").is_file():
                bed, bed_path = load_bed(run_dir / "bed.h5", scenario), str(run_dir / "bed.h5")
            else:
                bed, bed_path = obtain_bed(scenario, run_dir, progress.bed_update,
                                           BedCheckpoints(run_dir / BED_CHECKPOINT, scenario.bed.checkpoint_interval,
                                                          run_dir, stop))
            model, state, rig = tire_test.build_rig(scenario, bed)
            session = {"bed": dict(bed.report, file=bed_path, setup_wall_s=time.perf_counter() - t_wall),
                       "frame": 0, "loop_wall_s": 0.0, "segments": 1, "timing": [], "warnings": check["warnings"],
                       "tire_impulses": np.zeros(len(tire_test.IMPULSE_COLUMNS)),
                       "overlap_peaks": _no_peaks()}
            history = {c: [] for c in tire_test.HISTORY_COLUMNS}
            series = PvdSeries(run_dir / "vtk" / "run.pvd")
            write_vtk(model, state, rig, run_dir / "vtk", series, 0)
            _checkpoint(run_dir, model, state, rig, history, scenario, session)
            return _run_test(scenario, run_dir, model, state, rig, history, series, session, progress, stop_at, stop)
        except RunStopped as exc:
            if "preparing the bed" in exc.reason:
                _write_status(run_dir, "stopped", reason=exc.reason, bed_time_s=exc.time)
            raise
        finally:
            progress.stop()


def resume_run(run_dir, *, stop_at: float | None = None) -> dict:
    """Continue the run in ``run_dir`` from its ``checkpoint.h5`` to the scenario's end time.

    The continued run is bit-identical to one that was never stopped: the checkpoint holds the
    complete coupled Model and State (contact histories, rig state, health reference), the
    history so far and the output counters; rows and ParaView frames written after the
    checkpoint (by a run that was killed) are discarded and computed again.  Without a
    checkpoint (a run stopped while its bed was prepared) the run starts again from its
    ``scenario.toml``, reusing ``bed.h5`` if it was written.  Temporary files left by a killed
    writer are removed.  Of the scenario keys only
    :data:`RESUMABLE_KEYS` may have been edited in ``scenario.toml`` since.
    """
    from rutlab.core.checkpoint import load_checkpoint
    from rutlab.rigs.scenario import load_scenario, scenario_from_dict

    run_dir = Path(run_dir)
    toml = run_dir / "scenario.toml"
    if not run_dir.is_dir() or not toml.is_file():
        raise InputError("RUN_DIR", str(run_dir), "a run directory written by rutlab run (with scenario.toml)")
    edited = load_scenario(toml)
    _check_not_running(run_dir)
    for sub in ("", "vtk", "plots"):    # temporary files of a writer that was killed
        for stale in (run_dir / sub).glob(".*.tmp"):
            stale.unlink(missing_ok=True)
    ck_path = run_dir / "checkpoint.h5"
    if not ck_path.is_file():
        return run_scenario(edited, run_dir, stop_at=stop_at, reuse_bed=True)
    ck = load_checkpoint(ck_path)
    if "session" not in ck:
        raise InputError("RUN_DIR", str(run_dir), "a run directory whose checkpoint.h5 was written by rutlab run")
    scenario = scenario_from_dict(ck["scenario"])
    diff = [d for d in differences(scenario.model_dump(mode="json"), edited.model_dump(mode="json"))
            if d[0] not in RESUMABLE_KEYS]
    if diff:
        key, was, now = diff[0]
        raise InputError(f"scenario.toml {key}", now, f"{was!r}, the value in checkpoint.h5 (a resumed run "
                         f"continues the checkpointed scenario; only {', '.join(RESUMABLE_KEYS)} may change; "
                         f"start a new run directory for other changes)")
    scenario = edited
    set_threads(scenario.run.threads)
    model, state, rig, history, session = ck["model"], ck["state"], ck["rig"], ck["history"], ck["session"]
    state.upgrade()
    for c in tire_test.HISTORY_COLUMNS:            # columns added since the checkpoint was written
        history.setdefault(c, [float("nan")] * len(history["time_s"]))
    session["segments"] += 1
    session.setdefault("tire_impulses", np.zeros(len(tire_test.IMPULSE_COLUMNS)))   # a checkpoint of an older rutlab
    session.setdefault("overlap_peaks", _no_peaks())
    pvd = run_dir / "vtk" / "run.pvd"
    series = PvdSeries.load(pvd) if pvd.is_file() else PvdSeries(pvd)
    series.truncate_after(state.time)
    _write_tables(run_dir, history, session)
    progress = _Progress(scenario.run.progress, scenario.end_time)
    with StopRequests() as stop:
        try:
            return _run_test(scenario, run_dir, model, state, rig, history, series, session, progress, stop_at, stop)
        finally:
            progress.stop()


SCENARIO_TERMS = (
    ("health.surface_overlap", "tire.overlap_bound"),
    ("health.overlap", "run.overlap_bound"),
    ("raise the Young's modulus of the surface or gravel material", "raise tire.tread_young or gravel.young"),
    ("raise the Young's modulus (", "raise gravel.young ("),
    ("reduce dt to", "reduce run.dt to"),
)
"""The solvers' names in a health check's cause and hint, and the scenario keys that set them."""


def _in_scenario_terms(exc: NumericalError) -> None:
    """Name the scenario's keys in ``exc``'s cause and hint (:data:`SCENARIO_TERMS`), and say that a
    raised overlap bound continues the run from its last good checkpoint (:data:`RESUMABLE_KEYS`)."""
    for field in ("cause", "hint"):
        text = getattr(exc, field)
        if text:
            for solver_name, key in SCENARIO_TERMS:
                text = text.replace(solver_name, key)
            setattr(exc, field, text)
    if exc.what == "overlap" and exc.hint:
        exc.hint += ("; a raised bound continues this run: edit it in the run directory's scenario.toml and run "
                     "rutlab resume RUN_DIR (from the last good checkpoint)")


def health_bounds(scenario) -> CouplingHealthBounds:
    """The health bounds of the test: the scenario's sphere-sphere and sphere-tire overlap
    bounds and the drive speed (the tread's speed, forward speed + spin x outer radius)."""
    drive = scenario.test.velocity + scenario.spin * scenario.tire.outer_radius
    return CouplingHealthBounds(HealthBounds(overlap=scenario.run.overlap_bound),
                                surface_overlap=scenario.tire.overlap_bound, drive_speed=drive)


class _TireTestLoop:
    """The soil-bin tire test as a :class:`rutlab.rigs.protocol.Rig`: the rig's damping and the
    coupled step, history rows (``history.csv``, ``timing.csv``, progress), ParaView frames and
    checkpoints of the run directory."""

    def __init__(self, scenario, run_dir, model, rig, history, series, session, progress):
        self.scenario, self.run_dir, self.model, self.rig = scenario, run_dir, model, rig
        self.history, self.series, self.session, self.progress = history, series, session, progress
        self.bounds = health_bounds(scenario)
        self.t_seg = self.t_row = time.perf_counter()
        self.k_row = 0

    def advance(self, state) -> None:
        tire_test.apply_damping(self.scenario, self.model, state)
        tire_test.add_impulses(self.scenario, self.model, state, self.rig.dt, self.session["tire_impulses"])
        step(self.model, state, self.rig.dt, health=self.bounds, peaks=self.session["overlap_peaks"])

    def output(self, state, k: int) -> None:
        now = time.perf_counter()
        peaks = self.session["overlap_peaks"]
        row = tire_test.measure(self.scenario, self.model, state, self.rig, tire_test.previous_row(self.history),
                                self.session["tire_impulses"], peaks)
        peaks[:] = -np.inf                          # the next interval's peaks
        for c in tire_test.HISTORY_COLUMNS:
            self.history[c].append(row[c])
        active_region.update(self.scenario, self.model, state, self.rig.surface_height)
        self.session["timing"].append([row["time_s"], (now - self.t_row) / (k - self.k_row)])
        self.t_row, self.k_row = now, k
        _write_tables(self.run_dir, self.history, self.session)
        self.progress.update(row)

    def frame(self, state) -> None:
        self.session["frame"] += 1
        write_vtk(self.model, state, self.rig, self.run_dir / "vtk", self.series, self.session["frame"])

    def check(self, state) -> None:
        coupling_health.check(self.model, state, self.rig.dt, self.bounds, update=False)  # never checkpoint a bad state

    def checkpoint(self, state) -> None:
        now = time.perf_counter()
        self.session["loop_wall_s"] += now - self.t_seg
        self.t_seg = now
        _checkpoint(self.run_dir, self.model, state, self.rig, self.history, self.scenario, self.session)


def _run_test(scenario, run_dir, model, state, rig, history, series, session, progress, stop_at, stop) -> dict:
    """The test loop (``rutlab.rigs.protocol.run_loop``) from ``state.step_count`` to the end:
    history rows, ParaView frames and checkpoints at their intervals; a stop request (signal or
    ``stop_at``) checkpoints and raises :class:`RunStopped`; a numerical failure writes
    ``diagnostic.json`` (with the last good checkpoint) and re-raises."""
    dt = rig.dt
    r = scenario.run
    schedule = Schedule.of(dt, scenario.end_time, r.output_interval, r.vtk_interval, r.checkpoint_interval)
    loop = _TireTestLoop(scenario, run_dir, model, rig, history, series, session, progress)
    loop.k_row = state.step_count
    progress.start_test(state.time)
    _write_status(run_dir, "running", state, checkpoint_time_s=session["checkpoint_time_s"])

    def halt(state, k):
        if stop.requested or (stop_at is not None and state.time >= stop_at - 0.5 * dt):
            return stop.name or f"stop_at {stop_at:g} s"
        if scenario.test.until_steady and k % schedule.output_every == 0 and _steady_now(scenario, history, state):
            return STEADY
        return None

    try:
        reason = run_loop(loop, state, schedule, halt)
    except NumericalError as exc:
        _in_scenario_terms(exc)
        diagnostic = dict(exc.diagnostic)
        diagnostic["last_good_checkpoint"] = {"file": str(run_dir / "checkpoint.h5"),
                                              "time_s": session["checkpoint_time_s"],
                                              "step": session["checkpoint_step"]}
        write_json_atomic(run_dir / "diagnostic.json", diagnostic)
        _write_status(run_dir, "failed", state, reason=exc.summary,
                      checkpoint_time_s=session["checkpoint_time_s"])
        raise
    if reason == STEADY:
        loop.frame(state)                     # the last frame of a run that ended when steady
    elif reason:
        _write_status(run_dir, "stopped", state, reason=reason, checkpoint_time_s=state.time)
        raise RunStopped(run_dir, state.time, state.step_count, reason, stop.signal_number)
    session["ended"] = "steady" if reason == STEADY else "end of travel"
    summary = finite_or_null(_finish(scenario, run_dir, model, state, rig, history, session))
    write_json_atomic(run_dir / "summary.json", summary)
    _write_status(run_dir, "finished", state, checkpoint_time_s=state.time)
    return summary


STEADY = "steady"
"""The reason a ``test.until_steady`` run ends before its longest travel."""

PEAK_WARNING = 0.9
"""A run whose overlap peak reached this share of its bound is told so in its summary's warnings."""


def _no_peaks() -> np.ndarray:
    """The overlap-peak accumulator of an output interval before any check (``tire_test.PEAK_COLUMNS``)."""
    return np.full(len(tire_test.PEAK_COLUMNS), -np.inf)


def _peak_summary(scenario, h: dict) -> dict:
    """Per overlap peak column: the run's largest (None if no interval recorded one), when, its
    bound (the scenario key's value) and the share of the bound it reached."""
    out = {}
    for column, key in zip(tire_test.PEAK_COLUMNS, tire_test.PEAK_BOUNDS):
        v = h.get(column, np.zeros(0))
        section, name = key.split(".")
        bound = float(getattr(getattr(scenario, section), name))
        if not np.isfinite(v).any():
            out[column] = {"peak": None, "time_s": None, "bound": bound, "bound_key": key, "share_of_bound": None}
            continue
        i = int(np.nanargmax(v))
        out[column] = {"peak": float(v[i]), "time_s": float(h["time_s"][i]), "bound": bound, "bound_key": key,
                       "share_of_bound": float(v[i]) / bound}
    return out


def peak_warnings(peaks: dict) -> list[str]:
    """One warning per overlap peak (summary.json "overlap_peaks") at :data:`PEAK_WARNING` of its bound or more."""
    return [f"{c}: the deepest overlap reached {p['peak']:.3g} at t = {p['time_s']:.4g} s, "
            f"{100 * p['share_of_bound']:.0f} % of {p['bound_key']} = {p['bound']:g} (the run stops beyond it)"
            for c, p in peaks.items() if p["share_of_bound"] is not None and p["share_of_bound"] >= PEAK_WARNING]


def _steady_now(scenario, history: dict, state) -> bool:
    """A ``test.until_steady`` run's test at a history row: its steady window is complete
    (after the drive ramp) and steady."""
    if not window_complete(history, scenario.test.steady_window, scenario.test.drive_end):
        return False
    contacts = state.coupling.contacts()
    report = steadiness(history, tire_test.steady_window(scenario, history), scenario.test.load,
                        contact_length(contacts["point"], contacts["force"]), scenario.test.drive_end)
    return report["steady"]


def _finish(scenario, run_dir, model, state, rig, history, session) -> dict:
    h = {k: np.asarray(v, dtype=float) for k, v in history.items()}
    window = tire_test.steady_window(scenario, history)
    plot_histories(h, run_dir / "plots", load=scenario.test.load, window=window)
    dm, ds = model.dem, state.dem
    r_mean = 0.5 * (scenario.gravel.radius_min + scenario.gravel.radius_max)
    near = rig.body_start[:, 2] >= rig.surface_height - SURFACE_LAYER * 2.0 * r_mean
    dz = ds.body_position[:, 2] - rig.body_start[:, 2]
    half = 0.5 * scenario.tire.section_width
    plot_displacement_map(ds.body_position[near, 0], ds.body_position[near, 1], dz[near],
                          run_dir / "plots" / "displacement_map.png", track=(-half, half),
                          bin_size=4.0 * r_mean)
    stats = tire_test.steady_statistics(scenario, history)
    contacts = state.coupling.contacts()
    steady = steadiness(history, window, scenario.test.load,
                        contact_length(contacts["point"], contacts["force"]), scenario.test.drive_end)
    # rut and berms along the steady part of the track: mean vertical displacement of the
    # near-surface particles under the tire and beside it
    x0, x1 = float(np.interp(window[0], h["time_s"], h["rim_x_m"])), float(h["rim_x_m"][-1])
    xs = ds.body_position[:, 0]
    along = near & (xs >= rig.start_x) & (xs <= x0)
    y = np.abs(ds.body_position[:, 1])
    rut = along & (y < 0.5 * half)
    berm = along & (y > 1.1 * half) & (y < 1.1 * half + 6 * r_mean)
    sink = stats["sinkage_m"]["mean"]
    peaks = _peak_summary(scenario, h)
    summary = {
        "rutlab_version": rutlab.__version__, "scenario": scenario.run.name,
        "steady": stats, "steadiness": steady, "load_N": scenario.test.load, "slip_set": scenario.test.slip,
        "traction": tire_test.traction_ratios(scenario, history),
        "vertical_force_over_load": stats["vertical_force_N"]["mean"] / scenario.test.load
        if scenario.test.load > 0 else None,
        "paper_sinkage_m": PAPER_SINKAGE, "sinkage_over_paper": sink / PAPER_SINKAGE,
        "rut_mean_displacement_m": float(dz[rut].mean()) if rut.any() else None,
        "berm_mean_displacement_m": float(dz[berm].mean()) if berm.any() else None,
        "track_x_m": [rig.start_x, x1],
        "steps": int(state.step_count), "simulated_s": float(state.time), "dt_s": rig.dt,
        "fe_substeps": rig.fe_substeps, "time_step_limits_s": rig.time_step,
        "coupling_scheme": (f"DEM step {rig.dt:.3g} s, {rig.fe_substeps} FE sub-steps of "
                            f"{rig.dt / rig.fe_substeps:.3g} s with the contact force held; "
                            + (f"selective mass scaling of {', '.join(scenario.tire.mass_scaling_sets)} to "
                               f"{scenario.tire.mass_scaling_time_step:.3g} s, added mass "
                               f"{rig.mass_scaling.get('added_mass', 0.0):.3g} kg "
                               f"({rig.mass_scaling.get('added_mass_percent', 0.0):.3g} % of the tire)"
                               if rig.mass_scaling else "no mass scaling")),
        "mass_scaling": rig.mass_scaling,
        "particles": dm.body_count, "spheres": dm.sphere_count, "elements": model.fem.element_count,
        "nodes": model.fem.node_count, "tire_segments": model.coupling.topology.segment_count,
        "surface_height_m": rig.surface_height, "reference_height_m": rig.reference_height,
        "threads": numba.get_num_threads(), "loop_wall_s": session["loop_wall_s"],
        "ms_per_step": 1e3 * session["loop_wall_s"] / max(state.step_count, 1),
        "bed": session["bed"], "wall_s": session["bed"]["setup_wall_s"] + session["loop_wall_s"],
        "run_segments": session["segments"], "warnings": session["warnings"] + peak_warnings(peaks),
        "overlap_peaks": peaks, "pid": os.getpid(),
        "ended": session.get("ended", "end of travel"), "until_steady": scenario.test.until_steady,
        "active_region": _active_summary(scenario, h, window, dm.body_count),
    }
    return summary


def _active_summary(scenario, h: dict, window, particles: int) -> dict:
    """The moving active region's keys, the active particles over the steady window (mean and
    largest) against the bed's, and the most tire contacts seen on frozen particles."""
    sel = (h["time_s"] >= window[0]) & (h["time_s"] <= window[1])
    act = h["active_particles"][sel]
    act = act[np.isfinite(act)]
    frozen = h["frozen_tire_contacts"]
    return {**scenario.active.model_dump(), "particles": particles,
            "active_particles_window_mean": float(act.mean()) if act.size else None,
            "active_particles_window_max": int(act.max()) if act.size else None,
            "frozen_tire_contacts_max": int(np.nanmax(frozen)) if np.isfinite(frozen).any() else 0}
