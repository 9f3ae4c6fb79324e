"""Periodic boundaries of the DEM domain, along any of the axes x, y, z.

A Model periodic along axis d (``Model.domain_period[d] = L_d > 0``, origin
``Model.domain_origin[d]``) identifies x_d with x_d + k L_d.  As in LAMMPS and LIGGGHTS:

* every vector between two spheres (the neighbour test, the contact normal, the contact point,
  the lever arms, the overlap checks) is taken in the **minimum image**:
  dx <- dx - L round(dx / L), so a pair touching across the boundary sees the same geometry as
  a pair inside (a clump's member spheres stay where its pose puts them, so a clump straddles
  the boundary without being cut);
* the neighbour grid spans one period with a whole number of cells and its stencil wraps
  (``rutlab.core.cell_grid``, ``rutlab.dem.neighbours``);
* clump centres are wrapped into [origin, origin + L) when the neighbour list is rebuilt
  (:func:`wrap_bodies`), so positions stay bounded over any travel.

The minimum image is unique while L exceeds twice the interaction range (2 r_max + skin): the
builder refuses a shorter period.  Walls must not cut a periodic axis: a plane's normal and a
cylinder's offset from its axis have no component along it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rutlab.core.errors import InputError

AXES = "xyz"


@njit(cache=True, inline="always")
def minimum_image(dx, dy, dz, period):
    """The minimum image of the vector (dx, dy, dz) in a domain of ``period`` (3,) m (0: that
    axis is not periodic)."""
    if period[0] > 0.0:
        dx -= period[0] * math.floor(dx / period[0] + 0.5)
    if period[1] > 0.0:
        dy -= period[1] * math.floor(dy / period[1] + 0.5)
    if period[2] > 0.0:
        dz -= period[2] * math.floor(dz / period[2] + 0.5)
    return dx, dy, dz


def wrap_bodies(model, state) -> bool:
    """Wrap the clump centres into [origin, origin + L) along the periodic axes and place their
    spheres again; True when a clump was moved."""
    period = np.asarray(model.domain_period, dtype=float)
    if not np.any(period > 0.0):
        return False
    moved = False
    origin = np.asarray(model.domain_origin, dtype=float)
    x = state.body_position
    for d in np.flatnonzero(period > 0.0):
        shift = np.floor((x[:, d] - origin[d]) / period[d])
        out = shift != 0.0
        if out.any():
            x[out, d] -= shift[out] * period[d]
            moved = True
    if moved:
        state.place_spheres(model)
    return moved


def check_domain(period, walls, interaction_range: float) -> None:
    """Refuse a period shorter than twice ``interaction_range`` and walls that cut a periodic
    axis (module docstring)."""
    from rutlab.dem.walls import PLANE

    for d in range(3):
        if period[d] <= 0.0:
            continue
        name = f"periodic.{AXES[d]}"
        if period[d] <= 2.0 * interaction_range:
            raise InputError(name, f"period {period[d]:.4g} m", f"a period longer than twice the interaction "
                             f"range 2 r_max + skin ({2.0 * interaction_range:.4g} m)")
        for w in walls:
            axis_part = abs(float(w.normal[d]))
            cuts = axis_part > 1e-12 if w.kind == PLANE else axis_part < 1.0 - 1e-12
            if cuts:
                what = "normal" if w.kind == PLANE else "axis"
                raise InputError(f"wall[{w.name!r}].{what}", w.normal.tolist(),
                                 f"a wall that does not cut the periodic axis {AXES[d]} (a plane's normal "
                                 f"perpendicular to it, a cylinder's axis along it)")
