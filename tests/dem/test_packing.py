"""Solid fraction, bulk packing and equivalent height (rutlab.dem.packing) against closed forms."""

import math

import numpy as np
import pytest

from rutlab.dem.mass_closed_forms import dimer_exact
from rutlab.dem.packing import bed_packing, solid_fraction_profile


def _shifted_columns(layers: int, per_side: int, r: float) -> np.ndarray:
    """Simple cubic columns of ``layers`` spheres of radius r (lattice 2r in x and y) on the
    floor z = 0, column m lifted by u_m = 2r m / M (M columns, in a shuffled order): the
    horizontal average of the layer profiles is then flat in the bulk (no layering)."""
    idx = np.arange(per_side)
    x, y = (a.ravel() for a in np.meshgrid(idx, idx, indexing="ij"))
    lift = 2 * r * np.random.default_rng(1).permutation(x.size) / x.size
    k = np.arange(layers)
    return np.column_stack([np.repeat((2 * x + 1) * r, layers), np.repeat((2 * y + 1) * r, layers),
                            ((2 * k[None, :] + 1) * r + lift[:, None]).ravel()])


def test_simple_cubic_columns_have_packing_pi_over_6_and_height_n_2r():
    """Simple cubic packing phi = pi / 6 = 0.5236 (Conway & Sloane, Sphere Packings, ch. 1).
    Columns of n spheres hold n (4/3 pi r^3) / (2r)^2 = n pi r / 3 per unit floor area whatever
    their lift, so the equivalent height is exactly H = n pi r / 3 / (pi / 6) = 2 r n.
    Measured at the default spacing d / 12: phi +0.42 %, H to 1e-15 (grid-aligned columns are
    the midpoint rule's worst case; 0.10-0.56 % over spacings d/6.37 .. d/48)."""
    r, n = 0.005, 6
    c = _shifted_columns(n, 16, r)
    bp = bed_packing(c, np.full(len(c), r), 0.0, (2 * r, 30 * r), (2 * r, 30 * r), 2 * r)
    assert bp.packing_fraction == pytest.approx(math.pi / 6.0, rel=1e-2)
    assert bp.height == pytest.approx(n * 2 * r, rel=1e-3)
    assert bp.bulk_lower == pytest.approx(2 * r) and bp.bulk_upper == pytest.approx(bp.height - 2 * r)
    bulk = (bp.z > bp.bulk_lower) & (bp.z < bp.bulk_upper)
    assert np.ptp(bp.phi[bulk]) < 0.05                      # flat: no layering in the bulk


def test_overlapping_spheres_are_counted_once():
    """Two unit spheres at d = R: union volume from the exact dimer formula (verification.md
    §3.1, ``dimer_exact``), V = 2 (4/3 pi) - lens = 7.0686 (not the naive 8.3776)."""
    centres = np.array([[0.0, 0.0, -0.5], [0.0, 0.0, 0.5]])
    z, phi, h = solid_fraction_profile(centres, np.ones(2), (-1.2, -1.2, -1.7), (1.2, 1.2, 1.7), 0.02)
    side = np.floor(2.4 / h) * h                            # the grid's horizontal extent
    volume = phi.sum() * h * side**2
    assert volume == pytest.approx(dimer_exact(1.0)[0], rel=2e-3)


def test_a_bed_too_thin_for_a_bulk_layer_is_refused_or_averaged_whole():
    """One simple-cubic layer (H = 2 r) has no bulk one diameter clear of floor and top; with
    clearance 0 it is averaged over its whole height: H = 2 r exactly (all the solid lies below
    the top; the grid of d / 12 spans the layer exactly) and phi = pi / 6, the mean over one
    lattice period, to the voxel error of this grid-aligned worst case (measured -1.12 %; +0.40 %
    at d / 24, +0.14 % at d / 48)."""
    r = 0.005
    idx = np.arange(16)
    x, y = (a.ravel() for a in np.meshgrid(idx, idx, indexing="ij"))
    c = np.column_stack([(2 * x + 1) * r, (2 * y + 1) * r, np.full(x.size, r)])
    rad = np.full(len(c), r)
    with pytest.raises(ValueError, match="too thin"):
        bed_packing(c, rad, 0.0, (2 * r, 30 * r), (2 * r, 30 * r), 2 * r)
    bp = bed_packing(c, rad, 0.0, (2 * r, 30 * r), (2 * r, 30 * r), 2 * r, clearance=0.0)
    assert bp.height == pytest.approx(2 * r, rel=1e-12)
    assert bp.packing_fraction == pytest.approx(math.pi / 6, rel=1.5e-2)
