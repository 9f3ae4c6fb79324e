"""The command line is a thin layer over the API: JSON output, clear errors, exit codes."""

import csv
import json
import math
import subprocess
import sys

import pytest


def _rutlab(*args):
    return subprocess.run([sys.executable, "-m", "rutlab.cli.main", *args], capture_output=True, text=True,
                          timeout=600)


def test_bench_dem_prints_one_json_object():
    r = _rutlab("bench", "dem", "--n", "2000", "--steps", "20", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("sphere_steps_per_s", "particle_steps_per_s", "contacts_per_sphere", "threads",
                "peak_rss_mb", "steps", "wall_s"):
        assert key in out
    assert out["steps"] == 20 and out["spheres"] == 2000
    r = _rutlab("bench", "dem", "--n", "1250", "--layers", "5", "--steps", "5", "--json")   # self-similar bed
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["spheres"] == 1250 and out["layers"] == 5


def test_bad_input_exits_2_without_traceback():
    r = _rutlab("bench", "dem", "--n", "1234", "--json")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "--n = 1234" in r.stderr and "multiple of 2000" in r.stderr


def test_bench_coupled_prints_one_json_object():
    r = _rutlab("bench", "coupled", "--elements", "600", "--steps", "3", "--threads", "1", "--length", "0.5",
                "--width", "0.35", "--layers", "2", "--press-depth", "0.003", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for key in ("coupling_over_dem", "dem_ms_per_step", "coupling_ms_per_step", "fem_ms_per_step",
                "contacts_mean", "domain_spheres", "spheres", "fe_substeps", "wall_s", "peak_rss_mb"):
        assert key in out
    assert out["steps"] == 3 and out["threads"] == 1
    assert out["contacts_mean"] > 0                      # the tire really touches the bed
    assert out["domain_spheres"] < out["spheres"]        # only spheres near the tire are searched
    assert out["terrain_force_z_N"] > 0                  # the bed pushes the tire up


def test_repose_prints_mean_and_scatter_over_seeds_and_writes_its_files(tmp_path):
    r = _rutlab("repose", "--diameter-ratio", "5", "--seeds", "0,1", "--max-time", "0.2", "--lift-speed", "0.5",
                "--friction", "0.4", "--out", str(tmp_path / "aor"), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["shape"] == "sphere" and len(out["angles_deg"]) == 2 and len(out["runs"]) == 2
    assert all(run["particles"] > 50 for run in out["runs"])
    # a tiny heap may be too low for 3 profile bins on one machine and not on another (a chaotic
    # outcome): the statistics are over the seeds that gave an angle, never NaN-poisoned
    fitted = [a for a in out["angles_deg"] if math.isfinite(a)]
    assert out["seeds_fitted"] == len(fitted)
    if len(fitted) == 2:
        assert out["angle_deg_mean"] == pytest.approx(sum(fitted) / 2) and out["angle_deg_std"] >= 0.0
    elif len(fitted) == 1:
        assert out["angle_deg_mean"] == fitted[0] and out["angle_deg_std"] == 0.0
    assert out["friction"] == 0.4 and out["young_Pa"] == 1e9       # the scenario's gravel, friction replaced
    assert r.stderr.count("rutlab repose: ") == 2                    # one line per seed
    rows = list(csv.DictReader(open(tmp_path / "aor" / "repose.csv")))
    assert [float(row["angle_deg"]) for row in rows] == pytest.approx(out["angles_deg"], nan_ok=True)
    prof = list(csv.DictReader(open(tmp_path / "aor" / "profiles.csv")))
    assert {row["seed"] for row in prof} == {"0", "1"} and all(float(row["z_m"]) > 0 for row in prof)
    assert json.loads((tmp_path / "aor" / "summary.json").read_text())["angle_deg_mean"] == pytest.approx(
        out["angle_deg_mean"], nan_ok=True)
    assert (tmp_path / "aor" / "profile.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_repose_bad_input_exits_2():
    r = _rutlab("repose", "--shape", "pyramid", "--json")
    assert r.returncode == 2 and "repose.shape" in r.stderr and "Traceback" not in r.stderr
    r = _rutlab("repose", "--seeds", "a,b", "--json")
    assert r.returncode == 2 and "--seeds" in r.stderr
