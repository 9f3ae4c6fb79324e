"""Errors keep their fields through pickling (Dask workers send them back to the sweep) and a
stop maps to the shell's exit status convention (128 + signal number: 130 SIGINT, 143 SIGTERM)."""

import pickle
import signal

from rutlab.core.errors import InputError, RunStopped


def test_input_error_round_trips_with_its_fields():
    e = pickle.loads(pickle.dumps(InputError("gravel.young", -1.0, "> 0 Pa")))
    assert (e.field, e.value, e.allowed) == ("gravel.young", -1.0, "> 0 Pa")
    assert str(e) == "gravel.young = -1.0 is not allowed: > 0 Pa"


def test_run_stopped_round_trips_and_gives_the_exit_status():
    e = pickle.loads(pickle.dumps(RunStopped("runs/a", 0.25, 1000, "SIGTERM", signal.SIGTERM)))
    assert (e.run_dir, e.time, e.step, e.reason) == ("runs/a", 0.25, 1000, "SIGTERM")
    assert e.exit_status == 143 and "rutlab resume runs/a" in str(e)
    assert RunStopped("runs/a", 0.1, 5, "SIGINT", signal.SIGINT).exit_status == 130
    assert RunStopped("runs/a", 0.1, 5, "stop_at 0.1 s").exit_status == 0
