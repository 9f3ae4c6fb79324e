"""MacNeal-Harder 3-D patch test (verification.md 5.2), hourglass control ON.

Unit cube, 7 distorted hexes, E = 1e6, nu = 0.25; corner displacements
u = 1e-3 (2x + y + z)/2, v = 1e-3 (x + 2y + z)/2, w = 1e-3 (x + y + 2z)/2.
Exact: eps_x = eps_y = eps_z = gamma_xy = gamma_yz = gamma_zx = 1e-3, so
sigma_x = sigma_y = sigma_z = 2000 Pa and tau = 400 Pa in every element [MacNeal & Harder 1985,
FEAD 1:3; Schwer et al. 2005].  Tolerance: round-off (1e-9 relative) for the static check and
after dynamic relaxation 1e-6; 1 % for the explicit run at 1.2 ms (ramp 1 ms).
"""

from __future__ import annotations

import numpy as np
import pytest

from fem_helpers import macneal_harder_patch
from rutlab.fem import FemModelBuilder, FemOptions, LinearElastic, element_stress, init_state, step
from rutlab.fem import solver as S

GRAD = 1e-3 * np.array([[2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]]) / 2.0  # du_i/dX_j
SIGMA, TAU = 2000.0, 400.0


def _model(qm, density=1.0, mass_damping=0.0, corner_tables=None):
    mesh = macneal_harder_patch()
    b = FemModelBuilder(mesh, {"all": LinearElastic(1e6, 0.25, density)},
                        options=FemOptions(hourglass_coefficient=qm, mass_damping=mass_damping,
                                           bulk_viscosity_linear=0.0, bulk_viscosity_quadratic=0.0))
    if corner_tables is not None:
        for n in range(8):
            for c in range(3):
                b.prescribe_velocity([n], c, corner_tables[n][c])
    return b.build()


def _check_stress(sig, rel):
    assert np.abs(sig[:, [0, 1, 2], [0, 1, 2]] - SIGMA).max() < rel * SIGMA
    assert np.abs(sig[:, [0, 1, 0], [1, 2, 2]] - TAU).max() < rel * SIGMA


@pytest.mark.parametrize("qm", [0.1, 1.0])
def test_patch_static_linear_field_is_exact_equilibrium(qm):
    """Nodes on the linear field: every element stress exact and the interior nodes in
    equilibrium (residual force / (sigma * area) < 1e-12), hourglass energy and force zero."""
    model = _model(qm)
    st = init_state(model)
    st.x[:] = model.node_reference + model.node_reference @ GRAD.T
    sig, _ = element_stress(model, st)
    _check_stress(sig, 1e-10)
    S.stage_element_forces(model, st)
    S.stage_assemble(model, st, S._EMPTY, False)
    interior = model.mesh.node_sets["interior"]
    assert np.abs(st.node_force[interior]).max() < 1e-12 * SIGMA
    assert np.abs(st.element_hourglass_energy).max() < 1e-20
    assert st.element_internal_energy.sum() == pytest.approx(0.5 * (3 * SIGMA * 1e-3 + 3 * TAU * 1e-3), rel=1e-10)


def test_patch_explicit_and_relaxed():
    """Explicit run: corners ramped smoothly over t_r = 1 ms to the linear field, interior nodes
    free from rest.  At 1.2 ms stresses within 1 %; then dynamic relaxation (mass damping) to 1e-6."""
    t_r = 1e-3
    rho = 1e-4  # lowest period ~ 20 us << t_r: quasi-static ramp
    X = macneal_harder_patch().node_position
    # triangular velocity ramp 0 -> 2u/t_r -> 0: displacement reaches u at t_r with zero velocity
    tables = [[[(0.0, 0.0), (0.5 * t_r, 2.0 * (GRAD @ X[n])[c] / t_r), (t_r, 0.0)]
               for c in range(3)] for n in range(8)]
    model = _model(0.1, density=rho, corner_tables=tables)
    st = init_state(model)
    dt = 0.5 * S.stable_time_step(model, st)
    n = int(round(1.2e-3 / dt))
    for _ in range(n):
        step(model, st, dt)
    sig, _ = element_stress(model, st)
    _check_stress(sig, 1e-2)
    assert st.balance_error < 1e-2
    assert st.energy_hourglass < 0.01 * st.energy_internal
    # relaxation: same model with mass damping ~ critical for the lowest mode
    model_d = _model(0.1, density=rho, mass_damping=2e5, corner_tables=tables)
    st_d = init_state(model_d)
    st_d.x[:], st_d.v[:], st_d.time = st.x, st.v, st.time
    for _ in range(4000):
        step(model_d, st_d, dt)
    sig, _ = element_stress(model_d, st_d)
    _check_stress(sig, 1e-6)
    interior = model_d.mesh.node_sets["interior"]
    exact = X + X @ GRAD.T
    assert np.abs(st_d.x[interior] - exact[interior]).max() < 1e-9
