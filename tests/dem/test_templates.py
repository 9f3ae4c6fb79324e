"""Clump templates: gravel particle models (seed-paper.md §2, Fig. 2) built from overlapping spheres."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.dem import templates as T
from rutlab.dem.mass_closed_forms import coaxial_union_exact
from rutlab.dem.mass_properties import naive_mass_properties, union_mass_properties
from rutlab.dem.quaternion import rotation_from_quaternion

R_EQ = 6e-3  # paper's mid-range gravel radius, 5-7 mm (seed-paper.md §2)


def test_single_sphere_template_exact():
    # V = 4/3 pi r^3, I = 2/5 V r^2 (closed form)
    t = T.sphere(R_EQ)
    v = 4.0 / 3.0 * math.pi * R_EQ**3
    assert t.volume == v
    np.testing.assert_array_equal(t.inertia_principal, np.full(3, 0.4 * v * R_EQ**2))
    assert t.equivalent_radius == pytest.approx(R_EQ, rel=1e-15)
    assert t.bounding_radius == R_EQ
    assert t.sphere_count == 1
    assert t.mass(2650.0) == pytest.approx(2650.0 * v, rel=1e-15)
    # a one-member user clump is the same sphere
    u = T.from_spheres([[1.0, 2.0, 3.0]], [R_EQ])
    assert u.volume == t.volume
    np.testing.assert_array_equal(u.inertia_principal, t.inertia_principal)
    np.testing.assert_array_equal(u.sphere_offset, np.zeros((1, 3)))


@pytest.mark.parametrize("builder", [T.cylinder, T.cone])
@pytest.mark.parametrize("count", [2, 4, 7])
def test_axisymmetric_gravel_equivalent_radius_against_exact(builder, count):
    # the exact coaxial disc quadrature is the reference; stated accuracy at resolution 100:
    # volume 0.012 % (r_eq 0.004 %), principal moments 0.024 %  (templates module docstring)
    kw = {"aspect": 1.5} if builder is T.cylinder else {"aspect": 1.2}
    t = builder(R_EQ, count, **kw)
    assert t.equivalent_radius == pytest.approx(R_EQ, rel=1e-12)
    # members lie on the principal x axis (smallest moment), centred on the COM
    assert np.max(np.abs(t.sphere_offset[:, 1:])) < 1e-12 * R_EQ
    v, zc, i_ax, i_tr = coaxial_union_exact(t.sphere_offset[:, 0], t.sphere_radius)
    r_true = (3.0 * v / (4.0 * math.pi)) ** (1.0 / 3.0)
    assert r_true == pytest.approx(R_EQ, rel=5e-5)
    assert abs(zc) < 1e-4 * R_EQ
    assert t.inertia_principal[0] == pytest.approx(i_ax, rel=2.5e-4)
    assert t.inertia_principal[1] == pytest.approx(i_tr, rel=2.5e-4)
    assert t.inertia_principal[2] == pytest.approx(i_tr, rel=2.5e-4)


def _monte_carlo_union(centres, radii, n: int, seed: int):
    """Independent reference: volume and the three central second moments of inertia of the
    union of spheres by plain Monte Carlo over their bounding box (n uniform points), each with
    its standard error (binomial / sample variance over sqrt(n))."""
    rng = np.random.default_rng(seed)
    lo = (centres - radii[:, None]).min(axis=0)
    hi = (centres + radii[:, None]).max(axis=0)
    box = float(np.prod(hi - lo))
    sums = np.zeros(7)
    for _ in range(n // 2**20):
        x = rng.uniform(lo, hi, (2**20, 3))
        d2 = ((x[:, None, :] - centres[None]) ** 2).sum(axis=2)
        inside = np.any(d2 <= radii[None] ** 2, axis=1)
        xi = x[inside]
        sums += [inside.sum(), *xi.sum(axis=0), *(xi**2).sum(axis=0)]
    p = sums[0] / n
    volume = box * p
    com = sums[1:4] / sums[0]
    second = box * sums[4:7] / n - volume * com**2            # int (x_a - c_a)^2 dV
    inertia = np.array([second[1] + second[2], second[0] + second[2], second[0] + second[1]])
    se_v = box * math.sqrt(p * (1 - p) / n)
    return volume, se_v, com, inertia


@pytest.mark.parametrize("count", [8, 9, 27])
def test_cube_mass_properties_against_an_independent_monte_carlo(count):
    """The cube clumps against plain Monte Carlo (2^22 points, seed 1) of the same union: an
    estimator that shares nothing with the voxel routine.  Volume within 4 standard errors (the
    binomial error, about 0.03 %; over seeds 1-4 the voxel volume lay within -1.6 .. +2.0 of
    them); principal moments (cubic symmetry: all three equal, about the lattice centre) within
    0.2 % (over seeds 1-4 the Monte Carlo moments scattered up to 0.086 % about the voxel ones)."""
    t = T.cube(R_EQ, count)
    centres, radii = np.asarray(t.sphere_offset), np.asarray(t.sphere_radius)
    volume, se_v, com, inertia = _monte_carlo_union(centres, radii, 2**22, seed=1)
    assert abs(t.volume - volume) < 4.0 * se_v
    assert t.equivalent_radius == pytest.approx(R_EQ, rel=1e-12)
    np.testing.assert_allclose(com, 0.0, atol=2e-3 * R_EQ)        # principal frame: COM at the origin
    np.testing.assert_allclose(np.sort(inertia), t.inertia_principal, rtol=2e-3)
    np.testing.assert_allclose(t.inertia_principal, t.inertia_principal[0], rtol=1e-12)


def test_default_constructions_geometry():
    # cylinder: 4 equal spheres, spacing 2r/3 (aspect 2)
    c = T.cylinder(R_EQ)
    assert c.sphere_count == 4
    np.testing.assert_allclose(c.sphere_radius, c.sphere_radius[0])
    x = np.sort(c.sphere_offset[:, 0])
    np.testing.assert_allclose(np.diff(x), 2.0 * c.sphere_radius[0] / 3.0, rtol=1e-12)
    length = x[-1] - x[0] + 2.0 * c.sphere_radius[0]
    assert length / (2.0 * c.sphere_radius[0]) == pytest.approx(2.0, rel=1e-12)
    # cone: radii 1, 0.8, 0.6, 0.4 of the base, spacing 0.533 r0, tangent to a 22.0 deg cone
    k = T.cone(R_EQ)
    order = np.argsort(k.sphere_offset[:, 0])
    r = k.sphere_radius[order]
    np.testing.assert_allclose(r / r[0], [1.0, 0.8, 0.6, 0.4], rtol=1e-12)
    s = np.diff(k.sphere_offset[order, 0])
    np.testing.assert_allclose(s, (2 * 1.5 - 1 - 0.4) / 3 * r[0], rtol=1e-12)
    assert math.degrees(math.asin(0.2 * r[0] / s[0])) == pytest.approx(22.02, abs=0.01)
    # cube: 8 corners of a cube of edge a, r = 0.75 a
    q = T.cube(R_EQ)
    a = 2.0 * np.max(np.abs(q.sphere_offset))
    np.testing.assert_allclose(np.abs(q.sphere_offset), a / 2.0, rtol=1e-12)
    np.testing.assert_allclose(q.sphere_radius, 0.75 * a, rtol=1e-12)


@pytest.mark.parametrize(
    "template",
    [T.cylinder(R_EQ), T.cone(R_EQ), T.cube(R_EQ), T.cube(R_EQ, 27), T.cube(R_EQ, 9)],
    ids=["cylinder", "cone", "cube8", "cube27", "cube9"],
)
def test_union_volume_below_naive_sum(template):
    # overlaps are counted once: union < sum of member volumes (default cylinder: naive +64 %)
    naive = naive_mass_properties(template.sphere_offset, template.sphere_radius)
    assert template.volume < 0.95 * naive.volume
    assert template.equivalent_radius == pytest.approx(R_EQ, rel=1e-12)
    # the template frame is the principal frame about the COM: re-measuring the stored members
    # gives COM 0 and a diagonal tensor (to the voxel error of a grid on the new box, ~1e-7)
    mp = union_mass_properties(template.sphere_offset, template.sphere_radius)
    np.testing.assert_allclose(mp.centre_of_mass, 0.0, atol=1e-6 * R_EQ)
    off = mp.inertia - np.diag(np.diag(mp.inertia))
    assert np.max(np.abs(off)) <= 1e-6 * np.trace(mp.inertia)
    np.testing.assert_allclose(np.diag(mp.inertia), template.inertia_principal, rtol=1e-5)
    assert np.all(np.diff(template.inertia_principal) >= 0.0)


def test_scaled_is_exact():
    # offsets, radii x s; volume x s^3; inertia x s^5
    t = T.cone(5e-3)
    s = 7e-3 / 5e-3
    u = t.scaled(7e-3)
    np.testing.assert_allclose(u.sphere_offset, t.sphere_offset * s, rtol=1e-15, atol=0)
    np.testing.assert_allclose(u.sphere_radius, t.sphere_radius * s, rtol=1e-15)
    assert u.volume == pytest.approx(t.volume * s**3, rel=1e-14)
    np.testing.assert_allclose(u.inertia_principal, t.inertia_principal * s**5, rtol=1e-14)
    assert u.equivalent_radius == pytest.approx(7e-3, rel=1e-14)
    assert u.bounding_radius == pytest.approx(t.bounding_radius * s, rel=1e-14)
    # scaling by a direct build at the other size gives the same template (one cached measure)
    w = T.cone(7e-3)
    np.testing.assert_allclose(w.sphere_offset, u.sphere_offset, rtol=1e-14, atol=1e-18)
    assert w.volume == pytest.approx(u.volume, rel=1e-14)


def test_templates_are_immutable():
    t = T.cube(R_EQ)
    with pytest.raises(ValueError):
        t.sphere_offset[0, 0] = 1.0
    with pytest.raises(AttributeError):
        t.volume = 1.0  # type: ignore[misc]


def test_building_thousands_measures_each_shape_once(monkeypatch):
    """The voxel measurement is cached per dimensionless shape: 3000 builds of three shapes at
    1000 sizes call the union integration at most once per shape (no wall-clock assertion)."""
    import rutlab.dem.templates as module

    calls = []
    real = module.union_mass_properties
    monkeypatch.setattr(module, "union_mass_properties", lambda *a, **k: calls.append(1) or real(*a, **k))
    module._unit_template.cache_clear()
    for r in np.linspace(5e-3, 7e-3, 1000):
        T.cylinder(r), T.cone(r), T.cube(r)
    assert len(calls) == 3


def test_from_spheres_posed_reproduces_input():
    # member i sits at position + R(q) offset_i, in any input pose
    rng = np.random.default_rng(5)
    centres = rng.uniform(-3e-3, 3e-3, size=(5, 3)) + np.array([0.1, 0.2, -0.3])
    radii = rng.uniform(2e-3, 3e-3, size=5)
    t, pos, q = T.from_spheres_posed(centres, radii, "rock")
    assert t.name == "rock"
    rot = rotation_from_quaternion(q)
    np.testing.assert_allclose(pos + t.sphere_offset @ rot.T, centres, atol=1e-15)
    np.testing.assert_array_equal(t.sphere_radius, radii)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)


def test_registry_build():
    assert T.build("cube", R_EQ, 27).sphere_count == 27
    assert T.build("cylinder", R_EQ).sphere_count == 4
    assert T.build("sphere", R_EQ).volume == T.sphere(R_EQ).volume
    with pytest.raises(InputError) as err:
        T.build("dodecahedron", R_EQ)
    assert err.value.field == "shape"
    with pytest.raises(InputError) as err:
        T.build("sphere", R_EQ, 2)
    assert err.value.field == "sphere_count"


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: T.sphere(0.0), "radius"),
        (lambda: T.sphere(float("nan")), "radius"),
        (lambda: T.cylinder(-1e-3), "equivalent_radius"),
        (lambda: T.cylinder(R_EQ, 1), "sphere_count"),
        (lambda: T.cylinder(R_EQ, 17), "sphere_count"),
        (lambda: T.cylinder(R_EQ, 3.0), "sphere_count"),
        (lambda: T.cylinder(R_EQ, 3, aspect=3.0), "aspect"),  # spacing = diameter: no overlap
        (lambda: T.cylinder(R_EQ, 3, aspect=1.0), "aspect"),
        (lambda: T.cone(R_EQ, 4, tip_ratio=1.0), "tip_ratio"),
        (lambda: T.cone(R_EQ, 4, aspect=1.0), "aspect"),
        (lambda: T.cone(R_EQ, 4, aspect=4.0), "aspect"),
        (lambda: T.cube(R_EQ, 10), "sphere_count"),
        (lambda: T.cube(R_EQ, 8, radius_ratio=0.5), "radius_ratio"),
        (lambda: T.cube(R_EQ, 8, radius_ratio=1.5), "radius_ratio"),
        (lambda: T.cube(R_EQ, resolution=1), "resolution"),
        (lambda: T.from_spheres([[0, 0, np.inf]], [1e-3]), "sphere_centres"),
        (lambda: T.from_spheres([[0, 0, 0]], [-1e-3]), "sphere_radius"),
        (lambda: T.from_spheres([[0, 0, 0]], [1e-3], name=""), "name"),
        (lambda: T.sphere(R_EQ).scaled(0.0), "equivalent_radius"),
    ],
)
def test_validation_errors_name_the_field(call, field):
    with pytest.raises(InputError) as err:
        call()
    assert err.value.field == field
    assert field in str(err.value)
