"""Periodic boundaries of the DEM (rutlab.dem.periodic), issue 16 §1.

Reference: the minimum-image convention (Allen & Tildesley, Computer Simulation of Liquids,
2nd ed. 2017, §1.6.3; LAMMPS and LIGGGHTS ``boundary p``).  A pair in contact across the boundary
must see the geometry of the same pair inside the domain, so its force, torque and history, and
the motion they cause, equal those of the translated pair up to the rounding of the translation:
positions of order 0.1 m carry ulps of 1e-17 m and the two copies round differently at every
step (measured: 4e-15 m apart after 1,100 steps), which the Hertz stiffness dF/d delta =
2 E* sqrt(R* delta) (at most 2 E* sqrt(R* r) = 8.5e5 N/m here) turns into a force difference.
The bounds: positions 1e-12 m, forces that stiffness times 1e-12 m (observed 6e-9 N at the
first touching step, where the overlap is smallest).  The neighbour list is compared, pair by
pair, with a brute-force minimum-image search.
"""

import numpy as np
import pytest

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.dem import ModelBuilder, step, templates
from rutlab.dem.neighbours import build_pairs
from rutlab.dem.quaternion import random_unit

L = 0.2
SHIFT = 0.05
"""The interior copy of a boundary-crossing pair is translated by this much along x (m)."""
GRAVEL = Material("gravel", young=1e8, poisson=0.3, density=2600.0, friction=0.5, restitution=0.5)
POSITION_ROUNDING = 1e-12
"""m: bound on the rounding difference of the positions of a periodic run and its interior copy."""
E_STAR = GRAVEL.young / (2.0 * (1.0 - GRAVEL.poisson**2))
FORCE_ROUNDING = 2.0 * E_STAR * np.sqrt(0.006 * 0.01) * POSITION_ROUNDING
"""N: the largest Hertz stiffness of the pairs below (R* <= 6 mm, delta <= 10 mm) x the position
rounding."""
DIMER = templates.from_spheres([[-0.006, 0.0, 0.0], [0.006, 0.0, 0.0]], [0.008, 0.008])


def _two_particles(x1, x2, tpl2, q2, *, periodic: bool):
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.add_material(GRAVEL)
    if periodic:
        b.set_periodic("x", 0.0, L)
    drift = -2.0                       # both drift in -x, so the periodic pair wraps around x = 0
    b.add_particle(templates.sphere(0.01), "gravel", x1, velocity=(drift - 0.5, 0.2, 0.0),
                   angular_velocity=(0.0, 30.0, 10.0))
    b.add_particle(tpl2, "gravel", x2, quaternion=q2, velocity=(drift + 0.5, -0.1, 0.05))
    return b.build()


@pytest.mark.parametrize("dimer", [False, True], ids=["spheres", "straddling-dimer"])
def test_a_pair_across_the_boundary_moves_as_the_same_pair_inside(dimer):
    # sphere 1 near x = 0, particle 2 near x = L: they meet across the boundary, approaching and
    # sliding (tangential history, friction, spin).  The dimer's centre lies 2 mm inside x = L,
    # so a member sphere sticks out across the boundary (a clump straddling it).  The interior
    # copy is translated so that particle 2's image lies next to sphere 1, with no periodicity.
    q2 = random_unit(1, np.random.default_rng(3))[0]
    if dimer:
        x1, x2, tpl = np.array([0.0225, 0.004, 0.0]), np.array([L - 0.002, 0.0, 0.0]), DIMER
    else:
        x1, x2, tpl = np.array([0.004, 0.0, 0.0]), np.array([L - 0.0185, 0.003, 0.001]), templates.sphere(0.012)
    mp, sp = _two_particles(x1, x2, tpl, q2, periodic=True)
    mi, si = _two_particles(x1 + (SHIFT, 0, 0), x2 + (SHIFT - L, 0, 0), tpl, q2, periodic=False)
    dt = 2e-6
    touched = 0
    for _ in range(4000):
        step(mp, sp, dt)
        step(mi, si, dt)
        touched += bool(np.any(si.body_force != 0.0))
        np.testing.assert_allclose(sp.body_force, si.body_force, rtol=1e-12, atol=FORCE_ROUNDING)
        np.testing.assert_allclose(sp.body_torque, si.body_torque, rtol=1e-12, atol=0.02 * FORCE_ROUNDING)
    assert touched > 20                                   # they were in contact for many steps
    assert sp.neighbour_builds > 2                        # and wrapped (clumps drift 16 mm in -x)
    expected = si.body_position.copy()
    expected[:, 0] = np.mod(expected[:, 0] - SHIFT, L)
    np.testing.assert_allclose(sp.body_position, expected, rtol=0, atol=POSITION_ROUNDING)
    assert np.all((sp.body_position[:, 0] >= 0.0) & (sp.body_position[:, 0] < L))
    np.testing.assert_allclose(sp.body_velocity, si.body_velocity, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sp.body_angular_velocity, si.body_angular_velocity, rtol=0, atol=1e-9)


