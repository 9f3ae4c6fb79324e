"""The neighbour search (rutlab.dem.neighbours) against a brute-force O(n^2) search.

Reference: the Verlet list definition (Allen & Tildesley, Computer Simulation of Liquids, 2nd ed.
2017, §5.3): pair (i, j), i < j, of spheres of different clumps is listed when their centres are
closer than r_i + r_j + skin, in the minimum image along periodic axes (§1.6.3).  The list is a
set of pairs: it must not depend on the grid's cell edge (each sphere searches the cells of its
own reach r_i + r_max + skin, so any edge gives the same set) and must list every pair once.
"""

import numpy as np
import pytest

from rutlab.dem import records
from rutlab.dem.neighbours import build_pairs, build_walls, search_cell


def _brute_force(x, r, body, skin, period):
    d = x[None, :, :] - x[:, None, :]
    for a in range(3):
        if period[a] > 0.0:
            d[..., a] -= period[a] * np.floor(d[..., a] / period[a] + 0.5)
    cut = r[:, None] + r[None, :] + skin
    close = np.einsum("ijk,ijk->ij", d, d) < cut * cut
    return {(i, j) for i, j in zip(*np.nonzero(close)) if j > i and body[i] != body[j]}


def _listed(start, col):
    rows = np.repeat(np.arange(start.shape[0] - 1), np.diff(start))
    return set(zip(rows.tolist(), col.tolist()))


@pytest.mark.parametrize("period", [(0.0, 0.0, 0.0), (0.25, 0.0, 0.0), (0.25, 0.16, 0.0)])
@pytest.mark.parametrize("divide", [None, 1.0, 2.0, 3.0, 7.0])
def test_the_list_is_the_brute_force_list_for_any_cell_edge(period, divide):
    """A mixture of radii 2-12 mm (a size ratio of 6, as in a graded gravel's member spheres),
    four spheres per clump: the list equals the brute-force one whatever the cell edge
    (h0 / divide, h0 = 2 r_max + skin; None: the edge search_cell chooses)."""
    rng = np.random.default_rng(5)
    n = 1200
    box = np.array([0.25, 0.16, 0.12])
    period = np.asarray(period)
    x = rng.uniform(0.0, 1.0, (n, 3)) * box
    r = rng.uniform(0.002, 0.012, n)
    body = np.arange(n) // 4
    skin = 0.0015
    h0 = 2.0 * r.max() + skin
    start, col, *_ = build_pairs(x, r, body, skin, (0.0, 0.0, 0.0), period,
                                 cell=None if divide is None else h0 / divide)
    want = _brute_force(x, r, body, skin, period)
    got = _listed(start, col)
    assert got == want and len(want) > 1000
    assert len(got) == col.shape[0]                        # every pair once


def test_the_cell_edge_follows_the_size_ratio():
    """search_cell keeps h0 for equal spheres (the 27-cell search) and takes a finer grid only
    when small spheres reach much less than the largest."""
    lo, hi, period = np.zeros(3), np.ones(3), np.zeros(3)
    equal = np.full(10000, 0.005)
    assert search_cell(equal, 0.001, lo, hi * 0.3, period) == pytest.approx(0.011)
    dust = np.concatenate([np.full(20, 0.05), np.full(200000, 0.002)])    # a few boulders in fines
    assert search_cell(dust, 0.0005, lo, hi * 0.5, period) < 0.5 * (2 * 0.05 + 0.0005)


def test_frozen_wall_rows_are_copied_and_equal_a_full_search():
    """build_walls with ``keep``: the kept rows are the previous list's (here deliberately not
    the current search's, to show they are copied), every other row is searched."""
    from rutlab.contact.materials import Material
    from rutlab.dem import ModelBuilder, templates

    b = ModelBuilder(gravity=(0.0, 0.0, -9.81))
    b.add_material(Material("g", young=1e8, poisson=0.3, density=2600.0, friction=0.5, restitution=0.5))
    grid = np.meshgrid(np.arange(0.0055, 0.195, 0.0122), np.arange(0.0055, 0.095, 0.0122), np.arange(0.0052, 0.06, 0.0122))
    pos = np.column_stack([g.ravel() for g in grid])           # spacing 12.2 mm, radius 5 mm
    for p in pos:
        b.add_particle(templates.sphere(0.005), "g", p)
    b.add_box((0.0, 0.0, 0.0), (0.2, 0.1, 1.0), "g")
    model, state = b.build()
    walls = records.walls(model, state)
    x, r = state.sphere_position, model.sphere_radius
    s0, c0 = build_walls(x, r, model.skin, walls)
    keep = np.zeros(x.shape[0], np.bool_)
    keep[::2] = True
    fake = c0.copy()
    fake[:] = 5                                        # a previous list that differs from a search
    s1, c1 = build_walls(x, r, model.skin, walls, keep=keep, old_start=s0, old_col=fake)
    for i in range(x.shape[0]):
        row = c1[s1[i]:s1[i + 1]]
        assert np.array_equal(row, fake[s0[i]:s0[i + 1]] if keep[i] else c0[s0[i]:s0[i + 1]])
    assert (np.diff(s0) > 0).sum() > 50                # spheres near the floor and the side walls
