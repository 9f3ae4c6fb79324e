"""Long runs are safe: a stopped, interrupted or killed soil-bin run resumes bit for bit.

Reference: issue "Long runs are safe" §1 and §4: "A run of 2T and a run of T followed by a resume
to 2T give bit-identical history.csv rows and final state"; "a run killed with SIGKILL at any
moment leaves the previous checkpoint and all output files readable, and resume continues from
it"; "SIGINT/SIGTERM stop the run cleanly after writing a final checkpoint"; "the same scenario
with the same thread count gives bit-identical outputs".  Expected values are exact: the bytes
of history.csv and every array and float of the final coupled Model and State.

The case is tiny (about 1,100 particles, half spheres and half cubes, 16-mm gravel; a
480-element tire; the protocol compressed to 10 ms: inflate 0-4 ms, load 4-5 ms, drive 5-6 ms)
so that one run takes seconds; the bed is prepared once and reused through ``bed.file``.
"""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
import tomllib
import xml.etree.ElementTree as ET

import numba
import numpy as np
import pytest

from identical import assert_identical
from rutlab.core.checkpoint import load_checkpoint
from rutlab.core.config import dump_toml
from rutlab.core.errors import InputError, RunStopped
from rutlab.rigs.soil_bin.bed import prepare_bed, save_bed
from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.run import resume_run, run_scenario

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("run_safety")]

CASE = {
    "run": {"name": "tiny", "output_interval": 5e-4, "vtk_interval": 2e-3, "checkpoint_interval": 1.5e-3,
            "progress": False, "threads": 2},
    "gravel": {"radius_min": 0.014, "radius_max": 0.016, "sphere": 0.5, "cylinder": 0.0, "cone": 0.0, "cube": 0.5},
    "bin": {"length": 0.62, "width": 0.44},
    "bed": {"height": 0.1, "rest_energy": 1e-3, "deposition_friction": 0.1},
    "tire": {"elements": 500, "mass_scaling_time_step": 5.5e-6},
    "test": {"inflation_time": 0.004, "load_start": 0.004, "load_end": 0.005, "drive_start": 0.005,
             "drive_end": 0.006, "duration": 0.01, "steady_window": 0.002, "end_clearance": 0.0,
             "vertical_damping": 3000.0},
}


def _case(bed_file, **run):
    data = {k: dict(v) for k, v in CASE.items()}
    data["bed"]["file"] = str(bed_file)
    data["run"].update(run)
    return scenario_from_dict(data)


@pytest.fixture(scope="module")
def bed_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("bed") / "bed.h5"
    save_bed(path, prepare_bed(scenario_from_dict(CASE)))
    return path


@pytest.fixture(scope="module")
def reference(bed_file, tmp_path_factory):
    """The uninterrupted run (2 threads)."""
    out = tmp_path_factory.mktemp("reference")
    threads = numba.get_num_threads()
    try:
        summary = run_scenario(_case(bed_file), out)
    finally:
        numba.set_num_threads(threads)
    return out, summary


def _same_run(a, b):
    """history.csv byte for byte, and the final checkpoint's Model, State, rig and history."""
    assert (a / "history.csv").read_bytes() == (b / "history.csv").read_bytes()
    ca, cb = load_checkpoint(a / "checkpoint.h5"), load_checkpoint(b / "checkpoint.h5")
    for key in ("model", "state", "rig", "history"):
        assert_identical(ca[key], cb[key], key)
    assert json.loads((b / "status.json").read_text())["status"] == "finished"


def _cli(*args):
    return [sys.executable, "-m", "rutlab.cli.main", *map(str, args)]


