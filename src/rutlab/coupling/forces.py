"""Sphere-segment contact forces: local search, de-duplication, Hertz-Mindlin, gathers.

``local_search`` then ``segment_contacts`` (both parallel over domain spheres, each sphere
writing only its own rows; serial twins for small lists, so no thread-count switch is needed):

1. Local search: every candidate segment of the sphere gives its closest feature
   (``rutlab.coupling.inside_outside.closest_point``); it is a candidate contact when the
   overlap delta = r - d is positive and the centre is less than one radius behind the surface
   (d > -r).
2. De-duplication (the double-hierarchy rule of ``reference/verification.md`` 4.2, applied per
   member sphere, never per clump).  First the candidates whose centre is behind the surface
   (d < 0, overlap beyond one radius: a soft tread pressed in by a grain's corner), where the
   contact is that of the interior point with the body's nearest surface point:
   0. an edge or node candidate behind its segment (the centre behind a concave crease, where no
      facet region holds it, ``closest_point`` step 3) is the contact only if the sphere has no
      other candidate (no facet on either side, no edge or node in front: beside a convex ridge
      a centre outside the body is behind the neighbour segment's border too), and then only the
      nearest such one (the smallest overlap);
   f. of two neighbouring facet candidates both behind their planes the deeper one is dropped:
      only a convex ridge puts a centre behind two neighbouring facets inside both facet regions,
      and inside a convex body the nearest face is the way out (the distance field of a convex
      polytope), so the overlap does not jump up when the deeper facet's region is entered.
   Neither rule acts on an overlap under one radius.  Then, for every contact:
   a. facet contacts are all kept (a concave corner legitimately has two or three);
   b. an edge contact is dropped if a kept facet contact lies on a segment holding that edge,
      or if the same global edge was already reported by the other segment;
   c. a node contact is dropped if a kept facet or edge contact lies on a segment holding that
      node, or if the same node was already reported by another segment;
   d. a contact whose closest point coincides (within 1e-6 r) with a kept one is the same
      contact (guards the classification margin);
   e. concave creases: a facet contact k on a segment that shares a node with another facet
      contact m of the same sphere (the deepest such neighbour) is weighted against it, with
      w0 = min(1, (1 - n_k.n_m)/(1 - cos theta_c)) (theta_c the crease angle, default 45 deg),
      raised to one as the two contact patches part: w = w0 + (1 - w0) t(rho),
      rho = |q_k - q_m| / (a_k + a_m) with the Hertz contact radii a = sqrt(r delta), t = 0 for
      rho <= PATCH_PARTING (one patch), 1 for rho >= 1 (two separate patches, two contacts:
      a sphere lightly resting in a shallow V-groove), a smoothstep between;
      and f = F_shallow / F_deep the ratio of their Hertz forces d^(3/2):
          the deeper one:     W = 1 - (1 - w) s(f),   the shallower one:  W = w + (1 - w) s(f),
          s(f) = (1/2) clip((f - (1 - CREASE_BLEND)) / CREASE_BLEND, 0, 1),
      so that W_k + W_m = 1 + w.  A sphere pressed into a dented (nearly flat, concave) part of
      the mesh then acts as one contact (w -> 0) instead of two half-depth ones, a genuine
      concave corner (normals 45 degrees or more apart) keeps full contacts (w = 1), and the
      weights are symmetric and continuous in the overlaps: a sphere resting in a symmetric
      V-groove gets equal normal forces (N = m g / (2 cos alpha) each), and the total force does
      not jump when the deeper contact changes sides.  (A contact whose centre leaves its
      facet's region still ends with the step w F of its small weight.)
   On a flat or smooth mesh this leaves exactly one contact wherever the sphere is, and the
   distance (and so the force) is continuous across edges and nodes: at the border of a facet
   region the facet distance equals the edge distance.
3. Tangential history per contact, keyed by (sphere, feature key): a contact keeps the history
   of the previous step's contact with the same key; a contact whose key is new (the sphere
   slid from one segment, edge or node to the next) takes over the history of the nearest
   previous contact of the sphere within ``HANDOVER`` r of its contact point, carried to the new
   tangent plane.  A genuinely new contact starts at zero.
4. Forces: ``rutlab.contact.laws.pair.pair_response`` (the same laws as sphere-sphere
   and sphere-wall), R* = r (the segment is locally flat), the law and its coefficients (E*, G*
   or k_n, k_t, damping, friction mu) of the sphere's material against the surface material;
   under the Hertz-Mindlin law E* is that of a layer of the segment's thickness on a stiff
   substrate (``rutlab.contact.laws.bonded_layer``; a half-space where the thickness is inf).
   Effective mass 1/m* = 1/m_clump + sum_I N_I^2 / m_I: the apparent mass of the lumped FE nodes at the
   contact point for a force distributed with the shape functions N_I (a node whose three
   components are prescribed counts as infinitely heavy, so a fixed mesh acts as a rigid wall).
   Relative velocity of the contact point q: v_b + w_b x (q - X_b) - sum_I N_I v_I; the
   segment's spin about n is taken as zero in the history twist.

``gather`` (serial, in domain order, so bit-identical for any thread count) adds the forces and
their torques (q - X_b) x F to the clumps and -N_I F to the nodes.  Force and moment are
conserved exactly: the nodal forces sum to -F and, since sum N_I x_I = q, have no moment about q.
"""

