"""Contact force kernels: sphere-sphere pairs, sphere-wall contacts, gather onto clumps.

Stages (each a Numba kernel, all deterministic and independent of the thread count):
1. ``pair_forces``: for every listed pair (i, j) of spheres of different clumps, the force on i
   under the pair's contact law (``rutlab.contact.laws.pair.pair_response``: Hertz-Mindlin or
   linear, per material pair) from the relative velocity of the contact point with lever arms
   from each *clump's* centre of mass; history updated in place.
2. ``wall_forces``: the same for listed sphere-wall contacts (planes and cylinders,
   ``rutlab.dem.walls``; R* = r, m* = clump mass).
3. ``gather``: per clump, in a fixed order, the sum of its spheres' pair forces, wall forces,
   torques about the clump centre of mass, and gravity.  The pairs of row i (sphere i first) are
   summed by ``pair_forces`` itself, which owns the row, into ``pair_row_sum[i]`` (force on i and
   torque about its centre); the gather adds the reverse entries (sphere i second: minus the
   stored force) and the walls.  Wall reactions are summed per fixed block of clumps and then
   over blocks, so they too are independent of the thread count.

Frozen clumps (``rutlab.dem.active``): the kernels loop over the live rows, the active spheres
and the active clumps only, and skip pairs of two frozen spheres (their history and force
kept); frozen clumps get no gather (their force and torque stay as frozen: zero).

Geometry (x_i - x_j in the minimum image of a periodic domain, ``rutlab.dem.periodic``):
n = (x_i - x_j)/|x_i - x_j| (j -> i), overlap delta = r_i + r_j - |x_i - x_j|,
contact point c = x_j + (r_j - delta/2) n (middle of the overlap).  Wall: gap g and normal n
(into the domain) from ``rutlab.dem.walls.wall_gap``, delta = r - g, contact point c = x - g n
(on the wall surface), wall surface velocity from ``surface_velocity``.
Effective mass m* uses the clump masses (the usual choice for multi-sphere DEM; the exact
eccentric effective mass differs for off-centre impacts, see verification.md 2.1).
"""

from __future__ import annotations

import math

from numba import njit, prange

from rutlab.contact.effective import reduced
from rutlab.contact.laws.hertz_mindlin import epsd2_rolling
from rutlab.contact.laws.pair import pair_response
from rutlab.core.threads import FASTMATH
from rutlab.dem.periodic import minimum_image
from rutlab.dem.walls import surface_velocity, wall_gap

GATHER_BLOCK = 256
"""Clumps per block in the wall-reaction reduction (fixed, so results do not depend on threads);
small enough that the threads' equal shares of the blocks hold equal numbers of clumps (5,000
clumps: 20 blocks, 10 per thread)."""


