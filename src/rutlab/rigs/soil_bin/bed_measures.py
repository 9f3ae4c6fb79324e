"""What the bed preparation measures of a bed (``Bed.report``): the surface height the tire is
placed on, the bulk packing clear of the walls, the particles of each shape and their volumes."""

from __future__ import annotations

import numpy as np

from rutlab.dem.packing import BedPacking, bed_packing, solid_fraction_profile

WALL_MARGIN = 2.0
"""The bulk packing is measured this many mean diameters clear of the side and end walls."""


def surface_height(model, state, cell: float, margin: float, length: float, width: float) -> float:
    """Mean over grid cells (width ``cell``, ``margin`` away from the walls) of the highest
    sphere top in each cell, m."""
    x, y = state.sphere_position[:, 0], state.sphere_position[:, 1]
    top = state.sphere_position[:, 2] + model.sphere_radius
    inside = (x > margin) & (x < length - margin) & (np.abs(y) < 0.5 * width - margin)
    nx = max(1, int((length - 2 * margin) // cell))
    ny = max(1, int((width - 2 * margin) // cell))
    ix = np.minimum(((x[inside] - margin) / cell).astype(np.int64), nx - 1)
    iy = np.minimum(((y[inside] + 0.5 * width - margin) / cell).astype(np.int64), ny - 1)
    h = np.full(nx * ny, -np.inf)
    np.maximum.at(h, ix * ny + iy, top[inside])
    h = h[np.isfinite(h)]
    return float(h.mean()) if h.size else 0.0


def bulk_packing(model, state, length: float, width: float, diameter: float) -> BedPacking:
    """Bulk packing fraction and equivalent height of the bed (``rutlab.dem.packing.bed_packing``),
    measured ``WALL_MARGIN`` diameters clear of the side and end walls (fewer in a bin too
    small for that, but at least one diameter); a bed less than two diameters deep has no bulk
    layer, and its packing is the mean over its whole equivalent height."""
    margin = min(WALL_MARGIN * diameter, max(diameter, 0.25 * min(length, width)))
    box = (state.sphere_position, model.sphere_radius, 0.0, (margin, length - margin),
           (-0.5 * width + margin, 0.5 * width - margin), diameter)
    try:
        return bed_packing(*box)
    except ValueError:                  # a bed under 2 d deep has no bulk: its whole height
        return bed_packing(*box, clearance=0.0)


def shape_counts(model) -> dict[str, int]:
    """Number of particles of each template name."""
    names = np.array([t.name for t in model.templates])[model.body_template]
    kinds, counts = np.unique(names, return_counts=True)
    return {str(k): int(c) for k, c in zip(kinds, counts)}


def particle_volumes(model) -> np.ndarray:
    """Volume of every particle (its template's union volume), m^3."""
    return np.array([model.templates[k].volume for k in model.body_template])


def x_profile(model, state, width: float, height: float, diameter: float, slices) -> dict:
    """Profiles along x of a bed (the seam check of a tiled bed, issue 16 §1): for every slice
    (x0, x1) of ``slices``, the solid fraction of the union of the spheres in the box
    x0..x1, ``WALL_MARGIN`` diameters clear of the side walls, one diameter clear of the floor
    and of the surface ``height`` (``rutlab.dem.packing.solid_fraction_profile``, voxels of d/8),
    and the floor pressure: the normal force of the spheres on the floor wall whose centre lies
    in the slice over the slice's floor area (Pa).  Returns x (slice centres), packing, floor_pressure."""
    floor = next(k for k, w in enumerate(model.walls) if w.name == "floor")
    margin = WALL_MARGIN * diameter
    x_s = state.sphere_position[:, 0]
    rows = np.repeat(np.arange(model.sphere_count), np.diff(state.wall_start))
    on_floor = state.wall_col == floor
    centre, packing, pressure = [], [], []
    for x0, x1 in slices:
        _, phi, _ = solid_fraction_profile(state.sphere_position, model.sphere_radius,
                                           (x0, -0.5 * width + margin, diameter),
                                           (x1, 0.5 * width - margin, height - diameter), diameter / 8.0)
        inside = on_floor & (x_s[rows] >= x0) & (x_s[rows] < x1)
        centre.append(0.5 * (x0 + x1))
        packing.append(float(phi.mean()))
        pressure.append(float(state.wall_force[inside, 2].sum()) / ((x1 - x0) * width))
    return {"x": np.array(centre), "packing": np.array(packing), "floor_pressure": np.array(pressure)}
