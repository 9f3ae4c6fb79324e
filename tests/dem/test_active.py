"""Active and frozen clumps (rutlab.dem.active), issue 16 §2.

* A frozen clump is an immovable body at rest: it does not move, the contacts between frozen
  spheres keep their history and force, and the active clumps move exactly as they move against
  the same clumps held fixed (``fixed=True``, a model-level immovable body): bit for bit, since
  both see a partner of zero velocity at the same place.
* Hand-over: a settled bed frozen outside a box and activated again carries on from the
  contact state it had (histories kept), so nothing jumps: the bed's median creep after the
  reactivation stays at the level of the bed left alone, while dropping the histories instead
  (the bed's tangential springs lost) makes the bed slump several times more: the test can
  tell a hand-over that loses the contact state.  The bound is set from six seeds (the test's
  docstring); an earlier version of this test used the peak kinetic energy of one seed, which
  the free spinners of a settled bed make scatter by a factor 30 between seeds.
"""

import numpy as np
import pytest

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.dem import ModelBuilder, run, step, templates
from rutlab.dem import active as act
from rutlab.dem.quaternion import random_unit

GRAVEL = Material("gravel", young=1e8, poisson=0.3, density=2600.0, friction=0.6, restitution=0.4)
DT = 1e-5


def _bed(fixed_mask=None, seed=2):
    """192 dimers and spheres dropped in a 0.2 x 0.1 m box."""
    rng = np.random.default_rng(seed)
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(GRAVEL)
    b.add_box((0.0, 0.0, 0.0), (0.2, 0.1, 0.5), "gravel")
    g = np.stack(np.meshgrid(np.arange(8), np.arange(4), np.arange(6), indexing="ij"), -1).reshape(-1, 3)
    pos = (g + 0.5) * 0.025
    dimer = templates.from_spheres([[-0.004, 0.0, 0.0], [0.004, 0.0, 0.0]], [0.007, 0.007])
    quat = random_unit(len(pos), rng)
    for k, (x, q) in enumerate(zip(pos, quat)):
        fixed = bool(fixed_mask[k]) if fixed_mask is not None else False
        b.add_particle(dimer if k % 2 else templates.sphere(0.008), "gravel", x, quaternion=q, fixed=fixed)
    return b.build()


@pytest.fixture(scope="module")
def settled():
    m, s = _bed()
    run(m, s, 0.6, DT)
    return m, s


def test_frozen_clumps_hold_still_and_keep_their_contacts(settled):
    import copy

    m, s = settled
    s = copy.deepcopy(s)
    frozen = s.body_position[:, 0] < 0.1
    woken, fz = act.set_active(m, s, ~frozen)
    assert (woken, fz) == (0, int(frozen.sum())) and fz > 50
    x0 = s.body_position.copy()
    q0 = s.body_quaternion.copy()
    rows = np.repeat(np.arange(m.sphere_count), np.diff(s.pair_start))
    both = ~s.sphere_active[rows] & ~s.sphere_active[s.pair_col]
    hist0, force0 = s.pair_history[both].copy(), s.pair_force[both].copy()
    builds = s.neighbour_builds
    # drop a sphere onto the active half so that it moves
    s.body_velocity[~frozen & (s.body_position[:, 2] > s.body_position[:, 2].max() - 0.02)] = (0.0, 0.0, -1.0)
    run(m, s, s.time + 0.05, DT)
    assert np.array_equal(s.body_position[frozen], x0[frozen]) and np.array_equal(s.body_quaternion[frozen], q0[frozen])
    assert not np.any(s.body_velocity[frozen]) and not np.any(s.body_force[frozen])
    if s.neighbour_builds == builds:               # same list: the frozen pairs' state untouched
        assert np.array_equal(s.pair_history[both], hist0) and np.array_equal(s.pair_force[both], force0)
    assert np.abs(s.body_position[~frozen] - x0[~frozen]).max() > 1e-4     # the active half moved
    assert act.counts(m, s)["frozen_particles"] == int(frozen.sum())


def test_active_clumps_move_as_against_the_same_clumps_held_fixed():
    m, s = _bed()
    run(m, s, 0.1, DT)                              # still falling and colliding
    frozen = s.body_position[:, 0] < 0.1
    s.body_velocity[frozen] = 0.0                  # what set_active does to the frozen ones
    s.body_angular_momentum[frozen] = 0.0
    s.body_angular_velocity[frozen] = 0.0
    # the twin: the same poses, the frozen ones as fixed particles of the model
    mf, sf = _bed(fixed_mask=frozen)
    for name in ("body_position", "body_quaternion", "body_velocity", "body_angular_momentum",
                 "body_angular_velocity"):
        getattr(sf, name)[:] = getattr(s, name)
    sf.place_spheres(mf)
    sf.rebuild_neighbours(mf, inherit=False)
    s.pair_history[:] = 0.0
    s.rebuild_neighbours(m, inherit=False)
    act.set_active(m, s, ~frozen)
    s.forces_current = sf.forces_current = False
    for _ in range(2000):
        step(m, s, DT)
        step(mf, sf, DT)
    assert np.array_equal(s.body_position[~frozen], sf.body_position[~frozen])
    assert np.array_equal(s.body_velocity[~frozen], sf.body_velocity[~frozen])
    assert np.abs(s.body_position[~frozen] - sf.body_position[~frozen]).max() == 0.0


