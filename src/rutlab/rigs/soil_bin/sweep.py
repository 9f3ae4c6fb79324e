"""Parameter sweeps of the soil-bin tire test on a Dask cluster: one run per combination.

    params = [parse_param("slip=0:0.6:0.1"), parse_param("load=5000,10163")]
    result = run_sweep(load_scenario("examples/paper.toml"), params, "sweeps/paper")

Why Dask (``dask.distributed``): the runs are independent and each takes minutes to days, so a
sweep is a bag of tasks; Dask schedules them on the cores of this machine (a ``LocalCluster``)
or on any existing cluster given by its scheduler address (e.g. one on SLURM through
dask-jobqueue), retries a task whose worker died, and hands back results and exceptions.

Parameters: ``KEY=v1,v2,...`` or ``KEY=start:stop:step`` (inclusive end).  ``KEY`` is a dotted
scenario key (``test.slip``, ``gravel.friction``) or an alias of :data:`ALIASES`; several
parameters give the Cartesian product.  Every combination's scenario is validated and
pre-checked (:func:`rutlab.rigs.preflight.preflight`) before anything is submitted
(:class:`InputError` names the key, the value and the combination).

Sweep directory (``SWEEP_DIR``):

* ``<name>/``: the run directory of each combination (:func:`rutlab.rigs.soil_bin.run.run_scenario`),
  named by the swept values, e.g. ``slip=0.2`` or ``slip=0.2_load=5000``;
* ``bed-<hash>.h5``: the bed shared by every run with the same bed signature
  (:func:`rutlab.rigs.soil_bin.bed.signature`: ``[gravel]``, ``[bin]``, ``[bed]``, ``run.seed``),
  prepared once on a worker; one bed when only non-bed keys are swept (none when the scenario
  names its own ``bed.file``);
* ``sweep.csv``: one row per combination (:data:`CSV_STEADY` steady means, standard
  deviations and intervals, the :data:`CSV_TRACTION` ratios, status, wall time, run directory,
  error), rewritten atomically as runs complete;
* ``replicates.csv`` (when ``run.seed`` is swept): the seeds as independent replications of
  each combination of the other keys (:mod:`rutlab.rigs.soil_bin.replicates`): across-seed means
  with their t intervals, the steadiness trends pooled over the seeds, and the pooled
  ``steady`` flag;
* ``plots/``: drawbar pull, torque and sinkage against the first swept key, one line per value
  of the others (:mod:`rutlab.rigs.soil_bin.sweep_plots`); with ``run.seed`` and other keys
  swept, one point per combination of the others: the seeds' mean, its across-seed interval and
  the pooled steady flag.

Re-running a sweep skips finished runs, resumes stopped or killed ones from their checkpoint
(bit-identically, :func:`rutlab.rigs.soil_bin.run.resume_run`) and reports failed ones (numerical
failure, ``diagnostic.json``) without retrying them unless ``retry_failed`` (which starts them
again from scratch).  A run directory holding a different scenario is an :class:`InputError`.

Threads: the Numba kernels run on OpenMP, or on the workqueue threading layer where OpenMP does
not load (``rutlab/__init__.py``); workqueue is not safe under concurrent calls from several
Python threads of one process and GNU OpenMP not across ``fork``, so the Dask workers are spawned processes
with one task thread each, and each run uses ``threads`` Numba threads (``run.threads``; default 1,
with as many workers as cores).  Workers of an external cluster should be started with
``--nthreads 1``; a process-wide lock serialises the runs of a worker that has more.
"""

from __future__ import annotations

import copy
import csv
import functools
import hashlib
import itertools
import json
import math
import re
import shutil
import threading
import uuid
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from rutlab.core.config import differences
from rutlab.core.errors import InputError, NumericalError
from rutlab.core.output import write_csv_atomic
from rutlab.core.threads import set_threads
from rutlab.rigs.soil_bin.bed import BedCheckpoints, prepare_bed, save_bed, signature
from rutlab.rigs.soil_bin.preflight import preflight
from rutlab.rigs.soil_bin.replicates import (SEED_KEY, STEADY_COLUMNS, TRACTION_COLUMNS, replicate_columns,
                                              replicate_rows)
