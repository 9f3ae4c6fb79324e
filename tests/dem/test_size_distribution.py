"""Size distributions: table validation, reproducible sampling, fractions within binomial scatter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.dem.size_distribution import SizeClass, SizeDistribution, paper_default


def test_paper_default():
    # seed-paper.md §2: radii 5-7 mm; equal thirds of cylinder, cone, cube (our assumption)
    dist = paper_default()
    assert [r.shape for r in dist.rows] == ["cylinder", "cone", "cube"]
    np.testing.assert_allclose(dist.row_probability, 1.0 / 3.0, rtol=1e-12)
    assert dist.radius_range == (5e-3, 7e-3)
    assert [t.name for t in dist.templates] == ["cylinder", "cone", "cube"]
    for t in dist.templates:
        assert t.equivalent_radius == pytest.approx(1.0, rel=1e-12)


def test_same_seed_same_bed_and_generator_accepted():
    dist = paper_default()
    a = dist.sample(1000, 42)
    b = dist.sample(1000, 42)
    np.testing.assert_array_equal(a.particle_template, b.particle_template)
    np.testing.assert_array_equal(a.particle_radius, b.particle_radius)
    c = dist.sample(1000, 43)
    assert not np.array_equal(a.particle_radius, c.particle_radius)
    g = dist.sample(1000, np.random.default_rng(42))
    np.testing.assert_array_equal(a.particle_radius, g.particle_radius)
    assert a.particle_template.dtype == np.int64 and a.particle_count == 1000


def test_fractions_and_radii_within_binomial_scatter():
    # count of row i ~ Binomial(n, p_i): |count - n p| < 4 sqrt(n p (1 - p));
    # radius uniform on [a, b]: mean (a + b)/2 within 4 sigma = 4 (b - a)/sqrt(12 n)
    rows = [(0.5, "cylinder", 5e-3, 7e-3), (0.3, "cone", 4e-3, 5e-3), (0.2, "cube", 6e-3, 6e-3, 27)]
    dist = SizeDistribution(rows)
    n = 20000
    s = dist.sample(n, 2024)
    for i, (p, _, a, b, *_) in enumerate(rows):
        sel = s.particle_class == i
        k = int(sel.sum())
        assert abs(k - n * p) < 4.0 * math.sqrt(n * p * (1 - p))
        r = s.particle_radius[sel]
        assert r.min() >= a and r.max() <= b
        if b > a:
            assert abs(r.mean() - 0.5 * (a + b)) < 4.0 * (b - a) / math.sqrt(12.0 * k)
    # chi-square over the three rows, 2 dof: P(chi2 > 13.8) = 0.001
    counts = np.bincount(s.particle_class, minlength=3)
    expected = n * np.array([0.5, 0.3, 0.2])
    assert np.sum((counts - expected) ** 2 / expected) < 13.8
    # the 27-sphere cube is its own template
    assert dist.templates[dist.row_template[2]].sphere_count == 27


def test_rows_sharing_a_shape_share_a_template():
    dist = SizeDistribution([(0.5, "cube", 5e-3, 6e-3), (0.5, "cube", 6e-3, 7e-3)])
    assert len(dist.templates) == 1
    np.testing.assert_array_equal(dist.row_template, [0, 0])
    sized = dist.particle_templates(dist.sample(5, 1))
    assert all(t.name == "cube" for t in sized)


def test_volume_basis():
    # equal volume fractions of r = 1 mm and r = 2 mm spheres: 8 small per large by number
    dist = SizeDistribution([(0.5, "sphere", 1e-3, 1e-3), (0.5, "sphere", 2e-3, 2e-3)], basis="volume")
    np.testing.assert_allclose(dist.row_probability, [8.0 / 9.0, 1.0 / 9.0], rtol=1e-12)
    # uniform radius on [a, b]: E[r^3] = (b^4 - a^4) / (4 (b - a))
    d2 = SizeDistribution([(0.5, "sphere", 1e-3, 3e-3), (0.5, "sphere", 2e-3, 2e-3)], basis="volume")
    m = (3e-3**4 - 1e-3**4) / (4 * 2e-3)
    p = np.array([1 / m, 1 / 8e-9])
    np.testing.assert_allclose(d2.row_probability, p / p.sum(), rtol=1e-12)


def test_mapping_and_dataclass_rows():
    d = SizeDistribution([SizeClass(0.25, "cone", 5e-3, 7e-3, 3), {"fraction": 0.75, "shape": "sphere", "radius_min": 5e-3, "radius_max": 7e-3}])
    assert d.templates[0].sphere_count == 3 and d.templates[1].sphere_count == 1


@pytest.mark.parametrize(
    ("rows", "field"),
    [
        ([(0.5, "cube", 5e-3, 7e-3), (0.4, "cone", 5e-3, 7e-3)], "rows.fraction"),
        ([(0.0, "cube", 5e-3, 7e-3), (1.0, "cone", 5e-3, 7e-3)], "rows[0].fraction"),
        ([(1.0, "pyramid", 5e-3, 7e-3)], "rows[0].shape"),
        ([(1.0, "cube", -5e-3, 7e-3)], "rows[0].radius_min"),
        ([(1.0, "cube", 7e-3, 5e-3)], "rows[0].radius_max"),
        ([(1.0, "cube", 5e-3, float("inf"))], "rows[0].radius_max"),
        ([(1.0, "cube", 5e-3, 7e-3, 10)], "rows[0].sphere_count"),
        ([(1.0, "sphere", 5e-3, 7e-3, 2)], "rows[0].sphere_count"),
        ([(1.0, "cube")], "rows[0]"),
        ([], "rows"),
    ],
)
def test_table_validation_names_the_field(rows, field):
    with pytest.raises(InputError) as err:
        SizeDistribution(rows)
    assert err.value.field == field


def test_sample_validation():
    dist = paper_default()
    for bad, field in [((-1, 0), "n"), ((10, None), "rng"), ((10, 1.5), "rng"), ((2.0, 0), "n")]:
        with pytest.raises(InputError) as err:
            dist.sample(*bad)
        assert err.value.field == field
    with pytest.raises(InputError) as err:
        SizeDistribution([(1.0, "cube", 5e-3, 7e-3)], basis="mass")
    assert err.value.field == "basis"
