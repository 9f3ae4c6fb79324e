"""The report of soil-bin runs: one self-contained HTML page (``rutlab report``).

    write_report(["runs/default"])                       # -> runs/default/report.html
    write_report(["runs/a", "runs/b"], "compare.html")   # two runs compared
    write_report(["sweeps/default"])                     # a sweep directory -> sweeps/default/report.html

The page holds everything it shows (figures as base64 PNG, the animation as base64 GIF, no
script, no external file) and has these sections, for one run or several (the tables then have
one column, or one group of columns, per run):

* ``runs``: the runs, their directories, status, how they ended and whether they are steady;
* ``sweep`` (a sweep directory only): the steady drawbar pull, torque and sinkage against the
  first swept key with one-standard-deviation error bars
  (:func:`rutlab.rigs.soil_bin.sweep_plots.sweep_figures`) and ``sweep.csv`` as a table;
* ``steady``: the steady-window means and standard deviations of ``summary.json``, the window,
  the vertical force over the load, the sinkage over the paper's, the rut and berm displacements;
* ``steadiness``: every criterion of ``summary.json`` ``steadiness``
  (:mod:`rutlab.rigs.soil_bin.steadiness`) with its value, 95 % interval, threshold and verdict;
* ``histories``: vertical force, drawbar pull, torque, sinkage, deflection, contacts and kinetic
  energy against time, the steady window shaded (several runs: overlaid, each window in its
  run's colour);
* ``rut``: the map of the near-surface particles' vertical displacement (:func:`rut_map`), and
  for one run the side view animation of the rut forming
  (:mod:`rutlab.rigs.soil_bin.rut_animation`);
* ``numerics``: time step, its limits, FE sub-steps, the coupling scheme, mass scaling, warnings;
* ``run``: version, wall time, time per step, threads, sizes;
* ``scenario``: the resolved ``scenario.toml`` (several runs: the keys that differ, and each file).

Every number taken from a ``summary.json`` sits in an element with ``data-run`` (the run's index
on the page), ``data-key`` (its dotted path in that summary, list items by index) and
``data-value`` (the value as JSON, exactly); its text is :func:`format_value` of the value.

An unfinished run (stopped, failed, killed: no ``summary.json``) is reported from its
``history.csv``, ``status.json`` and ``diagnostic.json`` (:func:`provisional_summary`, whose keys
the cells then name): how far it got, why it ended, the failure's diagnosis, its histories and
the window means of the partial history, marked as not a result.
"""

from __future__ import annotations

import base64
import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import numpy as np

import rutlab
from rutlab.core.checkpoint import load_checkpoint
from rutlab.core.config import differences
from rutlab.core.errors import InputError
from rutlab.core.output import write_text_atomic
from rutlab.core.vtk import read_spheres_vtp
from rutlab.rigs.scenario import Scenario, load_scenario
from rutlab.rigs.soil_bin.plots import (
    HistorySeries,
    displacement_grid,
    displacement_map_figure,
    figure_png,
    history_figure,
)
from rutlab.rigs.soil_bin.run import SURFACE_LAYER
from rutlab.rigs.soil_bin.rut_animation import (
    MAX_FRAMES,
    particle_frames,
    rut_animation,
)
from rutlab.rigs.soil_bin.sweep import ALIASES
from rutlab.rigs.soil_bin.sweep_plots import FACTOR_KEY, SWEEP_PLOTS, sweep_figures
from rutlab.rigs.soil_bin.tire_test import steady_statistics

__all__ = ["REPORT_HISTORIES", "RunRecord", "format_value", "load_run", "lookup", "rut_map", "write_report"]

REPORT_HISTORIES = (
    ("vertical_force_N", "vertical force (N)", 1.0),
    ("tractive_force_N", "drawbar pull (N)", 1.0),
    ("torque_Nm", "driving torque (N m)", 1.0),
    ("sinkage_m", "sinkage (mm)", 1e3),
    ("deflection_m", "deflection (mm)", 1e3),
    ("contacts", "tire-gravel contacts", 1.0),
    ("kinetic_energy_J", "kinetic energy, DEM + FE (J)", 1.0),
)
"""(history.csv column, y label, factor from the column's unit to the plotted one) of the history plots."""
MAP_CELLS = (1.0, 1.5, 2.0, 3.0, 4.0)
"""Cell sizes tried for the rut map, in mean particle diameters, finest first."""
MAP_EMPTY = 0.1
"""Largest fraction of empty cells the rut map's cell size may leave."""
TEMPLATE = "report.html.j2"
"""The page's Jinja2 template, in ``rutlab/data``."""