from rutlab.rigs.scenario import Scenario, absolute_paths, load_scenario, scenario_from_dict
from rutlab.rigs.soil_bin.run import RESUMABLE_KEYS, resume_run, run_scenario
from rutlab.rigs.soil_bin.sweep_plots import FACTOR_KEY, plot_sweep

ALIASES = {"slip": "test.slip", "load": "test.load", "velocity": "test.velocity", "pressure": "test.pressure"}
"""Short names of the most swept keys."""
FIXED_KEYS = ("run.progress",)
"""Keys the sweep sets itself (no progress bars in workers)."""
CSV_STEADY = STEADY_COLUMNS
"""Steady-window quantities of ``summary.json`` in sweep.csv (mean, ``<name>_std`` the rows'
standard deviation, ``<name>_ci95`` the half-width of the mean's 95 % interval)."""
MAX_RANGE_VALUES = 10000
"""Largest number of values a ``start:stop:step`` range may give (a guard against typos)."""
CSV_TRACTION = TRACTION_COLUMNS
"""Traction ratios of ``summary.json`` ``traction`` in sweep.csv
(:func:`rutlab.rigs.soil_bin.tire_test.traction_ratios`; empty for a run of an older rutlab)."""
RESUMED_STATUSES = ("preparing", "running", "stopped")
"""Run statuses a re-run sweep continues (:func:`rutlab.rigs.soil_bin.run.resume_run`)."""

_NUMBA_LOCK = threading.Lock()
"""One run at a time per worker process (the workqueue layer, where it is used, is not thread-safe)."""


@dataclass(frozen=True)
class Param:
    """One swept scenario key: ``key`` dotted, ``label`` its name in run directory names (the
    alias if it has one), ``texts`` the values as given (the schema converts them)."""

    key: str
    label: str
    texts: tuple[str, ...]


@dataclass(frozen=True)
class Combination:
    """One run of a sweep: its ``name``, swept ``values`` (dotted key -> validated value), fully
    resolved ``scenario``, ``run_dir``, the shared ``bed`` file it reads (None: none) and the
    pre-run ``warnings`` of its scenario."""

    name: str
    values: dict
    scenario: Scenario
    run_dir: Path
    bed: Path | None
    warnings: tuple[str, ...]


def parse_param(text: str) -> Param:
    """``KEY=v1,v2,...`` or ``KEY=start:stop:step`` as a :class:`Param` (see the module docstring).

    The range gives start, start + step, ... up to and including stop, robust to round-off
    (``0:0.6:0.1`` gives 7 values, the last 0.6); values are written with 12 significant digits.
    """
    key, sep, values = (s.strip() for s in text.partition("="))
    if not sep or not key or not values:
        raise InputError("--param", text, "KEY=v1,v2,... or KEY=start:stop:step, e.g. slip=0.1,0.2")
    dotted = ALIASES.get(key, key)
    section, _, name = dotted.partition(".")
    fields = Scenario.model_fields
    if section not in fields or name not in fields[section].annotation.model_fields:
        raise InputError("--param", key, f"a dotted scenario key such as test.slip (docs/scenario.md) or "
                                         f"one of the aliases {', '.join(ALIASES)}")
    if dotted in FIXED_KEYS:
        raise InputError("--param", key, "a key the sweep does not set itself (it sets "
                                         f"{', '.join(FIXED_KEYS)})")
    label = next((a for a, k in ALIASES.items() if k == dotted), dotted)
    if ":" in values:
        texts = _range(key, values)
    else:
        texts = tuple(v.strip() for v in values.split(","))
        if not all(texts):
            raise InputError(f"--param {key}", values, "comma-separated values, none empty")
    return Param(dotted, label, texts)


