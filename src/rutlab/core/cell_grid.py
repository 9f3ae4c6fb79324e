"""A uniform cell grid by counting sort: the neighbour search of the DEM (spheres) and the
candidate search of the coupling (surface segments) both bin points with it.

``cell_grid(points, lo, hi, cell, max_cells, period)`` puts every point into the cell of the grid
over the box [lo, hi] (points outside are clamped into the border cells); cells of edge at least
``cell``, enlarged by 1.26 until the grid has at most ``max_cells`` cells (a stray particle must
not allocate a huge grid).  Along an axis d with ``period[d] > 0`` the grid covers one period
[lo[d], lo[d] + period[d]) with floor(period[d] / cell) cells of edge period[d] / cells (at least
``cell``, so a stencil of one cell each side wraps exactly) and every point is wrapped into it.  Cell index c = (iz ny + iy) nx + ix; the points of cell c are
``cell_items[cell_start[c]:cell_start[c + 1]]`` in ascending order (a stable counting sort, so
every search built on it visits neighbours in a fixed order: deterministic).  O(n + cells).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class CellGrid(NamedTuple):
    """lo (3,) corner, cell (edge, m; the edge along the non-periodic axes), dims (3,) cells per
    axis, edge (3,) cell edge per axis (m), cell_start (cells + 1,), cell_items (n,) point ids
    sorted by cell, cell_of (n,) cell of every point."""

    lo: np.ndarray
    cell: float
    dims: np.ndarray
    edge: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    cell_of: np.ndarray


@njit(cache=True, inline="always")
def _cell_index(p, lo, inv, dims, period):
    """Cell of coordinate p along one axis: wrapped into the period, or clamped to the grid."""
    u = (p - lo) * inv
    if period > 0.0:
        return int(np.floor(u)) % dims
    return min(max(int(u), 0), dims - 1)


@njit(cache=True)
def cell_grid(points, lo, hi, cell, max_cells, period):
    """The :class:`CellGrid` of ``points`` (n, 3) over [lo, hi], periodic along the axes with
    ``period`` (3,) > 0 (module docstring)."""
    dims = np.empty(3, np.int64)
    edge = np.empty(3)
    while True:
        total = 1
        for d in range(3):
            if period[d] > 0.0:
                dims[d] = max(1, int(period[d] / cell))
                edge[d] = period[d] / dims[d]
            else:
                dims[d] = int((hi[d] - lo[d]) / cell) + 1
                edge[d] = cell
            total *= dims[d]
        if total <= max_cells:
            break
        cell *= 1.26
    n = points.shape[0]
    cell_of = np.empty(n, np.int64)
    start = np.zeros(total + 1, np.int64)
    inv = 1.0 / edge
    for i in range(n):
        cx = _cell_index(points[i, 0], lo[0], inv[0], dims[0], period[0])
        cy = _cell_index(points[i, 1], lo[1], inv[1], dims[1], period[1])
        cz = _cell_index(points[i, 2], lo[2], inv[2], dims[2], period[2])
        c = (cz * dims[1] + cy) * dims[0] + cx
        cell_of[i] = c
        start[c + 1] += 1
    for c in range(total):
        start[c + 1] += start[c]
    items = np.empty(n, np.int64)
    fill = start[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        items[fill[c]] = i
        fill[c] += 1
    return CellGrid(lo, cell, dims, edge, start, items, cell_of)
