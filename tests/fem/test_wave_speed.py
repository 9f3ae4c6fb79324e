"""Stable step of anisotropic elements (rutlab.fem.wave_speed): the element eigenvalue bound.

References
* Closed form (derived in the test): a rectangular one-point hexahedron h1 x h2 x h3 with lumped
  mass rho V / 8 per node has the linear displacement fields as its deforming modes (its gradient
  vectors b_a are proportional to the node coordinates).  With nu = 0 orthotropic constants on the
  element axes, H:C:H = sum_k E_k H_kk^2 + sum_{i<j} G_ij (H_ij + H_ji)^2, and the Rayleigh
  quotient over u_a = H X_a gives omega^2 = 4 E_k / (rho h_k^2) (stretch along k) and
  4 G_ij (1/h_i^2 + 1/h_j^2) / rho (shear), so dt = 2 / omega_max is
  min(h_k sqrt(rho / E_k), sqrt(rho / (G_ij (h_i^-2 + h_j^-2)))).
* Element eigenvalue bound: Irons & Treharne (1971); Hughes, The Finite Element Method (1987),
  section 9.2: the assembled mesh's largest frequency is at most its elements' largest.
* The generated tire's own critical step is computed here, not taken from a table: the largest
  eigenvalue of M^-1 K (Lanczos, scipy eigsh, rim fixed) and a direct check that explicit steps
  of 0.97 x 2 / omega_max stay bounded while 1.03 x diverge (measured: omega_max gives 6.07 us,
  set by the sidewall and bead rubber; the cord layers' Courant estimate was 0.85 us).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse.linalg import LinearOperator, eigsh
from scipy.spatial.transform import Rotation

from rutlab.core.errors import NumericalError
from rutlab.fem import FemModelBuilder, FemOptions, MooneyRivlin, Orthotropic, init_state, stable_time_step
from rutlab.fem.box import box_mesh
from rutlab.fem.solver import _EMPTY, stage_assemble, stage_element_forces
from rutlab.fem.substeps import advance
from rutlab.fem.tire import TireParameters, generate_tire
from rutlab.fem.tire.model import build_tire_model

H = (0.040, 0.020, 0.002)          # m: a belt element's size (circumferential, lateral, thickness)
RHO = 2450.0                       # kg/m^3 (steel-cord belt by the rule of mixtures)
LAYER = Orthotropic(e1=10e9, e2=5e6, e3=5e6, g12=1.5e6, g13=1.5e6, g23=1.5e6, nu12=0.0, nu13=0.0, nu23=0.0,
                    density=RHO)


def _closed_form(h, e, g):
    """dt = 2 / omega_max of the rectangular element (module docstring); e (3,), g {(i, j): G_ij}."""
    normal = min(h[k] * np.sqrt(RHO / e[k]) for k in range(3))
    shear = min(np.sqrt(RHO / (gij * (h[i] ** -2 + h[j] ** -2))) for (i, j), gij in g.items())
    return min(normal, shear)


def _one_element(frame, rotation=None):
    mesh = box_mesh((1, 1, 1), H)
    if rotation is not None:
        mesh.node_position[:] = mesh.node_position @ rotation.T
        frame = frame @ rotation.T
    model = FemModelBuilder(mesh, {"all": LAYER}, fibre_frame=frame[None],
                            options=FemOptions(hourglass_coefficient=0.0)).build()
    return model, stable_time_step(model, init_state(model)) / model.options.time_step_safety


@pytest.mark.parametrize("cord_axis", [0, 1])
def test_thin_orthotropic_element_step_is_the_closed_form(cord_axis):
    """Cords along x (dt = 40 mm / 2,020 m/s = 19.8 us) or y (9.9 us): the old estimate paired
    the cord speed with the 2 mm thickness (0.99 us)."""
    frames = {0: np.eye(3), 1: np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])}  # a1 = x / y
    frame = frames[cord_axis]
    e = np.array([5e6, 5e6, 5e6])
    e[cord_axis] = 10e9
    expected = _closed_form(H, e, {(0, 1): 1.5e6, (0, 2): 1.5e6, (1, 2): 1.5e6})
    _, dt = _one_element(frame)
    assert dt == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(H[cord_axis] * np.sqrt(RHO / 10e9), rel=1e-12)
    old = H[2] / np.sqrt(LAYER.wave_modulus / RHO)
    assert dt > 9.0 * old


def test_step_factor_moves_with_the_material_frame():
    """A rigid rotation of the element and its fibre frame leaves the bound unchanged."""
    frame = np.eye(3)
    m0, dt0 = _one_element(frame)
    m1, dt1 = _one_element(frame, Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix())
    assert dt1 == pytest.approx(dt0, rel=1e-9)
    assert m1.element_step_factor[0] == pytest.approx(m0.element_step_factor[0], rel=1e-9)


def test_isotropic_elements_keep_the_courant_estimate():
    model = FemModelBuilder(box_mesh((2, 2, 1), (0.02, 0.02, 0.005)),
                            {"all": MooneyRivlin(c10=0.4e6, c01=0.1e6, bulk=100e6, density=1100.0)}).build()
    assert np.all(model.element_step_factor == 1.0)


def test_model_saved_without_the_factor_uses_one():
    """Checkpoints written before the factor existed resume with the Courant estimate."""
    model, _ = _one_element(np.eye(3))
    old = object.__new__(type(model))
    old.__dict__.update({k: v for k, v in model.__dict__.items() if k not in ("element_step_factor", "step_factor")})
    assert old.element_step_factor is None
    assert np.array_equal(old.mat().element_step_factor, np.ones(1))


def _largest_eigenvalue(model):
    """lambda_max of M^-1 K of the free (untied) nodes at the reference, by Lanczos on central
    differences of the internal force."""
    state = init_state(model)
    x0 = state.x.copy()
    free = np.flatnonzero(model.node_slot < 0)
    scale = 1.0 / np.sqrt(model.node_mass[free])
    eps = 1e-7

    def force(x):
        state.x[:] = x
        state.v[:] = 0.0
        stage_element_forces(model, state)
        stage_assemble(model, state, _EMPTY, False)
        return state.node_force.copy()

    def matvec(z):
        u = np.zeros_like(x0)
        u[free] = z.reshape(-1, 3) * scale[:, None]
        df = (force(x0 + eps * u) - force(x0 - eps * u)) / (2.0 * eps)
        return -(df[free] * scale[:, None]).ravel()

    n = 3 * free.size
    return float(eigsh(LinearOperator((n, n), matvec=matvec, dtype=float), k=1, which="LA", tol=1e-8)[0][0])


@pytest.fixture(scope="module")
def tire_model():
    tire = generate_tire(TireParameters.for_element_count(2500))
    opts = FemOptions(check_time_step=False, bulk_viscosity_linear=0.0, bulk_viscosity_quadratic=0.0)
    return build_tire_model(tire, pressure_table=[(0.0, 0.0), (1.0, 0.0)], options=opts)


def _energy_growth(model, dt, steps=4000):
    state = init_state(model, velocity=np.random.default_rng(0).normal(0.0, 1e-3, (model.node_count, 3)))
    e0 = None
    try:
        for _ in range(steps // 100):
            advance(model, state, dt, 100)
            e = state.energy_kinetic + state.energy_internal
            e0 = e if e0 is None else e0
    except NumericalError:
        return np.inf
    return e / e0


def test_tire_step_is_within_the_critical_step_of_the_assembled_tire(tire_model):
    lam = _largest_eigenvalue(tire_model)
    critical = 2.0 / np.sqrt(lam)
    state = init_state(tire_model)
    allowed = stable_time_step(tire_model, state)          # safety 0.9 included
    print(f"critical step {critical * 1e6:.3f} us, allowed {allowed * 1e6:.3f} us")
    assert allowed <= critical
    cords = np.isin(tire_model.element_material,
                    [tire_model.material_names.index(s) for s in ("carcass", "belt1", "belt2")])
    # the cord layers do not set the step: their bound is above the assembled tire's critical step
    assert state.element_time_step[cords].min() > critical
    # the eigenvalue is the tire's: explicit steps just under it stay bounded, just over it diverge
    assert _energy_growth(tire_model, 0.97 * critical) < 1.2
    assert _energy_growth(tire_model, 1.03 * critical) > 1e3