def _range(key: str, text: str) -> tuple[str, ...]:
    allowed = "start:stop:step, numbers with (stop - start) / step >= 0, e.g. 0:0.6:0.1"
    try:
        start, stop, step = (float(v) for v in text.split(":"))
    except ValueError:
        raise InputError(f"--param {key}", text, allowed) from None
    count = (stop - start) / step if step != 0 and all(map(math.isfinite, (start, stop, step))) else -1.0
    if not count >= 0.0:
        raise InputError(f"--param {key}", text, allowed)
    n = int(math.floor(count + 1e-9)) + 1
    if n > MAX_RANGE_VALUES:
        raise InputError(f"--param {key}", text, f"a range of at most {MAX_RANGE_VALUES} values (this gives {n})")
    return tuple(f"{start + i * step:.12g}" for i in range(n))


def _text(value) -> str:
    """A swept value as it appears in run directory names."""
    if isinstance(value, bool):
        text = str(value).lower()
    elif isinstance(value, float):
        text = f"{value:.12g}"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.+-]", "-", text)


def plan(scenario: Scenario, params: Sequence[Param], sweep_dir, *, scenario_dir: Path | None = None,
         threads: int = 1, one_at_a_time: bool = False) -> list[Combination]:
    """Every combination of ``params`` applied to ``scenario``, validated, with its run directory
    under ``sweep_dir`` and its shared bed; nothing is run.

    threads : Numba threads of each run (``run.threads``, unless swept).
    scenario_dir : relative ``bed.file`` paths are relative to it (the scenario file's folder).
    one_at_a_time : instead of the Cartesian product, the scenario itself (run ``base``) and each
        value of each parameter with every other key at the scenario's value (one factor at a
        time, a convergence study); a value equal to the scenario's is the base run.  Each run's
        ``values`` hold every swept key (the base's where not varied) and ``FACTOR_KEY``: the
        label of the key it varies, or ``base``.
    """
    if not params:
        raise InputError("--param", "none", "at least one swept key, e.g. --param slip=0.1,0.2")
    if not (isinstance(threads, int) and threads >= 1):
        raise InputError("--threads", threads, "an integer >= 1 (Numba threads of each run)")
    keys = [p.key for p in params]
    if len(set(keys)) < len(keys):
        raise InputError("--param", ", ".join(keys), "each scenario key swept once")
    sweep_dir = Path(sweep_dir).resolve()
    base = scenario.model_dump(mode="json")
    base["run"].update(progress=False, threads=threads)
    if one_at_a_time:
        settings = [((), None)] + [(((p, t),), p) for p in params for t in p.texts]
    else:
        settings = [(tuple(zip(params, texts)), None) for texts in itertools.product(*(p.texts for p in params))]
    combos = []
    for setting, factor in settings:
        data = copy.deepcopy(base)
        for p, t in setting:
            section, name = p.key.split(".")
            data[section][name] = t
        try:
            s = absolute_paths(scenario_from_dict(data), scenario_dir or Path.cwd())
            check = preflight(s)
        except InputError as exc:
            where = ", ".join(f"{p.label}={t}" for p, t in setting) or "base (the scenario as given)"
            raise InputError(exc.field, exc.value, f"{exc.allowed} (sweep combination {where})") from None
        values = {p.key: functools.reduce(getattr, p.key.split("."), s) for p in params}
        if one_at_a_time:
            if factor is not None and values[factor.key] == combos[0].values[factor.key]:
                continue                                  # the scenario's own value: the base run
            name = "base" if factor is None else f"{factor.label}={_text(values[factor.key])}"
            values[FACTOR_KEY] = "base" if factor is None else factor.label
        else:
            name = "_".join(f"{p.label}={_text(values[p.key])}" for p in params)
        combos.append(Combination(name, values, s, sweep_dir / name, None, tuple(check["warnings"])))
    names = [c.name for c in combos]
    if len(set(names)) < len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise InputError("--param", dup, "distinct values (two values give the same run directory)")
    return [_share_bed(c, sweep_dir) for c in combos]


