"""Neighbour search: a cell grid with a Verlet skin, rebuilt when a sphere has moved half the skin.

Sphere-sphere list: a half list in CSR form.  Row i holds the spheres j > i of *other* clumps
whose centres are closer than r_i + r_j + skin; rows are filled in a fixed cell-stencil order,
so the list (and everything computed from it) does not depend on the thread count.  A reverse
index (for every sphere, the pairs in which it is the second member) lets the force gather run
per sphere without scatter-adds.  Sphere-wall list: the same CSR form for walls (planes,
cylinders) closer than r + skin.  Cost per build: O(N) for the counting sort into cells, and a
search of the cells within r_i + r_max + skin of each sphere not at rest (the rows of frozen
spheres far from active ones, and the wall rows of frozen spheres beside walls at rest, are
copied from the previous lists).  Periodic domains (``rutlab.dem.periodic``): the grid spans
one period and the search box wraps.

Contact history survives a rebuild: each new pair looks up its (i, j) in the old row i (rows
are short) and inherits the tangential and rolling history; new pairs start at zero.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rutlab.core.cell_grid import cell_grid
from rutlab.dem.periodic import minimum_image
from rutlab.dem.walls import wall_gap


@njit(cache=True, inline="always")
def _stencil(c, n, periodic, k):
    """The cell offsets to visit along one axis from cell c of n for a reach of k cells: -k..k
    inside the grid, or wrapped around a periodic axis (each distinct cell once when n < 2k + 1)."""
    if periodic:
        if n >= 2 * k + 1:
            return -k, k + 1
        return 0, n
    return max(-k, -c), min(k + 1, n - c)


@njit(cache=True, inline="always")
def _cell_range(p, reach, lo, inv, n, periodic):
    """(first, count): the cells along one axis that hold every point within ``reach`` of the
    coordinate p, first to first + count - 1 (taken modulo n along a periodic axis, each distinct
    cell once; clamped to the grid along the others).  The binning is monotone in the
    coordinate (``rutlab.core.cell_grid``), so these cells cover [p - reach, p + reach]."""
    u0 = int(np.floor((p - reach - lo) * inv))
    u1 = int(np.floor((p + reach - lo) * inv))
    if periodic:
        if u1 - u0 + 1 >= n:
            return 0, n
        return u0, u1 - u0 + 1
    u0 = max(u0, 0)
    u1 = min(u1, n - 1)
    return u0, max(u1 - u0 + 1, 0)


@njit(cache=True)
def _quiet_spheres(grid, period, sphere_active, k, out):
    """out[i]: sphere i is frozen and no active sphere lies within ``k`` cells of its cell (k
    cells span the largest interaction range 2 r_max + skin; ``rutlab.dem.active``): its row can
    be kept from the previous list."""
    dims = grid.dims
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    hot = np.zeros(nx * ny * nz, np.bool_)
    seen = np.zeros(nx * ny * nz, np.bool_)
    for i in range(sphere_active.shape[0]):
        c = grid.cell_of[i]
        if not sphere_active[i] or seen[c]:
            continue
        seen[c] = True
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        z0, z1 = _stencil(cz, nz, period[2] > 0.0, k)
        y0, y1 = _stencil(cy, ny, period[1] > 0.0, k)
        x0, x1 = _stencil(cx, nx, period[0] > 0.0, k)
        for dz in range(z0, z1):
            for dy in range(y0, y1):
                for dx in range(x0, x1):
                    hot[(((cz + dz) % nz) * ny + (cy + dy) % ny) * nx + (cx + dx) % nx] = True
    for i in range(sphere_active.shape[0]):
        out[i] = not sphere_active[i] and not hot[grid.cell_of[i]]


@njit(cache=True, parallel=True)
def _copy_rows(rows, old_start, old_col, start, out, fill):
    """The rows ``rows`` of the previous CSR list (``old_start``, ``old_col``): their lengths into
    ``start[i]`` (fill=False) or their entries into ``out`` from ``start[i]`` (fill=True)."""
    for m in prange(rows.shape[0]):
        i = rows[m]
        a = old_start[i]
        length = old_start[i + 1] - a
        if fill:
            base = start[i]
            for q in range(length):
                out[base + q] = old_col[a + q]
        else:
            start[i] = length


@njit(cache=True, parallel=True)
def _pairs(position, radius, body, skin, grid, period, rows, row_count, out_j, fill):
    """Count (fill=False) or fill (fill=True) the rows ``rows`` of the half list (``grid`` a
    :class:`rutlab.core.cell_grid.CellGrid` of the sphere centres, periodic along the axes with
    ``period`` > 0, distances in the minimum image).  Sphere i visits the cells that hold every
    centre within its reach r_i + r_max + skin along each axis (:func:`_cell_range`), so a
    small sphere searches a smaller box than a large one; a cell's items are visited from the
    highest index down to the first j <= i (the half list), so the rejected half costs one test.
    A row lists its partners cell by cell in a fixed order (descending within a cell).  The
    threads share the list of searched rows, not the sphere range: in a bed with a small active
    region the searched rows are a few contiguous stretches of it."""
    cell_start = grid.cell_start
    cell_items = grid.cell_items
    dims = grid.dims
    lo = grid.lo
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    inv_x = 1.0 / grid.edge[0]
    inv_y = 1.0 / grid.edge[1]
    inv_z = 1.0 / grid.edge[2]
    periodic_x = period[0] > 0.0
    periodic_y = period[1] > 0.0
    periodic_z = period[2] > 0.0
    periodic_any = periodic_x or periodic_y or periodic_z
    r_max = radius.max()
    for m_row in prange(rows.shape[0]):
        i = rows[m_row]
        xi = position[i, 0]
        yi = position[i, 1]
        zi = position[i, 2]
        ri = radius[i] + skin
        reach = ri + r_max
        bi = body[i]
        k = 0
        base = 0
        if fill:
            base = row_count[i]
        x0, mx = _cell_range(xi, reach, lo[0], inv_x, nx, periodic_x)
        y0, my = _cell_range(yi, reach, lo[1], inv_y, ny, periodic_y)
        z0, mz = _cell_range(zi, reach, lo[2], inv_z, nz, periodic_z)
        for uz in range(z0, z0 + mz):
            z = uz % nz if periodic_z else uz
            for uy in range(y0, y0 + my):
                y = uy % ny if periodic_y else uy
                row = (z * ny + y) * nx
                for ux in range(x0, x0 + mx):
                    cc = row + (ux % nx if periodic_x else ux)
                    for m in range(cell_start[cc + 1] - 1, cell_start[cc] - 1, -1):
                        j = cell_items[m]
                        if j <= i:
                            break                       # a cell's items ascend: the rest are <= i
                        if body[j] == bi:
                            continue
                        ddx = position[j, 0] - xi
                        ddy = position[j, 1] - yi
                        ddz = position[j, 2] - zi
                        if periodic_any:
                            ddx, ddy, ddz = minimum_image(ddx, ddy, ddz, period)
                        cut = ri + radius[j]
                        if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                            if fill:
                                out_j[base + k] = j
                            k += 1
        if not fill:
            row_count[i] = k


@njit(cache=True)
def _prefix(row_count):
    n = row_count.shape[0]
    start = np.empty(n + 1, np.int64)
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + row_count[i]
    return start


@njit(cache=True)
def _reverse(start, col, n):
    """For each sphere j, the pair indices k (ascending) with col[k] == j, and their rows."""
    npair = col.shape[0]
    rstart = np.zeros(n + 1, np.int64)
    for k in range(npair):
        rstart[col[k] + 1] += 1
    for j in range(n):
        rstart[j + 1] += rstart[j]
    rk = np.empty(npair, np.int32)
    ri = np.empty(npair, np.int32)
    fill = rstart[:-1].copy()
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            j = col[k]
            rk[fill[j]] = k
            ri[fill[j]] = i
            fill[j] += 1
    return rstart, rk, ri


@njit(cache=True, parallel=True)
def _inherit(old_start, old_col, old_hist, new_start, new_col, new_hist):
    """Copy the history of every pair that was already in the old list."""
    n = new_start.shape[0] - 1
    width = new_hist.shape[1]
    for i in prange(n):
        a = old_start[i]
        b = old_start[i + 1]
        for k in range(new_start[i], new_start[i + 1]):
            j = new_col[k]
            found = -1
            for m in range(a, b):
                if old_col[m] == j:
                    found = m
                    break
            if found >= 0:
                for d in range(width):
                    new_hist[k, d] = old_hist[found, d]
            else:
                for d in range(width):
                    new_hist[k, d] = 0.0


@njit(cache=True, parallel=True)
def _walls(position, radius, skin, walls, rows, row_count, out_w, start, fill):
    """Count (fill=False) or fill (fill=True) the rows ``rows`` of the sphere-wall list."""
    nw = walls.wall_kind.shape[0]
    for m in prange(rows.shape[0]):
        i = rows[m]
        k = 0
        for w in range(nw):
            active, gap, _, _, _ = wall_gap(w, walls, position[i, 0], position[i, 1], position[i, 2])
            if active and gap < radius[i] + skin and gap > -radius[i]:
                if fill:
                    out_w[start[i] + k] = w
                k += 1
        if not fill:
            row_count[i] = k


@njit(cache=True)
def worst_overlap(position, radius, start, col, period):
    """Largest overlap (r_i + r_j - d) / min(r_i, r_j) over the listed pairs (d in the minimum
    image of a domain of ``period``), and the pair."""
    worst = -np.inf
    wi = -1
    wj = -1
    for i in range(start.shape[0] - 1):
        for k in range(start[i], start[i + 1]):
            j = col[k]
            dx = position[i, 0] - position[j, 0]
            dy = position[i, 1] - position[j, 1]
            dz = position[i, 2] - position[j, 2]
            dx, dy, dz = minimum_image(dx, dy, dz, period)
            o = (radius[i] + radius[j] - np.sqrt(dx * dx + dy * dy + dz * dz)) / min(radius[i], radius[j])
            if o > worst:
                worst = o
                wi = i
                wj = j
    return worst, wi, wj


SEARCH_CELL_COST = 1.4
"""Cost of visiting one cell of the search against testing one candidate sphere in it (measured
on this kernel, docs/dem.md): what :func:`search_cell` weighs."""


@njit(cache=True)
def _reach_moments(radius, add):
    """The first three moments of a_i = r_i + add, in one pass."""
    m1 = 0.0
    m2 = 0.0
    m3 = 0.0
    for i in range(radius.shape[0]):
        a = radius[i] + add
        m1 += a
        m2 += a * a
        m3 += a * a * a
    n = max(radius.shape[0], 1)
    return m1 / n, m2 / n, m3 / n


def search_cell(radius, skin, lo, hi, period) -> float:
    """The cell edge of the neighbour grid: the one of h0, h0/2, h0/3 (h0 = 2 r_max + skin, the
    largest interaction range) with the least estimated search cost per sphere,

        cost(h) = mean_i [ c (2 a_i / h + 1)^3 + rho (2 a_i + h)^3 ],   a_i = r_i + r_max + skin,

    the cells and the candidates of sphere i's search box (``_cell_range``: 2 a_i / h + 1 cells
    per axis on average, holding rho (2 a_i + h)^3 centres at the mean number density rho of the
    grid box), c = ``SEARCH_CELL_COST``.  Equal spheres keep h0 (27 cells); a mixture whose small
    spheres reach much less than the largest gets smaller cells and fewer candidates."""
    r_max = float(radius.max())
    h0 = 2.0 * r_max + skin
    extent = np.where(period > 0.0, period, np.maximum(hi - lo, h0))
    rho = radius.shape[0] / float(np.prod(extent))
    m1, m2, m3 = _reach_moments(radius, r_max + skin)     # they expand the cubes of the cost
    best, edge = np.inf, h0
    for k in (1, 2, 3):
        h = h0 / k
        cells = 8.0 * m3 / h**3 + 12.0 * m2 / h**2 + 6.0 * m1 / h + 1.0
        candidates = 8.0 * m3 + 12.0 * m2 * h + 6.0 * m1 * h * h + h**3
        cost = SEARCH_CELL_COST * cells + rho * candidates
        if cost < best:
            best, edge = cost, h
    return edge


def build_pairs(position, radius, body, skin, origin=(0.0, 0.0, 0.0), period=(0.0, 0.0, 0.0), *,
                sphere_active=None, old_start=None, old_col=None, cell=None):
    """Sphere-sphere half list: (start (n+1,), col (p,) int32, rstart, rk, ri); periodic along
    the axes with ``period`` > 0 from ``origin`` (``rutlab.dem.periodic``).  ``cell``: the grid's
    cell edge (default :func:`search_cell`); the list does not depend on it.

    With ``sphere_active`` (some spheres frozen, ``rutlab.dem.active``) and the previous list
    ``old_start``/``old_col``, the rows of the frozen spheres with no active sphere within the
    largest interaction range of their cell are copied from the previous list instead of
    searched: they cannot gain an active partner, and pairs of frozen spheres do not change while
    they stay frozen (a clump woken again gets a full search, ``rutlab.dem.active.set_active``).
    The search then costs the active region, not the bed."""
    n = position.shape[0]
    if n == 0:
        z = np.zeros(1, np.int64)
        return z, np.zeros(0, np.int32), z.copy(), np.zeros(0, np.int32), np.zeros(0, np.int32)
    period = np.asarray(period, dtype=np.float64)
    lo = np.where(period > 0.0, np.asarray(origin, dtype=np.float64), position.min(axis=0))
    hi = position.max(axis=0)
    if cell is None:
        cell = search_cell(radius, skin, lo, hi, period)
    grid = cell_grid(position, lo, hi, float(cell), 4 * n + 64, period)
    quiet = np.zeros(n, np.bool_)
    if sphere_active is not None and old_start is not None and not sphere_active.all():
        reach = int(np.ceil((2.0 * float(radius.max()) + skin) / float(grid.edge.min())))
        _quiet_spheres(grid, period, sphere_active, reach, quiet)
    else:
        old_start, old_col = np.zeros(1, np.int64), np.zeros(0, np.int32)
    searched, copied = np.flatnonzero(~quiet), np.flatnonzero(quiet)
    row_count = np.zeros(n, np.int64)
    dummy = np.zeros(0, np.int32)
    _pairs(position, radius, body, skin, grid, period, searched, row_count, dummy, False)
    _copy_rows(copied, old_start, old_col, row_count, dummy, False)
    start = _prefix(row_count)
    col = np.empty(start[-1], np.int32)
    _pairs(position, radius, body, skin, grid, period, searched, start, col, True)
    _copy_rows(copied, old_start, old_col, start, col, True)
    rstart, rk, ri = _reverse(start, col, n)
    return start, col, rstart, rk, ri


def build_walls(position, radius, skin, walls, keep=None, old_start=None, old_col=None):
    """Sphere-wall list: (start (n+1,), wall index (p,) int32); ``walls`` a
    :class:`rutlab.dem.records.Walls` record.  With ``keep`` (n,) bool and the previous list
    ``old_start``/``old_col``, the rows of the ``keep`` spheres are copied instead of searched:
    the caller's promise that neither those spheres nor the walls have moved since that list
    (frozen spheres, ``rutlab.dem.active``, beside walls at rest)."""
    n = position.shape[0]
    if keep is None or old_start is None:
        keep, old_start, old_col = np.zeros(n, np.bool_), np.zeros(1, np.int64), np.zeros(0, np.int32)
    searched, copied = np.flatnonzero(~keep), np.flatnonzero(keep)
    row_count = np.zeros(n, np.int64)
    dummy = np.zeros(0, np.int32)
    _walls(position, radius, skin, walls, searched, row_count, dummy, row_count, False)
    _copy_rows(copied, old_start, old_col, row_count, dummy, False)
    start = _prefix(row_count)
    col = np.empty(start[-1], np.int32)
    _walls(position, radius, skin, walls, searched, row_count, col, start, True)
    _copy_rows(copied, old_start, old_col, start, col, True)
    return start, col


def inherit(old_start, old_col, old_hist, new_start, new_col):
    """History array for a new list, inheriting from the old one (width = old_hist.shape[1])."""
    new_hist = np.zeros((new_col.shape[0], old_hist.shape[1]))
    if old_hist.shape[0] and new_col.shape[0]:
        _inherit(old_start, old_col, old_hist, new_start, new_col, new_hist)
    return new_hist
