"""The kernel policy of every layer: the fast-math flags of the hot Numba kernels and the
thread control.

Parallel kernels pay a fixed cost per launch (waking the worker threads); on a small problem,
and much more on a loaded machine, that cost dominates.  ``serial_below(n, threshold)`` runs
the enclosed kernels on one thread when the problem is smaller than ``threshold``.  All rutlab
kernels sum in a fixed order, so the result is bit-identical either way.
"""

from __future__ import annotations

import contextlib
import types

import numba
from numba import njit

FASTMATH = {"contract", "arcp"}
"""LLVM fast-math flags of the hot kernels: fused multiply-add and reciprocal multiplication only.
No 'nnan'/'ninf' (NaN and inf must propagate so blow-ups are detected) and no reassociation;
the compiled code is fixed, so results stay bit-identical between runs and thread counts."""

PARALLEL_MIN_ITEMS = 2000
"""Default size (spheres, elements) below which kernels run on one thread."""


def set_threads(threads: int) -> None:
    """Use ``threads`` Numba threads from now on (0: leave the default, all cores), at most the
    ``NUMBA_NUM_THREADS`` the process started with."""
    if threads:
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


@contextlib.contextmanager
def serial_below(n: int, threshold: int = PARALLEL_MIN_ITEMS):
    """Run the enclosed Numba kernels on one thread if ``n < threshold``."""
    prev = 1 if n >= threshold else numba.get_num_threads()
    if prev == 1:
        yield
        return
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(prev)


def serial_twin(kernel, name: str):
    """The Python function of the parallel Numba ``kernel`` compiled without threads (``prange``
    runs as ``range``), with the same fast-math flags and under its own ``name``: two
    dispatchers of one function would share (and overwrite) one on-disk cache entry.  For
    kernels whose lists are often too short to pay a parallel launch."""
    func = types.FunctionType(kernel.py_func.__code__, kernel.py_func.__globals__, name,
                              kernel.py_func.__defaults__, kernel.py_func.__closure__)
    func.__qualname__ = name
    func.__doc__ = kernel.py_func.__doc__
    return njit(cache=True, fastmath=kernel.targetoptions.get("fastmath", False))(func)
