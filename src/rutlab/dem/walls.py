"""Wall geometry: planes and finite open cylinders (thin tubes), as one scalar function.

Every wall kind answers the same question for a sphere centre x: the gap g of x from the
nearest point of the wall and the unit normal n pointing from that point towards x, so that the
overlap of a sphere of radius r is delta = r - g and its contact point is c = x - g n (on the
wall).  The contact law treats the wall as locally flat (R* = r, the usual ``wall/gran``
convention of LIGGGHTS and LAMMPS); a cylinder's curvature enters only through the geometry.

PLANE      point p, unit normal n (into the domain):     g = (x - p).n  (a half-space: a
           centre behind the plane has g < 0 and is pushed back out)
CYLINDER   axis point p, unit axis a, radius R, extent [s0, s1] of the axial coordinate
           s = (x - p).a; rho = x - p - s a, e_rho = rho/|rho|.  A thin tube with two faces:
           s0 <= s <= s1:  g = | |rho| - R |,  n = sign(|rho| - R) e_rho  (the face on the
                           centre's side);
           beyond an end s_e (s0 or s1): the nearest point of the tube is on its rim circle,
                           d = (s - s_e) a + (|rho| - R) e_rho,  g = |d|,  n = d / g.
           The rim makes the contact continuous where a particle passes the open end of a
           lifted cylinder: a cut-off at s0 (the wall acting only on centres inside the
           extent) switches a sphere under the lower edge from no contact to an overlap of up
           to its whole radius in one step, and such a kick threw a cube clump at 10 m/s in a
           lifting-cylinder test.  CYLINDER_INSIDE and CYLINDER_OUTSIDE share this geometry;
           the kind records on which side the particles start (checked when the State is
           built).

Walls move with a velocity (translation) and cylinders also with a radial velocity dR/dt (a
servo-controlled membrane-like wall); the surface velocity at the contact point is
v + dR/dt e_rho.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PLANE = 0
CYLINDER_INSIDE = 1
CYLINDER_OUTSIDE = 2


@njit(cache=True, inline="always")
def _radial(w, point, axis, x, y, z):
    """Axial coordinate s of (x, y, z) along cylinder w's axis, its radial vector (rx, ry, rz)
    and the length rho of that vector."""
    px = x - point[w, 0]
    py = y - point[w, 1]
    pz = z - point[w, 2]
    s = px * axis[w, 0] + py * axis[w, 1] + pz * axis[w, 2]
    rx = px - s * axis[w, 0]
    ry = py - s * axis[w, 1]
    rz = pz - s * axis[w, 2]
    return s, rx, ry, rz, math.sqrt(rx * rx + ry * ry + rz * rz)


@njit(cache=True, inline="always")
def wall_gap(w, walls, x, y, z):
    """(active, g, nx, ny, nz) of point (x, y, z) against wall w (module docstring).

    ``walls``: a :class:`rutlab.dem.records.Walls` record (its geometry fields ``wall_kind``,
    ``wall_point``, ``wall_normal`` (the axis of a cylinder), ``wall_radius``, ``wall_extent``
    are used).  ``active`` is False only on a cylinder's axis, where the normal is undefined
    (such a centre is R away from the tube); a centre on the tube itself (g = 0) gets the normal
    towards the particles' side of the kind.
    """
    kind = walls.wall_kind
    point = walls.wall_point
    axis = walls.wall_normal
    ax = axis[w, 0]
    ay = axis[w, 1]
    az = axis[w, 2]
    if kind[w] == PLANE:
        return True, (x - point[w, 0]) * ax + (y - point[w, 1]) * ay + (z - point[w, 2]) * az, ax, ay, az
    s, rx, ry, rz, rho = _radial(w, point, axis, x, y, z)
    if rho == 0.0:
        return False, math.inf, 0.0, 0.0, 0.0
    dr = rho - walls.wall_radius[w]
    extent = walls.wall_extent
    if s < extent[w, 0]:
        ds = s - extent[w, 0]
    elif s > extent[w, 1]:
        ds = s - extent[w, 1]
    else:
        ds = 0.0
    g = math.sqrt(ds * ds + dr * dr)
    if g == 0.0:
        # on the tube: the normal points to the particles' side
        c = -1.0 / rho if kind[w] == CYLINDER_INSIDE else 1.0 / rho
        return True, 0.0, c * rx, c * ry, c * rz
    cr = dr / (g * rho)
    ca = ds / g
    return True, g, cr * rx + ca * ax, cr * ry + ca * ay, cr * rz + ca * az


@njit(cache=True, inline="always")
def surface_velocity(w, walls, x, y, z):
    """Velocity of wall w's surface at the contact of a sphere centred at (x, y, z):
    translation plus, on a cylinder, the radial motion dR/dt e_rho (``walls`` a
    :class:`rutlab.dem.records.Walls` record)."""
    velocity = walls.wall_velocity
    radial_velocity = walls.wall_radial_velocity
    vx = velocity[w, 0]
    vy = velocity[w, 1]
    vz = velocity[w, 2]
    if walls.wall_kind[w] == PLANE or radial_velocity[w] == 0.0:
        return vx, vy, vz
    _, rx, ry, rz, rho = _radial(w, walls.wall_point, walls.wall_normal, x, y, z)
    c = radial_velocity[w] / rho
    return vx + c * rx, vy + c * ry, vz + c * rz


@njit(cache=True)
def gaps(walls, w, position):
    """Gap (n,) of every sphere centre from wall w (+inf where the wall is not active)."""
    out = np.empty(position.shape[0])
    for i in range(position.shape[0]):
        active, g, _, _, _ = wall_gap(w, walls, position[i, 0], position[i, 1], position[i, 2])
        out[i] = g if active else math.inf
    return out


@njit(cache=True)
def radial_side(walls, w, position):
    """Side (n,) of every sphere centre of cylinder w within its extent: -1 inside the tube,
    +1 outside, 0 on it or beyond the extent."""
    out = np.zeros(position.shape[0], np.int64)
    extent = walls.wall_extent
    radius = walls.wall_radius
    for i in range(position.shape[0]):
        s, _, _, _, rho = _radial(w, walls.wall_point, walls.wall_normal, position[i, 0], position[i, 1],
                                  position[i, 2])
        if s < extent[w, 0] or s > extent[w, 1]:
            continue
        out[i] = -1 if rho < radius[w] else (1 if rho > radius[w] else 0)
    return out