# --------------------------------------------------------------------------------------------
# reading run and sweep directories
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunRecord:
    """What the report reads from one run directory: its ``path``, the resolved ``scenario``
    and its text, ``summary.json``, ``status.json`` (empty without one) and ``history.csv``
    (column -> (n,) float array)."""

    path: Path
    scenario: Scenario
    scenario_text: str
    summary: dict
    status: dict
    history: dict[str, np.ndarray]


def load_run(path: str | Path) -> RunRecord:
    """Read the run directory ``path`` (written by ``rutlab run``); :class:`InputError` naming
    the path and what is missing when it is not a run directory.  An unfinished run (stopped,
    failed or killed: no ``summary.json``) gets :func:`provisional_summary` instead."""
    path = Path(path)
    expected = "a run directory written by rutlab run (scenario.toml, history.csv)"
    if not path.is_dir():
        raise InputError("RUN_DIR", str(path), f"{expected}; there is no such directory")
    for name in ("scenario.toml", "history.csv"):
        if not (path / name).is_file():
            raise InputError("RUN_DIR", str(path), f"{expected}; {name} is missing")
    status = _json(path / "status.json") if (path / "status.json").is_file() else {}
    scenario = load_scenario(path / "scenario.toml")
    history = _history(path / "history.csv")
    if (path / "summary.json").is_file():
        summary = _json(path / "summary.json")
    else:
        diagnostic = _json(path / "diagnostic.json") if (path / "diagnostic.json").is_file() else {}
        summary = provisional_summary(scenario, history, status, diagnostic)
        bed = path / "bed.h5" if (path / "bed.h5").is_file() else Path(scenario.bed.file) if scenario.bed.file else None
        if bed is not None and bed.is_file():            # the surface the rut map is measured from
            report = load_checkpoint(bed).get("report", {})
            summary.update({"bed": report, "surface_height_m": report.get("surface_height_m")})
    return RunRecord(path, scenario, (path / "scenario.toml").read_text(), summary, status, history)


def provisional_summary(scenario: Scenario, history: dict[str, np.ndarray], status: dict, diagnostic: dict) -> dict:
    """What the report shows of a run without ``summary.json``: how far it got and why it ended
    (``status.json``, the failure's ``diagnostic.json``), and the means and standard deviations
    over the last ``test.steady_window`` m of its partial history
    (:func:`rutlab.rigs.soil_bin.tire_test.steady_statistics`), flagged ``provisional``: never a
    result (no steadiness report, the window may hold any transient)."""
    reached = float(history["time_s"][-1])
    state = status.get("status", "unfinished (no status.json)")
    reason = status.get("reason") or diagnostic.get("summary")
    return {"provisional": True, "scenario": scenario.run.name, "slip_set": scenario.test.slip,
            "load_N": scenario.test.load, "reached_s": reached, "end_time_s": scenario.end_time,
            "ended": f"{state}, history to t = {reached:.4g} s of {scenario.end_time:.4g} s" + (f": {reason}" if reason else ""),
            "steady": steady_statistics(scenario, {k: list(v) for k, v in history.items()}),
            "steadiness": {"steady": False, "criteria": {}}, "diagnostic": diagnostic, "simulated_s": reached}


def _json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except ValueError as exc:
        raise InputError("RUN_DIR", str(path.parent), f"a run directory with a readable {path.name} ({exc})") from None


