"""Hourglass control (Flanagan-Belytschko stiffness type), verification.md 5.3 tests 1-4.

1. gamma_alpha . X_j = 0 and gamma_alpha . 1 = 0 to 1e-12 on random distorted elements;
   b0 . X_j = V delta (uniform gradient reproduces linear fields).
2. Rigid rotation through 90 deg in 10^4 steps (rigid body holding all nodes) gives no
   hourglass force/energy, and with the objective SVK law no stress.
3. A pure hourglass mode (x += a h_alpha) is resisted with force proportional to QM and not at
   all with QM = 0.
4. The patch test with HG on: test_fem_patch.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from fem_helpers import distorted_hex
from rutlab.fem import FemModelBuilder, FemOptions, StVenantKirchhoff, element_stress, init_state, step
from rutlab.fem import solver as S
from rutlab.fem.hex8 import HOURGLASS_BASE, compute_reference_geometry
from rutlab.fem.mesh import HexMesh


def test_gamma_orthogonal_to_linear_fields_on_distorted_elements():
    rng = np.random.default_rng(7)
    X = np.array([distorted_hex(rng, 0.3, size=0.02) + rng.uniform(-1, 1, 3) for _ in range(200)])
    nodes = np.arange(200 * 8).reshape(200, 8)
    g = compute_reference_geometry(X.reshape(-1, 3), nodes)
    gamma, b0, vol = g["gamma"], g["b0"], g["volume"]
    assert np.all(vol > 0)
    scale = np.abs(X).max()
    assert np.abs(np.einsum("eka,eaj->ekj", gamma, X)).max() < 1e-12 * scale
    assert np.abs(gamma.sum(axis=2)).max() < 1e-12
    # gamma_a . h_b = delta_ab - (h_a . X_j)(b0_j . h_b) / (8 V)  (b0 . h != 0 on distorted elements)
    hX = np.einsum("ka,eaj->ekj", HOURGLASS_BASE, X)
    bh = np.einsum("eaj,la->ejl", b0, HOURGLASS_BASE)
    expect = np.eye(4) - np.einsum("ekj,ejl->ekl", hX, bh) / (8 * vol[:, None, None])
    assert np.abs(np.einsum("eka,la->ekl", gamma, HOURGLASS_BASE) - expect).max() < 1e-12
    bx = np.einsum("eai,eaj->eij", b0, X) / vol[:, None, None]
    assert np.abs(bx - np.eye(3)).max() < 1e-12
    # exact volume: sum of the 7 MacNeal-Harder elements is the unit cube, and V = (1/3) b0 : X
    assert np.abs(np.einsum("eai,eai->e", b0, X) / 3.0 - vol).max() < 1e-12 * vol.max()


def _one_element_model(X, qm, body=False, omega=None, t_end=None):
    mesh = HexMesh(X, np.arange(8)[None, :], {"all": np.array([0])}, {"all": np.arange(8)})
    b = FemModelBuilder(mesh, {"all": StVenantKirchhoff(1e6, 0.3, 1000.0)}, options=FemOptions(hourglass_coefficient=qm))
    if body:
        b.add_rigid_body("spin", "all", mass=0.0, inertia=np.zeros((3, 3)), center=X.mean(axis=0),
                         velocity={"x": 0.0, "y": 0.0, "z": 0.0, "rx": 0.0, "ry": 0.0, "rz": omega})
    return b.build()


def test_rigid_rotation_gives_no_hourglass_force_and_no_stress():
    rng = np.random.default_rng(3)
    X = distorted_hex(rng, 0.3, size=0.05)
    nsteps = 10_000
    t_end = 1e-2
    model = _one_element_model(X, 0.1, body=True, omega=(np.pi / 2) / t_end)
    st = init_state(model)
    dt = t_end / nsteps
    hg_max = 0.0
    for _ in range(nsteps):
        step(model, st, dt)
        hg_max = max(hg_max, st.energy_hourglass)
    R = st.body_rotation[0]
    assert np.allclose(R, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-9)
    # nodes follow the rigid motion exactly
    c = st.body_position[0]
    assert np.abs(st.x - (c + (X - model.body_center[0]) @ R.T)).max() < 1e-15
    assert hg_max < 1e-22
    sig, F = element_stress(model, st)
    assert np.abs(sig).max() < 1e-6  # Pa, against E = 1e6 Pa
    # hourglass force f = -k gamma (gamma . x) at the final configuration, relative to k L
    k = model.element_hourglass_stiffness[0]
    g = model.element_gamma[0]
    f_hg = -k * g.T @ (g @ st.x)
    assert np.abs(f_hg).max() < 1e-13 * k * 0.05
    # total element force: elastic part from round-off only (E A * 1e-12)
    st.v[:] = 0.0
    S.stage_element_forces(model, st)
    assert np.abs(st.element_force).max() < 1e-12 * 1e6 * 0.05**2


@pytest.mark.parametrize("mode", range(4))
def test_pure_hourglass_mode_is_resisted_in_proportion_to_qm(mode):
    rng = np.random.default_rng(11)
    X = distorted_hex(rng, 0.0, size=0.01)  # cube: gamma = h/8, the mode is strain-free
    forces = {}
    for qm in (0.0, 0.1, 0.2):
        model = _one_element_model(X, qm)
        st = init_state(model)
        u = 1e-5 * HOURGLASS_BASE[mode][:, None] * np.array([1.0, -0.5, 0.25])
        st.x[:] = X + u
        S.stage_element_forces(model, st)
        f = st.element_force[0]
        forces[qm] = f
        if qm > 0:
            assert np.sum(f * u) < 0.0  # restoring
            # E_hg = k/2 |q|^2 with q = gamma . u = amplitude vector; k = QM 2G b0:b0/V0 = 3 QM G L (cube)
            G = 1e6 / 2.6
            k = 3 * qm * G * 0.01
            assert st.energy_hourglass == 0.0 and st.element_hourglass_energy[0] == pytest.approx(
                0.5 * k * np.sum((1e-5 * np.array([1.0, -0.5, 0.25])) ** 2), rel=1e-10)
    assert np.abs(forces[0.0]).max() < 1e-13 * 1e6 * 0.01**2  # round-off of E A; hourglass force ~1e-3 N
    assert np.abs(forces[0.2] - 2 * forces[0.1]).max() < 1e-10 * np.abs(forces[0.1]).max()
