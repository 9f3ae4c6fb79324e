"""Shared test configuration."""

import os

import numba
import pytest

os.environ.setdefault("NUMBA_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".numba_cache"))
# Idle OpenMP threads sleep instead of spinning: a test that starts a two-thread run (a module
# fixture, or a `rutlab` subprocess) beside the other xdist worker puts more threads than cores on
# the machine, and spinning threads then hold every parallel barrier for a time slice (measured:
# 42 ms instead of about 5 ms per coupled step, the suite past 25 minutes).  Inherited by the
# subprocesses; read by libgomp when Numba loads its OpenMP layer, after this file.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


@pytest.fixture(autouse=True)
def _one_numba_thread_per_xdist_worker():
    """Under pytest-xdist (``make test`` runs one worker per core) each worker runs its kernels
    on one thread unless a test sets the count itself: two workers with two threads each on two
    cores oversubscribe them, and a parallel kernel then waits at every barrier for a thread the
    other worker has.  ``NUMBA_NUM_THREADS`` stays the machine's, so the tests that compare one
    and two threads still do."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        numba.set_num_threads(1)
    yield
