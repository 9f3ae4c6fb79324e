"""Sphere (and clump) against meshed surfaces: continuity across edges and nodes, no double
counting, true normals.  Expected values: ``reference/verification.md`` 4.4 (C1-C4, C8), with
K = (4/3) E* sqrt(R) for a sphere of radius R on a rigid (fixed-node) surface, F_n = K delta^1.5.
"""

import math

import numpy as np
import pytest

from coupling_helpers import couple, fixed_plate, one_sphere, place, surface_model, v_groove
from rutlab.contact.materials import Material
from rutlab.coupling import run
from rutlab.coupling.inside_outside import EDGE, FACET, NODE
from rutlab.dem import ModelBuilder, templates

R = 0.1
DELTA = 1e-3

# Tolerances.  The physical ones are verification.md's: C1 "constant to 1e-10 relative", and for
# identities "round-off (1e-10 relative)" (verification.md 0); they are written at each assertion.
# Where the model meets one with a hundredfold margin, a regression band follows it so that a
# regression shows: ROUND_OFF_BAND where the achieved error is round-off (measured Dec 2026:
# 0 to 2e-14 relative), and about 4x the achieved error where it is what is left of a decaying
# bounce (C2, C4, C8: deterministic given the inputs, differing between CPUs only at round-off;
# the measured values are in the comments).
ROUND_OFF_BAND = 1e-12


def _stiffness(model):
    return 4.0 / 3.0 * model.coupling.pair_e_star[0] * math.sqrt(R)


def _path(start, end, n):
    return [np.asarray(start) + t * (np.asarray(end) - np.asarray(start)) for t in np.linspace(0, 1, n)]


# ---------------------------------------------------------------------------------------------
# C1: constant force across a flat mesh of 4 x 4 quads (z = 0, fixed nodes); the centre moves
# kinematically at height R - delta0.  Expected: F_n = K delta0^1.5 constant (1e-10 relative),
# exactly one contact at all times, force exactly along +z; with friction |F_t| = mu F_n.
# ---------------------------------------------------------------------------------------------
PATHS = {
    "17_degrees": ((0.02, 0.05), (0.02 + 0.95 * math.cos(math.radians(17)), 0.05 + 0.95 * math.sin(math.radians(17)))),
    "along_a_mesh_line": ((0.01, 0.5), (0.99, 0.5)),
    "through_a_node": ((0.05, 0.05), (0.95, 0.95)),   # diagonal through the nodes (0.25, 0.25) ...
}


@pytest.mark.parametrize("name", sorted(PATHS))
def test_c1_constant_normal_force_across_edges_and_nodes(name):
    a, b = PATHS[name]
    z = R - DELTA
    model, state = couple(one_sphere(R, (a[0], a[1], z), fixed=True), fixed_plate(), "z1")
    expected = _stiffness(model) * DELTA**1.5
    kinds = set()
    for p in _path((a[0], a[1], z), (b[0], b[1], z), 401):
        c = place(model, state, p)
        assert c["force"].shape[0] == 1, f"{c['force'].shape[0]} contacts at {p}"
        f = c["force"][0]
        # physical tolerance 1e-10 (verification.md C1), then the round-off band: achieved
        # (Dec 2026) 1.4e-15 relative on F_n, exactly 0 on the tangential components
        for tol in (1e-10, ROUND_OFF_BAND):
            assert f[2] == pytest.approx(expected, rel=tol)
            assert abs(f[0]) <= tol * expected and abs(f[1]) <= tol * expected
        np.testing.assert_allclose(state.coupling.surface_force, -f, rtol=0, atol=1e-12 * expected)
        kinds.add(int(c["kind"][0]))
    if name == "17_degrees":
        assert kinds == {FACET}
    else:
        assert EDGE in kinds or NODE in kinds  # the path really visits the shared features


