"""Pressurised thick-walled cylinder, plane strain (verification.md 5.5).

Quarter ring A = 0.10 m, B = 0.15 m, one element thick (u_z = 0 on all nodes), symmetry
u_y = 0 on theta = 0 and u_x = 0 on theta = 90 deg, follower pressure on r = A, ramped and then
held, dynamic relaxation with mass damping.

Small strain (linear elastic, E = 1e7 Pa, nu = 0.3, p = 1e4 Pa), Lame plane strain:
    u(r) = (1 + nu)/E p A^2/(B^2 - A^2) [(1 - 2 nu) r + B^2 / r]     (1 %)
Large strain (incompressible Mooney-Rivlin C10 = 0.5, C01 = 0.1 MPa; K/mu = 500):
    P = (C10 + C01)[2 ln(la/lb) + lb^-2 - la^-2],  b^2 = B^2 + a^2 - A^2
    table: la = 1.25 at P = 229.886 kPa (b/B = 1.1180), la = 1.50 at 340.506 kPa (b/B = 1.2472)
    radii within 1 %, volume (J) within 0.5 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.fem import (
    FemModelBuilder,
    FemOptions,
    LinearElastic,
    MooneyRivlin,
    init_state,
    stable_time_step,
    step,
)
from rutlab.fem.box import ring_mesh

A, B = 0.10, 0.15


def _ring_model(material, pressure, t_ramp, damping, nr=8, nt=16):
    mesh = ring_mesh(A, B, np.pi / 2, nr, nt, 0.008)
    b = FemModelBuilder(mesh, {"all": material}, options=FemOptions(mass_damping=damping))
    b.fix(np.arange(mesh.node_count), "z")
    b.fix("y0", "y")
    b.fix("y1", "x")
    b.add_pressure("x0", [(0.0, 0.0), (t_ramp, pressure)])
    return b.build()


def _relax(model, t_end):
    st = init_state(model)
    stable_time_step(model, st)
    while st.time < t_end:
        step(model, st, st.time_step_limit)  # automatic step: estimate at the current shape
    return st


def _radii(model, st):
    X = model.node_reference
    r0 = np.linalg.norm(X[:, :2], axis=1)
    r = np.linalg.norm(st.x[:, :2], axis=1)
    inner, outer = np.isclose(r0, A), np.isclose(r0, B)
    return r[inner], r[outer]


def test_lame_small_strain():
    E, nu, p = 1e7, 0.3, 1e4
    rho = 1000.0
    model = _ring_model(LinearElastic(E, nu, rho), p, 5e-3, damping=400.0)
    st = _relax(model, 0.04)
    ra, rb = _radii(model, st)
    u = lambda r: (1 + nu) / E * p * A**2 / (B**2 - A**2) * ((1 - 2 * nu) * r + B**2 / r)
    assert (ra - A).mean() == pytest.approx(u(A), rel=1e-2)
    assert (rb - B).mean() == pytest.approx(u(B), rel=1e-2)
    assert np.ptp(ra) < 1e-2 * u(A)  # axisymmetric
    assert st.energy_hourglass < 0.01 * st.energy_internal


@pytest.mark.slow
@pytest.mark.parametrize("lam_a, p_kpa, b_ratio", [(1.25, 229.886, 1.1180), (1.50, 340.506, 1.2472)])
def test_mooney_rivlin_large_strain_inflation(lam_a, p_kpa, b_ratio):
    c10, c01 = 0.5e6, 0.1e6
    mu = 2 * (c10 + c01)
    rho = 1000.0
    model = _ring_model(MooneyRivlin(c10, c01, 500 * mu, rho), p_kpa * 1e3, 0.03, damping=150.0)
    st = _relax(model, 0.08)
    ra, rb = _radii(model, st)
    assert ra.mean() / A == pytest.approx(lam_a, rel=1e-2)
    assert rb.mean() / B == pytest.approx(b_ratio, rel=1e-2)
    # volume: deformed ring area (plane strain) vs reference, J within 0.5 %
    area0 = np.pi / 4 * (B**2 - A**2)
    area = np.pi / 4 * (rb.mean() ** 2 - ra.mean() ** 2)
    assert area / area0 == pytest.approx(1.0, abs=5e-3)
    assert st.energy_hourglass < 0.05 * st.energy_internal


def test_closed_ring_has_no_seam():
    """``ring_mesh(closed=True)``: the nodes at theta = 2 pi are those at theta = 0 (no duplicate
    positions), and the free faces (faces of one element only) are exactly the inner, outer and
    two end surfaces; a full turn without ``closed`` keeps a seam (two y faces)."""
    from rutlab.fem.mesh import HEX_FACES

    nr, nt = 3, 24
    for closed in (True, False):
        mesh = ring_mesh(A, B, 2 * np.pi, nr, nt, 0.008, closed=closed)
        x = mesh.node_position
        unique = np.unique(np.round(x / 1e-9).astype(np.int64), axis=0)
        assert (len(unique) == len(x)) == closed
        faces = np.sort(mesh.element_nodes[:, HEX_FACES].reshape(-1, 4), axis=1)
        keys, counts = np.unique(faces, axis=0, return_counts=True)
        free = {tuple(k) for k in keys[counts == 1]}
        named = {tuple(sorted(f)) for name in ("x0", "x1", "z0", "z1") for f in mesh.surfaces[name]}
        if closed:
            assert len(x) == (nr + 1) * nt * 2 and "y0" not in mesh.surfaces and "y0" not in mesh.node_sets
            assert free == named
        else:
            assert free == named | {tuple(sorted(f)) for name in ("y0", "y1") for f in mesh.surfaces[name]}
    with pytest.raises(InputError) as err:
        ring_mesh(A, B, np.pi, nr, nt, 0.008, closed=True)
    assert err.value.field == "ring_mesh.angle"


def test_lame_on_the_closed_ring():
    """The full closed ring (no symmetry conditions, only u_z = 0) under internal pressure gives
    the Lame plane-strain displacement of the module docstring within 1 %, axisymmetric."""
    E, nu, p = 1e7, 0.3, 1e4
    mesh = ring_mesh(A, B, 2 * np.pi, 4, 48, 0.008, closed=True)
    b = FemModelBuilder(mesh, {"all": LinearElastic(E, nu, 1000.0)}, options=FemOptions(mass_damping=400.0))
    b.fix(np.arange(mesh.node_count), "z")
    b.add_pressure("x0", [(0.0, 0.0), (5e-3, p)])
    model = b.build()
    st = _relax(model, 0.04)
    ra, rb = _radii(model, st)
    u = lambda r: (1 + nu) / E * p * A**2 / (B**2 - A**2) * ((1 - 2 * nu) * r + B**2 / r)
    assert (ra - A).mean() == pytest.approx(u(A), rel=1e-2)
    assert (rb - B).mean() == pytest.approx(u(B), rel=1e-2)
    assert np.ptp(ra) < 1e-2 * u(A)