def _share_bed(c: Combination, sweep_dir: Path) -> Combination:
    """Point a combination without its own ``bed.file`` at the bed of its signature."""
    if c.scenario.bed.file:
        return c
    digest = hashlib.sha1(json.dumps(signature(c.scenario), sort_keys=True).encode()).hexdigest()[:12]
    bed = sweep_dir / f"bed-{digest}.h5"
    s = c.scenario.model_copy(update={"bed": c.scenario.bed.model_copy(update={"file": str(bed)})})
    return Combination(c.name, c.values, s, c.run_dir, bed, c.warnings)


def run_status(run_dir: Path) -> str | None:
    """The ``status.json`` status of a run directory (finished only with its summary.json);
    None if the run has not started."""
    try:
        status = json.loads((run_dir / "status.json").read_text())["status"]
    except FileNotFoundError:
        return None
    if status == "finished" and not (run_dir / "summary.json").is_file():
        return "running"
    return status


def _check_existing(c: Combination) -> None:
    """A run directory already there must hold this combination's scenario."""
    toml = c.run_dir / "scenario.toml"
    if not toml.is_file():
        return
    old = load_scenario(toml).model_dump(mode="json")
    diff = [d for d in differences(old, c.scenario.model_dump(mode="json")) if d[0] not in RESUMABLE_KEYS]
    if diff:
        key, was, now = diff[0]
        raise InputError(f"{c.run_dir}/scenario.toml {key}", was, f"{now!r} as in this sweep (the directory "
                         f"holds a run of another scenario; sweep into a new --out)")


def _prepare_bed_task(path: str, scenario: Scenario) -> str:
    """Worker task: prepare and save the shared bed unless it is there already.  The preparation
    checkpoints to ``bed-<digest>-checkpoint.h5`` every ``bed.checkpoint_interval``, so that a
    task retried after its worker died, or the next run of the sweep, continues it."""
    with _NUMBA_LOCK:
        bed = Path(path)
        if not bed.is_file():
            set_threads(scenario.run.threads)
            ckpt = bed.with_name(f"{bed.stem}-checkpoint.h5")
            save_bed(bed, prepare_bed(scenario, checkpoints=BedCheckpoints(ckpt, scenario.bed.checkpoint_interval)))
            ckpt.unlink(missing_ok=True)
    return path


def _run_task(run_dir: str, scenario: Scenario, bed: str | None) -> dict:
    """Worker task: resume a stopped or killed run (also after Dask retries a task whose worker
    died), or start the run afresh (a failed one from scratch); returns its summary.
    ``bed`` is the shared bed's task result, so that the run waits for it."""
    with _NUMBA_LOCK:
        run_dir = Path(run_dir)
        status = run_status(run_dir)
        if status in RESUMED_STATUSES and (run_dir / "scenario.toml").is_file():
            return resume_run(run_dir)
        if status == "failed":
            shutil.rmtree(run_dir)
        return run_scenario(scenario, run_dir)


@contextmanager
def _client(scheduler: str | None, workers: int | None, threads: int):
    """A Dask client of the cluster at ``scheduler``, or of a LocalCluster of process workers."""
    from dask.distributed import Client, LocalCluster
    from dask.system import CPU_COUNT

    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    n = workers or max(1, CPU_COUNT // threads)
    # no dashboard; the scheduler's HTTP routes on a free local port (not 8787, which may be taken)
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "localhost:0"}) as cluster, Client(cluster) as client:
        yield client


def _message(exc: BaseException) -> str:
    text = exc.summary if isinstance(exc, NumericalError) else f"{type(exc).__name__}: {exc}"
    return " ".join(text.split())