def test_c1_sliding_friction_is_constant_and_smooth():
    """Imposed sliding at 0.5 m/s along the 17-degree path with mu = 0.5: after the spring has
    loaded (a few steps), |F_t| = mu F_n at every step, also across edges and nodes (history
    handed over between segments, no spikes)."""
    mu, v = 0.5, 0.5
    ang = math.radians(17)
    direction = np.array([math.cos(ang), math.sin(ang), 0.0])
    z = R - DELTA
    start = np.array([0.02, 0.05, z])
    model, state = couple(one_sphere(R, start, fixed=True), fixed_plate(), "z1")
    fn = _stiffness(model) * DELTA**1.5
    dt = 1e-3
    ft = []
    for k in range(int(0.95 / (v * dt))):
        c = place(model, state, start + v * dt * k * direction, velocity=v * direction, dt=dt)
        assert c["force"].shape[0] == 1
        ft.append(c["force"][0, :2])
    ft = np.array(ft[20:])
    # physical tolerance 1e-9, then the round-off band: achieved (Dec 2026) 1.4e-15 relative on
    # |F_t|, 5.6e-17 on the direction
    for tol in (1e-9, ROUND_OFF_BAND):
        np.testing.assert_allclose(np.linalg.norm(ft, axis=1), mu * fn, rtol=tol)
        # friction opposes the sliding direction
        np.testing.assert_allclose(ft / np.linalg.norm(ft, axis=1)[:, None],
                                   np.broadcast_to(-direction[:2], ft.shape), atol=tol)


def test_c1_stick_spring_survives_the_handover_between_segments():
    """Slow imposed sliding that stays in the stick range across an edge: the elastic spring
    keeps growing linearly (S_t * v t) as the contact passes from segment to segment."""
    v, dt = 1e-4, 1e-3
    z = R - DELTA
    start = np.array([0.25 - 1e-5, 0.1, z])    # crosses the edge x = 0.25 after 100 steps
    model, state = couple(one_sphere(R, start, fixed=True), fixed_plate(), "z1")
    a = math.sqrt(R * DELTA)
    s_t = 8.0 * model.coupling.pair_g_star[0] * a
    keys = set()
    for k in range(200):
        c = place(model, state, start + (v * dt * k, 0, 0), velocity=(v, 0, 0), dt=dt)
        keys.add(int(c["key"][0]))
        # elastic spring after k + 1 increments of v dt, plus the damping term -gamma_t v
        assert -c["force"][0, 0] > s_t * v * dt * (k + 1) * (1 - 1e-9)
    assert len([k for k in keys if k % 3 == FACET]) == 2  # handed over to the next facet
    assert -c["force"][0, 0] == pytest.approx(s_t * v * dt * 200, rel=0.05)


# ---------------------------------------------------------------------------------------------
# C2: a sphere at rest under gravity on a node shared by 4 quads, and on an edge shared by 2:
# equilibrium overlap delta = (m g / K)^(2/3) and total force m g.  Double counting would give
# 4^(-2/3) = 0.397 (node) or 2^(-2/3) = 0.63 (edge) of that overlap.
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("where, kind", [((0.5, 0.5), NODE), ((0.5, 0.375), EDGE), ((0.375, 0.375), FACET)])
def test_c2_resting_sphere_on_node_edge_facet(where, kind):
    g = 9.81
    soft = Material("gravel", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.1)
    dem = one_sphere(R, (where[0], where[1], R), material=soft, gravity=(0, 0, -g))
    model, state = couple(dem, fixed_plate(), "z1", material=Material("plate", young=1e7, poisson=0.3,
                                                                      restitution=0.1))
    m = model.dem.body_mass[0]
    K = _stiffness(model)
    delta_eq = (m * g / K) ** (2.0 / 3.0)
    dt = 2e-5
    run(model, state, 0.3, dt)
    c = state.coupling.contacts()
    assert c["force"].shape[0] == 1 and int(c["kind"][0]) == kind
    # physical tolerance: 1e-3 (double counting would be off by 37 % or more), at rest
    assert c["overlap"][0] == pytest.approx(delta_eq, rel=1e-3)
    assert c["force"][0, 2] == pytest.approx(m * g, rel=1e-3)
    assert abs(state.dem.body_velocity[0, 2]) < 1e-4
    # regression band, about 4x what is left of the bounce after 0.3 s, achieved (Dec 2026) at
    # most (node, edge, facet alike): overlap 6.3e-9, force 3.4e-9 relative, speed 5.2e-10 m/s
    assert c["overlap"][0] == pytest.approx(delta_eq, rel=2.5e-8)
    assert c["force"][0, 2] == pytest.approx(m * g, rel=1.5e-8)
    assert abs(state.dem.body_velocity[0, 2]) < 2e-9


