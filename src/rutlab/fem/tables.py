"""Piecewise-linear time tables (t, value), packed into flat arrays for the kernels.

A table is a sequence of (t_k, y_k) with strictly increasing t_k; between points the value is
interpolated linearly, before the first point it is y_0 and after the last point y_last (held
constant).  Example (seed paper inflation): ``[(0, 0), (0.010, 0.35e6)]`` ramps the pressure to
0.35 MPa in 10 ms and holds it.  Table 0 of every packed set is the constant 0 (used for fixed
degrees of freedom).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from rutlab.core.errors import InputError


def as_table(table: float | Sequence[Sequence[float]] | np.ndarray, field: str) -> np.ndarray:
    """Validate a table given as a constant or (k, 2) points; returns a (k, 2) float array."""
    arr = np.asarray(table, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.array([[0.0, float(arr)]])
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise InputError(field, table, "a constant or a list of (t, value) points")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, table, "finite numbers")
    if np.any(np.diff(arr[:, 0]) <= 0.0):
        raise InputError(field, table, "strictly increasing times")
    return arr


class TablePacker:
    """Collects tables and packs them: ``offset`` (T+1,), ``time`` (k,), ``value`` (k,)."""

    def __init__(self) -> None:
        self._tables: list[np.ndarray] = [np.array([[0.0, 0.0]])]

    def add(self, table, field: str) -> int:
        self._tables.append(as_table(table, field))
        return len(self._tables) - 1

    def pack(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        offset = np.zeros(len(self._tables) + 1, dtype=np.int64)
        offset[1:] = np.cumsum([t.shape[0] for t in self._tables])
        data = np.concatenate(self._tables, axis=0)
        return offset, np.ascontiguousarray(data[:, 0]), np.ascontiguousarray(data[:, 1])


@njit(cache=True)
def table_value(tid, t, offset, time, value):
    """Value of packed table ``tid`` at time ``t`` (linear interpolation, constant extrapolation)."""
    lo = offset[tid]
    hi = offset[tid + 1] - 1
    if t <= time[lo]:
        return value[lo]
    if t >= time[hi]:
        return value[hi]
    # binary search for the interval
    a = lo
    b = hi
    while b - a > 1:
        m = (a + b) // 2
        if time[m] <= t:
            a = m
        else:
            b = m
    w = (t - time[a]) / (time[b] - time[a])
    return value[a] + w * (value[b] - value[a])
