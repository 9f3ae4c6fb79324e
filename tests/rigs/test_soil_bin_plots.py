"""Soil-bin plots (rutlab.rigs.soil_bin.plots): history PNGs and the displacement map."""

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.rigs.soil_bin.plots import (default_bin_size, displacement_grid, plot_displacement_map,
                                        plot_histories)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def assert_png(path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 5_000
    assert not list(path.parent.glob(".*.tmp"))


def history(n=200, torque=False):
    t = np.linspace(0.0, 2.0, n)
    h = {"time_s": t, "vertical_force_N": 4000.0 * (1 - np.exp(-5 * t)),
         "tractive_force_N": 600.0 * np.tanh(3 * t), "sinkage_m": 0.02 * (1 - np.exp(-4 * t)),
         "slip": np.full(n, 0.2)}
    if torque:
        h["torque_Nm"] = 350.0 * np.tanh(3 * t)
    return h


def test_history_plots_are_pngs(tmp_path):
    paths = plot_histories(history(), tmp_path / "plots", load=4000.0, window=(1.0, 2.0))
    assert [p.name for p in paths] == ["vertical_force.png", "tractive_force.png", "sinkage.png"]
    for p in paths:
        assert_png(p)


def test_torque_plot_only_when_the_history_has_it(tmp_path):
    paths = plot_histories(history(torque=True), tmp_path)
    assert [p.name for p in paths][-1] == "torque.png"
    assert_png(paths[-1])


@pytest.mark.parametrize("change, kwargs, field", [
    (dict(sinkage_m=None), {}, "history"),
    (dict(sinkage_m=np.zeros(3)), {}, "history['sinkage_m']"),
    ({}, dict(window=(2.0, 1.0)), "plot.window"),
    ({}, dict(load=float("nan")), "plot.load"),
])
def test_bad_history_input_names_the_field(tmp_path, change, kwargs, field):
    h = history()
    for k, v in change.items():
        h.pop(k) if v is None else h.__setitem__(k, v)
    with pytest.raises(InputError) as err:
        plot_histories(h, tmp_path, **kwargs)
    assert err.value.field == field


def rut_field(per_cell=3):
    """Particles at the centres of 0.05 m cells over x in [0, 1), y in [-0.3, 0.3): a rut of
    -10 mm for |y| < 0.1, berms of +5 mm for 0.1 < |y| < 0.2, 0 outside."""
    b = 0.05
    xc = (np.arange(20) + 0.5) * b
    yc = (np.arange(-6, 6) + 0.5) * b
    X, Y = np.meshgrid(xc, yc)
    x, y = np.repeat(X.ravel(), per_cell), np.repeat(Y.ravel(), per_cell)
    dz = np.where(np.abs(y) < 0.1, -10e-3, np.where(np.abs(y) < 0.2, 5e-3, 0.0))
    return x, y, dz, b


def test_displacement_grid_recovers_the_rut_and_berms():
    x, y, dz, b = rut_field()
    x_edges, y_edges, grid = displacement_grid(x, y, dz, b)
    np.testing.assert_allclose(x_edges, np.arange(21) * b, rtol=0, atol=1e-15)
    np.testing.assert_allclose(y_edges, np.arange(-6, 7) * b, rtol=0, atol=1e-15)
    assert grid.shape == (12, 20)  # (ny, nx)
    yc = 0.5 * (y_edges[1:] + y_edges[:-1])
    expected = np.where(np.abs(yc) < 0.1, -10e-3, np.where(np.abs(yc) < 0.2, 5e-3, 0.0))
    np.testing.assert_allclose(grid, np.broadcast_to(expected[:, None], grid.shape), rtol=1e-14, atol=0)
    assert (grid[np.abs(yc) < 0.1] == -10e-3).all()
    assert (grid[(np.abs(yc) > 0.1) & (np.abs(yc) < 0.2)] == 5e-3).all()


def test_displacement_grid_takes_the_mean_and_leaves_empty_cells_nan():
    x = np.array([0.01, 0.02, 0.04, 0.21])
    y = np.array([0.01, 0.03, 0.04, 0.01])
    dz = np.array([-0.01, -0.02, -0.03, 0.004])
    x_edges, y_edges, grid = displacement_grid(x, y, dz, 0.05)
    assert grid.shape == (1, 5)
    assert grid[0, 0] == pytest.approx(-0.02, rel=1e-15)
    assert grid[0, 4] == 0.004
    assert np.isnan(grid[0, 1:4]).all()


@pytest.mark.parametrize("args, field", [
    ((np.zeros(3), np.zeros(2), np.zeros(3), 0.1), "displacement_map.y"),
    ((np.zeros(0), np.zeros(0), np.zeros(0), 0.1), "displacement_map.x"),
    ((np.zeros(2), np.zeros(2), np.array([0.0, np.nan]), 0.1), "displacement_map.dz"),
    ((np.zeros(2), np.zeros(2), np.zeros(2), 0.0), "displacement_map.bin_size"),
    ((np.array([0.0, 10.0]), np.array([0.0, 10.0]), np.zeros(2), 1e-3), "displacement_map.bin_size"),
])
def test_bad_grid_input_names_the_field(args, field):
    with pytest.raises(InputError) as err:
        displacement_grid(*args)
    assert err.value.field == field


@pytest.mark.parametrize("extent, expected", [(3.0, 0.05), (1.0, 0.02), (0.3, 0.005), (5.0, 0.1), (0.0, 1.0)])
def test_default_bin_size_is_two_percent_rounded_down_to_1_2_5(extent, expected):
    assert default_bin_size(np.array([0.0, extent]), np.array([0.0, 0.3 * extent])) == pytest.approx(expected)


def test_displacement_map_is_a_png(tmp_path):
    x, y, dz, _ = rut_field(per_cell=1)
    out = plot_displacement_map(x, y, dz, tmp_path / "plots" / "displacement_map.png", track=(-0.1, 0.1))
    assert out == tmp_path / "plots" / "displacement_map.png"
    assert_png(out)
    with pytest.raises(InputError):
        plot_displacement_map(x, y, dz, tmp_path / "bad.png", track=(0.1, -0.1))