# ---------------------------------------------------------------------------------------------
# C3: convex ridge, two quads meeting at a 160-degree dihedral angle along the y axis.
# A sphere translated across the ridge at constant height above the ridge line keeps |F|
# continuous; the normal turns smoothly from n1 through the edge normal to n2; the edge
# contact is active only where the centre lies in the wedge outside both facet prisms.
# ---------------------------------------------------------------------------------------------
def _ridge(half_angle_deg=10.0):
    s = math.tan(math.radians(half_angle_deg))
    x = np.array([[-1.0, 0.0, -s], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 1.0, -s],
                  [1.0, 0.0, -s], [1.0, 1.0, -s]])
    quads = [[0, 1, 2, 3], [1, 4, 5, 2]]
    return surface_model(x, quads)


def test_c3_convex_ridge_force_is_continuous():
    """Closed form along the path (ridge along y at the origin, facets inclined 10 degrees,
    centre at height z): in the wedge |x| < z tan 10 the closest point is the edge, distance
    sqrt(x^2 + z^2), normal (x, 0, z)/|.|; outside, the facet, distance |x| sin 10 + z cos 10,
    normal (+-sin 10, 0, cos 10).  Both agree on the wedge border, so |F| = K (R - dist)^1.5 is
    continuous; the computed force must follow it everywhere."""
    fem = _ridge()
    z = R - 0.01
    model, state = couple(one_sphere(R, (-0.3, 0.5, z), fixed=True), fem, "top")
    K = _stiffness(model)
    sn, cs = math.sin(math.radians(10)), math.cos(math.radians(10))
    wedge = z * math.tan(math.radians(10))
    kinds = []
    for x in np.linspace(-0.07, 0.07, 1401):
        c = place(model, state, (x, 0.5, z))
        if abs(x) < wedge:
            dist, n = math.hypot(x, z), np.array([x, 0.0, z]) / math.hypot(x, z)
        else:
            dist, n = abs(x) * sn + z * cs, np.array([math.copysign(sn, x), 0.0, cs])
        if dist >= R:
            assert c["force"].shape[0] == 0
            continue
        assert c["force"].shape[0] == 1
        kinds.append(int(c["kind"][0]))
        if abs(abs(x) - wedge) > 1e-9:
            assert kinds[-1] == (EDGE if abs(x) < wedge else FACET)
        # physical tolerance 1e-9, then the round-off band: achieved (Dec 2026) 5.8e-11 N
        # (2.6e-15 relative where |F| is largest, 8e-17 K R^1.5)
        for tol in (1e-9, ROUND_OFF_BAND):
            np.testing.assert_allclose(c["force"][0], K * (R - dist) ** 1.5 * n, rtol=tol, atol=tol * K * R**1.5)
    assert EDGE in kinds and FACET in kinds