def _median_motion(m, s, ms):
    """Median displacement of the clumps over the next ``ms`` milliseconds (m): how much the bed
    as a whole creeps, insensitive to the few rattlers and free spinners of a settled bed."""
    x0 = s.body_position.copy()
    run(m, s, s.time + 1e-3 * ms, DT)
    return float(np.median(np.linalg.norm(s.body_position - x0, axis=1)))


def test_reactivating_a_settled_region_does_not_jump(settled):
    """Seeds 0-5 of ``_bed`` (2026-12-24): median motion over 20 ms of the bed left alone
    2.5-4.3e-7 m; reactivated after 20 ms frozen, 0.46-1.06 x that; with the histories dropped,
    4.4-13 x.  In log scale the ratios are -0.27 +- 0.29 and 1.81 +- 0.41 (mean +- std): the bound
    1.8 x lies three standard deviations from both."""
    import copy

    m, s = settled
    reference = _median_motion(m, copy.deepcopy(s), 20)
    s = copy.deepcopy(s)
    outside = (s.body_position[:, 0] > 0.12) & act.at_rest(m, s, 1e-4 * m.body_mass.mean() * 9.81 * 0.016)
    assert outside.sum() > 50
    act.set_active(m, s, ~outside)
    run(m, s, s.time + 0.02, DT)
    act.set_active(m, s, np.ones(m.body_count, bool))
    assert _median_motion(m, s, 20) <= 1.8 * reference
    # the same bed with its contact histories dropped (tangential springs lost) slumps
    lost = copy.deepcopy(settled[1])
    lost.pair_history[:] = 0.0
    lost.wall_history[:] = 0.0
    assert _median_motion(m, lost, 20) >= 1.8 * reference


def test_the_kernels_index_lists_follow_the_flags(settled):
    """The kernels loop over index lists of the active clumps, active spheres and live rows: they
    are the flags' indices after every change of the region, and a State without them (a
    checkpoint written before they existed) gets them from its flags."""
    import copy

    m, s = settled
    s = copy.deepcopy(s)
    assert np.array_equal(s.body_active_list, np.arange(m.body_count))
    act.set_active(m, s, s.body_position[:, 0] > 0.1)
    for flags, lst in ((s.body_active, s.body_active_list), (s.sphere_active, s.sphere_active_list),
                       (s.sphere_live, s.sphere_live_list)):
        assert np.array_equal(lst, np.flatnonzero(flags))
    assert 0 < s.body_active_list.size < m.body_count
    assert s.sphere_active_list.size < s.sphere_live_list.size < m.sphere_count   # frozen rows with an active partner
    lists = s.body_active_list.copy(), s.sphere_live_list.copy()
    s.body_active_list = s.sphere_active_list = s.sphere_live_list = None
    act.ensure(m, s)
    assert np.array_equal(s.body_active_list, lists[0]) and np.array_equal(s.sphere_live_list, lists[1])


def test_a_wrong_activity_array_is_refused(settled):
    m, s = settled
    with pytest.raises(InputError, match="active"):
        act.set_active(m, s, np.ones(3, bool))


@pytest.mark.parametrize("period", [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0)])
def test_a_rebuild_searches_near_the_active_spheres_and_keeps_the_frozen_rows(period):
    """rutlab.dem.neighbours.build_pairs with frozen spheres: every pair with an active sphere is
    found as by a full search (the active spheres moved since the last list), the rows of frozen
    spheres far from active ones are the previous list's."""
    from rutlab.dem.neighbours import build_pairs

    rng = np.random.default_rng(8)
    n = 3000
    x = rng.uniform(0.0, 1.0, (n, 3)) * [0.3, 0.2, 0.1]
    r = rng.uniform(0.004, 0.008, n)
    body = np.arange(n)
    skin = 0.002
    origin = (0.0, 0.0, 0.0)
    s0, c0, *_ = build_pairs(x, r, body, skin, origin, period)
    active = x[:, 0] < 0.1
    moved = x.copy()
    moved[active] += rng.uniform(-0.5, 0.5, (int(active.sum()), 3)) * skin      # under skin / 2 each
    s1, c1, *_ = build_pairs(moved, r, body, skin, origin, period, sphere_active=active, old_start=s0, old_col=c0)
    full, cf, *_ = build_pairs(moved, r, body, skin, origin, period)

    def pairs(start, col, keep):
        rows = np.repeat(np.arange(n), np.diff(start))
        sel = keep(rows, col)
        return set(zip(rows[sel].tolist(), col[sel].tolist()))

    with_active = lambda i, j: active[i] | active[j]                             # noqa: E731
    assert pairs(s1, c1, with_active) == pairs(full, cf, with_active) and len(pairs(full, cf, with_active)) > 500
    far = x[:, 0] > 0.15 if period[0] == 0.0 else (x[:, 0] > 0.15) & (x[:, 0] < 0.25)
    for i in np.flatnonzero(far)[:200]:
        assert np.array_equal(c1[s1[i]:s1[i + 1]], c0[s0[i]:s0[i + 1]])