from __future__ import annotations

import math

from numba import njit, prange

from rutlab.contact.laws import HERTZ_MINDLIN
from rutlab.contact.laws.bonded_layer import layer_e_star
from rutlab.contact.laws.pair import pair_response
from rutlab.contact.laws.tangential import carry_history
from rutlab.coupling.inside_outside import EDGE, FACET, NO_CONTACT, NODE, closest_point, shape_functions
from rutlab.core.quad import diagonal_cross
from rutlab.core.threads import FASTMATH, serial_twin

HANDOVER = 0.5
"""A new contact takes over the history of a previous contact of the same sphere whose contact
point is within HANDOVER * r of its own (the contact point moves |v_t| dt per step)."""

COINCIDENT = 1e-6
"""Closest points closer than COINCIDENT * r are one contact (rule 2d)."""

GEOM = 10
"""Columns of the per-candidate scratch: u, v, q (3), n (3), delta, weight."""


@njit(cache=True, inline="always")
def _holds(row, value):
    return row[0] == value or row[1] == value or row[2] == value or row[3] == value


@njit(cache=True, inline="always")
def _neighbours(seg_nodes, a, b):
    """Whether segments a and b share a node."""
    for i in range(4):
        if _holds(seg_nodes[b], seg_nodes[a, i]):
            return True
    return False