def _row(c: Combination, status: str, summary: dict | None = None, error: str = "") -> dict:
    row = dict(c.values, name=c.name, status=status, run_dir=str(c.run_dir), error=error)
    if summary is not None:
        for k in CSV_STEADY:
            row[k] = summary["steady"][k]["mean"]
            row[f"{k}_std"] = summary["steady"][k]["std"]
            row[f"{k}_ci95"] = summary["steady"][k].get("ci95")       # None: a summary of an older rutlab
        for k in CSV_TRACTION:
            row[k] = summary.get("traction", {}).get(k)
        row["steady"] = summary.get("steadiness", {}).get("steady")
        row["wall_s"] = summary["wall_s"]
    return row


def _failed_row(c: Combination) -> dict:
    reason = json.loads((c.run_dir / "status.json").read_text()).get("reason", "")
    return _row(c, "failed", error=" ".join(str(reason).split()))


EFFECT_COLUMNS = ("name", FACTOR_KEY, "value", "base_value",
                  *(c for k in CSV_STEADY for c in (k, f"{k}_effect", f"{k}_effect_ci95", f"{k}_effect_percent",
                                                     f"{k}_within")),
                  "steady", "base_steady", "wall_ratio")
"""convergence.csv of a one-at-a-time sweep (:func:`effect_row`)."""


def effect_row(base: dict, row: dict, key: str) -> dict:
    """The effect of a one-at-a-time run's factor (the swept ``key`` it varies) on each steady
    mean: ``<q>_effect`` = mean - base mean, ``<q>_effect_ci95`` = sqrt(ci95^2 + ci95_base^2) (the 95 % half-width of the
    difference of two independent window means, each from its batch means; None where either is
    unknown), ``<q>_effect_percent`` = 100 effect / |base mean|, ``<q>_within`` = |effect| <=
    effect_ci95 (the factor's effect is not resolved from the window noise: converged in it at
    that resolution); ``wall_ratio`` the run's wall time over the base's."""
    out = {"name": row["name"], FACTOR_KEY: row[FACTOR_KEY], "value": row[key], "base_value": base[key],
           "steady": row["steady"], "base_steady": base["steady"], "wall_ratio": row["wall_s"] / base["wall_s"]}
    for k in CSV_STEADY:
        effect = row[k] - base[k]
        cis = (row.get(f"{k}_ci95"), base.get(f"{k}_ci95"))
        half = math.hypot(*cis) if None not in cis else None
        out[f"{k}_effect"] = effect
        out[f"{k}_effect_ci95"] = half
        out[f"{k}_effect_percent"] = 100.0 * effect / abs(base[k]) if base[k] else None
        out[f"{k}_within"] = None if half is None else abs(effect) <= half
    return out


def _write(sweep_dir: Path, params: Sequence[Param], combos: list[Combination], rows: dict) -> None:
    one_at_a_time = any(FACTOR_KEY in rows[c.name] for c in combos)
    columns = ["name", *([FACTOR_KEY] if one_at_a_time else []), *(p.key for p in params), "status"]
    columns += [c for k in CSV_STEADY for c in (k, f"{k}_std", f"{k}_ci95")] + list(CSV_TRACTION)
    columns += ["steady", "wall_s", "run_dir", "error"]
    write_csv_atomic(sweep_dir / "sweep.csv", columns, [[rows[c.name].get(k) for k in columns] for c in combos])
    done = [rows[c.name] for c in combos if rows[c.name]["status"] == "finished"]
    if one_at_a_time:
        base = rows[combos[0].name]
        key_of = {p.label: p.key for p in params}
        effects = ([effect_row(base, r, key_of[r[FACTOR_KEY]]) for r in done if r[FACTOR_KEY] != "base"]
                   if base["status"] == "finished" else [])
        write_csv_atomic(sweep_dir / "convergence.csv", EFFECT_COLUMNS, [[e.get(k) for k in EFFECT_COLUMNS] for e in effects])
    keys = [(p.key, p.label) for p in params]
    if done and not one_at_a_time and SEED_KEY in (k for k, _ in keys):
        summaries = {r["name"]: json.loads((Path(r["run_dir"]) / "summary.json").read_text()) for r in done}
        replicated = replicate_rows(done, summaries, [k for k, _ in keys])
        rep_columns = replicate_columns([k for k, _ in keys])
        write_csv_atomic(sweep_dir / "replicates.csv", rep_columns, [[r.get(k) for k in rep_columns] for r in replicated])
        if len(keys) > 1:                   # the seeds' means, not one line per seed
            done, keys = replicated, [(k, lab) for k, lab in keys if k != SEED_KEY]
    if done:
        plot_sweep(done, keys, sweep_dir / "plots")


