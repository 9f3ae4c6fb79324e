"""Sphere-segment contact beyond one radius: the centre behind the surface.

A soft tread is pressed in by a grain's corner (a member sphere of a clump) deeper than the
sphere's radius: the centre lies behind the surface, inside the body.  The contact is then that of
an interior point with the body's nearest surface point (``rutlab.coupling.forces``, rules 0 and
2f): overlap delta = r + dist, dist the distance from the centre to the surface, the force along
the way out.  Closed forms for the meshes of ``reference/verification.md`` 4.4 (C1 flat, C3 convex
ridge, C4 concave groove), a sphere of radius R held at a depth h behind the surface, K = (4/3) E*
sqrt(R) on a fixed (rigid) mesh, |F| = K delta^1.5:

* flat mesh: dist = h, normal +z, everywhere, also exactly below a mesh line or a node (before,
  the contact was lost there: no facet region holds such a centre and the edge rule was
  one-sided);
* concave groove (faces z = |x| tan a): behind the valley line, within |x| < h tan a (where no
  face region holds the centre), dist = sqrt(x^2 + h^2) to the valley line, normal (-x, 0, h) /
  dist; beyond, the face: dist = h cos a + |x| sin a, normal (+-sin a, 0, cos a);
* convex ridge (faces z = -|x| tan t): the nearest face plane, dist = h cos t - |x| sin t, normal
  (-+sin t, 0, cos t) (inside a convex body the distance to the surface is that to the nearest
  face plane); before, both faces were contacts within |x| < h tan t and their crease weights made
  the force jump as the deeper face's region was entered.
"""

import math

import numpy as np
import pytest
from coupling_helpers import couple, fixed_plate, one_sphere, place, surface_model, v_groove
from test_layer_contact import layered_plate

from rutlab.contact.laws.bonded_layer import layer_factor
from rutlab.contact.materials import Material
from rutlab.coupling import run
from rutlab.coupling.inside_outside import EDGE, FACET, NODE, closest_point

R = 0.1
DEPTH = 0.3 * R
"""Depth h of the centre behind the surface: overlap 1.3 R and more."""

ROUND_OFF = 1e-10
"""verification.md 0: identities hold to round-off, 1e-10 relative."""


def _stiffness(model):
    return 4.0 / 3.0 * model.coupling.pair_e_star[0] * math.sqrt(R)


def _one_contact(c, p):
    assert c["force"].shape[0] == 1, f"{c['force'].shape[0]} contacts at {p}"
    return c["force"][0], int(c["kind"][0])


UNIT = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0], [0.0, 1.0, 0]])


def test_behind_an_edge_or_a_node_the_distance_is_negative_and_the_normal_points_out():
    """Closest point of a centre behind the unit square, beyond an edge and beyond a node: the
    border point q, d = -|p - q|, n = (q - p)/|q - p| (the way out)."""
    for p, kind, q in (((1.3, 0.5, -0.1), EDGE, (1.0, 0.5, 0.0)), ((1.3, 1.3, -0.1), NODE, (1.0, 1.0, 0.0))):
        k, _, _, _, qx, qy, qz, nx, ny, nz, d = closest_point(UNIT, 0, 1, 2, 3, *p)
        out = np.subtract(q, p)
        assert k == kind and (qx, qy, qz) == pytest.approx(q, abs=1e-15)
        assert d == pytest.approx(-np.linalg.norm(out), rel=1e-14)
        np.testing.assert_allclose([nx, ny, nz], out / np.linalg.norm(out), rtol=1e-14)


@pytest.mark.parametrize("path", [((0.02, 0.05), (0.97, 0.83)), ((0.01, 0.5), (0.99, 0.5)),
                                  ((0.05, 0.05), (0.95, 0.95))], ids=["oblique", "along_a_mesh_line",
                                                                      "through_nodes"])
def test_flat_mesh_holds_a_centre_behind_it_everywhere(path):
    """C1 with the centre 0.3 R behind the flat 4 x 4 mesh (overlap 1.3 R): one contact, K (1.3
    R)^1.5 along +z to round-off at every point, below facets, mesh lines and nodes."""
    (a, b) = path
    z = -DEPTH
    model, state = couple(one_sphere(R, (a[0], a[1], z), fixed=True), fixed_plate(), "z1")
    expected = _stiffness(model) * (R + DEPTH) ** 1.5
    kinds = set()
    for t in np.linspace(0.0, 1.0, 401):
        p = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), z)
        f, kind = _one_contact(place(model, state, p), p)
        kinds.add(kind)
        assert f[2] == pytest.approx(expected, rel=ROUND_OFF)
        assert abs(f[0]) <= ROUND_OFF * expected and abs(f[1]) <= ROUND_OFF * expected
    if path[0] == (0.02, 0.05):
        assert FACET in kinds
    else:
        assert EDGE in kinds or NODE in kinds      # the path really is below the mesh lines


