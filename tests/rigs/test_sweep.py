"""``rutlab sweep``: one soil-bin run per combination of swept keys, on Dask (rigs/soil_bin/sweep.py).

Reference: issue 7 §4: "runs one tire test per combination on Dask ... results gathered into
sweep.csv and plots of drawbar pull, torque and sinkage against slip ... Each run keeps its own
run directory, and a failed run is reported without losing the others; re-running the sweep
skips finished runs.  Test in CI: a sweep of 2-3 tiny runs on a LocalCluster of 2 workers."
Expected values are exact: sweep.csv holds each run's summary.json means (floats round-trip
exactly), each run directory's scenario.toml is the scenario with the swept value set, and a run
done by a Dask worker gives the same history.csv bytes as the same scenario run in this process
with run_scenario up to 7 ms and continued by a re-run sweep (the runs are deterministic for a
given thread count, here 1).

The case is that of test_run_safety.py (about 1,100 particles, a 500-element tire, a 10-ms
protocol); the sweep prepares its shared bed once for the module.  A run fails quickly and
legitimately with ``run.overlap_bound = 0.01``: the overlap health check trips during the
inflation (measured: t = 0.28 ms, 3 s of wall time).
"""

import csv
import json

import numba
import numpy as np
import pytest
from matplotlib.image import imread

from rutlab.cli.main import main
from rutlab.core.config import dump_toml
from rutlab.core.errors import InputError, RunStopped
from rutlab.rigs.scenario import scenario_from_dict
from rutlab.rigs.soil_bin.run import run_scenario
from rutlab.rigs.soil_bin.sweep import parse_param, plan, run_order, run_sweep

CASE = {
    "run": {"name": "tiny", "output_interval": 5e-4, "vtk_interval": 0.0, "checkpoint_interval": 5e-3,
            "progress": False},
    "gravel": {"radius_min": 0.014, "radius_max": 0.016, "sphere": 0.5, "cylinder": 0.0, "cone": 0.0, "cube": 0.5},
    "bin": {"length": 0.62, "width": 0.44},
    "bed": {"height": 0.1, "rest_energy": 1e-3, "deposition_friction": 0.1},
    "tire": {"elements": 500, "mass_scaling_time_step": 5.5e-6},
    "test": {"inflation_time": 0.004, "load_start": 0.004, "load_end": 0.005, "drive_start": 0.005,
             "drive_end": 0.006, "duration": 0.01, "steady_window": 0.002, "end_clearance": 0.0,
             "vertical_damping": 3000.0},
}
STEADY = ("vertical_force_N", "tractive_force_N", "torque_Nm", "sinkage_m")
PNG = b"\x89PNG\r\n\x1a\n"


def _case(**tables):
    data = {k: dict(v) for k, v in CASE.items()}
    for table, values in tables.items():
        data[table].update(values)
    return scenario_from_dict(data)


def _rows(sweep_dir):
    with (sweep_dir / "sweep.csv").open() as fh:
        return {r["name"]: r for r in csv.DictReader(fh)}


def _json(path):
    return json.loads(path.read_text())


# ---------------------------------------------------------------------------------------------
# parameters and planning (no Dask, no run)
# ---------------------------------------------------------------------------------------------
def test_parse_param_aliases_dotted_keys_and_ranges():
    p = parse_param("slip=0.1, 0.3")
    assert (p.key, p.label, p.texts) == ("test.slip", "slip", ("0.1", "0.3"))
    assert parse_param("test.load=5000").label == "load"
    assert parse_param("gravel.friction=0.5,0.8").label == "gravel.friction"
    # inclusive end, robust to round-off: 0.6 / 0.1 = 5.999999999999999
    assert parse_param("slip=0:0.6:0.1").texts == ("0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6")
    assert parse_param("slip=0.6:0:-0.3").texts == ("0.6", "0.3", "0")
    assert parse_param("slip=0.1:0.1:0.05").texts == ("0.1",)