def _history(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    try:
        data = np.array(rows[1:], dtype=float).reshape(len(rows) - 1, len(rows[0]))
    except (IndexError, ValueError):
        data = None
    if data is None or data.shape[0] == 0 or "time_s" not in rows[0]:
        raise InputError("RUN_DIR", str(path.parent), "a run directory whose history.csv has a header with time_s "
                         "and at least one row of numbers")
    return {name: data[:, i] for i, name in enumerate(rows[0])}


@dataclass(frozen=True)
class Sweep:
    """A sweep directory: its ``path``, the swept ``keys`` ((dotted key, label), the first the x
    axis), ``columns`` and ``rows`` of sweep.csv (values parsed) and the finished runs."""

    path: Path
    keys: list[tuple[str, str]]
    columns: list[str]
    rows: list[dict]
    runs: list[RunRecord]


def is_sweep(path: Path) -> bool:
    """A sweep directory holds ``sweep.csv`` (``rutlab sweep``)."""
    return (path / "sweep.csv").is_file()


def load_sweep(path: Path) -> Sweep:
    """Read the sweep directory ``path``: sweep.csv and the run directory of every finished row
    (``path/<name>``, so that a moved sweep directory still reads)."""
    with (path / "sweep.csv").open(newline="") as fh:
        reader = csv.DictReader(fh)
        columns = list(reader.fieldnames or [])
        rows = [{k: _parse(v) for k, v in r.items()} for r in reader]
    if "name" not in columns or "status" not in columns:
        raise InputError("SWEEP_DIR", str(path), "a sweep directory written by rutlab sweep (sweep.csv with "
                         "name and status columns)")
    swept = [c for c in columns[1:columns.index("status")] if c != FACTOR_KEY]
    labels = {v: k for k, v in ALIASES.items()}
    keys = [(k, labels.get(k, k)) for k in swept]
    runs = [load_run(path / str(r["name"])) for r in rows if r["status"] == "finished"]
    return Sweep(path, keys, columns, rows, runs)


def _parse(text: str | None):
    """A sweep.csv field: int, float, bool or the text itself ('' stays '')."""
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except (TypeError, ValueError):
            pass
    return text


# --------------------------------------------------------------------------------------------
# page content
# --------------------------------------------------------------------------------------------
def format_value(value) -> str:
    """The text of a value on the page: 6 significant digits for a float, yes / no for a bool,
    n/a for None (a non-finite float in summary.json), the value itself otherwise."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


@dataclass(frozen=True)
class Cell:
    """One table cell: its ``text``; for a summary.json value its ``run`` index, ``key`` and
    ``value`` (JSON); ``css`` class (pass / fail)."""

    text: str
    run: int | None = None
    key: str | None = None
    value: str | None = None
    css: str = ""


@dataclass
class Table:
    caption: str
    header: list[str]
    rows: list[list[Cell]]


@dataclass(frozen=True)
class Image:
    """An embedded figure: ``caption``, ``mime`` type, the base64 ``data``; ``wide``: the page's
    width (else half of it)."""

    caption: str
    mime: str
    data: str
    wide: bool = False


@dataclass
class Section:
    id: str
    title: str
    notes: list[str] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    images: list[Image] = field(default_factory=list)
    blocks: list[tuple[str, str]] = field(default_factory=list)
    """(title, preformatted text): a file's text, folded."""


def lookup(summary: dict, key: str):
    """The value at the dotted ``key`` of ``summary`` (list items by index); None if absent."""
    value = summary
    for part in key.split("."):
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            return None
    return value


def _cell(runs: Sequence[RunRecord], i: int, key: str, verdict: bool = False) -> Cell:
    """The cell of summary value ``key`` of run ``i``; ``verdict``: a pass / fail flag."""
    value = lookup(runs[i].summary, key)
    if value is None or isinstance(value, (dict, list)):
        return Cell("n/a")
    css = ("pass" if value else "fail") if verdict else ""
    if isinstance(value, str):
        return Cell(value, i, key, None, css)
    return Cell(format_value(value), i, key, json.dumps(value), css)


def _image(caption: str, data: bytes, mime: str = "image/png", wide: bool = False) -> Image:
    return Image(caption, mime, base64.b64encode(data).decode("ascii"), wide)


def _labels(runs: Sequence[RunRecord]) -> list[str]:
    """Each run's name on the page: its directory's name, or its path where names repeat."""
    names = [r.path.name for r in runs]
    return [n if names.count(n) == 1 else str(r.path) for n, r in zip(names, runs)]


def _runs_section(runs, labels) -> Section:
    rows = [[Cell(lab), Cell(str(r.path)), Cell(str(r.status.get("status", "unknown"))), _cell(runs, i, "ended"),
             _cell(runs, i, "steadiness.steady", verdict=True), _cell(runs, i, "slip_set"), _cell(runs, i, "load_N")]
            for i, (r, lab) in enumerate(zip(runs, labels))]
    notes = []
    for r, lab in zip(runs, labels):
        if r.summary.get("provisional"):
            notes.append(f"{lab}: unfinished run (no summary.json): {r.summary['ended']}. Its tables show the "
                         "means over the last test.steady_window metres of the partial history: not a result.")
            d = r.summary.get("diagnostic") or {}
            notes += [f"{lab}: {k}: {d[k]}" for k in ("what", "solver", "quantity", "value", "bound", "cause", "hint")
                      if k in d]
    return Section("runs", "Runs", tables=[Table("", ["run", "directory", "status", "ended", "steady",
                                                      "set slip", "load (N)"], rows)], notes=notes)


def _quantities(runs) -> list[str]:
    """The steady-window quantities (mean and std) of the runs' summaries, in their order."""
    out = []
    for r in runs:
        out += [k for k, v in r.summary.get("steady", {}).items()
                if isinstance(v, dict) and "mean" in v and k not in out]
    return out


def _steady_section(runs, labels) -> Section:
    n = len(runs)
    stats = ("mean", "ci95", "std")
    header = ["quantity"] + [f"{lab} {what}" for lab in labels for what in ("mean", "95 % of mean", "std")]
    rows = [[Cell(q)] + [_cell(runs, i, f"steady.{q}.{what}") for i in range(n) for what in stats]
            for q in _quantities(runs)]
    single = [("window start (s)", "steady.window_s.0"), ("window end (s)", "steady.window_s.1"),
              ("window travel (m)", "steady.window_travel_m"), ("samples", "steady.samples"),
              ("vertical force / load", "vertical_force_over_load"),
              ("sinkage / paper's 53.6 mm", "sinkage_over_paper"),
              ("rut mean displacement (m)", "rut_mean_displacement_m"),
              ("berm mean displacement (m)", "berm_mean_displacement_m"),
              ("net traction ratio DP / W", "traction.net_traction_ratio"),
              ("gross traction ratio T / (R W)", "traction.gross_traction_ratio"),
              ("motion resistance ratio", "traction.motion_resistance_ratio"),
              ("tractive efficiency", "traction.tractive_efficiency")]
    rows += [[Cell(label)] + [c for i in range(n) for c in (_cell(runs, i, key), Cell(""), Cell(""))]
             for label, key in single]
    return Section("steady", "Steady window",
                   notes=[("Means over the steady window (the last test.steady_window metres of travel), the "
                           "half-width of each mean's 95 % confidence interval (batch means of the correlated "
                           "rows: compare two runs' means with these, not with the standard deviations; n/a for a "
                           "run of an older rutlab) and the standard deviation of the rows, the fluctuation of "
                           "the signal. Units: those of the names (N, N m, m).")],
                   tables=[Table("", header, rows)])


def _steadiness_section(runs, labels) -> Section:
    names = []
    for r in runs:
        names += [k for k in r.summary.get("steadiness", {}).get("criteria", {}) if k not in names]
    tables = []
    if len(runs) > 1:
        rows = [[Cell(c)] + [_cell(runs, i, f"steadiness.criteria.{c}.ok", verdict=True) for i in range(len(runs))]
                for c in names]
        rows.append([Cell("steady (all hold)")] + [_cell(runs, i, "steadiness.steady", verdict=True)
                                                   for i in range(len(runs))])
        tables.append(Table("Verdicts", ["criterion", *labels], rows))
    for i, lab in enumerate(labels):
        rows = [[Cell(c)] + [_cell(runs, i, f"steadiness.criteria.{c}.{k}") for k in ("value", "ci95.0", "ci95.1",
                                                                                      "threshold", "unit")]
                + [_cell(runs, i, f"steadiness.criteria.{c}.ok", verdict=True)] for c in names]
        rows.append([Cell("steady (all hold)")] + [Cell("")] * 5 + [_cell(runs, i, "steadiness.steady", verdict=True)])
        tables.append(Table(lab, ["criterion", "value", "95 % interval low", "95 % interval high", "threshold",
                                  "unit", "holds"], rows))
    return Section("steadiness", "Steadiness",
                   notes=[("Trends of sinkage, vertical force and drawbar pull against travel over the window "
                          "(least squares, 95 % interval inflated for serial correlation) and the window's travel "
                          "against two contact lengths; a criterion holds when its whole interval lies within "
                          "the threshold (docs/soil-bin.md §3).")], tables=tables)


def _histories_section(runs, labels) -> Section:
    loads = {r.summary.get("load_N") for r in runs}
    load = loads.pop() if len(loads) == 1 else None
    images = []
    for column, ylabel, factor in REPORT_HISTORIES:
        series = [HistorySeries(lab, r.history["time_s"], r.history[column], _window(r))
                  for r, lab in zip(runs, labels) if column in r.history]
        if series:
            fig = history_figure(series, ylabel, factor, load=load if column == "vertical_force_N" else None)
            images.append(_image(f"{ylabel} against time ({column})", figure_png(fig)))
    return Section("histories", "Histories", notes=[("history.csv, one row per run.output_interval; shaded: the "
                                                    "steady window of summary.json.")], images=images)


def _window(run: RunRecord) -> tuple[float, float] | None:
    w = lookup(run.summary, "steady.window_s")
    return (float(w[0]), float(w[1])) if isinstance(w, list) and len(w) == 2 and None not in w and w[0] < w[1] else None


def rut_map(run: RunRecord) -> Image | None:
    """The rut displacement map of ``run`` from its last ParaView particle frame: the mean
    vertical displacement (since the start of the test) of the near-surface particles
    (:func:`_near_surface`) on the finest grid of :data:`MAP_CELLS` mean diameters that leaves
    at most :data:`MAP_EMPTY` of its cells empty.  Without a frame after the start: the run's own
    ``plots/displacement_map.png``; None without either."""
    frames = particle_frames(run.path)
    if len(frames) >= 2 and run.summary.get("surface_height_m") is None:
        return None                                   # an unfinished run whose bed file is gone
    if len(frames) < 2:
        own = run.path / "plots" / "displacement_map.png"
        if not own.is_file():
            return None
        return _image("vertical displacement of the near-surface particles (mm): plots/displacement_map.png of the "
                      "run (it wrote no ParaView frame after the start)", own.read_bytes(), wide=True)
    x, y, dz = _near_surface(run, frames[-1].particles)
    g = run.scenario.gravel
    d = g.radius_min + g.radius_max
    cell = _map_cell(x, y, dz, d)
    half = 0.5 * run.scenario.tire.section_width
    fig = displacement_map_figure(x, y, dz, track=(-half, half), bin_size=cell)
    end = run.summary.get("simulated_s")
    when = f"t = {frames[-1].time:.6g} s" + ("" if end is None or frames[-1].time >= end else
                                              f", the last ParaView frame (the run ended at {end:.6g} s)")
    return _image(f"vertical displacement (mm) of the {x.size} near-surface particles at {when}, cells of "
                  f"{cell:.3g} m ({cell / d:g} mean particle diameters); dashed: the tire's track",
                  figure_png(fig), wide=True)


def _near_surface(run: RunRecord, vtp: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y (m) and vertical displacement dz (m) of the particles of the frame ``vtp`` whose
    centre started within ``SURFACE_LAYER`` mean diameters of the bed surface (as the run's own
    map).  A particle's centre is its spheres' centroid (within a fraction of a radius of its
    mass centre); its displacement is the frame's ``displacement`` array (since the start of the test)."""
    position, arrays = read_spheres_vtp(vtp)
    clump = arrays["clump_id"]
    count = np.bincount(clump)
    keep = count > 0
    centre = np.stack([np.bincount(clump, position[:, k])[keep] / count[keep] for k in range(3)], axis=1)
    dz = np.bincount(clump, arrays["displacement"][:, 2])[keep] / count[keep]
    g = run.scenario.gravel
    near = centre[:, 2] - dz >= run.summary["surface_height_m"] - SURFACE_LAYER * (g.radius_min + g.radius_max)
    return centre[near, 0], centre[near, 1], dz[near]


def _map_cell(x, y, dz, d: float) -> float:
    """The finest cell of :data:`MAP_CELLS` x ``d`` (m) leaving at most :data:`MAP_EMPTY` of
    the grid's cells empty (the coarsest if none does)."""
    for k in MAP_CELLS:
        _, _, grid = displacement_grid(x, y, dz, k * d)
        if np.isnan(grid).mean() <= MAP_EMPTY:
            break
    return k * d


def _rut_section(runs, labels, animate: bool, half_width: float | None, max_frames: int) -> Section:
    section = Section("rut", "Rut")
    for r, lab in zip(runs, labels):
        image = rut_map(r)
        if image is None:
            section.notes.append(f"{lab}: no rut map (no ParaView frames and no plots/displacement_map.png).")
        else:
            section.images.append(Image(f"{lab}: {image.caption}" if len(runs) > 1 else image.caption,
                                        image.mime, image.data, wide=len(runs) == 1))
    if animate:
        run = runs[0]
        frames = particle_frames(run.path)
        g = run.scenario.gravel
        w = half_width if half_width is not None else g.radius_min + g.radius_max
        if len(frames) < 2:
            section.notes.append("No side view animation: the run wrote no ParaView frame after the start "
                                 "(run.vtk_interval = 0, or the run ended before the first one).")
        else:
            gif = rut_animation(frames, half_width=w, max_frames=max_frames)
            section.images.append(_image(f"side view of the rut forming: the particles with |y| < {w:.3g} m at the "
                                         f"start, coloured by their vertical displacement since the first frame "
                                         f"(mm); {min(len(frames), max_frames)} of the run's {len(frames)} "
                                         f"ParaView frames", gif, "image/gif", wide=True))
    else:
        section.notes.append("The side view animation of each run is in that run's own report.")
    return section


def _table_of(runs, labels, rows: Sequence[tuple[str, str]], caption: str = "") -> Table:
    return Table(caption, ["figure", *labels],
                 [[Cell(label)] + [_cell(runs, i, key) for i in range(len(runs))] for label, key in rows])


def _keys(runs, prefix: str) -> list[str]:
    """The scalar leaves under ``prefix`` (a dict) in the runs' summaries, dotted."""
    out = []
    for r in runs:
        node = lookup(r.summary, prefix)
        for k, v in (node.items() if isinstance(node, dict) else ()):
            if not isinstance(v, (dict, list)) and f"{prefix}.{k}" not in out:
                out.append(f"{prefix}.{k}")
    return out


def _numerics_section(runs, labels) -> Section:
    rows = [("time step (s)", "dt_s"), ("FE sub-steps per step", "fe_substeps"), ("steps", "steps"),
            ("simulated time (s)", "simulated_s"), ("coupling scheme", "coupling_scheme")]
    rows += [(k.split(".", 1)[1] + " (s)" if "exponent" not in k else k.split(".", 1)[1], k)
             for k in _keys(runs, "time_step_limits_s")]
    rows += [(f"mass scaling: {k.split('.', 1)[1]}", k) for k in _keys(runs, "mass_scaling")]
    section = Section("numerics", "Numerics", tables=[_table_of(runs, labels, rows)],
                      notes=[("Time step limits: the DEM (Rayleigh, Hertz collision), the FE (element) and the "
                             "coupled stable step; mass scaling: the added mass of the scaled element sets.")])
    for r, lab in zip(runs, labels):
        section.notes += [f"{lab}: warning: {w}" for w in r.summary.get("warnings", [])]
    return section


def _run_section(runs, labels) -> Section:
    rows = [("rutlab version", "rutlab_version"), ("wall time (s)", "wall_s"), ("bed setup wall time (s)",
            "bed.setup_wall_s"), ("test loop wall time (s)", "loop_wall_s"), ("ms per step", "ms_per_step"),
            ("threads", "threads"), ("run segments (1 + resumes)", "run_segments"), ("particles", "particles"),
            ("spheres", "spheres"), ("tire elements", "elements"), ("tire nodes", "nodes"),
            ("bed packing fraction", "bed.packing_fraction"), ("surface height (m)", "surface_height_m")]
    return Section("run", "Run time and version", tables=[_table_of(runs, labels, rows)],
                   notes=[f"Report written by rutlab {rutlab.__version__}."])


def _scenario_section(runs, labels) -> Section:
    blocks = [(f"{lab}: scenario.toml", r.scenario_text) for r, lab in zip(runs, labels)]
    if len(runs) == 1:
        return Section("scenario", "Scenario", notes=[("The resolved scenario (scenario.toml of the run directory: "
                                                      "every key with its value, defaults included).")], blocks=blocks)
    dumps = [r.scenario.model_dump(mode="json") for r in runs]
    keys = sorted({k for d in dumps[1:] for k, _, _ in differences(dumps[0], d)} - {"run.name"})
    rows = [[Cell(k)] + [Cell(format_value(lookup(d, k))) for d in dumps] for k in keys]
    return Section("scenario", "Scenario", notes=[("The keys whose resolved values differ between the runs, and "
                                                  "each run's scenario.toml.")],
                   tables=[Table("", ["key", *labels], rows)], blocks=blocks)


def _sweep_section(sweep: Sweep) -> Section:
    finished = [r for r in sweep.rows if r["status"] == "finished"]
    figures = sweep_figures(finished, sweep.keys) if finished else []
    ylabels = {stem: ylabel for stem, _, ylabel, _ in SWEEP_PLOTS}
    images = [_image(f"steady {ylabels[stem]} against {x_label}, error bars the 95 % interval of the window "
                     f"mean, pale bars one standard deviation over the steady window ({name})", figure_png(fig))
              for name, fig in figures for stem, x_label in [name.removesuffix(".png").split("_", 1)]]
    rows = [[Cell(format_value(r.get(c))) for c in sweep.columns if c != "run_dir"] for r in sweep.rows]
    return Section("sweep", "Sweep", notes=[(f"sweep.csv of {sweep.path}: {len(finished)} of {len(sweep.rows)} runs "
                                            "finished (docs/sweep.md).")],
                   tables=[Table("sweep.csv", [c for c in sweep.columns if c != "run_dir"], rows)], images=images)


# --------------------------------------------------------------------------------------------
# the page
# --------------------------------------------------------------------------------------------
def build_sections(runs: Sequence[RunRecord], sweep: Sweep | None = None, *, half_width: float | None = None,
                   max_frames: int = MAX_FRAMES) -> list[Section]:
    """The page's sections (module docstring) for ``runs`` (at least one) and a sweep."""
    labels = _labels(runs)
    sections = [_runs_section(runs, labels)] + ([_sweep_section(sweep)] if sweep is not None else [])
    return sections + [_steady_section(runs, labels), _steadiness_section(runs, labels),
                       _histories_section(runs, labels),
                       _rut_section(runs, labels, len(runs) == 1 and sweep is None, half_width, max_frames),
                       _numerics_section(runs, labels), _run_section(runs, labels), _scenario_section(runs, labels)]


def render(title: str, sections: Sequence[Section]) -> str:
    """The HTML page of ``sections`` (the Jinja2 template :data:`TEMPLATE`, autoescaped)."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(Path(rutlab.__file__).parent / "data"),
                             autoescape=True, undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    return env.get_template(TEMPLATE).render(title=title, sections=sections, version=rutlab.__version__)


def write_report(paths: Sequence[str | Path], out: str | Path | None = None, *, half_width: float | None = None,
                 max_frames: int | None = None) -> dict:
    """Write the report page of the run directories ``paths`` (or of one sweep directory).

    out : the page (default: ``report.html`` in the run or sweep directory; for several runs
          ``report.html`` in the current directory)
    half_width : m, half-width of the animation's slice (default: one mean particle diameter)
    max_frames : frames of the animation at most (default :data:`MAX_FRAMES`)
    Returns ``report`` (the page's path), ``runs``, ``figures`` (embedded images) and ``sweep``.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("RUN_DIR", "none", "at least one run directory (or one sweep directory)")
    max_frames = MAX_FRAMES if max_frames is None else max_frames
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise InputError("--max-frames", max_frames, "an integer >= 2")
    if half_width is not None and not (math.isfinite(half_width) and half_width > 0):
        raise InputError("--slice-half-width", half_width, "a slice half-width > 0 in m")
    sweeps = [p for p in paths if p.is_dir() and is_sweep(p)]
    if sweeps and len(paths) > 1:
        raise InputError("RUN_DIR", str(sweeps[0]), "run directories, or one sweep directory on its own")
    sweep = load_sweep(paths[0]) if sweeps else None
    runs = sweep.runs if sweep else [load_run(p) for p in paths]
    if not runs:
        raise InputError("SWEEP_DIR", str(paths[0]), "a sweep directory with at least one finished run")
    target = Path(out) if out else (paths[0] / "report.html" if len(paths) == 1 else Path("report.html"))
    title = (f"rutlab sweep {paths[0].name}" if sweep else f"rutlab run {runs[0].path.name}" if len(runs) == 1
             else f"rutlab: {len(runs)} runs compared")
    sections = build_sections(runs, sweep, half_width=half_width, max_frames=max_frames)
    target.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(target, render(title, sections))
    return {"report": str(target), "runs": len(runs), "figures": sum(len(s.images) for s in sections),
            "sweep": sweep is not None}
