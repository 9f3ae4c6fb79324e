"""Local search on one segment: closest point, classification, shape functions.

References: ``reference/verification.md`` 4.1 (inside-outside: facet / edge / node) and 4.4 C5
(warped quad: nodes (0,0,0), (1,0,0), (1,1,h), (0,1,0), h = 0.05; the gap at 20 sample sphere
positions matches a brute-force closest point on the bilinear surface to 1e-6, independent of
the node numbering).
"""

import numpy as np
import pytest
from scipy.optimize import minimize

from rutlab.coupling.inside_outside import EDGE, FACET, NO_CONTACT, NODE, closest_point, shape_functions

WARPED = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.05], [0.0, 1.0, 0.0]])


def bilinear(x, u, v):
    n = np.array(shape_functions(u, v))
    return n @ x


def brute_force_distance(x, p):
    """Closest distance of p to the bilinear patch: 1001^2 grid, then a bounded local refine."""
    g = np.linspace(0.0, 1.0, 1001)
    u, v = np.meshgrid(g, g)
    u, v = u.ravel(), v.ravel()
    pts = (((1 - u) * (1 - v))[:, None] * x[0] + (u * (1 - v))[:, None] * x[1]
           + (u * v)[:, None] * x[2] + ((1 - u) * v)[:, None] * x[3])
    k = int(np.argmin(((pts - p) ** 2).sum(axis=1)))
    res = minimize(lambda w: float(((bilinear(x, w[0], w[1]) - p) ** 2).sum()), [u[k], v[k]],
                   bounds=[(0, 1), (0, 1)], method="L-BFGS-B", options={"ftol": 1e-15, "gtol": 1e-13})
    return float(np.sqrt(res.fun))


def test_warped_quad_gap_matches_brute_force_c5():
    rng = np.random.default_rng(5)
    points = rng.uniform([-0.4, -0.4, 0.1], [1.4, 1.4, 0.4], size=(20, 3))  # in front of the surface
    for p in points:
        kind, _, u, v, qx, qy, qz, nx, ny, nz, d = closest_point(WARPED, 0, 1, 2, 3, *p)
        assert kind != NO_CONTACT
        assert d == pytest.approx(brute_force_distance(WARPED, p), abs=1e-6)
        q = np.array([qx, qy, qz])
        # the returned point is on the surface at (u, v) and p = q + d n
        np.testing.assert_allclose(bilinear(WARPED, u, v), q, atol=1e-12)
        np.testing.assert_allclose(q + d * np.array([nx, ny, nz]), p, atol=1e-12)


@pytest.mark.parametrize("shift", [1, 2, 3])
def test_warped_quad_independent_of_node_numbering(shift):
    rng = np.random.default_rng(6)
    order = np.roll(np.arange(4), shift)
    for p in rng.uniform([-0.4, -0.4, 0.02], [1.4, 1.4, 0.4], size=(20, 3)):
        a = closest_point(WARPED, 0, 1, 2, 3, *p)
        b = closest_point(WARPED, *order, *p)
        assert a[0] == b[0]
        np.testing.assert_allclose(a[4:], b[4:], atol=1e-12)


UNIT = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])


@pytest.mark.parametrize("p, kind, local, q", [
    ((0.3, 0.6, 0.2), FACET, 0, (0.3, 0.6, 0.0)),
    ((0.5, -0.2, 0.1), EDGE, 0, (0.5, 0.0, 0.0)),     # beyond edge 0 (node 0 -> 1)
    ((1.3, 0.5, 0.1), EDGE, 1, (1.0, 0.5, 0.0)),
    ((0.4, 1.1, 0.1), EDGE, 2, (0.4, 1.0, 0.0)),
    ((-0.1, 0.7, 0.1), EDGE, 3, (0.0, 0.7, 0.0)),
    ((-0.2, -0.3, 0.1), NODE, 0, (0.0, 0.0, 0.0)),
    ((1.2, 1.2, 0.1), NODE, 2, (1.0, 1.0, 0.0)),
    ((0.5, 1.0, 0.1), EDGE, 2, (0.5, 1.0, 0.0)),      # exactly above an edge: the edge itself
    ((1.0, 1.0, 0.1), NODE, 2, (1.0, 1.0, 0.0)),      # exactly above a node: the node itself
])
def test_classification_on_a_unit_square(p, kind, local, q):
    k, loc, u, v, qx, qy, qz, nx, ny, nz, d = closest_point(UNIT, 0, 1, 2, 3, *p)
    assert (k, loc) == (kind, local)
    np.testing.assert_allclose([qx, qy, qz], q, atol=1e-12)
    diff = np.asarray(p) - np.asarray(q)
    assert d == pytest.approx(np.linalg.norm(diff), rel=1e-12)
    np.testing.assert_allclose([nx, ny, nz], diff / np.linalg.norm(diff), atol=1e-12)
    # the shape functions at (u, v) reproduce the contact point: sum N = 1, sum N x = q
    n = np.array(shape_functions(u, v))
    assert n.sum() == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(n @ UNIT, q, atol=1e-12)


def test_facet_behind_the_surface_has_negative_distance():
    k, _, _, _, _, _, _, _, _, nz, d = closest_point(UNIT, 0, 1, 2, 3, 0.5, 0.5, -0.01)
    assert k == FACET and nz == 1.0 and d == pytest.approx(-0.01)