@njit(cache=True, inline="always")
def _local_search(x, seg_nodes, p, r, j, geom, k):
    """Closest feature of segment j for a sphere (p, r); writes geom[k]; returns (kind, id)."""
    n0 = seg_nodes[j, 0]
    n1 = seg_nodes[j, 1]
    n2 = seg_nodes[j, 2]
    n3 = seg_nodes[j, 3]
    # bounding-sphere reject at the current node positions
    cx = 0.25 * (x[n0, 0] + x[n1, 0] + x[n2, 0] + x[n3, 0])
    cy = 0.25 * (x[n0, 1] + x[n1, 1] + x[n2, 1] + x[n3, 1])
    cz = 0.25 * (x[n0, 2] + x[n1, 2] + x[n2, 2] + x[n3, 2])
    rb2 = 0.0
    for m in range(4):
        nm = seg_nodes[j, m]
        dx = x[nm, 0] - cx
        dy = x[nm, 1] - cy
        dz = x[nm, 2] - cz
        rb2 = max(rb2, dx * dx + dy * dy + dz * dz)
    dx = p[0] - cx
    dy = p[1] - cy
    dz = p[2] - cz
    reach = r + math.sqrt(rb2)
    if dx * dx + dy * dy + dz * dz >= reach * reach:
        return NO_CONTACT, -1
    # slab reject: the bilinear surface lies within the nodes' spread h about the centre plane,
    # so a centre farther than r + h from that plane cannot be within r of the segment
    mx, my, mz = diagonal_cross(x, n0, n1, n2, n3)
    mn = math.sqrt(mx * mx + my * my + mz * mz)
    if mn > 0.0:
        h = abs((x[n0, 0] - cx) * mx + (x[n0, 1] - cy) * my + (x[n0, 2] - cz) * mz) / mn
        if abs(dx * mx + dy * my + dz * mz) / mn >= r + h:
            return NO_CONTACT, -1
    kind, local, u, v, qx, qy, qz, nx, ny, nz, d = closest_point(x, n0, n1, n2, n3, p[0], p[1], p[2])
    if kind == NO_CONTACT or not (-r < d < r):
        return NO_CONTACT, -1
    geom[k, 0] = u
    geom[k, 1] = v
    geom[k, 2] = qx
    geom[k, 3] = qy
    geom[k, 4] = qz
    geom[k, 5] = nx
    geom[k, 6] = ny
    geom[k, 7] = nz
    geom[k, 8] = r - d
    return kind, local


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def local_search(spheres, fe, surface, cand):
    """Step 1 for every candidate (sphere, segment) pair: kind, feature key and geometry.

    Records ``Spheres`` (``rutlab.dem.records``), ``FeNodes``, ``Surface`` and ``Candidates``
    (``rutlab.coupling.records``); writes the candidates' kind, key and geom.  A separate tight
    pass (it is most of the work: one closest-point search per candidate, most of them rejected
    early).
    """
    position = spheres.sphere_position
    radius = spheres.sphere_radius
    node_position = fe.x
    seg_nodes = surface.segment_nodes
    seg_edges = surface.segment_edges
    domain = cand.domain
    start = cand.cand_start
    cseg = cand.cand_segment
    ckind = cand.cand_kind
    ckey = cand.cand_key
    geom = cand.cand_geom
    for s in prange(domain.shape[0]):
        i = domain[s]
        p = position[i]
        r = radius[i]
        for k in range(start[s], start[s + 1]):
            j = cseg[k]
            kind, local = _local_search(node_position, seg_nodes, p, r, j, geom, k)
            ckind[k] = kind
            if kind == FACET:
                ckey[k] = 3 * j + FACET
            elif kind == EDGE:
                ckey[k] = 3 * seg_edges[j, local] + EDGE
            elif kind == NODE:
                ckey[k] = 3 * seg_nodes[j, local] + NODE


local_search_serial = serial_twin(local_search, "local_search_serial")


CREASE_BLEND = 0.1
"""Rule 2e: two neighbouring facet contacts whose Hertz forces differ by less than this fraction
share the crease weight linearly (equal shares at equal overlaps)."""


@njit(cache=True, inline="always")
def _crease_share(f):
    """The shallower contact's share s of the crease blend (rule 2e) at the Hertz-force ratio
    f = F_shallow / F_deep in (0, 1]: 1/2 at f = 1, falling linearly to 0 at f = 1 - CREASE_BLEND."""
    return 0.5 * min(1.0, max(0.0, (f - (1.0 - CREASE_BLEND)) / CREASE_BLEND))


PATCH_PARTING = 0.5
"""Rule 2e: two facet contacts whose points are closer than PATCH_PARTING (a_k + a_m) apart (a =
sqrt(r delta), the Hertz contact radius) are one patch and blend fully; at (a_k + a_m) and beyond
(separate patches) they are two full contacts."""


