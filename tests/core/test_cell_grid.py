"""The shared cell grid (rutlab.core.cell_grid): every point in the cell that contains it,
cells listed in ascending point order, points outside the box clamped into the border cells,
and the cell size enlarged by 1.26 until the cell count is within the bound; along a periodic
axis a whole number of cells spans the period and points are wrapped into it.  Expected values
are exact (integer cell arithmetic on a hand-made box)."""

import numpy as np

from rutlab.core.cell_grid import cell_grid


def test_points_land_in_their_cells_in_ascending_order():
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.0, 1.0, (500, 3))
    g = cell_grid(pts, np.zeros(3), np.ones(3), 0.25, 10_000, np.zeros(3))
    assert g.dims.tolist() == [5, 5, 5] and g.cell == 0.25          # int(1 / 0.25) + 1 cells per axis
    ijk = np.floor(pts / 0.25).astype(np.int64)
    expected = (ijk[:, 2] * 5 + ijk[:, 1]) * 5 + ijk[:, 0]
    assert np.array_equal(g.cell_of, expected)
    assert g.cell_start[0] == 0 and g.cell_start[-1] == 500 and np.all(np.diff(g.cell_start) >= 0)
    for c in range(125):
        items = g.cell_items[g.cell_start[c]:g.cell_start[c + 1]]
        assert np.array_equal(items, np.flatnonzero(expected == c))    # stable: ascending ids


def test_outside_points_are_clamped_and_the_grid_is_bounded():
    pts = np.array([[-5.0, 0.5, 0.5], [9.0, 9.0, 9.0], [0.5, 0.5, 0.5]])
    g = cell_grid(pts, np.zeros(3), np.ones(3), 0.25, 10_000, np.zeros(3))
    assert g.cell_of.tolist() == [(2 * 5 + 2) * 5 + 0, 124, (2 * 5 + 2) * 5 + 2]
    # at most 30 cells: 0.25 -> 0.315 (4^3 = 64) -> 0.397 (3^3 = 27 cells)
    g = cell_grid(pts, np.zeros(3), np.ones(3), 0.25, 30, np.zeros(3))
    assert g.dims.tolist() == [3, 3, 3] and abs(g.cell - 0.25 * 1.26 ** 2) < 1e-15


def test_a_periodic_axis_has_whole_cells_and_wraps_points():
    # period 1.1 along x with nominal cell 0.25: floor(1.1 / 0.25) = 4 cells of 0.275 m;
    # x = -0.1 wraps to 1.0 (cell 3), x = 1.2 to 0.1 (cell 0), x = 0.6 is in cell 2
    pts = np.array([[-0.1, 0.5, 0.5], [1.2, 0.5, 0.5], [0.6, 0.1, 0.9]])
    g = cell_grid(pts, np.zeros(3), np.ones(3), 0.25, 10_000, np.array([1.1, 0.0, 0.0]))
    assert g.dims.tolist() == [4, 5, 5] and abs(g.edge[0] - 0.275) < 1e-15 and g.edge[1] == 0.25
    assert g.cell_of.tolist() == [(2 * 5 + 2) * 4 + 3, (2 * 5 + 2) * 4 + 0, (3 * 5 + 0) * 4 + 2]
