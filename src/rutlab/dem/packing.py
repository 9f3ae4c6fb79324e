"""Solid fraction of a sphere packing: the profile over height, the bulk packing fraction away
from walls and free surface, and the equivalent (Gibbs) height of a bed.

Solid fraction by voxel sampling of the union of all member spheres (overlapping spheres of one
clump, or contact overlaps, are counted once).  A regular grid of points of spacing ``h`` fills
the measuring box; a point is solid when it lies inside at least one sphere.  The fraction of
solid points on the horizontal grid plane at height z_k is

    phi(z_k) = (1 / n_x n_y) sum_ij [ x_ijk in U ]                                   [-]

(the midpoint rule on the indicator of the union U; its error is O(h / d) at the sphere
surfaces and cancels largely over many spheres, as for the clump volumes of
``rutlab.dem.mass_properties``).

Bulk packing fraction and equivalent height (``bed_packing``).  A bed of bulk fraction phi_b
that held the same solid per unit floor area as the measured profile would be

    H = int_0^inf phi(z) dz / phi_b                                                  [m]

tall (the Gibbs dividing surface of the solid-void interface: the excess solid above H equals
the deficit below it).  phi_b is the mean of phi(z) over the bulk layer ``d <= z <= H - d``
(one diameter d clear of the floor and of the rough top, whose wall-like layering and surface
roughness lower the local fraction; verification.md §6.2 asks the measure away from walls).
The two equations are solved together by fixed-point iteration from the highest sphere top.
In the horizontal the caller gives the measuring box, already clear of the side walls
(``rutlab.rigs.soil_bin.bed_measures.bulk_packing``: 2 d).

This replaces "solid volume / (floor area x highest sphere top)", which mixes the bulk with the
roughness of the top layer and, in a small bin, with one extreme particle: a plate-compacted
bed with 5 % more solid below the trim height measured 0.413 against 0.440 for the loose bed
by that rule (issue 18).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

MAX_POINTS = 40_000_000
"""Largest voxel grid; the spacing grows beyond ``spacing`` to stay below it."""


@njit(cache=True)
def _mark_union(sphere_position, sphere_radius, lower, spacing, shape, solid):
    """Mark the grid points x = lower + (i + 1/2) h inside any sphere.

    sphere_position (n, 3) m, sphere_radius (n,) m, lower (3,) m, spacing h m, shape (3,) int;
    solid (n_x, n_y, n_z) bool, output, set to True where a point is inside a sphere."""
    for s in range(sphere_radius.shape[0]):
        r = sphere_radius[s]
        lo = np.empty(3, np.int64)
        hi = np.empty(3, np.int64)
        for a in range(3):
            lo[a] = max(0, int(math.ceil((sphere_position[s, a] - r - lower[a]) / spacing - 0.5)))
            hi[a] = min(shape[a] - 1, int(math.floor((sphere_position[s, a] + r - lower[a]) / spacing - 0.5)))
        r2 = r * r
        for i in range(lo[0], hi[0] + 1):
            dx = lower[0] + (i + 0.5) * spacing - sphere_position[s, 0]
            for j in range(lo[1], hi[1] + 1):
                dy = lower[1] + (j + 0.5) * spacing - sphere_position[s, 1]
                rest = r2 - dx * dx - dy * dy
                if rest < 0.0:
                    continue
                for k in range(lo[2], hi[2] + 1):
                    dz = lower[2] + (k + 0.5) * spacing - sphere_position[s, 2]
                    if dz * dz <= rest:
                        solid[i, j, k] = True


def solid_fraction_profile(sphere_position, sphere_radius, lower, upper, spacing: float):
    """Solid fraction phi(z) of the union of the spheres on horizontal planes of the box
    [lower, upper] (m), sampled on a grid of ``spacing`` (m; coarsened so that the grid has at
    most ``MAX_POINTS`` points).  Returns (z (n_z,) m, phi (n_z,) -, spacing used m)."""
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    size = upper - lower
    if np.any(size <= 0.0) or not spacing > 0.0:
        raise ValueError(f"empty measuring box {lower} .. {upper} or spacing {spacing}")
    spacing = max(float(spacing), float(np.prod(size) / MAX_POINTS) ** (1.0 / 3.0))
    shape = np.maximum(1, np.floor(size / spacing).astype(np.int64))
    lower = lower + 0.5 * (size - shape * spacing)          # the grid centred in the box
    solid = np.zeros(tuple(shape), dtype=np.bool_)
    _mark_union(np.ascontiguousarray(sphere_position, dtype=float), np.ascontiguousarray(sphere_radius, dtype=float),
                lower, spacing, shape, solid)
    z = lower[2] + (np.arange(shape[2]) + 0.5) * spacing
    return z, solid.mean(axis=(0, 1)), spacing


@dataclass(frozen=True)
class BedPacking:
    """Bulk packing fraction ``packing_fraction`` (-), equivalent height ``height`` (m, above
    the floor), the profile ``z`` (m) / ``phi`` (-) it came from, and the bulk layer
    ``bulk_lower`` .. ``bulk_upper`` (m) over which phi was averaged."""

    packing_fraction: float
    height: float
    z: np.ndarray
    phi: np.ndarray
    bulk_lower: float
    bulk_upper: float


def bed_packing(sphere_position, sphere_radius, floor: float, x_range, y_range, diameter: float,
                spacing: float | None = None, clearance: float | None = None,
                max_iterations: int = 50) -> BedPacking:
    """Bulk packing fraction and equivalent height of a bed on the floor z = ``floor`` (module
    docstring).  x_range, y_range: the horizontal extent of the measuring box (m, already clear
    of the walls); diameter: the mean particle diameter d (m); spacing: the voxel size (default
    d / 12); clearance: how far the bulk layer keeps from the floor and the top (default d;
    0 averages over the whole equivalent height)."""
    spacing = diameter / 12.0 if spacing is None else spacing
    clearance = diameter if clearance is None else clearance
    top = float((sphere_position[:, 2] + sphere_radius).max())
    z, phi, h = solid_fraction_profile(sphere_position, sphere_radius, (x_range[0], y_range[0], floor),
                                       (x_range[1], y_range[1], top), spacing)
    solid = float(phi.sum() * h)                            # int phi dz, m
    height = top - floor
    phi_b = 0.0
    for _ in range(max_iterations):
        bulk = (z - floor >= clearance) & (z - floor <= height - clearance)
        if not bulk.any():
            raise ValueError(f"bed too thin for a bulk layer: equivalent height {height:.4g} m, "
                             f"clearance {clearance:.4g} m from the floor and the top")
        phi_b = float(phi[bulk].mean())
        new = solid / phi_b
        if abs(new - height) < 0.01 * h:
            height = new
            break
        height = new
    return BedPacking(phi_b, height, z, phi, floor + clearance, floor + height - clearance)
