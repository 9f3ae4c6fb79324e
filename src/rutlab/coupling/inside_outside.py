"""Local search: closest point of a sphere centre on one quadrilateral FE segment, classified
point-to-facet (PTF), point-to-edge (PTE) or point-to-node (PTN).

The segment is the bilinear surface of its four nodes P0..P3 (counter-clockwise seen from
outside, so the right-hand normal points out of the body, ``rutlab.fem.mesh``)::

    x(u, v) = P0 + u a + v b + u v c,   a = P1 - P0,  b = P3 - P0,  c = P0 - P1 + P2 - P3,
    (u, v) in [0, 1]^2,   shape functions N = ((1-u)(1-v), u(1-v), u v, (1-u) v).

This is the inside-outside idea of Wang & Nakamachi (1997, IJNME 40:3665) and of the seed
paper's eqs. (1)-(10), derived for a possibly warped segment instead of copied (the printed
equations are garbled, e.g. eq. (1) crosses an edge with its own negative):

1. Facet: the stationary point of |x(u, v) - p|^2 by Newton's method on (u, v) (gradient
   g = (r.x_u, r.x_v), Hessian [[x_u.x_u, x_u.x_v + r.c], [., x_v.x_v]], r = x - p; Gauss-Newton
   when the Hessian is not positive definite).  If it lies strictly inside the unit square
   (margin ``INSIDE_TOL``) it is a PTF candidate with the surface normal n = x_u x x_v / |.|
   at the point and the signed distance d = (p - q).n (negative when the centre is behind the
   surface).  For a planar segment this is the paper's "all judgement values positive" test.
2. Edges: the four edges of a bilinear patch are straight, so the closest point on edge k
   (from node k to node k+1) is the clamped projection t = (p - P_k).e / |e|^2.  t strictly
   inside (0, 1) gives a PTE candidate, t at an end a PTN candidate; the normal is the line
   from the closest point to the centre, n = (p - q)/|p - q|, d = |p - q|.
3. The closest of the candidates wins.  An edge or node result with the centre on the outer
   side of the segment there ((p - q).n_surface(q) > 0) has d = |p - q| and the normal from q to
   the centre; with the centre behind the segment there it has d = -|p - q| and the normal from
   the centre to q, n = (q - p)/|q - p|: the way out of the body through its nearest border point
   (the centre of a sphere pressed more than its radius into a concave crease, where no facet
   region holds it).  Whether such a point is inside the body is for the caller to decide from
   all the segments around it (``rutlab.coupling.forces``, rule 0): from one segment alone the
   centre behind its border may as well lie outside the body beside a convex ridge.

Every result carries the (u, v) of the closest point, so the force goes to the nodes through the
same bilinear shape functions for all three types (for an edge they reduce to the linear
interpolation along the edge, for a node to 1 at that node): sum N_I = 1 and sum N_I x_I = q
exactly, so the nodal forces have the force and the moment of the contact force about q.
"""

from __future__ import annotations

import math

from numba import njit

FACET = 0
EDGE = 1
NODE = 2
NO_CONTACT = -1

INSIDE_TOL = 1e-9
"""Margin (in u, v and in the edge parameter t) inside which a closest point on the border is
treated as the edge or the node itself, so that a centre exactly above a shared edge or node
gives the same feature from every segment that holds it (de-duplicated by feature id).  The
change of distance this causes is second order in the margin (~1e-18 of the segment size)."""

NEWTON_ITERATIONS = 20

# corner (u, v) of node k and the (u, v) of the point at parameter t along edge k (node k -> k+1)
_CORNER_U = (0.0, 1.0, 1.0, 0.0)
_CORNER_V = (0.0, 0.0, 1.0, 1.0)


@njit(cache=True, inline="always")
def shape_functions(u, v):
    """Bilinear shape functions (N0, N1, N2, N3) at (u, v) in [0, 1]^2."""
    return (1.0 - u) * (1.0 - v), u * (1.0 - v), u * v, (1.0 - u) * v


