"""The bending form of the hourglass control (``rutlab.fem.hourglass``) against closed forms.

* Pure bending of a cantilever one element thick (nu = 0): tip deflection M L^2 / (2 E I) and
  rotation M L / (E I), Euler-Bernoulli (exact for a constant moment), for elements of aspect
  ratio 1 and 10.  The stiffness form (QM = 0.1) is shown to miss it by the factor the module
  docstring derives.
* Pure bending with n = 1-4 elements through the thickness: the hourglass modes hold exactly
  1 / n^2 of the strain energy (E_hg / E_int = 1 / (n^2 - 1)), the closed form behind the
  per-set hourglass energies of the tire (docs/fem-api.md).
* Tip-loaded cantilever: P L^3 / (3 E I) + P L / (kappa G A), Timoshenko with kappa = 5/6 (a
  constant curvature per element converges as 1/n^2; 10 elements along, one through the thickness).
* Objectivity: a rigid rotation of a bent element (objective SVK material) leaves its hourglass
  energy unchanged and rotates its nodal forces.
* Conservative: the hourglass force is minus the gradient of E_hg (central differences), so a
  free bending vibration conserves E_kin + E_int + E_hg.

The static solutions use the tangent stiffness at the reference configuration from central
differences of the assembled internal force (a linear problem: small displacements of a linear
elastic beam), solved directly.
"""

import numpy as np
import pytest

from rutlab.fem import (
    FemModelBuilder,
    FemOptions,
    LinearElastic,
    StVenantKirchhoff,
    init_state,
    step,
)
from rutlab.fem import solver as S
from rutlab.fem.box import box_mesh
from rutlab.fem.hourglass import bending_modes

E, L, H, B = 1.0e7, 1.0, 0.1, 0.1
I_AREA = B * H ** 3 / 12.0


def beam(n_along, form, qm=0.1, poisson=0.0, n_thick=1, material=None):
    mesh = box_mesh((n_along, n_thick, 1), (L, H, B), (0.0, -H / 2, 0.0))
    material = material or LinearElastic(youngs=E, poisson=poisson, density=1000.0)
    b = FemModelBuilder(mesh, {"all": material},
                        options=FemOptions(hourglass_coefficient=qm, hourglass_form=form))
    b.fix(mesh.node_sets["x0"], "xyz")
    return b.build(), mesh


def static_solution(model, load):
    """u solving K u = f for the free DOFs (K from central differences of the internal force)."""
    st = init_state(model)
    x0 = st.x.copy()
    free = np.flatnonzero((model.node_dof_table < 0).ravel())
    eps = 1e-7 * L

    def internal(x):
        st.x[:] = x
        st.v[:] = 0.0
        S.stage_element_forces(model, st)
        S.stage_assemble(model, st, S._EMPTY, False)
        return st.node_force.ravel().copy()

    K = np.empty((free.size, free.size))
    for c, dof in enumerate(free):
        d = np.zeros(x0.size)
        d[dof] = eps
        K[:, c] = -(internal((x0.ravel() + d).reshape(x0.shape)) - internal((x0.ravel() - d).reshape(x0.shape)))[free] / (2 * eps)
    u = np.zeros(x0.size)
    u[free] = np.linalg.solve(K, load.ravel()[free])
    return u.reshape(x0.shape)


def tip_moment(mesh, moment):
    """Nodal forces of an end couple at x = L: +-M / H along x on the top and bottom edges."""
    f = np.zeros((mesh.node_count, 3))
    tip = mesh.node_sets["x1"]
    y = mesh.node_position[tip, 1]
    top, bottom = tip[np.isclose(y, H / 2)], tip[np.isclose(y, -H / 2)]
    f[bottom, 0] = moment / H / bottom.size
    f[top, 0] = -moment / H / top.size
    return f


@pytest.mark.parametrize("n_along", [10, 1])        # element aspect ratio 1 and 10
def test_pure_bending_is_exact_with_one_element_through_the_thickness(n_along):
    moment = 10.0
    model, mesh = beam(n_along, "bending")
    u = static_solution(model, tip_moment(mesh, moment))
    tip = mesh.node_sets["x1"]
    deflection = u[tip, 1].mean()
    rotation = (u[tip, 0].max() - u[tip, 0].min()) / H
    assert deflection == pytest.approx(moment * L ** 2 / (2 * E * I_AREA), rel=1e-6)
    assert rotation == pytest.approx(moment * L / (E * I_AREA), rel=1e-6)