@pytest.mark.parametrize("text, field, value", [
    ("slip", "--param", "slip"),                         # no '='
    ("slip=", "--param", "slip="),                       # no values
    ("grip=0.1", "--param", "grip"),                     # unknown alias
    ("test.grip=0.1", "--param", "test.grip"),           # unknown key
    ("test=0.1", "--param", "test"),                     # a table, not a key
    ("run.progress=true", "--param", "run.progress"),    # set by the sweep
    ("slip=0.1,,0.2", "--param slip", "0.1,,0.2"),       # empty value
    ("slip=0:0.6:0", "--param slip", "0:0.6:0"),         # zero step
    ("slip=0:0.6:-0.1", "--param slip", "0:0.6:-0.1"),   # step away from stop
    ("slip=a:b:c", "--param slip", "a:b:c"),             # not numbers
    ("slip=0:1", "--param slip", "0:1"),                 # no step
])
def test_parse_param_bad_input_names_the_parameter(text, field, value):
    with pytest.raises(InputError) as err:
        parse_param(text)
    assert (err.value.field, err.value.value) == (field, value)


def test_plan_is_the_validated_cartesian_product(tmp_path):
    combos = plan(_case(), [parse_param("slip=0.1,0.3"), parse_param("load=5000,8000.5")], tmp_path, threads=1)
    assert [c.name for c in combos] == ["slip=0.1_load=5000", "slip=0.1_load=8000.5", "slip=0.3_load=5000",
                                        "slip=0.3_load=8000.5"]
    assert combos[3].values == {"test.slip": 0.3, "test.load": 8000.5}
    assert (combos[3].scenario.test.slip, combos[3].scenario.test.load) == (0.3, 8000.5)
    assert all(c.run_dir == tmp_path.resolve() / c.name for c in combos)
    assert all(c.scenario.run.threads == 1 and not c.scenario.run.progress for c in combos)
    # only non-bed keys vary: one shared bed, named in every scenario (absolute path)
    assert len({c.bed for c in combos}) == 1 and combos[0].bed.parent == tmp_path.resolve()
    assert all(c.scenario.bed.file == str(combos[0].bed) for c in combos)


def test_interrupted_runs_go_first_then_the_order_of_the_values(tmp_path):
    """A sweep run again finishes the runs it had started (their checkpoint.h5) before it starts
    new ones; otherwise the order of the --param values."""
    combos = plan(_case(), [parse_param("slip=0,0.45,0.1,0.3")], tmp_path, threads=1)
    assert [c.name for c in run_order(combos)] == ["slip=0", "slip=0.45", "slip=0.1", "slip=0.3"]
    for name in ("slip=0.1", "slip=0.3"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "checkpoint.h5").write_bytes(b"")
    assert [c.name for c in run_order(combos)] == ["slip=0.1", "slip=0.3", "slip=0", "slip=0.45"]


def test_plan_one_at_a_time_varies_each_key_alone(tmp_path):
    """One factor at a time: the base run, then each value of each key with the others at the
    scenario's values; a value equal to the scenario's is the base run; a bed key gets its own bed."""
    combos = plan(_case(), [parse_param("slip=0.1,0.2"), parse_param("bin.width=0.44,0.5")], tmp_path,
                  one_at_a_time=True)
    assert [c.name for c in combos] == ["base", "slip=0.1", "bin.width=0.5"]
    assert [c.values for c in combos] == [
        {"test.slip": 0.2, "bin.width": 0.44, "factor": "base"},
        {"test.slip": 0.1, "bin.width": 0.44, "factor": "slip"},
        {"test.slip": 0.2, "bin.width": 0.5, "factor": "bin.width"}]
    assert combos[0].scenario.model_dump() == plan(_case(), [parse_param("slip=0.2")], tmp_path)[0].scenario.model_dump()
    assert combos[0].bed == combos[1].bed != combos[2].bed
    with pytest.raises(InputError, match="sweep combination slip=2"):
        plan(_case(), [parse_param("slip=0.1,2")], tmp_path, one_at_a_time=True)


def test_plan_shares_a_bed_per_bed_signature(tmp_path):
    combos = plan(_case(), [parse_param("slip=0.1,0.3"), parse_param("gravel.friction=0.5,0.8")], tmp_path)
    beds = {c.name: c.bed for c in combos}
    assert beds["slip=0.1_gravel.friction=0.5"] == beds["slip=0.3_gravel.friction=0.5"]
    assert beds["slip=0.1_gravel.friction=0.5"] != beds["slip=0.1_gravel.friction=0.8"]
    # a scenario naming its own bed file keeps it (made absolute): no shared bed
    bed = tmp_path / "own.h5"
    bed.touch()
    own = plan(_case(bed={**CASE["bed"], "file": "own.h5"}), [parse_param("slip=0.1")], tmp_path / "s",
               scenario_dir=tmp_path)
    assert own[0].bed is None and own[0].scenario.bed.file == str(bed.resolve())


