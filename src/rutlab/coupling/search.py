"""Global search: which spheres may touch which FE segments, with a Verlet skin.

1. Dynamic contact domain (Guo et al. 2022, CPM, doi 10.1007/s40571-022-00479-5): the box
   around the current surface nodes, widened by ``margin`` = largest sphere radius + coupling
   skin + DEM skin.  Only spheres whose centre lies in it ("domain spheres") are searched.
2. Virtual bounding spheres of the segments: centre = mean of the four nodes, radius = largest
   node distance from it.  A bilinear segment lies inside its bounding sphere (each of its
   points is a convex combination of the nodes).
3. A uniform grid over the domain with cells of size r_max + R_max + skin, segments binned by
   their bounding-sphere centre; a sphere looks in the 27 cells around its own and keeps the
   segments with |x_s - c_j| < r_s + R_j + skin (CSR list per domain sphere, filled in a fixed
   stencil order, so it does not depend on the thread count).

Validity (no contact can be missed before the next build):
* domain spheres and segments: every surface point moves at most as far as the farthest node,
  so the list stays complete while (largest domain-sphere displacement) + (largest surface
  node displacement) < skin;
* spheres outside the domain: the coupled driver rebuilds this list whenever the DEM rebuilds
  its own (DEM criterion: no sphere has moved more than half the DEM skin since the DEM build),
  so since this build a sphere has moved less than one DEM skin, and it started at least
  r_max + skin + DEM skin from the surface box.

Cost: the domain selection is one pass over the sphere positions at each build only (builds
are rare); the per-step check and the candidate list scale with the spheres near the surface.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from rutlab.core.cell_grid import cell_grid


@njit(cache=True)
def segment_bounds(x, segment_nodes, centre, radius):
    """Bounding sphere of every segment: centre (f, 3) = node mean, radius (f,) = max distance."""
    for f in range(segment_nodes.shape[0]):
        for d in range(3):
            centre[f, d] = 0.25 * (x[segment_nodes[f, 0], d] + x[segment_nodes[f, 1], d]
                                   + x[segment_nodes[f, 2], d] + x[segment_nodes[f, 3], d])
        r2 = 0.0
        for k in range(4):
            n = segment_nodes[f, k]
            dx = x[n, 0] - centre[f, 0]
            dy = x[n, 1] - centre[f, 1]
            dz = x[n, 2] - centre[f, 2]
            r2 = max(r2, dx * dx + dy * dy + dz * dz)
        radius[f] = np.sqrt(r2)


@njit(cache=True)
def select_domain(position, lo, hi):
    """Indices (ascending) of the spheres whose centre lies in the box [lo, hi]."""
    n = position.shape[0]
    inside = np.zeros(n, np.bool_)
    count = 0
    for i in range(n):
        ok = True
        for d in range(3):
            v = position[i, d]
            if v < lo[d] or v > hi[d]:
                ok = False
        inside[i] = ok
        if ok:
            count += 1
    out = np.empty(count, np.int64)
    k = 0
    for i in range(n):
        if inside[i]:
            out[k] = i
            k += 1
    return out


@njit(cache=True, parallel=True)
def candidate_pairs(position, radius, domain, seg_centre, seg_radius, skin, grid, row_count, out, fill):
    """Count (``fill`` False) or fill the candidate segments of every domain sphere.

    grid : the :class:`rutlab.core.cell_grid.CellGrid` of the segment centres; ``row_count``
    (nd + 1,) holds the counts at index s + 1 after counting and the CSR start on filling.
    """
    lo = grid.lo
    dims = grid.dims
    cell_start = grid.cell_start
    cell_items = grid.cell_items
    inv = 1.0 / grid.cell
    for s in prange(domain.shape[0]):
        i = domain[s]
        px = position[i, 0]
        py = position[i, 1]
        pz = position[i, 2]
        cx = min(max(int((px - lo[0]) * inv), 0), dims[0] - 1)
        cy = min(max(int((py - lo[1]) * inv), 0), dims[1] - 1)
        cz = min(max(int((pz - lo[2]) * inv), 0), dims[2] - 1)
        k = row_count[s] if fill else 0
        for gz in range(max(cz - 1, 0), min(cz + 2, dims[2])):
            for gy in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                for gx in range(max(cx - 1, 0), min(cx + 2, dims[0])):
                    c = (gz * dims[1] + gy) * dims[0] + gx
                    for m in range(cell_start[c], cell_start[c + 1]):
                        f = cell_items[m]
                        dx = px - seg_centre[f, 0]
                        dy = py - seg_centre[f, 1]
                        dz = pz - seg_centre[f, 2]
                        reach = radius[i] + seg_radius[f] + skin
                        if dx * dx + dy * dy + dz * dz < reach * reach:
                            if fill:
                                out[k] = f
                            k += 1
        if not fill:
            row_count[s + 1] = k


@njit(cache=True)
def largest_displacement(position, reference, index):
    """max_k |position[index[k]] - reference[k]| (m)."""
    best = 0.0
    for k in range(index.shape[0]):
        i = index[k]
        dx = position[i, 0] - reference[k, 0]
        dy = position[i, 1] - reference[k, 1]
        dz = position[i, 2] - reference[k, 2]
        best = max(best, dx * dx + dy * dy + dz * dz)
    return np.sqrt(best)


def build_candidates(sphere_position, sphere_radius, node_position, topology, skin, margin):
    """Domain spheres and their candidate segments at the current positions.

    Returns (domain (nd,), cand_start (nd + 1,), cand_segment (nc,)).
    """
    seg = topology.segment_nodes
    centre = np.empty((seg.shape[0], 3))
    rad = np.empty(seg.shape[0])
    segment_bounds(node_position, seg, centre, rad)
    surf = node_position[topology.node_ids]
    lo = surf.min(axis=0) - margin
    hi = surf.max(axis=0) + margin
    domain = select_domain(sphere_position, lo, hi)
    start = np.zeros(domain.shape[0] + 1, np.int64)
    if domain.shape[0] == 0:
        return domain, start, np.zeros(0, np.int64)
    r_max = float(sphere_radius[domain].max())
    cell = r_max + float(rad.max()) + skin
    grid = cell_grid(centre, lo, hi, cell, 8 * seg.shape[0] + 64, np.zeros(3))
    candidate_pairs(sphere_position, sphere_radius, domain, centre, rad, skin, grid, start,
                    np.zeros(0, np.int64), False)
    np.cumsum(start, out=start)
    out = np.empty(int(start[-1]), np.int64)
    candidate_pairs(sphere_position, sphere_radius, domain, centre, rad, skin, grid, start, out, True)
    return domain, start, out