@njit(cache=True, inline="always")
def _patch_separation(rho):
    """The share t of rule 2e's separation term at rho = |q_k - q_m| / (a_k + a_m): 0 up to
    PATCH_PARTING, 1 from rho = 1 on, the smoothstep 3 u^2 - 2 u^3 between (continuous in the
    overlaps and positions)."""
    u = min(1.0, max(0.0, (rho - PATCH_PARTING) / (1.0 - PATCH_PARTING)))
    return u * u * (3.0 - 2.0 * u)


@njit(cache=True, inline="always")
def _any_overlap(ckind, a0, a1):
    for k in range(a0, a1):
        if ckind[k] != NO_CONTACT:
            return True
    return False


@njit(cache=True, fastmath=FASTMATH)
def _sphere_contacts(s, spheres, bodies, fe, surface, pairs, cand, old, new, dt, cos_crease):
    """Steps 2-4 for domain sphere s, called only for spheres with an overlapping candidate.

    A separate (not inlined) function: with this body inside the ``prange`` loop, Numba's parfor
    pass mistook the per-sphere counters for reductions (the contacts were lost).
    """
    rad = spheres.sphere_radius
    sbody = spheres.sphere_body
    smat = spheres.sphere_material
    xb = bodies.body_position
    vb = bodies.body_velocity
    wb = bodies.body_angular_velocity
    mb = bodies.body_mass
    vn = fe.v
    inv_mass = fe.node_inverse_mass
    seg_nodes = surface.segment_nodes
    seg_edges = surface.segment_edges
    layer = surface.layer_thickness
    pair_law = pairs.pair_contact_law
    pair_e_star = pairs.pair_e_star
    pair_g_star = pairs.pair_g_star
    pair_k_n = pairs.pair_normal_stiffness
    pair_k_t = pairs.pair_tangential_stiffness
    pair_damping = pairs.pair_damping
    pair_friction = pairs.pair_friction
    domain = cand.domain
    start = cand.cand_start
    cseg = cand.cand_segment
    ckind = cand.cand_kind
    ckey = cand.cand_key
    geom = cand.cand_geom
    ocount = old.count
    okey = old.key
    ohist = old.history
    opoint = old.point
    ncount = new.count
    nkey = new.key
    nhist = new.history
    npoint = new.point
    nseg = new.segment
    nuv = new.uv
    nnormal = new.normal
    ndelta = new.delta
    nforce = new.force
    cap = nkey.shape[1]
    i = domain[s]
    r = rad[i]
    a0 = start[s]
    a1 = start[s + 1]
    # 2.0 a border behind its segment counts only where nothing else holds the sphere, the nearest
    # 2f. of two neighbouring facets with the centre behind both, the shallower
    other = False
    nearest = -1
    for k in range(a0, a1):
        if ckind[k] == NO_CONTACT:
            continue
        if ckind[k] != FACET and geom[k, 8] > r:
            if nearest < 0 or geom[k, 8] < geom[nearest, 8]:
                nearest = k
        else:
            other = True
    for k in range(a0, a1):                 # marks in the weight column, so that no order matters
        geom[k, 9] = 1.0
        if ckind[k] == FACET and geom[k, 8] > r:
            for m in range(a0, a1):
                if (m != k and ckind[m] == FACET and r < geom[m, 8]
                        and (geom[m, 8] < geom[k, 8] or (geom[m, 8] == geom[k, 8] and m < k))
                        and _neighbours(seg_nodes, cseg[k], cseg[m])):
                    geom[k, 9] = -1.0
                    break
    for k in range(a0, a1):
        if ckind[k] == FACET:
            if geom[k, 9] < 0.0:
                ckind[k] = NO_CONTACT
        elif ckind[k] != NO_CONTACT and geom[k, 8] > r and (other or k != nearest):
            ckind[k] = NO_CONTACT
    # 2. de-duplication: edges against facets, then nodes against facets and edges
    for k in range(a0, a1):
        if ckind[k] != EDGE:
            continue
        edge = ckey[k] // 3
        for m in range(a0, a1):
            if m == k:
                continue
            if ckind[m] == FACET and _holds(seg_edges[cseg[m]], edge):
                ckind[k] = NO_CONTACT
                break
            if m < k and ckind[m] == EDGE and ckey[m] == ckey[k]:
                ckind[k] = NO_CONTACT
                break
    for k in range(a0, a1):
        if ckind[k] != NODE:
            continue
        node = ckey[k] // 3
        for m in range(a0, a1):
            if m == k:
                continue
            if (ckind[m] == FACET or ckind[m] == EDGE) and _holds(seg_nodes[cseg[m]], node):
                ckind[k] = NO_CONTACT
                break
            if m < k and ckind[m] == NODE and ckey[m] == ckey[k]:
                ckind[k] = NO_CONTACT
                break
    tol2 = (COINCIDENT * r) ** 2
    for k in range(a0, a1):
        if ckind[k] == NO_CONTACT:
            continue
        for m in range(a0, k):
            if ckind[m] == NO_CONTACT:
                continue
            dx = geom[k, 2] - geom[m, 2]
            dy = geom[k, 3] - geom[m, 3]
            dz = geom[k, 4] - geom[m, 4]
            if dx * dx + dy * dy + dz * dz < tol2:
                ckind[k] = NO_CONTACT
                break
    # e. concave creases: weight of a facet contact against its deepest neighbouring one
    for k in range(a0, a1):
        if ckind[k] == NO_CONTACT:
            continue
        geom[k, 9] = 1.0
        if ckind[k] != FACET:
            continue
        deepest = -1
        for m in range(a0, a1):
            if m == k or ckind[m] != FACET:
                continue
            if _neighbours(seg_nodes, cseg[k], cseg[m]) and (deepest < 0 or geom[m, 8] > geom[deepest, 8]):
                deepest = m
        if deepest >= 0:
            cos_nm = geom[k, 5] * geom[deepest, 5] + geom[k, 6] * geom[deepest, 6] + geom[k, 7] * geom[deepest, 7]
            w = min(1.0, max(0.0, (1.0 - cos_nm) / (1.0 - cos_crease)))
            # separate contact patches are two contacts: w -> 1 as the patches part
            dx = geom[k, 2] - geom[deepest, 2]
            dy = geom[k, 3] - geom[deepest, 3]
            dz = geom[k, 4] - geom[deepest, 4]
            reach = math.sqrt(r * geom[k, 8]) + math.sqrt(r * geom[deepest, 8])
            w += (1.0 - w) * _patch_separation(math.sqrt(dx * dx + dy * dy + dz * dz) / reach)
            fk = geom[k, 8] * math.sqrt(geom[k, 8])
            fm = geom[deepest, 8] * math.sqrt(geom[deepest, 8])
            if fk >= fm:
                geom[k, 9] = 1.0 - (1.0 - w) * _crease_share(fm / fk)
            else:
                geom[k, 9] = w + (1.0 - w) * _crease_share(fk / fm)
    c = 0
    for k in range(a0, a1):
        if ckind[k] != NO_CONTACT:
            c += 1
    ncount[s] = c
    if c <= cap:  # else overflow: the driver enlarges the slots and repeats the evaluation
        # 3-4. history hand-over and forces
        b = sbody[i]
        mat = smat[i]
        slot = 0
        used = 0  # bit mask of the old slots already taken over (capacity <= 62)
        for k in range(a0, a1):
            if ckind[k] == NO_CONTACT:
                continue
            key = ckey[k]
            u = geom[k, 0]
            v = geom[k, 1]
            qx = geom[k, 2]
            qy = geom[k, 3]
            qz = geom[k, 4]
            nx = geom[k, 5]
            ny = geom[k, 6]
            nz = geom[k, 7]
            delta = geom[k, 8]
            hx = 0.0
            hy = 0.0
            hz = 0.0
            found = -1
            for o in range(ocount[s]):
                if okey[s, o] == key and not (used >> o) & 1:
                    found = o
                    break
            if found < 0:
                best = (HANDOVER * r) ** 2
                for o in range(ocount[s]):
                    if (used >> o) & 1:
                        continue
                    dx = opoint[s, o, 0] - qx
                    dy = opoint[s, o, 1] - qy
                    dz = opoint[s, o, 2] - qz
                    d2 = dx * dx + dy * dy + dz * dz
                    if d2 < best:
                        best = d2
                        found = o
            if found >= 0:
                used |= 1 << found
                hx = ohist[s, found, 0]
                hy = ohist[s, found, 1]
                hz = ohist[s, found, 2]
                if okey[s, found] != key:
                    hx, hy, hz = carry_history(hx, hy, hz, nx, ny, nz, 0.0)
            j = cseg[k]
            w0, w1, w2, w3 = shape_functions(u, v)
            n0 = seg_nodes[j, 0]
            n1 = seg_nodes[j, 1]
            n2 = seg_nodes[j, 2]
            n3 = seg_nodes[j, 3]
            rx = qx - xb[b, 0]
            ry = qy - xb[b, 1]
            rz = qz - xb[b, 2]
            vx = vb[b, 0] + wb[b, 1] * rz - wb[b, 2] * ry
            vy = vb[b, 1] + wb[b, 2] * rx - wb[b, 0] * rz
            vz = vb[b, 2] + wb[b, 0] * ry - wb[b, 1] * rx
            vx -= w0 * vn[n0, 0] + w1 * vn[n1, 0] + w2 * vn[n2, 0] + w3 * vn[n3, 0]
            vy -= w0 * vn[n0, 1] + w1 * vn[n1, 1] + w2 * vn[n2, 1] + w3 * vn[n3, 1]
            vz -= w0 * vn[n0, 2] + w1 * vn[n1, 2] + w2 * vn[n2, 2] + w3 * vn[n3, 2]
            inv_star = (1.0 / mb[b] + w0 * w0 * inv_mass[n0] + w1 * w1 * inv_mass[n1]
                        + w2 * w2 * inv_mass[n2] + w3 * w3 * inv_mass[n3])
            spin_n = wb[b, 0] * nx + wb[b, 1] * ny + wb[b, 2] * nz
            e_star = pair_e_star[mat]
            if pair_law[mat] == HERTZ_MINDLIN:
                e_star = layer_e_star(e_star, r, delta, layer[j])
            fx, fy, fz, hx, hy, hz, fn, _ = pair_response(
                pair_law[mat], delta, nx, ny, nz, vx, vy, vz, spin_n, hx, hy, hz, e_star,
                pair_g_star[mat], pair_k_n[mat], pair_k_t[mat], r, 1.0 / inv_star, pair_damping[mat],
                pair_friction[mat], dt)
            wk = geom[k, 9]
            fx *= wk
            fy *= wk
            fz *= wk
            nkey[s, slot] = key
            nhist[s, slot, 0] = hx
            nhist[s, slot, 1] = hy
            nhist[s, slot, 2] = hz
            npoint[s, slot, 0] = qx
            npoint[s, slot, 1] = qy
            npoint[s, slot, 2] = qz
            nseg[s, slot] = j
            nuv[s, slot, 0] = u
            nuv[s, slot, 1] = v
            nnormal[s, slot, 0] = nx
            nnormal[s, slot, 1] = ny
            nnormal[s, slot, 2] = nz
            ndelta[s, slot] = delta
            nforce[s, slot, 0] = fx
            nforce[s, slot, 1] = fy
            nforce[s, slot, 2] = fz
            slot += 1


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def segment_contacts(spheres, bodies, fe, surface, pairs, cand, old, new, dt, cos_crease):
    """Steps 2-4 (de-duplication, history, forces) of every domain sphere, from the candidate
    kinds, keys and geometry that ``local_search`` wrote (see the module docstring).

    Records: spheres ``Spheres``, bodies ``Bodies`` (``rutlab.dem.records``); fe ``FeNodes``,
    surface ``Surface``, pairs ``SurfacePairs``, cand ``Candidates``, old and new ``Slots``
    (``rutlab.coupling.records``): the previous step's slots are read (count, key, history,
    point), this step's written (new.count[s] > K means the slots overflowed).
    dt : history increment (s); 0 evaluates without advancing the history.
    cos_crease : cosine of the crease angle of rule 2e.
    """
    start = cand.cand_start
    ckind = cand.cand_kind
    ncount = new.count
    for s in prange(start.shape[0] - 1):
        if _any_overlap(ckind, start[s], start[s + 1]):
            _sphere_contacts(s, spheres, bodies, fe, surface, pairs, cand, old, new, dt, cos_crease)
        else:
            ncount[s] = 0  # no overlapping candidate (most domain spheres)


