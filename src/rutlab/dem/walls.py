"""Wall geometry: planes and finite cylinders (inside or outside), as one scalar function.

Every wall kind answers the same question for a sphere centre x: the signed gap g of x from the
wall surface and the unit normal n pointing from the wall into the domain, so that the overlap
of a sphere of radius r is delta = r - g and its contact point is c = x - g n (on the surface).
The contact law treats the wall as locally flat (R* = r, the usual ``wall/gran`` convention of
LIGGGHTS and LAMMPS); a cylinder's curvature enters only through the geometry.

PLANE             point p, unit normal n (into the domain):       g = (x - p).n
CYLINDER_INSIDE   axis point p, unit axis a, radius R, particles inside:
                  s = (x - p).a, rho = x - p - s a,               g = R - |rho|,  n = -rho/|rho|
CYLINDER_OUTSIDE  the same, particles outside:                    g = |rho| - R,  n = +rho/|rho|

A cylinder acts only while the centre's axial coordinate s lies in its extent [s0, s1] (open
ends; a lifted cylinder releases the particles below its lower end).  Walls move with a
velocity (translation) and cylinders also with a radial velocity dR/dt (a servo-controlled
membrane-like wall); the surface velocity at the contact point is v + dR/dt rho/|rho|.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PLANE = 0
CYLINDER_INSIDE = 1
CYLINDER_OUTSIDE = 2
KINDS = {"plane": PLANE, "cylinder_inside": CYLINDER_INSIDE, "cylinder_outside": CYLINDER_OUTSIDE}


@njit(cache=True, inline="always")
def wall_gap(w, kind, point, axis, radius, extent, x, y, z, margin):
    """(active, g, nx, ny, nz) of point (x, y, z) against wall w.

    The wall geometry arrays (``State.wall_geometry``): kind (nw,), point (nw,3),
    normal_or_axis (nw,3), radius (nw,), extent (nw,2) (passed flat: Numba's parallel loops take
    no nested tuples).  ``margin`` widens a cylinder's axial extent (the neighbour list uses the
    skin).  ``active`` is False outside a cylinder's extent (and on its axis, where the normal is
    undefined).
    """
    px = x - point[w, 0]
    py = y - point[w, 1]
    pz = z - point[w, 2]
    ax = axis[w, 0]
    ay = axis[w, 1]
    az = axis[w, 2]
    if kind[w] == PLANE:
        return True, px * ax + py * ay + pz * az, ax, ay, az
    s = px * ax + py * ay + pz * az
    if s < extent[w, 0] - margin or s > extent[w, 1] + margin:
        return False, math.inf, 0.0, 0.0, 0.0
    rx = px - s * ax
    ry = py - s * ay
    rz = pz - s * az
    rho = math.sqrt(rx * rx + ry * ry + rz * rz)
    if rho == 0.0:
        return False, math.inf, 0.0, 0.0, 0.0
    if kind[w] == CYLINDER_INSIDE:
        return True, radius[w] - rho, -rx / rho, -ry / rho, -rz / rho
    return True, rho - radius[w], rx / rho, ry / rho, rz / rho


@njit(cache=True, inline="always")
def surface_velocity(w, kind, velocity, radial_velocity, nx, ny, nz):
    """Velocity of wall w's surface at a contact with normal n (translation + radial motion)."""
    vx = velocity[w, 0]
    vy = velocity[w, 1]
    vz = velocity[w, 2]
    if kind[w] == CYLINDER_INSIDE:
        # rho/|rho| = -n
        vx -= radial_velocity[w] * nx
        vy -= radial_velocity[w] * ny
        vz -= radial_velocity[w] * nz
    elif kind[w] == CYLINDER_OUTSIDE:
        vx += radial_velocity[w] * nx
        vy += radial_velocity[w] * ny
        vz += radial_velocity[w] * nz
    return vx, vy, vz


@njit(cache=True)
def gaps(kind, point, axis, radius, extent, w, position):
    """Gap (n,) of every sphere centre from wall w (+inf where the wall is not active)."""
    out = np.empty(position.shape[0])
    for i in range(position.shape[0]):
        active, g, _, _, _ = wall_gap(w, kind, point, axis, radius, extent, position[i, 0], position[i, 1],
                                      position[i, 2], 0.0)
        out[i] = g if active else math.inf
    return out