@pytest.mark.parametrize("params, field, where", [
    (["slip=0.1,2"], "test.slip", "slip=2"),                      # out of range
    (["slip=0.1", "load=heavy"], "test.load", "load=heavy"),      # not a number
    (["velocity=1.5,30"], "test.velocity", "velocity=30"),        # out of range
])
def test_plan_rejects_a_bad_combination_before_anything_runs(tmp_path, params, field, where):
    with pytest.raises(InputError) as err:
        plan(_case(), [parse_param(p) for p in params], tmp_path)
    assert err.value.field == field and where in err.value.allowed


def test_plan_rejects_duplicates(tmp_path):
    with pytest.raises(InputError, match="same run directory"):
        plan(_case(), [parse_param("slip=0.1,0.10")], tmp_path)
    with pytest.raises(InputError, match="each scenario key swept once"):
        plan(_case(), [parse_param("slip=0.1"), parse_param("test.slip=0.2")], tmp_path)


def test_cli_bad_input_exits_2_before_any_work(tmp_path, capsys):
    toml = tmp_path / "case.toml"
    toml.write_text(dump_toml(_case()))
    out = tmp_path / "sweep"
    assert main(["sweep", str(toml), "--param", "grip=0.1", "--out", str(out)]) == 2
    assert main(["sweep", str(toml), "--param", "slip=0.1,2", "--out", str(out)]) == 2
    assert main(["sweep", str(toml), "--param", "slip=0.1", "--workers", "0", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "grip" in err and "test.slip = '2'" in err and "--workers" in err
    assert "Traceback" not in err and not out.exists()


# ---------------------------------------------------------------------------------------------
# sweeps on a LocalCluster of 2 process workers
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """slip = 0.1, 0.3 on 2 workers; the sweep prepares the shared bed on a worker first."""
    out = tmp_path_factory.mktemp("sweep") / "tiny"
    params = [parse_param("slip=0.1,0.3")]
    lines = []
    result = run_sweep(_case(), params, out, workers=2, report=lines.append)
    return out, params, result, lines


@pytest.mark.slow
@pytest.mark.xdist_group("sweep")
def test_sweep_gathers_every_run(sweep):
    out, params, result, lines = sweep
    assert result == {"runs": 2, "finished": 2, "failed": 0, "skipped": 0, "sweep_csv": str(out / "sweep.csv")}
    rows = _rows(out)
    assert list(rows) == ["slip=0.1", "slip=0.3"]
    beds = list(out.glob("bed-*.h5"))
    assert len(beds) == 1, "one bed shared by the runs"
    for name, row in rows.items():
        run = out / name
        assert row["status"] == "finished" and row["error"] == "" and row["run_dir"] == str(run)
        slip = float(name.split("=")[1])
        assert float(row["test.slip"]) == slip
        # the run is the scenario with the swept value, one Numba thread and the shared bed, nothing else
        expected = _case(run={**CASE["run"], "threads": 1}, test={**CASE["test"], "slip": slip},
                         bed={**CASE["bed"], "file": str(beds[0])})
        assert (run / "scenario.toml").read_text() == dump_toml(expected)
        assert _json(run / "status.json")["status"] == "finished"
        summary = _json(run / "summary.json")
        for k in STEADY:
            assert float(row[k]) == summary["steady"][k]["mean"]
            assert float(row[f"{k}_std"]) == summary["steady"][k]["std"]
            ci = summary["steady"][k]["ci95"]                  # null: too few effective samples
            assert row[f"{k}_ci95"] == "" if ci is None else float(row[f"{k}_ci95"]) == ci > 0.0
        assert row["steady"] == str(summary["steadiness"]["steady"])
        assert float(row["wall_s"]) == summary["wall_s"]
        assert summary["threads"] == 1 and summary["bed"]["file"] == str(beds[0])
        assert not (run / "bed.h5").exists()
    # each run drove at its own slip
    assert float(rows["slip=0.3"]["torque_Nm"]) != float(rows["slip=0.1"]["torque_Nm"])
    for stem in ("dp", "torque", "sinkage"):
        png = out / "plots" / f"{stem}_slip.png"
        assert png.read_bytes()[:8] == PNG and imread(png).shape[2] in (3, 4)
    assert lines[0].startswith("rutlab sweep: 2 runs") and sum("finished" in ln for ln in lines) == 2


@pytest.mark.slow
@pytest.mark.xdist_group("sweep")
def test_rerun_skips_finished_runs(sweep, tmp_path, capsys):
    out, _, _, _ = sweep
    toml = tmp_path / "case.toml"
    toml.write_text(dump_toml(_case()))
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/*.json")}
    csv_before = (out / "sweep.csv").read_bytes()
    assert main(["sweep", str(toml), "--param", "slip=0.1,0.3", "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["runs"], result["finished"], result["skipped"], result["failed"]) == (2, 2, 2, 0)
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/*.json")} == stamps, "nothing computed again"
    assert (out / "sweep.csv").read_bytes() == csv_before
    # a changed scenario into the same directory is refused, not mixed
    other = tmp_path / "other.toml"
    other.write_text(dump_toml(_case(test={**CASE["test"], "load": 5000.0})))
    assert main(["sweep", str(other), "--param", "slip=0.1,0.3", "--out", str(out)]) == 2
    assert "test.load" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.xdist_group("sweep")
def test_runs_start_in_order_one_per_worker(sweep, tmp_path):
    """A one-at-a-time sweep of slip on 2 workers, on the first sweep's bed: base (slip 0.2, the
    scenario's), slip = 0.1 and 0.3.  The first two of the order start at once, the third only
    when one of them has finished, whatever worker Dask would have queued it on; sweep.csv names
    the factor of each run and the plots go through the base run."""
    first, _, _, _ = sweep
    bed = next(first.glob("bed-*.h5"))
    base = _case(bed={**CASE["bed"], "file": str(bed)})
    out = tmp_path / "order"
    result = run_sweep(base, [parse_param("slip=0.1,0.2,0.3")], out, workers=2, one_at_a_time=True)
    assert (result["runs"], result["finished"]) == (3, 3)
    # a run writes scenario.toml as it starts and summary.json as it ends
    span = {name: ((out / name / "scenario.toml").stat().st_mtime, (out / name / "summary.json").stat().st_mtime)
            for name in ("base", "slip=0.1", "slip=0.3")}
    assert span["slip=0.3"][0] >= min(span["base"][1], span["slip=0.1"][1]), span
    assert span["slip=0.1"][0] < span["base"][1], span         # the first two side by side
    rows = _rows(out)
    assert [(n, r["factor"], float(r["test.slip"])) for n, r in rows.items()] == [
        ("base", "base", 0.2), ("slip=0.1", "slip", 0.1), ("slip=0.3", "slip", 0.3)]
    assert all(r["status"] == "finished" for r in rows.values())
    assert (out / "plots" / "dp_slip.png").read_bytes()[:8] == PNG
    # convergence.csv: each run's effect on the steady means against the base run's, with the
    # 95 % half-width of a difference of two independent means, sqrt(h1^2 + h2^2)
    with (out / "convergence.csv").open() as fh:
        effects = {r["name"]: r for r in csv.DictReader(fh)}
    assert list(effects) == ["slip=0.1", "slip=0.3"]
    b = rows["base"]
    for name, e in effects.items():
        r = rows[name]
        assert (e["factor"], float(e["value"]), float(e["base_value"])) == ("slip", float(r["test.slip"]), 0.2)
        for k in STEADY:
            assert float(e[f"{k}_effect"]) == pytest.approx(float(r[k]) - float(b[k]), rel=1e-12)
            if r[f"{k}_ci95"] and b[f"{k}_ci95"]:
                half = float(e[f"{k}_effect_ci95"])
                assert half == pytest.approx(np.hypot(float(r[f"{k}_ci95"]), float(b[f"{k}_ci95"])), rel=1e-12)
                assert e[f"{k}_within"] == str(abs(float(e[f"{k}_effect"])) <= half)
            else:
                assert e[f"{k}_effect_ci95"] == "" and e[f"{k}_within"] == ""
        assert float(e["wall_ratio"]) == pytest.approx(float(r["wall_s"]) / float(b["wall_s"]))


@pytest.mark.slow
@pytest.mark.xdist_group("sweep")
def test_failed_run_is_reported_and_a_stopped_run_resumed(sweep, tmp_path, capsys):
    """run.overlap_bound = 0.01 trips the health check in the inflation; 0.3 (the default) is the
    slip = 0.3 scenario of the first sweep, here from the scenario's own bed file, stopped at
    7 ms before the sweep: the sweep continues it from its checkpoint, bit for bit."""
    first, _, _, _ = sweep
    bed = next(first.glob("bed-*.h5"))
    base = _case(bed={**CASE["bed"], "file": str(bed)}, test={**CASE["test"], "slip": 0.3})
    toml = tmp_path / "case.toml"
    toml.write_text(dump_toml(base))
    out = tmp_path / "failing"
    good = {c.name: c for c in plan(base, [parse_param("run.overlap_bound=0.01,0.3")], out)}["run.overlap_bound=0.3"]
    threads = numba.get_num_threads()
    try:
        with pytest.raises(RunStopped):
            run_scenario(good.scenario, good.run_dir, stop_at=0.007)
    finally:
        numba.set_num_threads(threads)
    cmd = ["sweep", str(toml), "--param", "run.overlap_bound=0.01,0.3", "--out", str(out), "--workers", "2"]
    assert main(cmd) == 3
    err = capsys.readouterr().err
    assert "1 of 2 runs failed" in err and "Traceback" not in err
    rows = _rows(out)
    bad = rows["run.overlap_bound=0.01"]
    assert bad["status"] == "failed" and "overlap" in bad["error"] and bad["tractive_force_N"] == ""
    assert _json(out / bad["name"] / "status.json")["status"] == "failed"
    assert (out / bad["name"] / "diagnostic.json").is_file()
    assert rows[good.name]["status"] == "finished" and rows[good.name]["error"] == ""
    assert _json(good.run_dir / "summary.json")["run_segments"] == 2, "resumed from the checkpoint, not started again"
    assert (good.run_dir / "history.csv").read_bytes() == (first / "slip=0.3" / "history.csv").read_bytes()
    assert (out / "plots" / "dp_run.overlap_bound.png").read_bytes()[:8] == PNG
    # re-run: the failure is reported again, not retried
    status = out / bad["name"] / "status.json"
    stamp = status.stat().st_mtime_ns
    assert main(cmd + ["--json"]) == 3
    assert json.loads(capsys.readouterr().out)["skipped"] == 2 and status.stat().st_mtime_ns == stamp
    assert _rows(out)[bad["name"]]["error"] == bad["error"]
    # --retry-failed starts it again from scratch (and it fails again the same way)
    assert main(cmd + ["--retry-failed"]) == 3
    assert status.stat().st_mtime_ns != stamp and _rows(out)[bad["name"]]["error"] == bad["error"]


def test_sweep_plot_error_bars_are_the_mean_intervals_and_open_markers_not_steady():
    """The DP-slip plot: error bars are each point's ``_ci95`` (the 95 % interval of the window
    mean; none where the window had too few effective samples), behind them a pale bar of +- the
    window's row standard deviation for every run, filled markers the steady runs, open markers
    the others (issue 17 §3: steady at every slip, the flag shown on the plot)."""
    from rutlab.rigs.soil_bin.sweep_plots import sweep_figures

    rows = [{"test.slip": s, "steady": st, "tractive_force_N": dp, "tractive_force_N_ci95": h,
             "tractive_force_N_std": sd, "torque_Nm": 1.0, "torque_Nm_ci95": 0.1, "torque_Nm_std": 0.5,
             "sinkage_m": 0.02, "sinkage_m_ci95": 1e-3, "sinkage_m_std": 2e-3}
            for s, st, dp, h, sd in ((0.0, True, -300.0, 50.0, 200.0), (0.2, False, 3000.0, None, 900.0))]
    name, fig = sweep_figures(rows, [("test.slip", "slip")])[0]
    assert name == "dp_slip.png"
    ax = fig.axes[0]
    bars = [c for c in ax.collections if len(c.get_segments())]
    # the interval: only where it is finite (the second run's window had too few samples)
    ends = sorted((seg[0][1], seg[1][1]) for seg in bars[0].get_segments() if len(seg) == 2 and np.all(np.isfinite(seg)))
    assert ends == [(-350.0, -250.0)]
    # behind it the window std of every run, the interval's absence notwithstanding
    spread = sorted((seg[0][1], seg[1][1]) for seg in bars[1].get_segments() if len(seg) == 2 and np.all(np.isfinite(seg)))
    assert spread == [(-500.0, -100.0), (2100.0, 3900.0)]
    filled = {tuple(line.get_xdata()): line.get_markerfacecolor() for line in ax.lines if len(line.get_xdata())}
    assert filled[(0.2,)] == "white" and filled[(0.0,)] != "white"