@njit(cache=True, inline="always")
def _edge_uv(k, t):
    if k == 0:
        return t, 0.0
    if k == 1:
        return 1.0, t
    if k == 2:
        return 1.0 - t, 1.0
    return 0.0, 1.0 - t


@njit(cache=True, inline="always")
def _surface_normal(x, n0, n1, n2, n3, u, v):
    """Unit normal x_u x x_v of the bilinear surface at (u, v) (outward for CCW nodes)."""
    ax = x[n1, 0] - x[n0, 0]
    ay = x[n1, 1] - x[n0, 1]
    az = x[n1, 2] - x[n0, 2]
    bx = x[n3, 0] - x[n0, 0]
    by = x[n3, 1] - x[n0, 1]
    bz = x[n3, 2] - x[n0, 2]
    cx = x[n0, 0] - x[n1, 0] + x[n2, 0] - x[n3, 0]
    cy = x[n0, 1] - x[n1, 1] + x[n2, 1] - x[n3, 1]
    cz = x[n0, 2] - x[n1, 2] + x[n2, 2] - x[n3, 2]
    xux = ax + v * cx
    xuy = ay + v * cy
    xuz = az + v * cz
    xvx = bx + u * cx
    xvy = by + u * cy
    xvz = bz + u * cz
    nx = xuy * xvz - xuz * xvy
    ny = xuz * xvx - xux * xvz
    nz = xux * xvy - xuy * xvx
    s = math.sqrt(nx * nx + ny * ny + nz * nz)
    if s > 0.0:
        return nx / s, ny / s, nz / s
    return 0.0, 0.0, 0.0