# ---------------------------------------------------------------------------------------------
# C4: concave V-groove with faces inclined +-alpha (normals (-+sin alpha, 0, cos alpha) on x >< 0),
# a frictionless sphere (R = 0.1 m, E 1e7, nu 0.3, rho 2600) dropped from touching and left to
# settle under gravity.  Closed form of a sphere resting in a symmetric V-groove (static
# equilibrium, two facet contacts): each contact force N n_i with N = m g / (2 cos alpha), so the
# vertical sum is m g, the horizontal parts cancel, and the sphere rests at x = 0.
# Overlap: two full Hertz contacts each carry N = K delta^1.5 (K = (4/3) E* sqrt(R)), so
#   delta_eq = (N / K)^(2/3),  centre height z = (R - delta_eq) / cos alpha.
# The concave-crease rule 2e of rutlab.coupling.forces blends two facet contacts into one only
# where their Hertz patches overlap: here the contact points are 2 (R - delta) sin alpha = 34.4,
# 67.8 and 99.1 mm apart against a_1 + a_2 = 2 sqrt(R delta) = 18.1-18.9 mm (rho = 1.9 and more),
# so both are full contacts at every angle.  (Before the patch test, w = (1 - cos 2 alpha) / (1 - cos 45)
# = 0.206 and 0.799 at 10 and 20 deg weighted them and the overlaps came out 1.401 and 1.073 x
# delta_eq: the groove was too soft.)  Asserted after 0.3 s (restitution 0.1): both
# contacts facets, each force N along its facet normal, the two equal (1e-9), the vertical sum
# m g, the overlaps delta_eq, the centre at x = 0 and at z, the sphere at rest.  Measured
# (2026-12-24), what is left of the decaying bounce: N and the vertical sum 0.7e-7 .. 1.3e-7
# relative, overlaps and z 2.7e-7 .. 7.0e-7 of delta_eq, speed 1.4e-8 .. 2.7e-8 m/s, resultant
# with gravity 0.7e-7 .. 1.3e-7 m g; asserted within 1e-5 (speed 1e-6 m/s; x and the horizontal
# sum within 1e-9 of delta_eq and m g: the set-up is mirror-symmetric); these are the physical
# tolerances, each followed by a regression band (in the test).
# (issue 18: while the weight was a step between the deeper and the shallower contact, 10 deg
# gave 0.34 / 1.66 x N.)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("degrees", [10, 20, 30])
def test_c4_concave_groove_two_facet_contacts(degrees):
    alpha = math.radians(degrees)
    fem = v_groove(alpha)
    g, young, nu, rho = 9.81, 1e7, 0.3, 2600.0
    soft = Material("gravel", young=young, poisson=nu, density=rho, friction=0.0, restitution=0.1)
    z0 = R / math.cos(alpha)
    dem = one_sphere(R, (0.0, 0.5, z0), material=soft, gravity=(0, 0, -g))
    model, state = couple(dem, fem, "top", material=Material("plate", young=young, poisson=nu,
                                                             friction=0.0, restitution=0.1))
    m = rho * 4.0 / 3.0 * math.pi * R**3
    k_hertz = 4.0 / 3.0 * math.sqrt(R) / (2.0 * (1.0 - nu**2) / young)   # E* of two equal materials
    n_closed = m * g / (2 * math.cos(alpha))
    delta_eq = (n_closed / k_hertz) ** (2.0 / 3.0)
    assert 2 * (R - delta_eq) * math.sin(alpha) > 1.9 * 2 * math.sqrt(R * delta_eq)     # separate patches
    run(model, state, 0.3, 2e-5)
    c = state.coupling.contacts()
    assert c["force"].shape[0] == 2 and set(c["kind"].tolist()) == {FACET}
    normal = np.linalg.norm(c["force"], axis=1)
    np.testing.assert_allclose(normal, n_closed, rtol=1e-5)
    np.testing.assert_allclose(normal, n_closed, rtol=5e-7)        # regression band (below)
    assert abs(normal[0] - normal[1]) <= 1e-9 * n_closed
    assert abs(normal[0] - normal[1]) <= ROUND_OFF_BAND * n_closed   # achieved 7.4e-14
    # the face on the side x < 0 of the crease has the normal (+sin alpha, 0, cos alpha)
    facet_normals = np.array([[-math.copysign(math.sin(alpha), x), 0.0, math.cos(alpha)] for x in c["point"][:, 0]])
    np.testing.assert_allclose(c["force"] / normal[:, None], facet_normals, atol=1e-9)
    total = c["force"].sum(axis=0)
    assert total[2] == pytest.approx(m * g, rel=1e-5)
    assert abs(total[0]) < 1e-9 * m * g
    np.testing.assert_allclose(c["overlap"], delta_eq, rtol=1e-5)
    ds = state.dem
    z_eq = (R - delta_eq) / math.cos(alpha)
    assert abs(ds.body_position[0, 0]) < 1e-9 * delta_eq
    assert ds.body_position[0, 2] == pytest.approx(z_eq, abs=1e-5 * delta_eq)
    assert np.linalg.norm(ds.body_velocity[0]) < 1e-6
    assert np.linalg.norm(ds.body_force[0]) < 1e-5 * m * g         # body_force includes gravity
    # regression bands, about 4x the achieved (2026-12-24, with rule 2e's patch separation; worst
    # of 10/20/30 deg): N and the vertical sum 1.3e-7 relative, overlaps 6.9e-7 and z 7.0e-7 of
    # delta_eq, speed 2.7e-8 m/s, resultant with gravity 1.3e-7 m g; the mirror-symmetric parts at
    # round-off (horizontal sum 1.3e-14 m g, x 1.7e-15 delta_eq)
    assert total[2] == pytest.approx(m * g, rel=5e-7)
    assert abs(total[0]) < ROUND_OFF_BAND * m * g
    np.testing.assert_allclose(c["overlap"], delta_eq, rtol=3e-6)
    assert abs(ds.body_position[0, 0]) < ROUND_OFF_BAND * delta_eq
    assert ds.body_position[0, 2] == pytest.approx(z_eq, abs=3e-6 * delta_eq)
    assert np.linalg.norm(ds.body_velocity[0]) < 1e-7
    assert np.linalg.norm(ds.body_force[0]) < 5e-7 * m * g