@njit(cache=True, inline="always")
def _separate(k, hist, roll, force, rolling):
    """A listed contact that is not touching: no force, history forgotten."""
    for d in range(3):
        hist[k, d] = 0.0
        force[k, d] = 0.0
        if rolling:
            roll[k, d] = 0.0


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def pair_forces(spheres, bodies, pairs, contacts, dt, rolling):
    """Contact forces of all listed sphere pairs.

    Records (``rutlab.dem.records``, ``rutlab.contact.materials.PairCoefficients``): spheres
    ``Spheres``, bodies ``Bodies``, pairs the (nm, nm) pair coefficients, contacts
    ``PairContacts``: its history (p,3) m and rolling torque on i (p,3) N m (when ``rolling``)
    are advanced, its force (p,3), the force on sphere i (N), written, and its ``pair_row_sum``
    (ns, 6) receives, for every live row i that is not empty, the sum over the row of the force
    on sphere i and of its torque about the sphere centre, (c - x_i) x F + M_r =
    -(r_i - delta/2) n x F + M_r (the rows of an empty row are zeroed at each neighbour rebuild).
    ``dt`` is the history increment time (0 for an evaluation that must not advance the history).
    """
    xs = spheres.sphere_position
    rad = spheres.sphere_radius
    sbody = spheres.sphere_body
    smat = spheres.sphere_material
    xb = bodies.body_position
    vb = bodies.body_velocity
    wb = bodies.body_angular_velocity
    mb = bodies.body_mass
    law = pairs.contact_law
    e_star = pairs.e_star
    g_star = pairs.g_star
    k_n = pairs.normal_stiffness
    k_t = pairs.tangential_stiffness
    damping = pairs.damping
    friction = pairs.friction
    rolling_friction = pairs.rolling_friction
    start = contacts.pair_start
    col = contacts.pair_col
    hist = contacts.pair_history
    roll = contacts.pair_rolling
    force = contacts.pair_force
    row_sum = contacts.pair_row_sum
    period = spheres.domain_period
    periodic = period[0] > 0.0 or period[1] > 0.0 or period[2] > 0.0
    act = spheres.sphere_active
    live = spheres.sphere_live_list
    for m in prange(live.shape[0]):
        i = live[m]               # rows holding an active sphere (rutlab.dem.active)
        xi = xs[i, 0]
        yi = xs[i, 1]
        zi = xs[i, 2]
        ri = rad[i]
        bi = sbody[i]
        mi = smat[i]
        act_i = act[i]
        sfx = 0.0
        sfy = 0.0
        sfz = 0.0
        stx = 0.0
        sty = 0.0
        stz = 0.0
        for k in range(start[i], start[i + 1]):
            j = col[k]
            if not act_i and not act[j]:
                continue          # two frozen spheres: history and force kept
            dx = xi - xs[j, 0]
            dy = yi - xs[j, 1]
            dz = zi - xs[j, 2]
            # the image of j next to i: x_j + (sx, sy, sz) (0 unless periodic)
            sx = 0.0
            sy = 0.0
            sz = 0.0
            if periodic:
                ex, ey, ez = minimum_image(dx, dy, dz, period)
                sx = dx - ex
                sy = dy - ey
                sz = dz - ez
                dx = ex
                dy = ey
                dz = ez
            rj = rad[j]
            rsum = ri + rj
            d2 = dx * dx + dy * dy + dz * dz
            if d2 >= rsum * rsum:
                _separate(k, hist, roll, force, rolling)
                continue
            dist = math.sqrt(d2)
            inv = 1.0 / dist
            nx = dx * inv
            ny = dy * inv
            nz = dz * inv
            delta = rsum - dist
            arm_j = rj - 0.5 * delta
            cx = xs[j, 0] + sx + arm_j * nx
            cy = xs[j, 1] + sy + arm_j * ny
            cz = xs[j, 2] + sz + arm_j * nz
            bj = sbody[j]
            # contact-point velocity of i relative to j, lever arms from the clump centres
            aix = cx - xb[bi, 0]
            aiy = cy - xb[bi, 1]
            aiz = cz - xb[bi, 2]
            ajx = cx - (xb[bj, 0] + sx)
            ajy = cy - (xb[bj, 1] + sy)
            ajz = cz - (xb[bj, 2] + sz)
            wix = wb[bi, 0]
            wiy = wb[bi, 1]
            wiz = wb[bi, 2]
            wjx = wb[bj, 0]
            wjy = wb[bj, 1]
            wjz = wb[bj, 2]
            vx = (vb[bi, 0] + wiy * aiz - wiz * aiy) - (vb[bj, 0] + wjy * ajz - wjz * ajy)
            vy = (vb[bi, 1] + wiz * aix - wix * aiz) - (vb[bj, 1] + wjz * ajx - wjx * ajz)
            vz = (vb[bi, 2] + wix * aiy - wiy * aix) - (vb[bj, 2] + wjx * ajy - wjy * ajx)
            mj = smat[j]
            m_star = reduced(mb[bi], mb[bj])
            r_star = reduced(ri, rj)
            spin_n = nx * (wix + wjx) + ny * (wiy + wjy) + nz * (wiz + wjz)
            fx, fy, fz, hx, hy, hz, fn, s_t = pair_response(
                law[mi, mj], delta, nx, ny, nz, vx, vy, vz, spin_n, hist[k, 0], hist[k, 1], hist[k, 2],
                e_star[mi, mj], g_star[mi, mj], k_n[mi, mj], k_t[mi, mj], r_star, m_star, damping[mi, mj],
                friction[mi, mj], dt)
            hist[k, 0] = hx
            hist[k, 1] = hy
            hist[k, 2] = hz
            force[k, 0] = fx
            force[k, 1] = fy
            force[k, 2] = fz
            arm_i = ri - 0.5 * delta
            sfx += fx
            sfy += fy
            sfz += fz
            stx -= arm_i * (ny * fz - nz * fy)
            sty -= arm_i * (nz * fx - nx * fz)
            stz -= arm_i * (nx * fy - ny * fx)
            if rolling:
                mx, my, mz = epsd2_rolling(roll[k, 0], roll[k, 1], roll[k, 2], wix - wjx,
                                           wiy - wjy, wiz - wjz, nx, ny, nz, s_t, fn, r_star,
                                           rolling_friction[mi, mj], dt)
                roll[k, 0] = mx
                roll[k, 1] = my
                roll[k, 2] = mz
                stx += mx
                sty += my
                stz += mz
        if start[i + 1] > start[i]:   # an empty row's sum stays the zero of the rebuild
            row_sum[i, 0] = sfx
            row_sum[i, 1] = sfy
            row_sum[i, 2] = sfz
            row_sum[i, 3] = stx
            row_sum[i, 4] = sty
            row_sum[i, 5] = stz


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def wall_forces(spheres, bodies, pairs, walls, contacts, dt, rolling):
    """Contact forces of all listed sphere-wall contacts.

    walls : ``rutlab.dem.records.Walls`` (geometry as in :func:`rutlab.dem.walls.wall_gap`,
    motion, material); contacts : ``WallContacts`` (its force (p,3) is the force on the sphere).
    Other arguments as in :func:`pair_forces`.
    """
    xs = spheres.sphere_position
    rad = spheres.sphere_radius
    sbody = spheres.sphere_body
    smat = spheres.sphere_material
    xb = bodies.body_position
    vb = bodies.body_velocity
    wb = bodies.body_angular_velocity
    mb = bodies.body_mass
    law = pairs.contact_law
    e_star = pairs.e_star
    g_star = pairs.g_star
    k_n = pairs.normal_stiffness
    k_t = pairs.tangential_stiffness
    damping = pairs.damping
    friction = pairs.friction
    rolling_friction = pairs.rolling_friction
    wm = walls.wall_material
    start = contacts.wall_start
    col = contacts.wall_col
    hist = contacts.wall_history
    roll = contacts.wall_rolling
    force = contacts.wall_force
    act = spheres.sphere_active_list
    for m in prange(act.shape[0]):
        i = act[m]                # frozen spheres: history and force kept
        ri = rad[i]
        bi = sbody[i]
        mi = smat[i]
        for k in range(start[i], start[i + 1]):
            w = col[k]
            active, gap, nx, ny, nz = wall_gap(w, walls, xs[i, 0], xs[i, 1], xs[i, 2])
            delta = ri - gap
            if not active or delta <= 0.0 or gap <= -ri:
                _separate(k, hist, roll, force, rolling)
                continue
            aix = xs[i, 0] - gap * nx - xb[bi, 0]
            aiy = xs[i, 1] - gap * ny - xb[bi, 1]
            aiz = xs[i, 2] - gap * nz - xb[bi, 2]
            wix = wb[bi, 0]
            wiy = wb[bi, 1]
            wiz = wb[bi, 2]
            svx, svy, svz = surface_velocity(w, walls, xs[i, 0], xs[i, 1], xs[i, 2])
            vx = vb[bi, 0] + wiy * aiz - wiz * aiy - svx
            vy = vb[bi, 1] + wiz * aix - wix * aiz - svy
            vz = vb[bi, 2] + wix * aiy - wiy * aix - svz
            mw = wm[w]
            fx, fy, fz, hx, hy, hz, fn, s_t = pair_response(
                law[mi, mw], delta, nx, ny, nz, vx, vy, vz, nx * wix + ny * wiy + nz * wiz,
                hist[k, 0], hist[k, 1], hist[k, 2], e_star[mi, mw], g_star[mi, mw], k_n[mi, mw],
                k_t[mi, mw], ri, mb[bi], damping[mi, mw], friction[mi, mw], dt)
            hist[k, 0] = hx
            hist[k, 1] = hy
            hist[k, 2] = hz
            force[k, 0] = fx
            force[k, 1] = fy
            force[k, 2] = fz
            if rolling:
                mx, my, mz = epsd2_rolling(roll[k, 0], roll[k, 1], roll[k, 2], wix, wiy, wiz,
                                           nx, ny, nz, s_t, fn, ri, rolling_friction[mi, mw], dt)
                roll[k, 0] = mx
                roll[k, 1] = my
                roll[k, 2] = mz


