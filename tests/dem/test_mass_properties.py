"""Union-volume mass properties against closed forms (reference/verification.md §3.1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rutlab.core.errors import InputError
from rutlab.dem.mass_closed_forms import coaxial_union_exact, dimer_exact
from rutlab.dem.mass_properties import naive_mass_properties, union_mass_properties
from rutlab.dem.quaternion import quaternion_from_rotation, rotation_from_quaternion

# verification.md §3.1, two unit spheres (R = 1, rho = 1) at centres +-d/2 on z:
# d/R : (V, I_zz axial, I_xx transverse about the COM)
DIMER_TABLE = {
    0.5: (5.726862, 2.428803, 3.131877),
    1.0: (7.068583, 3.004148, 5.213080),
    1.5: (8.017606, 3.297241, 8.032639),
    2.0: (8.377580, 3.351032, 11.728613),
}
# same table, naive sum (overlap counted twice)
NAIVE_TABLE = {
    0.5: (8.377580, 3.351032, 3.874631),
    1.0: (8.377580, 3.351032, 5.445427),
    1.5: (8.377580, 3.351032, 8.063421),
}


def _dimer(d, r=1.0):
    return np.array([[0.0, 0.0, -0.5 * d], [0.0, 0.0, 0.5 * d]]), np.array([r, r])


@pytest.mark.parametrize("d", sorted(DIMER_TABLE))
def test_exact_dimer_quadrature_matches_table(d):
    # reference: verification.md §3.1 table, 6 decimals
    v, izz, ixx = dimer_exact(d)
    ref = DIMER_TABLE[d]
    assert v == pytest.approx(ref[0], abs=1e-6)
    assert izz == pytest.approx(ref[1], abs=1e-6)
    assert ixx == pytest.approx(ref[2], abs=1e-6)


def test_exact_dimer_closed_form_volume():
    # V = 2 (4/3) pi R^3 - pi (4R + d)(2R - d)^2 / 12 (verification.md §3.1); d = R gives 9 pi / 4
    assert dimer_exact(1.0)[0] == pytest.approx(9.0 * math.pi / 4.0, rel=1e-14)
    for d in (0.3, 0.8, 1.7):
        lens = math.pi * (4.0 + d) * (2.0 - d) ** 2 / 12.0
        assert dimer_exact(d)[0] == pytest.approx(8.0 * math.pi / 3.0 - lens, rel=1e-13)


@pytest.mark.parametrize("d", [0.5, 1.0, 1.5, 2.0])
def test_voxel_dimer_within_half_percent_at_h_R_over_50(d):
    # acceptance of verification.md §3.1: V, I_zz, I_xx within 0.5 % at h = R/50
    c, r = _dimer(d)
    mp = union_mass_properties(c, r, resolution=50)
    assert mp.cell_size == pytest.approx(1.0 / 50)
    ref = DIMER_TABLE[d]
    assert mp.volume == pytest.approx(ref[0], rel=5e-3)
    # ascending moments: the axis (z) has the smallest, the two transverse ones are equal
    assert mp.principal_moments[0] == pytest.approx(ref[1], rel=5e-3)
    assert mp.principal_moments[1] == pytest.approx(ref[2], rel=5e-3)
    assert mp.principal_moments[2] == pytest.approx(ref[2], rel=5e-3)
    # observed (module docstring): worst 0.13 % at resolution 50
    assert abs(mp.volume / ref[0] - 1.0) < 2e-3
    # principal axes exactly z and perpendicular to z (round-off)
    axis = mp.rotation[:, 0]
    assert np.allclose(axis, [0.0, 0.0, 1.0], atol=1e-12)
    assert np.allclose(mp.rotation[2, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(mp.centre_of_mass, 0.0, atol=1e-12)
    off = mp.inertia - np.diag(np.diag(mp.inertia))
    assert np.max(np.abs(off)) < 1e-12 * np.trace(mp.inertia)


@pytest.mark.parametrize("d", [0.5, 1.0, 1.5])
def test_naive_sum_overcounts(d):
    # naive columns of verification.md §3.1: +46 / +18.5 / +4.5 % volume
    c, r = _dimer(d)
    naive = naive_mass_properties(c, r)
    ref = NAIVE_TABLE[d]
    assert naive.volume == pytest.approx(ref[0], abs=1e-6)
    assert naive.principal_moments[0] == pytest.approx(ref[1], abs=1e-6)
    assert naive.principal_moments[1] == pytest.approx(ref[2], abs=1e-6)
    assert union_mass_properties(c, r, resolution=50).volume < naive.volume


def test_voxel_converges_with_resolution():
    # error at d = R falls from ~0.4 % (resolution 25) to < 0.01 % (resolution 100)
    c, r = _dimer(1.0)
    ref = DIMER_TABLE[1.0][0]
    errs = [abs(union_mass_properties(c, r, resolution=n).volume / ref - 1.0) for n in (25, 100)]
    assert errs[1] < errs[0]
    assert errs[1] < 1e-4


def test_single_sphere_exact():
    # V = 4/3 pi r^3, I = 2/5 V r^2, no voxels
    mp = union_mass_properties([[1.0, -2.0, 3.0]], [0.5])
    v = 4.0 / 3.0 * math.pi * 0.125
    assert mp.volume == v
    np.testing.assert_array_equal(mp.principal_moments, np.full(3, 0.4 * v * 0.25))
    np.testing.assert_array_equal(mp.centre_of_mass, [1.0, -2.0, 3.0])
    np.testing.assert_array_equal(mp.quaternion, [1.0, 0.0, 0.0, 0.0])
    assert mp.cell_size == 0.0


def test_coincident_spheres_are_one_sphere():
    # union of two identical spheres = one sphere: V = 4/3 pi, I = 8 pi / 15 (voxel error < 0.1 %)
    mp = union_mass_properties([[0, 0, 0], [0, 0, 0]], [1.0, 1.0], resolution=50)
    assert mp.volume == pytest.approx(4.0 / 3.0 * math.pi, rel=1e-3)
    np.testing.assert_allclose(mp.principal_moments, 8.0 * math.pi / 15.0, rtol=2e-3)


def _random_rotation(rng):
    q = rng.normal(size=4)
    return rotation_from_quaternion(q / np.linalg.norm(q))


def test_translation_and_rotation_invariance():
    # a rigid motion of the sphere set moves the COM with it and leaves the principal moments
    rng = np.random.default_rng(7)
    centres = rng.uniform(-1.0, 1.0, size=(5, 3))
    radii = rng.uniform(0.6, 1.0, size=5)
    base = union_mass_properties(centres, radii, resolution=60)
    rot = _random_rotation(rng)
    shift = np.array([10.0, -3.0, 0.25])
    moved = union_mass_properties(centres @ rot.T + shift, radii, resolution=60)
    # translation alone: the grid moves with the box, identical up to round-off
    shifted = union_mass_properties(centres + shift, radii, resolution=60)
    np.testing.assert_allclose(shifted.principal_moments, base.principal_moments, rtol=1e-9)
    np.testing.assert_allclose(shifted.centre_of_mass, base.centre_of_mass + shift, rtol=0, atol=1e-9)
    # rotation: a different discretisation, equal within the voxel error (< 0.2 % at 60)
    assert moved.volume == pytest.approx(base.volume, rel=2e-3)
    np.testing.assert_allclose(moved.principal_moments, base.principal_moments, rtol=3e-3)
    np.testing.assert_allclose(moved.centre_of_mass, rot @ base.centre_of_mass + shift, atol=3e-3)


def test_principal_frame_is_proper_and_diagonalises():
    rng = np.random.default_rng(3)
    centres = rng.uniform(-1.0, 1.0, size=(4, 3))
    mp = union_mass_properties(centres, np.full(4, 0.8), resolution=30)
    rot = mp.rotation
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot.T @ mp.inertia @ rot, np.diag(mp.principal_moments), atol=1e-12 * mp.principal_moments[2])
    assert np.all(np.diff(mp.principal_moments) >= 0.0)
    q = mp.quaternion
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)
    assert q[0] >= 0.0
    np.testing.assert_allclose(rotation_from_quaternion(q), rot, atol=1e-12)


def test_quaternion_round_trip():
    rng = np.random.default_rng(11)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        np.testing.assert_allclose(quaternion_from_rotation(rotation_from_quaternion(q)), q, atol=1e-12)
    # 180 deg about x: w = 0
    np.testing.assert_allclose(quaternion_from_rotation(np.diag([1.0, -1.0, -1.0])), [0, 1, 0, 0], atol=1e-15)


def test_coaxial_exact_disjoint_spheres():
    # two separated spheres r = 1 and 0.5 at z = 0, 3: V = 4/3 pi (1 + 1/8), parallel-axis exact
    v, zc, i_ax, i_tr = coaxial_union_exact([0.0, 3.0], [1.0, 0.5])
    v1, v2 = 4 / 3 * math.pi, 4 / 3 * math.pi / 8
    assert v == pytest.approx(v1 + v2, rel=1e-13)
    assert zc == pytest.approx(3.0 * v2 / (v1 + v2), rel=1e-13)
    assert i_ax == pytest.approx(0.4 * (v1 + v2 * 0.25), rel=1e-13)
    i_par = 0.4 * (v1 + v2 * 0.25) + v1 * zc**2 + v2 * (3.0 - zc) ** 2
    assert i_tr == pytest.approx(i_par, rel=1e-12)


def test_thread_count_independence():
    # DESIGN principle 5: per-slice partial sums added in a fixed order
    import numba

    c, r = _dimer(0.7)
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = union_mass_properties(c, r, resolution=40)
        numba.set_num_threads(old)
        many = union_mass_properties(c, r, resolution=40)
    finally:
        numba.set_num_threads(old)
    assert one.volume == many.volume
    np.testing.assert_array_equal(one.inertia, many.inertia)


@pytest.mark.parametrize(
    ("centres", "radii", "field"),
    [
        ([[0, 0, 0]], [0.0], "sphere_radius"),
        ([[0, 0, 0]], [-1.0], "sphere_radius"),
        ([[0, 0, np.nan]], [1.0], "sphere_centres"),
        ([[0, 0]], [1.0], "sphere_centres"),
        ([[0, 0, 0], [1, 0, 0]], [1.0], "sphere_radius"),
        (np.zeros((0, 3)), [], "sphere_centres"),
    ],
)
def test_bad_input_names_field(centres, radii, field):
    with pytest.raises(InputError) as err:
        union_mass_properties(centres, radii)
    assert err.value.field == field


def test_bad_resolution():
    with pytest.raises(InputError) as err:
        union_mass_properties([[0, 0, 0], [1, 0, 0]], [1, 1], resolution=2)
    assert err.value.field == "resolution"
