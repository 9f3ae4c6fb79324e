"""A uniform cell grid by counting sort: the neighbour search of the DEM (spheres) and the
candidate search of the coupling (surface segments) both bin points with it.

``cell_grid(points, lo, hi, cell, max_cells)`` puts every point into the cube cell of the grid
over the box [lo, hi] (points outside are clamped into the border cells); cells of edge at least
``cell``, enlarged by 1.26 until the grid has at most ``max_cells`` cells (a stray particle must
not allocate a huge grid).  Cell index c = (iz ny + iy) nx + ix; the points of cell c are
``cell_items[cell_start[c]:cell_start[c + 1]]`` in ascending order (a stable counting sort, so
every search built on it visits neighbours in a fixed order: deterministic).  O(n + cells).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class CellGrid(NamedTuple):
    """lo (3,) corner, cell (edge, m), dims (3,) cells per axis, cell_start (cells + 1,),
    cell_items (n,) point ids sorted by cell, cell_of (n,) cell of every point."""

    lo: np.ndarray
    cell: float
    dims: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    cell_of: np.ndarray


@njit(cache=True)
def cell_grid(points, lo, hi, cell, max_cells):
    """The :class:`CellGrid` of ``points`` (n, 3) over [lo, hi] (module docstring)."""
    while True:
        dims = np.empty(3, np.int64)
        total = 1
        for d in range(3):
            dims[d] = int((hi[d] - lo[d]) / cell) + 1
            total *= dims[d]
        if total <= max_cells:
            break
        cell *= 1.26
    n = points.shape[0]
    cell_of = np.empty(n, np.int64)
    start = np.zeros(total + 1, np.int64)
    inv = 1.0 / cell
    for i in range(n):
        cx = min(max(int((points[i, 0] - lo[0]) * inv), 0), dims[0] - 1)
        cy = min(max(int((points[i, 1] - lo[1]) * inv), 0), dims[1] - 1)
        cz = min(max(int((points[i, 2] - lo[2]) * inv), 0), dims[2] - 1)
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
    return CellGrid(lo, cell, dims, start, items, cell_of)