def test_the_stiffness_form_misses_pure_bending_by_its_derived_factor():
    """On a parallelepiped with half-lengths (a_x, a_y, a_z) the stiffness form resists the bending
    mode with k = QM (G V / 4) sum 1/a^2 instead of E V / (3 a_x^2) (module docstring): with
    nu = 0 (G = E/2), aspect 10 (a_x = 0.5, a_y = a_z = 0.05) and QM = 0.1 that is 7.5x too stiff,
    and the deflection is 1/7.5 of Euler-Bernoulli's."""
    moment = 10.0
    model, mesh = beam(1, "stiffness")
    u = static_solution(model, tip_moment(mesh, moment))
    a = np.array([0.5, 0.05, 0.05])
    ratio = 0.1 * (0.5 * E * 8 * a.prod() / 4) * (1 / a ** 2).sum() / (E * 8 * a.prod() / (3 * a[0] ** 2))
    assert ratio == pytest.approx(7.5, rel=0.01)
    deflection = u[mesh.node_sets["x1"], 1].mean()
    assert deflection == pytest.approx(moment * L ** 2 / (2 * E * I_AREA) / ratio, rel=1e-6)


def test_tip_loaded_cantilever_converges_to_timoshenko():
    load = 1.0
    model, mesh = beam(10, "bending", poisson=0.0)
    tip = mesh.node_sets["x1"]
    f = np.zeros((mesh.node_count, 3))
    f[tip, 1] = load / tip.size
    u = static_solution(model, f)
    shear = load * L / (5.0 / 6.0 * (E / 2.0) * B * H)
    expected = load * L ** 3 / (3 * E * I_AREA) + shear
    assert u[tip, 1].mean() == pytest.approx(expected, rel=0.01)


def _bent_element_state(form="bending"):
    model, _ = beam(1, form, material=StVenantKirchhoff(E, 0.3, 1000.0))
    st = init_state(model)
    rng = np.random.default_rng(5)
    st.x[:] = st.x + 0.002 * rng.standard_normal(st.x.shape)
    return model, st


def test_rigid_rotation_leaves_the_hourglass_energy_and_rotates_the_forces():
    model, st = _bent_element_state()
    S.stage_element_forces(model, st)
    e0, f0 = st.element_hourglass_energy.copy(), st.element_force.copy()
    assert e0[0] > 0.0
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]) @ np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    st.x[:] = st.x @ R.T + np.array([0.3, -0.2, 0.1])
    S.stage_element_forces(model, st)
    assert st.element_hourglass_energy[0] == pytest.approx(e0[0], rel=1e-11)
    assert np.abs(st.element_force[0] - f0[0] @ R.T).max() < 1e-10 * np.abs(f0).max()


def test_free_bending_vibration_conserves_energy():
    """E_kin + E_int + E_hg + E_damp (bulk viscosity) - W_ext constant to 1e-3 of the energy over
    about three periods of the first bending mode, at a tenth of the stable step (the
    central-difference energy measure itself oscillates by O(dt^2): 0.9 % at half the stable step,
    for the stiffness form as for this one)."""
    model, mesh = beam(4, "bending")
    kick = np.zeros((mesh.node_count, 3))
    kick[mesh.node_sets["x1"], 1] = 0.5                     # a kick at the tip
    st = init_state(model, kick)
    dt = 0.1 * S.stable_time_step(model, st)
    balance, hourglass = [], []
    for _ in range(20000):
        step(model, st, dt)
        balance.append(st.energy_kinetic + st.energy_internal + st.energy_hourglass + st.energy_damping
                       - st.work_external)
        hourglass.append(st.energy_hourglass / max(st.energy_internal + st.energy_hourglass, 1e-300))
    assert max(hourglass) > 0.5                               # the bending modes carry the motion
    assert np.ptp(balance) < 1e-3 * max(balance)


def test_frames_and_mode_stiffness_of_a_rotated_box():
    """A box rotated in space: frame rows are its edge directions, K = E V / (3 a_k^2) for the
    bending modes and the stiffness form for the shear-only ones."""
    mesh = box_mesh((1, 1, 1), (0.4, 0.1, 0.02))
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    X = mesh.node_position @ R.T
    V = 0.4 * 0.1 * 0.02
    frame, modes = bending_modes(X, mesh.element_nodes, np.array([V]), np.array([E]), np.array([7.0]),
                                 np.array([True]))
    assert np.abs(np.abs(frame[0]) - np.abs(R.T)).max() < 1e-12
    a = np.array([0.2, 0.05, 0.01])
    assert modes[0, 2, 0] == pytest.approx(E * V / (3 * a[0] ** 2), rel=1e-12)   # h3 = xi eta along xi
    assert modes[0, 3, 2] == pytest.approx(E * V / (9 * a[2] ** 2), rel=1e-12)   # h4 along zeta
    assert modes[0, 0, 0] == 7.0 and modes[0, 1, 1] == 7.0 and modes[0, 2, 2] == 7.0