def run_order(todo: list[Combination]) -> list[Combination]:
    """The order in which the runs start: those that have a checkpoint (started by an earlier
    sweep and interrupted) before the others, so that a sweep run again finishes what it started
    before it starts anything new, and within each group the order of the plan (the order of the
    ``--param`` values)."""
    return sorted(todo, key=lambda c: not (c.run_dir / "checkpoint.h5").is_file())


def _slots(client) -> int:
    """Runs that may be in flight at once: the task threads of the cluster's workers (at least 1)."""
    return max(1, sum(client.nthreads().values()))


def _compute(client, todo: list[Combination], record: Callable[[Combination, dict], None],
             say: Callable[[str], None]) -> None:
    """Submit the shared beds, then the runs in :func:`run_order`, never more at once than the
    cluster has task threads (each run waits for its bed), and record every run's row as it
    completes, failed or not.  Dask's own priorities do not hold the order: a run that depends on
    a bed is assigned to a worker as soon as the bed is ready, so several can queue on one worker
    while the first of the order waits on another (seen: a sweep run again started a new run
    before an interrupted one)."""
    from dask.distributed import as_completed

    beds = {}
    for c in todo:
        if c.bed is not None and c.bed not in beds:
            beds[c.bed] = client.submit(_prepare_bed_task, str(c.bed), c.scenario, pure=False,
                                        key=f"rutlab-bed-{c.bed.stem}-{uuid.uuid4().hex[:8]}")
    if beds:
        say(f"  preparing {len(beds)} shared bed(s) on the workers")
    waiting = list(reversed(run_order(todo)))
    futures: dict = {}
    running = as_completed()

    def top_up() -> None:
        while waiting and running.count() < _slots(client):
            c = waiting.pop()
            f = client.submit(_run_task, str(c.run_dir), c.scenario, beds.get(c.bed), pure=False,
                              key=f"rutlab-run-{c.name}-{uuid.uuid4().hex[:8]}")
            futures[f] = c
            running.add(f)

    top_up()
    for done, f in enumerate(running, 1):
        c = futures[f]
        if f.status == "finished":
            summary = f.result()
            record(c, _row(c, "finished", summary))
            st = summary["steady"]
            say(f"  [{done}/{len(todo)}] {c.name}: finished, drawbar pull {st['tractive_force_N']['mean']:.0f} N, "
                f"sinkage {1e3 * st['sinkage_m']['mean']:.1f} mm ({summary['wall_s']:.0f} s)")
        else:
            bed = beds.get(c.bed)
            prefix = "bed preparation: " if bed is not None and bed.status == "error" else ""
            exc = f.exception() if f.status == "error" else None
            error = prefix + (_message(exc) if exc else f"task {f.status}")
            record(c, _row(c, "failed", error=error))
            say(f"  [{done}/{len(todo)}] {c.name}: failed: {error}")
        top_up()


