"""Relative damping (rutlab.fem.damping): f_a = -alpha m_a (v_a - V - Omega x (x_a - X))."""

import numpy as np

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
    assert np.all(f[tied] == 0.0)