# ---------------------------------------------------------------------------------------------
# Shallow concave crease (a dent): faces inclined +-1.5 degrees.  A sphere pressed into it must
# act as one contact, not two (rule 2e of rutlab.coupling.forces): the two contact points are
# 5 mm apart against Hertz radii of 10 mm (one patch), so w = (1 - cos 3 deg) / (1 - cos 45 deg)
# = 0.00468 (raised by the patch separation term only where one overlap is nearly gone), and
# each facet contact carries W_i = w + (1 - w) F_i / (F_1 + F_2)
# (F_i = K delta_i^1.5, delta_i = R - d_i, the closed form per facet), so the total is the
# Hertz-weighted blend of the two, about one contact's worth (W_1 + W_2 = 1 + w), and it is
# continuous along a traverse across the crease line.
# ---------------------------------------------------------------------------------------------
def test_shallow_concave_crease_acts_as_one_contact():
    beta = math.radians(1.5)
    fem = v_groove(beta)
    z = R - DELTA
    model, state = couple(one_sphere(R, (0.0, 0.5, z), fixed=True), fem, "top")
    K = _stiffness(model)
    w_small = (1 - math.cos(2 * beta)) / (1 - math.cos(math.radians(45)))
    normals = [np.array([math.sin(beta), 0, math.cos(beta)]), np.array([-math.sin(beta), 0, math.cos(beta)])]
    totals, delta_max = [], 0.0
    for x in np.linspace(-0.02, 0.02, 81):
        c = place(model, state, (x, 0.5, z))
        p = np.array([x, z])
        d = [p @ n[[0, 2]] for n in normals]          # both faces pass through the crease line
        # face i is touched on its facet while the centre projects onto it (|x| <= z tan beta on
        # the far side); beyond that its closest point is the crease edge, dropped (rule 2b)
        on_face = [x <= z * math.tan(beta), x >= -z * math.tan(beta)]
        delta = [R - di if ok else 0.0 for di, ok in zip(d, on_face)]
        force = [K * dl**1.5 if dl > 0 else 0.0 for dl in delta]
        deep = int(np.argmax(force))
        share = 0.5 * min(1.0, max(0.0, (min(force) / max(force) - 0.9) / 0.1))   # CREASE_BLEND 0.1
        # the patches part (rule 2e): contact points q_i = p - d_i n_i, radii sqrt(R delta_i)
        q = [p - di * n[[0, 2]] for di, n in zip(d, normals)]
        rho = np.linalg.norm(q[0] - q[1]) / sum(math.sqrt(R * max(dl, 0.0)) for dl in delta)
        u = min(1.0, max(0.0, (rho - 0.5) / 0.5))                                 # PATCH_PARTING 0.5
        w = w_small + (1 - w_small) * u * u * (3 - 2 * u)
        expected = np.zeros(3)
        for i in range(2):
            if force[0] > 0 and force[1] > 0:
                weight = 1 - (1 - w) * share if i == deep else w + (1 - w) * share
            else:
                weight = 1.0
            expected += weight * force[i] * normals[i]
        delta_max = max(delta_max, *delta)
        total = c["force"].sum(axis=0)
        # physical tolerance 1e-9, then the round-off band: achieved (Dec 2026) 1.9e-11 N,
        # 2.6e-14 K delta^1.5
        for tol in (1e-9, ROUND_OFF_BAND):
            np.testing.assert_allclose(total, expected, rtol=tol, atol=tol * K * DELTA**1.5)
        totals.append(total)
    # continuous across the crease line: no step between neighbouring points of the traverse
    # (dx = 0.5 mm) beyond the smooth variation of the weighted forces, (1 + w) dF/dx dx with
    # dF/dx = 1.5 K delta^0.5 sin(beta), plus the w F step where a contact leaves its facet
    dx = 0.04 / 80
    smooth = (1 + w_small) * 1.5 * K * math.sqrt(delta_max) * math.sin(beta) * dx
    steps = np.linalg.norm(np.diff(np.array(totals), axis=0), axis=1)
    assert steps.max() <= smooth + w_small * K * delta_max**1.5
    # at the crease line the total is (1 + w) K delta^1.5 cos(beta), not twice that
    c = place(model, state, (0.0, 0.5, z))
    # physical tolerance 1e-9; achieved (Dec 2026) 0, round-off band
    for tol in (1e-9, ROUND_OFF_BAND):
        assert c["force"].sum(axis=0)[2] == pytest.approx((1 + w_small) * K * (R - z * math.cos(beta)) ** 1.5
                                                          * math.cos(beta), rel=tol)