def run_sweep(scenario: Scenario, params: Sequence[Param], sweep_dir, *, scenario_dir: Path | None = None,
              threads: int = 1, workers: int | None = None, scheduler: str | None = None,
              retry_failed: bool = False, one_at_a_time: bool = False,
              report: Callable[[str], None] | None = None) -> dict:
    """Run every combination (:func:`plan`) on Dask and gather sweep.csv and the plots.

    workers : LocalCluster worker processes (default: the cores // ``threads``); ignored with
        ``scheduler``, the address of an existing Dask scheduler (``tcp://host:8786``).
    retry_failed : start failed runs again from scratch instead of reporting them.
    one_at_a_time : the base scenario and each parameter varied alone (:func:`plan`) instead of
        the Cartesian product; sweep.csv gets the ``factor`` column, plots/ one set per factor.
    report : called with one line per event (start, each run done).
    Returns ``runs`` (combinations), ``finished`` and ``failed`` (runs in that state now, this
    sweep or an earlier one), ``skipped`` (not run this time: finished or failed before),
    ``sweep_csv`` and, when ``run.seed`` is swept, ``replicates_csv`` (each replicated point is
    also reported).  No run starts unless every combination is valid.
    """
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InputError("--workers", workers, "an integer >= 1 (LocalCluster worker processes)")
    say = report or (lambda line: None)
    combos = plan(scenario, params, sweep_dir, scenario_dir=scenario_dir, threads=threads, one_at_a_time=one_at_a_time)
    sweep_dir = Path(sweep_dir).resolve()
    rows, todo = {}, []
    for c in combos:
        _check_existing(c)
        status = run_status(c.run_dir)
        if status == "finished":
            rows[c.name] = _row(c, "finished", json.loads((c.run_dir / "summary.json").read_text()))
        elif status == "failed" and not retry_failed:
            rows[c.name] = _failed_row(c)
        else:
            rows[c.name] = _row(c, "pending")
            todo.append(c)
    skipped = len(combos) - len(todo)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    _write(sweep_dir, params, combos, rows)
    say(f"rutlab sweep: {len(combos)} runs in {sweep_dir}, {skipped} done before, {len(todo)} to run")
    for w in dict.fromkeys(w for c in todo for w in c.warnings):
        say(f"  warning: {w}")
    if todo:
        def record(c: Combination, row: dict) -> None:
            rows[c.name] = row
            _write(sweep_dir, params, combos, rows)

        with _client(scheduler, workers, threads) as client:
            _compute(client, todo, record, say)
    statuses = [rows[c.name]["status"] for c in combos]
    result = {"runs": len(combos), "finished": statuses.count("finished"), "failed": statuses.count("failed"),
              "skipped": skipped, "sweep_csv": str(sweep_dir / "sweep.csv")}
    if not one_at_a_time and (sweep_dir / "replicates.csv").is_file() and any(p.key == SEED_KEY for p in params):
        result["replicates_csv"] = str(sweep_dir / "replicates.csv")
        for line in _replicate_lines(sweep_dir / "replicates.csv", [p for p in params if p.key != SEED_KEY]):
            say(line)
    return result


def _replicate_lines(path: Path, others: Sequence[Param]) -> list[str]:
    """One line per replicated point of replicates.csv: its seeds' mean drawbar pull and sinkage
    with their 95 % intervals, and the pooled steady flag with the criteria that fail."""
    def pm(row, key, scale, unit):
        half = row[f"{key}_ci95"]
        return f"{scale * float(row[key]):.4g}" + (f" +- {scale * float(half):.3g}" if half else "") + f" {unit}"

    lines = []
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            name = "_".join(f"{p.label}={row[p.key]}" for p in others) or "all"
            failing = [n for n in ("sinkage_trend", "vertical_force_trend", "drawbar_pull_trend")
                       if row[f"{n}_ok"] != "True"]
            flag = "steady" if row["steady"] == "True" else "not steady (" + (", ".join(failing) or "window") + ")"
            lines.append(f"  {name}: {row['runs']} seeds, drawbar pull {pm(row, 'tractive_force_N', 1.0, 'N')}, "
                         f"sinkage {pm(row, 'sinkage_m', 1e3, 'mm')}, {flag}")
    return lines
