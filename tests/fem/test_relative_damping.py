"""Relative damping (rutlab.fem.damping): f_a = -alpha m_a (v_a - V - Omega x (x_a - X)), its
reaction on the body's tied nodes."""

import numpy as np
import pytest

from rutlab.fem import FemModelBuilder, MooneyRivlin, init_state
from rutlab.fem.box import box_mesh
from rutlab.fem.damping import relative_damping_force


def _model():
    mesh = box_mesh(shape=(3, 2, 2), size=(0.3, 0.2, 0.2))
    b = FemModelBuilder(mesh, {"all": MooneyRivlin(c10=0.5e6, c01=0.1e6, bulk=50e6, density=1100)})
    b.add_rigid_body("hub", "x0", mass=2.0, inertia=np.eye(3) * 0.01, center=(0.0, 0.1, 0.1),
                     velocity={d: 0.0 for d in ("x", "y", "z", "rx", "ry", "rz")})
    return b.build()


def test_rigid_motion_is_not_damped():
    """Every node moving with the body (V + Omega x r) gets exactly zero force (to round-off)."""
    m = _model()
    s = init_state(m)
    V, W = np.array([1.0, -0.5, 0.2]), np.array([0.3, 2.0, -1.0])
    s.body_velocity[0], s.body_omega[0] = V, W
    s.v[:] = V + np.cross(W, s.x - s.body_position[0])
    f = relative_damping_force(m, s, "hub", 100.0)
    assert np.abs(f).max() < 1e-12 * 100.0 * m.node_mass.max() * 3.0


def test_deformation_velocity_is_damped_exactly():
    """A velocity u on top of the rigid motion gives f = -alpha m u on the free nodes, 0 on tied ones."""
    m = _model()
    s = init_state(m)
    W = np.array([0.0, 3.0, 0.0])
    s.body_omega[0] = W
    rng = np.random.default_rng(1)
    u = rng.normal(size=s.v.shape)
    s.v[:] = np.cross(W, s.x - s.body_position[0]) + u
    alpha = 42.0
    f = relative_damping_force(m, s, "hub", alpha)
    tied = m.body_node
    free = np.setdiff1d(np.arange(m.node_count), tied)
    np.testing.assert_allclose(f[free], -alpha * m.node_mass[free, None] * u[free], rtol=1e-12, atol=1e-15)


def test_the_damping_is_internal_and_dissipative():
    """Newton's third law (module docstring): the tied nodes take the reaction, so the forces on
    all nodes sum to zero and so do their moments about the body's reference point X (to
    round-off, against the free nodes' resultant); the tied nodes' forces are a rigid-link field
    c + d x r.  The power of the damping on the motion relative to the body is
    -alpha sum m u^2 exactly, the rigid motion's share of the total power is zero, so the total
    power sum f . v = -alpha sum_free m |u|^2 <= 0 for any motion."""
    m = _model()
    s = init_state(m)
    rng = np.random.default_rng(7)
    s.x += 0.01 * rng.normal(size=s.x.shape)                  # a deformed mesh, off the reference point
    V, W = np.array([0.4, -0.2, 0.1]), np.array([0.5, -1.5, 2.0])
    s.body_velocity[0], s.body_omega[0] = V, W
    u = rng.normal(size=s.v.shape)
    r = s.x - s.body_position[0]
    s.v[:] = V + np.cross(W, r) + u
    tied = m.body_node
    free = np.setdiff1d(np.arange(m.node_count), tied)
    s.v[tied] = V + np.cross(W, r[tied])                      # tied nodes move with the body
    alpha = 30.0
    f = relative_damping_force(m, s, "hub", alpha)
    scale = np.abs(f[free]).sum()
    np.testing.assert_allclose(f.sum(axis=0), 0.0, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(np.cross(r, f).sum(axis=0), 0.0, rtol=0, atol=1e-12 * scale * np.abs(r).max())
    # the tied nodes' forces: a rigid-link field, g = c + d x r, fitted exactly by least squares
    g, rt = f[tied], r[tied]
    basis = np.zeros((3 * tied.size, 6))
    for i in range(3):
        basis[i::3, i] = 1.0
        e = np.eye(3)[i]
        basis[:, 3 + i] = np.cross(e, rt).ravel()
    coef = np.linalg.lstsq(basis, g.ravel(), rcond=None)[0]
    np.testing.assert_allclose(basis @ coef, g.ravel(), rtol=0, atol=1e-12 * scale)
    power = float(np.einsum("ni,ni->", f, s.v))
    expected = -alpha * float(np.sum(m.node_mass[free] * np.einsum("ni,ni->n", u[free], u[free])))
    assert power == pytest.approx(expected, rel=1e-10)
    assert power < 0.0


def test_tied_nodes_on_one_line_cannot_take_the_reaction_moment():
    """The reaction's rigid-link field needs tied nodes off one line (J_c regular); on a line the
    kernel refuses (relative_damping_force turns that into an InputError naming the body)."""
    from rutlab.fem.damping import _damping_kernel

    m = _model()
    s = init_state(m)
    s.v[:] = np.random.default_rng(3).normal(size=s.v.shape)
    on_line = np.flatnonzero((np.abs(s.x[:, 1]) < 1e-12) & (np.abs(s.x[:, 2]) < 1e-12))   # the edge y = z = 0
    assert on_line.size >= 3
    f = np.empty_like(s.x)
    assert not _damping_kernel(s.x, s.v, m.node_mass, on_line, s.body_position[0], s.body_velocity[0],
                               s.body_omega[0], 10.0, f)
    assert _damping_kernel(s.x, s.v, m.node_mass, m.body_node, s.body_position[0], s.body_velocity[0],
                           s.body_omega[0], 10.0, f)


def test_a_blown_up_state_gives_nan_not_an_exception():
    """A non-finite velocity (a run blowing up) passes on as NaN forces, for the solver's health
    check to report (tests/rigs/test_run_safety.py: exit 3), instead of failing in the solve."""
    m = _model()
    s = init_state(m)
    free = np.setdiff1d(np.arange(m.node_count), m.body_node)
    s.v[free[0], 0] = np.nan
    f = relative_damping_force(m, s, "hub", 10.0)
    assert np.isnan(f[m.body_node]).all()
