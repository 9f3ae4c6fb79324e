"""The command line is a thin layer over the API: JSON output, clear errors, exit codes."""

import json
import subprocess
import sys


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


def test_bad_input_exits_2_without_traceback():
    r = _rutlab("bench", "dem", "--n", "1234", "--json")
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert "--n = 1234" in r.stderr and "multiple of 2000" in r.stderr