def minimum_image_array(d, period):
    """The reference: d - L round(d / L) along the periodic axes (NumPy, vectorised)."""
    d = np.array(d, dtype=float)
    on = np.asarray(period) > 0.0
    d[..., on] -= period[on] * np.floor(d[..., on] / period[on] + 0.5)
    return d


@pytest.mark.parametrize("axes", ["x", "xy", "xyz"])
def test_the_neighbour_list_is_the_minimum_image_list(axes):
    rng = np.random.default_rng(11)
    n = 600
    box = np.array([0.2, 0.15, 0.12])
    period = np.array([box[d] if "xyz"[d] in axes else 0.0 for d in range(3)])
    x = rng.uniform(-0.01, 1.0, (n, 3)) * box              # some points just outside the period
    r = rng.uniform(0.004, 0.008, n)
    body = np.arange(n)
    skin = 0.002
    start, col, *_ = build_pairs(x, r, body, skin, (0.0, 0.0, 0.0), period)
    got = {(i, int(j)) for i in range(n) for j in col[start[i]:start[i + 1]]}
    d = minimum_image_array(x[None, :, :] - x[:, None, :], period)
    cut = r[:, None] + r[None, :] + skin
    want = {(i, j) for i, j in zip(*np.nonzero(np.einsum("ijk,ijk->ij", d, d) < cut * cut)) if j > i}
    assert got == want and len(want) > 300
    # every row once per pair: no duplicates from a wrapped stencil
    assert len(got) == col.shape[0]


def test_a_short_period_is_refused_with_the_range_it_needs():
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(GRAVEL)
    b.set_periodic("x", 0.0, 0.04)
    b.add_particle(templates.sphere(0.01), "gravel", (0.02, 0.0, 0.05))
    with pytest.raises(InputError, match=r"periodic\.x.*twice the interaction range"):
        b.build()


def test_a_wall_across_the_periodic_axis_is_refused():
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(GRAVEL)
    b.set_periodic("x", 0.0, L)
    b.add_wall((0.0, 0.0, 0.0), (0, 0, 1), "gravel", name="floor")          # allowed: normal along z
    b.add_wall((0.0, 0.0, 0.0), (1, 0, 0), "gravel", name="x_min")
    with pytest.raises(InputError, match=r"x_min.*does not cut the periodic axis x"):
        b.build()
    with pytest.raises(InputError, match="periodic.axis"):
        ModelBuilder().set_periodic("w", 0.0, 1.0)
    with pytest.raises(InputError, match="periodic.y"):
        ModelBuilder().set_periodic("y", 1.0, 0.5)


def test_a_periodic_gas_conserves_momentum_and_stays_in_the_period():
    # frictional clumps in a box periodic along x and y (frictionless floor and lid along z), no
    # gravity: contact forces are pairwise equal and opposite, so the total x and y momentum
    # stays at its start (the only external forces are the floor's and the lid's, along z), also
    # across the boundaries.
    rng = np.random.default_rng(5)
    b = ModelBuilder(gravity=(0.0, 0.0, 0.0))
    b.add_material(GRAVEL)
    b.add_material(Material("smooth", young=2e11, poisson=0.3, density=7850.0, friction=0.0, restitution=0.5))
    b.set_pair("gravel", "smooth", friction=0.0)
    b.set_periodic("x", 0.0, 0.12)
    b.set_periodic("y", -0.06, 0.06)
    b.add_wall((0.0, 0.0, 0.0), (0, 0, 1), "smooth", name="floor")
    b.add_wall((0.0, 0.0, 0.06), (0, 0, -1), "smooth", name="lid")
    grid = np.stack(np.meshgrid(np.arange(4), np.arange(4), np.arange(2), indexing="ij"), -1).reshape(-1, 3)
    pos = (grid + 0.5) * [0.03, 0.03, 0.03] + [0.0, -0.06, 0.0]
    n = pos.shape[0]
    b.add_particles(DIMER, "gravel", pos, quaternion=random_unit(n, rng),
                    velocity=rng.normal(0.0, 1.0, (n, 3)), angular_velocity=rng.normal(0.0, 50.0, (n, 3)))
    m, s = b.build()
    mass = m.body_mass[:, None]
    p0 = (mass * s.body_velocity).sum(axis=0)
    collisions = 0
    for _ in range(5000):
        step(m, s, 2e-6)
        collisions += s.contact_count
    assert collisions > 100                             # contact-steps: the clumps did collide
    p1 = (mass * s.body_velocity).sum(axis=0)
    scale = float((mass * np.abs(s.body_velocity)).sum())
    assert s.neighbour_builds > 3
    np.testing.assert_allclose(p1[:2], p0[:2], rtol=0, atol=1e-12 * scale)
    assert np.all((s.body_position[:, 0] >= 0.0) & (s.body_position[:, 0] < 0.12))
    assert np.all((s.body_position[:, 1] >= -0.06) & (s.body_position[:, 1] < 0.06))