@pytest.mark.parametrize("degrees", [10, 20])
def test_concave_groove_holds_a_centre_behind_its_valley(degrees):
    """C4's groove with the centre 0.3 R behind the valley line, moved across it: the closed form
    of the module docstring (valley line within |x| < h tan a, the faces beyond), one contact."""
    alpha = math.radians(degrees)
    model, state = couple(one_sphere(R, (0.0, 0.5, -DEPTH), fixed=True), v_groove(alpha), "top")
    K = _stiffness(model)
    shadow = DEPTH * math.tan(alpha)
    kinds = []
    for x in np.linspace(-3 * shadow, 3 * shadow, 601):
        p = (x, 0.5, -DEPTH)
        f, kind = _one_contact(place(model, state, p), p)
        if abs(x) < shadow:
            dist = math.hypot(x, DEPTH)
            n = np.array([-x, 0.0, DEPTH]) / dist
        else:
            dist = DEPTH * math.cos(alpha) + abs(x) * math.sin(alpha)
            n = np.array([math.copysign(math.sin(alpha), -x), 0.0, math.cos(alpha)])
        if abs(abs(x) - shadow) > 1e-9:
            assert kind == (EDGE if abs(x) < shadow else FACET)
        kinds.append(kind)
        np.testing.assert_allclose(f, K * (R + dist) ** 1.5 * n, rtol=ROUND_OFF, atol=ROUND_OFF * K * R**1.5)
    assert EDGE in kinds and FACET in kinds


def _roof(half_angle):
    """C3's convex ridge along the y axis: faces z = -|x| tan t."""
    s = math.tan(half_angle)
    x = np.array([[-1.0, 0.0, -s], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 1.0, -s],
                  [1.0, 0.0, -s], [1.0, 1.0, -s]])
    return surface_model(x, [[0, 1, 2, 3], [1, 4, 5, 2]])


@pytest.mark.parametrize("degrees", [5, 10])
def test_convex_ridge_pushes_a_centre_behind_it_out_through_the_nearest_face(degrees):
    """C3's ridge (5 and 10 degrees: the kink of a tire meshed 72 and 36 around) with the centre
    0.3 R behind the ridge line, moved across it: one facet contact, the nearest face plane (module
    docstring); at x = 0 the two faces are equally near (either normal)."""
    theta = math.radians(degrees)
    model, state = couple(one_sphere(R, (-0.07, 0.5, -DEPTH), fixed=True), _roof(theta), "top")
    K = _stiffness(model)
    for x in np.linspace(-0.07, 0.07, 1401):
        p = (x, 0.5, -DEPTH)
        f, kind = _one_contact(place(model, state, p), p)
        assert kind == FACET
        dist = DEPTH * math.cos(theta) - abs(x) * math.sin(theta)
        magnitude = K * (R + dist) ** 1.5
        if abs(x) < 1e-12:
            assert np.linalg.norm(f) == pytest.approx(magnitude, rel=ROUND_OFF)
            continue
        n = np.array([math.copysign(math.sin(theta), x), 0.0, math.cos(theta)])
        np.testing.assert_allclose(f, magnitude * n, rtol=ROUND_OFF, atol=ROUND_OFF * K * R**1.5)


def test_resting_sphere_pressed_deeper_than_its_radius_into_a_layer_settles_at_the_closed_form():
    """A 5 mm grain on a 12 mm layer (the tread over the belts) loaded to the layered Hertz force of
    an overlap of 1.3 r (F = (4/3) E* r^(1/2) delta^(3/2) g(sqrt(r delta) / h), Dimitriadis et al.
    2002, test_layer_contact): it comes to rest there, the centre 0.3 r behind the surface, the
    contact force equal to the load (1e-3, what is left of the decaying bounce after 0.05 s)."""
    radius, h = 0.005, 0.012
    delta = 1.3 * radius
    soft = Material("gravel", young=1e9, poisson=0.3, density=2600.0, friction=0.5, restitution=0.1)
    rubber = Material("tread", young=2e7, poisson=0.49, restitution=0.1)
    probe = one_sphere(radius, (0.375, 0.375, radius), material=soft)
    model, _ = couple(probe, layered_plate(h), "z1", material=rubber, layer_substrate=("substrate",))
    e_star = model.coupling.pair_e_star[0]
    load = 4.0 / 3.0 * e_star * math.sqrt(radius) * delta**1.5 * layer_factor(math.sqrt(radius * delta) / h)
    g = load / model.dem.body_mass[0]
    dem = one_sphere(radius, (0.375, 0.375, radius), material=soft, gravity=(0, 0, -g))
    model, state = couple(dem, layered_plate(h), "z1", material=rubber, layer_substrate=("substrate",))
    run(model, state, 0.05, 2e-6, check_every=0)
    c = state.coupling.contacts()
    assert c["force"].shape[0] == 1 and int(c["kind"][0]) == FACET
    assert c["overlap"][0] == pytest.approx(delta, rel=1e-3)
    assert state.dem.body_position[0, 2] == pytest.approx(radius - delta, rel=1e-2)
    assert c["force"][0, 2] == pytest.approx(load, rel=1e-3)