# ---------------------------------------------------------------------------------------------
# Curved surface: a cylinder of radius 0.5 meshed with 24 x 4 quads (outward normals).  The
# contact force points along the line from the closest point of the meshed surface to the
# centre (facet normal inside a facet, the edge normal at an edge) and its magnitude is
# K delta^1.5 with delta = R - distance.
# ---------------------------------------------------------------------------------------------
def test_force_along_the_true_normal_on_a_meshed_cylinder():
    rc, na, nz = 0.5, 24, 4
    th = np.linspace(0, 2 * np.pi, na, endpoint=False)
    zs = np.linspace(0.0, 1.0, nz + 1)
    x = np.array([[rc * math.cos(t), rc * math.sin(t), z] for z in zs for t in th])
    quads = []
    for k in range(nz):
        for i in range(na):
            a, b = k * na + i, k * na + (i + 1) % na
            quads.append([a, b, b + na, a + na])
    fem = surface_model(x, quads)
    model, state = couple(one_sphere(R, (0.7, 0.0, 0.5), fixed=True), fem, "top")
    K = _stiffness(model)
    seg_x = state.fem.x
    rng = np.random.default_rng(3)
    for phi in rng.uniform(0, 2 * np.pi, 30):
        p = np.array([(rc + R - 0.01) * math.cos(phi), (rc + R - 0.01) * math.sin(phi), 0.5])
        c = place(model, state, p)
        assert c["force"].shape[0] == 1
        q = c["point"][0]
        f = c["force"][0]
        # the closest point: brute force over all segments' closest points (the distance |d|: a
        # segment on the far side has the centre behind its border, d < 0)
        from rutlab.coupling.inside_outside import closest_point
        best = min(abs(closest_point(seg_x, *sg, *p)[-1]) for sg in model.coupling.topology.segment_nodes)
        assert np.linalg.norm(p - q) == pytest.approx(best, rel=1e-12)
        np.testing.assert_allclose(f / np.linalg.norm(f), (p - q) / np.linalg.norm(p - q), atol=1e-12)
        assert np.linalg.norm(f) == pytest.approx(K * (R - best) ** 1.5, rel=1e-10)
        assert np.linalg.norm(f) == pytest.approx(K * (R - best) ** 1.5, rel=ROUND_OFF_BAND)  # achieved 1.1e-14