segment_contacts_serial = serial_twin(segment_contacts, "segment_contacts_serial")
"""The kernels' serial twins serve small candidate lists: no thread-pool launch and no change of
the thread count (which is costly with the TBB threading layer)."""


@njit(cache=True)
def gather(domain, sphere_body, body_position, seg_nodes, slots, body_force, body_torque, node_force, total):
    """Add the contact forces to the clumps (force, torque about the COM) and -N_I F to the nodes.

    slots: this step's ``Slots`` (count, segment, uv, point, force are read).
    ``node_force`` (N,3) is overwritten on the touched nodes only after being zeroed by the
    caller; ``total`` (3,) receives the total force of the spheres on the surface.
    """
    count = slots.count
    segment = slots.segment
    uv = slots.uv
    point = slots.point
    force = slots.force
    for d in range(3):
        total[d] = 0.0
    for s in range(domain.shape[0]):
        if count[s] == 0:
            continue
        b = sphere_body[domain[s]]
        for k in range(count[s]):
            fx = force[s, k, 0]
            fy = force[s, k, 1]
            fz = force[s, k, 2]
            rx = point[s, k, 0] - body_position[b, 0]
            ry = point[s, k, 1] - body_position[b, 1]
            rz = point[s, k, 2] - body_position[b, 2]
            body_force[b, 0] += fx
            body_force[b, 1] += fy
            body_force[b, 2] += fz
            body_torque[b, 0] += ry * fz - rz * fy
            body_torque[b, 1] += rz * fx - rx * fz
            body_torque[b, 2] += rx * fy - ry * fx
            w = shape_functions(uv[s, k, 0], uv[s, k, 1])
            j = segment[s, k]
            for m in range(4):
                n = seg_nodes[j, m]
                node_force[n, 0] -= w[m] * fx
                node_force[n, 1] -= w[m] * fy
                node_force[n, 2] -= w[m] * fz
            total[0] -= fx
            total[1] -= fy
            total[2] -= fz


@njit(cache=True)
def inherit_slots(old_domain, new_index, old_slots, new_slots):
    """Carry the contact slots of the spheres that stay in the domain across a list rebuild.

    new_index (ns,) maps a sphere to its new domain row (-1 if it left the domain); old_slots and
    new_slots are ``Slots`` records (count, key, history and point are carried).
    """
    ocount = old_slots.count
    okey = old_slots.key
    ohist = old_slots.history
    opoint = old_slots.point
    ncount = new_slots.count
    nkey = new_slots.key
    nhist = new_slots.history
    npoint = new_slots.point
    for s in range(old_domain.shape[0]):
        t = new_index[old_domain[s]]
        if t < 0:
            continue
        c = ocount[s]
        ncount[t] = c
        for k in range(c):
            nkey[t, k] = okey[s, k]
            for d in range(3):
                nhist[t, k, d] = ohist[s, k, d]
                npoint[t, k, d] = opoint[s, k, d]