@njit(cache=True, inline="always")
def closest_point(x, n0, n1, n2, n3, px, py, pz):
    """Closest point of p on the bilinear segment with nodes (n0, n1, n2, n3) of ``x`` (N, 3).

    Returns (kind, local, u, v, qx, qy, qz, nx, ny, nz, d):
    kind FACET / EDGE / NODE / NO_CONTACT; local = 0 (facet), the edge k (node k -> k+1) or the
    node k (0..3); (u, v) of the closest point q; unit contact normal n (from the surface to p);
    signed distance d of p from the surface along n (m; negative behind it, for a facet and for
    an edge or node alike).
    """
    p0x = x[n0, 0]
    p0y = x[n0, 1]
    p0z = x[n0, 2]
    ax = x[n1, 0] - p0x
    ay = x[n1, 1] - p0y
    az = x[n1, 2] - p0z
    bx = x[n3, 0] - p0x
    by = x[n3, 1] - p0y
    bz = x[n3, 2] - p0z
    cx = p0x - x[n1, 0] + x[n2, 0] - x[n3, 0]
    cy = p0y - x[n1, 1] + x[n2, 1] - x[n3, 1]
    cz = p0z - x[n1, 2] + x[n2, 2] - x[n3, 2]

    # 1. interior stationary point (Newton on u, v)
    u = 0.5
    v = 0.5
    inside = False
    for _ in range(NEWTON_ITERATIONS):
        xux = ax + v * cx
        xuy = ay + v * cy
        xuz = az + v * cz
        xvx = bx + u * cx
        xvy = by + u * cy
        xvz = bz + u * cz
        rx = p0x + u * ax + v * bx + u * v * cx - px
        ry = p0y + u * ay + v * by + u * v * cy - py
        rz = p0z + u * az + v * bz + u * v * cz - pz
        g0 = rx * xux + ry * xuy + rz * xuz
        g1 = rx * xvx + ry * xvy + rz * xvz
        h00 = xux * xux + xuy * xuy + xuz * xuz
        h11 = xvx * xvx + xvy * xvy + xvz * xvz
        guv = xux * xvx + xuy * xvy + xuz * xvz
        h01 = guv + rx * cx + ry * cy + rz * cz
        det = h00 * h11 - h01 * h01
        if not det > 1e-14 * h00 * h11:
            h01 = guv  # Gauss-Newton: J^T J is positive definite for a non-degenerate segment
            det = h00 * h11 - h01 * h01
            if not det > 0.0:
                break
        du = -(h11 * g0 - h01 * g1) / det
        dv = -(h00 * g1 - h01 * g0) / det
        u += du
        v += dv
        if u < -1.0 or u > 2.0 or v < -1.0 or v > 2.0:
            break  # no stationary point near the segment: the answer is on the border
        if du * du + dv * dv < 1e-26:
            inside = INSIDE_TOL < u < 1.0 - INSIDE_TOL and INSIDE_TOL < v < 1.0 - INSIDE_TOL
            break
    best = math.inf
    kind = NO_CONTACT
    local = 0
    bu = 0.0
    bv = 0.0
    qx = 0.0
    qy = 0.0
    qz = 0.0
    if inside:
        qx = p0x + u * ax + v * bx + u * v * cx
        qy = p0y + u * ay + v * by + u * v * cy
        qz = p0z + u * az + v * bz + u * v * cz
        dx = px - qx
        dy = py - qy
        dz = pz - qz
        best = dx * dx + dy * dy + dz * dz
        kind = FACET
        bu = u
        bv = v

    # 2. the four straight edges (and their end nodes)
    for k in range(4):
        if k == 0:
            i = n0
            j = n1
        elif k == 1:
            i = n1
            j = n2
        elif k == 2:
            i = n2
            j = n3
        else:
            i = n3
            j = n0
        ex = x[j, 0] - x[i, 0]
        ey = x[j, 1] - x[i, 1]
        ez = x[j, 2] - x[i, 2]
        e2 = ex * ex + ey * ey + ez * ez
        t = ((px - x[i, 0]) * ex + (py - x[i, 1]) * ey + (pz - x[i, 2]) * ez) / e2
        ekind = EDGE
        elocal = k
        if t <= INSIDE_TOL:
            t = 0.0
            ekind = NODE
        elif t >= 1.0 - INSIDE_TOL:
            t = 1.0
            ekind = NODE
            elocal = (k + 1) % 4
        if ekind == NODE:
            node = n0 if elocal == 0 else (n1 if elocal == 1 else (n2 if elocal == 2 else n3))
            ox = x[node, 0]
            oy = x[node, 1]
            oz = x[node, 2]
        else:
            ox = x[i, 0] + t * ex
            oy = x[i, 1] + t * ey
            oz = x[i, 2] + t * ez
        dx = px - ox
        dy = py - oy
        dz = pz - oz
        dd = dx * dx + dy * dy + dz * dz
        if dd < best:
            best = dd
            kind = ekind
            local = elocal
            if ekind == NODE:
                bu = _CORNER_U[elocal]
                bv = _CORNER_V[elocal]
            else:
                bu, bv = _edge_uv(k, t)
            qx = ox
            qy = oy
            qz = oz

    # 3. normal and signed distance; the side of an edge or node point from the segment's normal
    snx, sny, snz = _surface_normal(x, n0, n1, n2, n3, bu, bv)
    dx = px - qx
    dy = py - qy
    dz = pz - qz
    if kind == FACET:
        d = dx * snx + dy * sny + dz * snz
        return kind, local, bu, bv, qx, qy, qz, snx, sny, snz, d
    dist = math.sqrt(best)
    if not dist > 0.0:
        return NO_CONTACT, local, bu, bv, qx, qy, qz, 0.0, 0.0, 0.0, dist
    if dx * snx + dy * sny + dz * snz > 0.0:
        return kind, local, bu, bv, qx, qy, qz, dx / dist, dy / dist, dz / dist, dist
    return kind, local, bu, bv, qx, qy, qz, -dx / dist, -dy / dist, -dz / dist, -dist