# ---------------------------------------------------------------------------------------------
# C8: a dimer lying across a quad edge, one member on each quad: two contacts, each M g / 2,
# no rotation; slid along the edge direction the forces stay constant.
# ---------------------------------------------------------------------------------------------
def test_c8_dimer_across_an_edge():
    g = 9.81
    r = 0.05
    dimer = templates.from_spheres([(-0.06, 0, 0), (0.06, 0, 0)], [r, r])
    soft = Material("gravel", young=1e7, poisson=0.3, density=2600.0, friction=0.5, restitution=0.1)
    b = ModelBuilder(gravity=(0, 0, -g))
    b.add_material(soft)
    b.add_particle(dimer, "gravel", (0.25, 0.4, r))   # members at x = 0.19 and 0.31, edge x = 0.25
    dem = b.build()
    model, state = couple(dem, fixed_plate(), "z1", material=Material("plate", young=1e7, poisson=0.3,
                                                                      restitution=0.1))
    M = model.dem.body_mass[0]
    run(model, state, 0.3, 2e-5)
    c = state.coupling.contacts()
    assert c["force"].shape[0] == 2
    assert sorted(c["segment"].tolist()) != [c["segment"][0]] * 2   # one member on each quad
    # physical tolerance 1e-3 (as C2), no rotation to 1e-8 rad/s; regression bands: about 4x the
    # achieved (Dec 2026) 4.0e-10 relative on the forces, and the rotation exactly 0 (mirror
    # symmetry) held at round-off
    np.testing.assert_allclose(c["force"][:, 2], M * g / 2, rtol=1e-3)
    np.testing.assert_allclose(c["force"][:, 2], M * g / 2, rtol=1.6e-9)
    np.testing.assert_allclose(state.dem.body_angular_velocity[0], 0.0, atol=1e-8)
    np.testing.assert_allclose(state.dem.body_angular_velocity[0], 0.0, atol=ROUND_OFF_BAND)
    # kinematic slide along y (across the edges y = 0.5, 0.75): both forces unchanged
    x0 = state.dem.body_position[0].copy()
    fz = place(model, state, x0)["force"][:, 2].copy()
    for y in np.linspace(0.0, 0.45, 91):
        c = place(model, state, x0 + (0, y, 0))
        assert c["force"].shape[0] == 2
        # physical tolerance 1e-9; achieved (Dec 2026) 0, round-off band
        for tol in (1e-9, ROUND_OFF_BAND):
            np.testing.assert_allclose(np.sort(c["force"][:, 2]), np.sort(fz), rtol=tol)