@njit(cache=True, inline="always")
def _sphere_sum(s, xs, rad, period, periodic, pairs, wall_contacts, walls, rolling):
    """Force and torque (about the sphere centre) on sphere s from all its contacts: its row's
    sum (``pair_forces``), the reverse entries and the walls."""
    rstart = pairs.pair_rstart
    rk = pairs.pair_rk
    ri = pairs.pair_ri
    pforce = pairs.pair_force
    proll = pairs.pair_rolling
    row_sum = pairs.pair_row_sum
    wstart = wall_contacts.wall_start
    wcol = wall_contacts.wall_col
    wforce = wall_contacts.wall_force
    wroll = wall_contacts.wall_rolling
    fx = row_sum[s, 0]
    fy = row_sum[s, 1]
    fz = row_sum[s, 2]
    tx = row_sum[s, 3]
    ty = row_sum[s, 4]
    tz = row_sum[s, 5]
    x = xs[s, 0]
    y = xs[s, 1]
    z = xs[s, 2]
    r = rad[s]
    # pairs where s is the second sphere: force -F (F on the first sphere o), torque about the
    # centre of s (c - x_s) x (-F) = -(r_s - delta/2) n x F = h d x F, d = x_s - x_o = -|d| n,
    # h = (r_s - delta/2) / |d|
    for q in range(rstart[s], rstart[s + 1]):
        k = rk[q]
        gx = pforce[k, 0]
        gy = pforce[k, 1]
        gz = pforce[k, 2]
        if gx == 0.0 and gy == 0.0 and gz == 0.0:
            continue
        o = ri[q]
        dx = x - xs[o, 0]
        dy = y - xs[o, 1]
        dz = z - xs[o, 2]
        if periodic:
            dx, dy, dz = minimum_image(dx, dy, dz, period)
        dist = math.sqrt(dx * dx + dy * dy + dz * dz)
        h = 0.5 * (r - rad[o] + dist) / dist
        fx -= gx
        fy -= gy
        fz -= gz
        tx += h * (dy * gz - dz * gy)
        ty += h * (dz * gx - dx * gz)
        tz += h * (dx * gy - dy * gx)
        if rolling:
            tx -= proll[k, 0]
            ty -= proll[k, 1]
            tz -= proll[k, 2]
    for k in range(wstart[s], wstart[s + 1]):
        gx = wforce[k, 0]
        gy = wforce[k, 1]
        gz = wforce[k, 2]
        if gx == 0.0 and gy == 0.0 and gz == 0.0:
            continue
        w = wcol[k]
        # lever arm to the contact point on the wall: (c - x_s) = -g n
        _, g, nx, ny, nz = wall_gap(w, walls, x, y, z)
        fx += gx
        fy += gy
        fz += gz
        tx -= g * (ny * gz - nz * gy)
        ty -= g * (nz * gx - nx * gz)
        tz -= g * (nx * gy - ny * gx)
        if rolling:
            tx += wroll[k, 0]
            ty += wroll[k, 1]
            tz += wroll[k, 2]
    return fx, fy, fz, tx, ty, tz


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def gather(spheres, clumps, gravity, pairs, wall_contacts, walls, rolling, wall_reaction_blocks):
    """Clump force (contacts + m g) and torque about the clump centre of mass, written to
    ``clumps.body_force`` and ``clumps.body_torque``.

    Records of ``rutlab.dem.records``: spheres ``Spheres``, clumps ``Clumps``, pairs
    ``PairContacts``, wall_contacts ``WallContacts``, walls ``Walls``.
    ``wall_reaction_blocks`` (nblock, nw, 3) receives, per block of ``GATHER_BLOCK`` consecutive
    entries of the active clumps' list (all clumps when all are active), the force the spheres
    exert on each wall; blocks past the list's end are zero.  Frozen clumps are not visited.
    """
    xs = spheres.sphere_position
    rad = spheres.sphere_radius
    period = spheres.domain_period
    periodic = period[0] > 0.0 or period[1] > 0.0 or period[2] > 0.0
    body_sphere_start = clumps.body_sphere_start
    active = clumps.body_active_list
    xb = clumps.body_position
    mb = clumps.body_mass
    body_force = clumps.body_force
    body_torque = clumps.body_torque
    wstart = wall_contacts.wall_start
    wcol = wall_contacts.wall_col
    wforce = wall_contacts.wall_force
    na = active.shape[0]
    nw = wall_reaction_blocks.shape[1]
    used = min(wall_reaction_blocks.shape[0], (na + GATHER_BLOCK - 1) // GATHER_BLOCK)
    wall_reaction_blocks[used:] = 0.0
    for blk in prange(used):      # only the blocks that hold active clumps: balanced threads
        for w in range(nw):
            wall_reaction_blocks[blk, w, 0] = 0.0
            wall_reaction_blocks[blk, w, 1] = 0.0
            wall_reaction_blocks[blk, w, 2] = 0.0
        for m in range(blk * GATHER_BLOCK, min(na, (blk + 1) * GATHER_BLOCK)):
            b = active[m]
            fx = mb[b] * gravity[0]
            fy = mb[b] * gravity[1]
            fz = mb[b] * gravity[2]
            tx = 0.0
            ty = 0.0
            tz = 0.0
            for s in range(body_sphere_start[b], body_sphere_start[b + 1]):
                gx, gy, gz, ux, uy, uz = _sphere_sum(s, xs, rad, period, periodic, pairs, wall_contacts, walls,
                                                     rolling)
                fx += gx
                fy += gy
                fz += gz
                ax = xs[s, 0] - xb[b, 0]
                ay = xs[s, 1] - xb[b, 1]
                az = xs[s, 2] - xb[b, 2]
                tx += ux + ay * gz - az * gy
                ty += uy + az * gx - ax * gz
                tz += uz + ax * gy - ay * gx
                for k in range(wstart[s], wstart[s + 1]):
                    w = wcol[k]
                    wall_reaction_blocks[blk, w, 0] -= wforce[k, 0]
                    wall_reaction_blocks[blk, w, 1] -= wforce[k, 1]
                    wall_reaction_blocks[blk, w, 2] -= wforce[k, 2]
            body_force[b, 0] = fx
            body_force[b, 1] = fy
            body_force[b, 2] = fz
            body_torque[b, 0] = tx
            body_torque[b, 1] = ty
            body_torque[b, 2] = tz


def block_count(body_count: int) -> int:
    """Number of reduction blocks for ``body_count`` clumps."""
    return max(1, -(-body_count // GATHER_BLOCK))