def test_hourglass_force_is_the_gradient_of_the_hourglass_energy():
    """Conservative: f_a = -dE_hg/dx_a (central differences on a bent and rotated element), with
    the rotation's share of the gradient included."""
    model, st = _bent_element_state()
    c, s = np.cos(0.4), np.sin(0.4)
    st.x[:] = st.x @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    S.stage_element_forces(model, st)
    no_hourglass = beam(1, "stiffness", qm=0.0, material=StVenantKirchhoff(E, 0.3, 1000.0))[0]  # stress alone
    st0 = init_state(no_hourglass)
    st0.x[:] = st.x
    S.stage_element_forces(no_hourglass, st0)
    f_hg = st.element_force[0] - st0.element_force[0]
    x0 = st.x.copy()
    h = 1e-7
    grad = np.empty((8, 3))
    for a in range(8):
        for i in range(3):
            e = []
            for sign in (1, -1):
                st.x[:] = x0
                st.x[model.element_nodes[0, a], i] += sign * h
                S.stage_element_forces(model, st)
                e.append(st.element_hourglass_energy[0])
            grad[a, i] = (e[0] - e[1]) / (2 * h)
    assert np.abs(-grad - f_hg).max() < 1e-6 * np.abs(f_hg).max()


def _end_couple(mesh, moment):
    """Consistent nodal forces at x = L of the bending stress sigma_xx = -M y / I (the linear
    end traction of pure bending), 2-point Gauss over each bilinear face along y (exact)."""
    f = np.zeros((mesh.node_count, 3))
    tip = mesh.node_sets["x1"]
    ys = np.unique(np.round(mesh.node_position[tip, 1], 12))
    g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    per_y = np.zeros(ys.size)
    for k in range(ys.size - 1):
        h = ys[k + 1] - ys[k]
        for s in g:
            y = 0.5 * (ys[k] + ys[k + 1]) + 0.5 * h * s
            t = -moment * y / I_AREA * B * 0.5 * h          # traction x width x Gauss weight
            per_y[k] += t * 0.5 * (1 - s)
            per_y[k + 1] += t * 0.5 * (1 + s)
    for n in tip:
        k = np.argmin(np.abs(ys - mesh.node_position[n, 1]))
        f[n, 0] = per_y[k] / 2.0                            # two nodes across the width
    return f


@pytest.mark.parametrize("n_thick", [1, 2, 3, 4])
def test_pure_bending_holds_one_over_n_squared_of_its_energy_in_the_hourglass_modes(n_thick):
    """Why a bending-dominated layer of one-point elements cannot meet the 10 % hourglass rule
    (verification.md 5.3) unless it has at least 4 elements through its thickness: with the
    strain epsilon = -kappa y exact (bending form, nu = 0), element i of n through the thickness
    H carries its mean strain in its one-point internal energy, E kappa^2 y_i^2 h / 2 per unit
    length and width, and the rest, E kappa^2 h^3 / 24, in its bending (hourglass) modes.  Summed:
    E_hg / (E_int + E_hg) = n h^3 / H^3 = 1 / n^2 exactly, so E_hg / E_int = 1 / (n^2 - 1):
    100 % at n = 1, 33 % at 2, 12.5 % at 3, 6.7 % at 4.  The total is the beam's M^2 L / (2 E I).
    The moment is small (tip rotation 1.2e-4 rad) because the energies are those of the state:
    the small-strain material is not objective, so a finite rotation would add its theta^2 strain."""
    moment = 0.01
    model, mesh = beam(10, "bending", n_thick=n_thick)
    u = static_solution(model, _end_couple(mesh, moment))
    st = init_state(model)
    st.x[:] = st.x + u
    S.stage_element_forces(model, st)
    e_int, e_hg = st.element_internal_energy.sum(), st.element_hourglass_energy.sum()
    assert e_int + e_hg == pytest.approx(moment ** 2 * L / (2 * E * I_AREA), rel=1e-6)
    assert e_hg / (e_int + e_hg) == pytest.approx(1.0 / n_thick ** 2, rel=1e-6)