def _start(scenario, tmp_path):
    toml = tmp_path / "case.toml"
    toml.write_text(dump_toml(scenario))
    out = tmp_path / "run"
    return out, subprocess.Popen(_cli("run", toml, "--out", out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _rows(out):
    try:
        return max(0, len((out / "history.csv").read_text().splitlines()) - 1)
    except FileNotFoundError:
        return 0


def _wait(predicate, proc, limit=600.0):
    t0 = time.monotonic()
    while not predicate():
        assert proc.poll() is None, f"the run ended early: {proc.communicate()}"
        assert time.monotonic() - t0 < limit, "timed out"
        time.sleep(0.001)


def _all_files_readable(out):
    """Every output file parses: a killed run leaves no partial file behind."""
    rows = list(csv.reader((out / "history.csv").open()))
    assert all(len(r) == len(rows[0]) for r in rows) and all(math.isfinite(float(v)) or v == "nan"
                                                             for r in rows[1:] for v in r)
    list(csv.reader((out / "timing.csv").open()))
    tomllib.loads((out / "scenario.toml").read_text())
    json.loads((out / "status.json").read_text())
    ck = load_checkpoint(out / "checkpoint.h5")
    assert len(ck["history"]["time_s"]) <= len(rows) - 1
    for ds in ET.parse(out / "vtk" / "run.pvd").getroot().iter("DataSet"):
        assert (out / "vtk" / ds.get("file")).stat().st_size > 0
    return ck


def test_stop_and_resume_is_bit_identical(reference, bed_file, tmp_path):
    ref, _ = reference
    out = tmp_path / "run"
    with pytest.raises(RunStopped) as stop:
        run_scenario(_case(bed_file), out, stop_at=0.0047)      # mid-load, between checkpoints
    assert stop.value.exit_status == 0 and abs(stop.value.time - 0.0047) < 2e-5
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "stopped" and status["checkpoint_time_s"] == stop.value.time
    assert load_checkpoint(out / "checkpoint.h5")["state"].time == stop.value.time
    summary = resume_run(out)
    assert summary["run_segments"] == 2
    _same_run(ref, out)


def test_sigterm_writes_a_final_checkpoint_and_resumes_bit_identically(reference, bed_file, tmp_path):
    ref, _ = reference
    out, proc = _start(_case(bed_file), tmp_path)
    _wait(lambda: _rows(out) >= 3, proc)
    from rutlab.core.errors import InputError

    with pytest.raises(InputError, match=f"process {proc.pid} on this host is still running it"):
        resume_run(out)                                       # two writers in one directory: refused
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "Traceback" not in err and f"rutlab resume {out}" in err
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "stopped" and status["reason"] == "SIGTERM"
    ck = _all_files_readable(out)
    assert ck["state"].time == status["time_s"]                   # the final checkpoint is the stop
    resume_run(out)
    _same_run(ref, out)


@pytest.mark.parametrize("target", ["checkpoint.h5", "history.csv"])
def test_sigkill_during_a_write_leaves_every_file_readable_and_resumes(reference, bed_file, tmp_path, target):
    """Killed while the checkpoint (or history.csv) is half written: its temporary file is
    present at the kill, the previous version is intact, and the resumed run is the same run."""
    ref, _ = reference
    out, proc = _start(_case(bed_file), tmp_path)
    _wait(lambda: _rows(out) >= 2, proc)
    _wait(lambda: any(out.glob(f".{target}.*.tmp")), proc)
    proc.kill()
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert json.loads((out / "status.json").read_text())["status"] == "running"
    _all_files_readable(out)
    resume_run(out)
    assert not list(out.glob(".*.tmp"))
    _same_run(ref, out)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 cores to compare thread counts")
def test_one_and_two_threads_give_the_same_bits(reference, bed_file, tmp_path):
    """DESIGN.md principle 5: forces are gathered per body from sorted contact lists, so the
    result does not depend on the thread count (preferred over 'same thread count only')."""
    ref, _ = reference
    threads = numba.get_num_threads()
    try:
        run_scenario(_case(bed_file, threads=1), tmp_path / "one")
    finally:
        numba.set_num_threads(threads)
    _same_run(ref, tmp_path / "one")


def test_run_and_resume_refuse_to_lose_or_mix_work(reference, bed_file, tmp_path):
    from rutlab.core.errors import InputError

    out = tmp_path / "run"
    with pytest.raises(RunStopped):
        run_scenario(_case(bed_file), out, stop_at=0.002)
    with pytest.raises(InputError, match=f"holds a stopped run.*rutlab resume {out}"):
        run_scenario(_case(bed_file), out)                # a repeated command does not lose the work
    text = (out / "scenario.toml").read_text()
    (out / "scenario.toml").write_text(text.replace("slip = 0.2", "slip = 0.3"))
    with pytest.raises(InputError, match=r"test\.slip.*0\.2"):
        resume_run(out)
    with pytest.raises(InputError, match="RUN_DIR"):
        resume_run(tmp_path / "nothing")


def test_a_run_stopped_by_an_overlap_bound_continues_with_a_raised_bound_bit_identically(reference, bed_file,
                                                                                          tmp_path):
    """A sphere-tire overlap bound below the tiny case's overlaps (0.1 r: its soft tread meets
    the bed while inflating, before the first checkpoint after the start) stops the run with a
    diagnosis that names the scenario key (tire.overlap_bound, not the solver's
    health.surface_overlap) and says how to go on; with the reference's bound (0.8) written into
    scenario.toml, ``rutlab resume`` continues from the last good checkpoint and ends bit for bit
    as the reference run: a health bound decides only when a run stops (RESUMABLE_KEYS)."""
    from rutlab.core.errors import NumericalError

    ref, _ = reference
    data = {k: dict(v) for k, v in CASE.items()}
    data["bed"]["file"] = str(bed_file)
    data["tire"]["overlap_bound"] = 0.1
    out = tmp_path / "run"
    with pytest.raises(NumericalError) as err:
        run_scenario(scenario_from_dict(data), out)
    diag = json.loads((out / "diagnostic.json").read_text())
    assert diag["what"] == "overlap" and diag["solver"] == "coupling" and diag["bound"] == 0.1
    assert "tire.overlap_bound" in diag["hint"] and "health." not in diag["hint"]
    assert "rutlab resume" in diag["hint"] and "tire.overlap_bound" in str(err.value)
    assert 0.0 <= diag["last_good_checkpoint"]["time_s"] < diag["time"]
    text = (out / "scenario.toml").read_text()
    assert text.count("overlap_bound = 0.1\n") == 1
    (out / "scenario.toml").write_text(text.replace("overlap_bound = 0.1\n", "overlap_bound = 0.8\n"))
    summary = resume_run(out)
    assert summary["run_segments"] == 2
    _same_run(ref, out)


@pytest.fixture(scope="module")
def stopped(bed_file, tmp_path_factory):
    """A run stopped at 3 ms (inflating, the tire touching the bed), to be doctored and resumed."""
    out = tmp_path_factory.mktemp("stopped") / "run"
    with pytest.raises(RunStopped):
        run_scenario(_case(bed_file), out, stop_at=0.003)
    return out


def _doctored(stopped, tmp_path, change):
    """A copy of the stopped run whose checkpointed state ``change(state)`` has corrupted."""
    import shutil

    from rutlab.core.checkpoint import save_checkpoint

    out = tmp_path / "run"
    shutil.copytree(stopped, out)
    ck = load_checkpoint(out / "checkpoint.h5")
    change(ck["state"])
    save_checkpoint(out / "checkpoint.h5", **ck)
    return out, ck["state"].time


def _fails_with(out, t_checkpoint):
    """resume -> NumericalError; diagnostic.json, status.json and the last good checkpoint."""
    from rutlab.core.errors import NumericalError

    rows_before = (out / "history.csv").read_bytes()
    with pytest.raises(NumericalError) as err:
        resume_run(out)
    diag = json.loads((out / "diagnostic.json").read_text())
    assert diag["last_good_checkpoint"]["time_s"] == t_checkpoint
    assert load_checkpoint(out / "checkpoint.h5")["state"].time == t_checkpoint     # not overwritten
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "failed" and status["checkpoint_time_s"] == t_checkpoint
    assert (out / "history.csv").read_bytes().startswith(rows_before.split(b"\n", 1)[0])
    return err.value, diag


def test_nan_injected_into_a_clump_stops_the_run_naming_the_clump(stopped, tmp_path):
    """A NaN velocity of body 17 (as a memory error or a bad restart would leave it): the DEM
    health check names body 17 and the run stops with the checkpoint it started from."""
    out, t0 = _doctored(stopped, tmp_path, lambda s: s.dem.body_velocity.__setitem__((17, 0), float("nan")))
    err, diag = _fails_with(out, t0)
    assert diag["what"] == "non-finite" and diag["solver"] == "dem"
    assert diag["entity"] == "body" and diag["index"] == 17


def test_inverted_tire_element_stops_the_run_naming_the_element(stopped, tmp_path):
    """One node of the tire moved through its element (beyond the opposite face): the FE check
    names an inverted element that holds that node."""
    state_holder = {}

    def invert(s):
        ck = load_checkpoint(stopped / "checkpoint.h5")
        fm = ck["model"].fem
        centre = s.fem.x.mean(axis=0)
        d = s.fem.x[fm.element_nodes].mean(axis=1) - centre
        e = int(np.argmax(d[:, 0] ** 2 + d[:, 2] ** 2))  # a tread element, far from the rim's nodes
        nodes = fm.element_nodes[e]
        a, opposite = nodes[0], nodes[6]                  # hex8: node 6 is opposite node 0
        s.fem.x[a] = s.fem.x[opposite] + (s.fem.x[opposite] - s.fem.x[a])
        state_holder.update(element=e, node=int(a), elements=np.flatnonzero((fm.element_nodes == a).any(axis=1)))

    out, t0 = _doctored(stopped, tmp_path, invert)
    err, diag = _fails_with(out, t0)
    assert diag["what"] == "inverted element"
    assert diag["solver"] == "fem" and diag["entity"] == "element"
    assert diag["index"] in state_holder["elements"]


def test_numerical_failure_through_the_cli_exits_3_without_traceback(stopped, tmp_path):
    out, _ = _doctored(stopped, tmp_path, lambda s: s.fem.v.__setitem__((5, 2), float("inf")))
    proc = subprocess.run(_cli("resume", out), capture_output=True, text=True, timeout=300)
    assert proc.returncode == 3, proc.stderr
    assert "Traceback" not in proc.stderr and "rutlab: numerical failure" in proc.stderr
    assert json.loads((out / "diagnostic.json").read_text())["solver"] == "fem"


def test_sigterm_while_the_bed_is_prepared_resumes_to_the_same_bed(bed_file, tmp_path):
    """SIGTERM during the bed's settling: the preparation is checkpointed (bed-checkpoint.h5) and
    the resumed run prepares the same bed, bit for bit, as an uninterrupted preparation."""
    data = {k: dict(v) for k, v in CASE.items()}
    out, proc = _start(scenario_from_dict(data), tmp_path)
    _wait(lambda: (out / "bed-checkpoint.h5").is_file(), proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    status = json.loads((out / "status.json").read_text())
    assert status["status"] == "stopped" and "preparing the bed (settle)" in status["reason"]
    assert not (out / "bed.h5").exists()
    with pytest.raises(RunStopped):
        resume_run(out, stop_at=0.001)               # finishes the bed, then stops early in the test
    assert not (out / "bed-checkpoint.h5").exists()
    a, b = load_checkpoint(bed_file), load_checkpoint(out / "bed.h5")
    assert_identical(a["model"], b["model"], "model")
    assert_identical(a["state"], b["state"], "state")


def test_rutlab_bed_prepares_the_runs_bed_and_keeps_it(bed_file, tmp_path):
    """``rutlab bed``: the bed a run would prepare, bit for bit, in DIR/bed.h5 (no test run); run
    again, it keeps the file; a run names it as bed.file."""
    toml = tmp_path / "case.toml"
    toml.write_text(dump_toml(scenario_from_dict(CASE)))
    out = tmp_path / "bed"
    for prepared in (True, False):
        proc = subprocess.run(_cli("bed", toml, "--out", out, "--json"), capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        result = json.loads(proc.stdout)
        assert result["prepared"] is prepared and result["file"] == str(out / "bed.h5") and result["settled"]
    assert sorted(p.name for p in out.iterdir()) == ["bed.h5"]
    a, b = load_checkpoint(bed_file), load_checkpoint(out / "bed.h5")
    assert_identical(a["model"], b["model"], "model")
    assert_identical(a["state"], b["state"], "state")


def test_soil_bin_benchmark_starts_from_the_runs_own_state_after_the_load_ramp(reference, bed_file, tmp_path):
    """``rutlab bench soil-bin``: its start state is the scenario's run stopped at
    ``test.load_end`` (5 ms here), so that, stepped on to the next history row, it gives the
    uninterrupted run's row, value for value; it is made once and reused; its figures are
    consistent (coupled_over_dem is the ratio of the two step times; no timing is asserted: a
    loaded machine can invert it) and the stage shares are fractions of the step."""
    import csv

    from rutlab.coupling import step
    from rutlab.rigs.soil_bin import bench, tire_test
    from rutlab.rigs.soil_bin.run import health_bounds

    ref, _ = reference
    case = _case(bed_file)
    first = bench.run(case, steps=20, workdir=tmp_path)
    again = bench.run(case, steps=20, workdir=tmp_path)
    assert first["start_state_computed"] and not again["start_state_computed"]
    assert first["start_time_s"] == again["start_time_s"] == pytest.approx(0.005, abs=first["dt"])
    saved, _ = bench.start_state(case, tmp_path)
    model, state, rig = saved["model"], saved["state"], saved["rig"]
    impulses = saved["session"]["tire_impulses"].copy()
    every = round(case.run.output_interval / rig.dt)
    while state.step_count % every:                          # on to the next history row of the run
        tire_test.apply_damping(case, model, state)
        tire_test.add_impulses(case, model, state, rig.dt, impulses)
        step(model, state, rig.dt, health=health_bounds(case))
    rows = list(csv.DictReader((ref / "history.csv").read_text().splitlines()))
    k = min(range(len(rows)), key=lambda i: abs(float(rows[i]["time_s"]) - state.time))
    at = rows[k]
    previous = {c: float(rows[k - 1][c]) for c in ("time_s", "rim_impulse_x_Ns", "rim_angular_impulse_y_Nms")
                + tire_test.IMPULSE_COLUMNS}
    row = tire_test.measure(case, model, state, rig, previous, impulses)      # the interval averages too
    assert float(at["time_s"]) == pytest.approx(row["time_s"], abs=1e-3 * first["dt"])
    for column in ("vertical_force_N", "tractive_force_N", "sinkage_m", "torque_Nm", "terrain_force_x_N",
                   "terrain_torque_Nm", "damper_force_N"):
        assert float(at[column]) == pytest.approx(row[column], rel=1e-12, abs=1e-12), column
    for result in (first, again):
        assert result["spheres"] == saved["model"].dem.sphere_count and result["steps"] == 20
        assert result["ms_per_step"] > 0.0 and result["dem_only_ms_per_step"] > 0.0     # figures, never timed
        assert result["ms_per_step"] == pytest.approx(result["dem_only_ms_per_step"] * result["coupled_over_dem"])
        assert all(0.0 <= v <= 1.0 for k, v in result["shares"].items() if k != "python_and_launch")
        assert sum(v for k, v in result["shares"].items() if k != "python_and_launch") <= 1.0 + 1e-9
    # --from RUN_DIR: the run directory's own last checkpoint and scenario
    ck = load_checkpoint(ref / "checkpoint.h5")
    there = bench.run(None, steps=5, workdir=tmp_path, from_run=ref)
    assert there["start_time_s"] == ck["state"].time and there["scenario"] == ck["scenario"]["run"]["name"]
    assert there["spheres"] == ck["model"].dem.sphere_count and not there["start_state_computed"]
    with pytest.raises(InputError) as e:
        bench.run(None, steps=5, from_run=tmp_path / "nowhere")
    assert e.value.field == "--from"


def test_a_run_until_steady_ends_at_the_first_steady_row_and_says_so(reference, bed_file, tmp_path, monkeypatch):
    """``test.until_steady``: the run ends after the history row at which its window is steady
    (here made steady at t >= 8 ms by replacing the test with a clock), checkpointed, with its
    last ParaView frame, status finished and ``ended`` = "steady"; the rows up to there are the
    uninterrupted run's, bit for bit.  A run whose window never becomes steady ends at its
    longest travel, ``ended`` = "end of travel"."""
    import rutlab.rigs.soil_bin.run as run_module

    monkeypatch.setattr(run_module, "_steady_now", lambda scenario, history, state: state.time >= 0.008)
    data = {k: dict(v) for k, v in CASE.items()}
    data["bed"]["file"] = str(bed_file)
    data["test"]["until_steady"] = True
    summary = run_scenario(scenario_from_dict(data), tmp_path / "steady")
    assert summary["ended"] == "steady" and summary["until_steady"]
    assert 0.008 <= summary["simulated_s"] < 0.008 + CASE["run"]["output_interval"] + 1e-9
    ref_rows = (reference[0] / "history.csv").read_text().splitlines()
    rows = (tmp_path / "steady" / "history.csv").read_text().splitlines()
    assert rows == ref_rows[:len(rows)] and len(rows) < len(ref_rows)
    assert json.loads((tmp_path / "steady" / "status.json").read_text())["status"] == "finished"
    frames = [ds.get("timestep") for ds in ET.parse(tmp_path / "steady" / "vtk" / "run.pvd").getroot().iter("DataSet")]
    assert float(frames[-1]) == pytest.approx(summary["simulated_s"], rel=1e-12)
    assert load_checkpoint(tmp_path / "steady" / "checkpoint.h5")["state"].time == summary["simulated_s"]
    assert reference[1]["ended"] == "end of travel" and not reference[1]["until_steady"]
