"""Netting-angle check of the cord layers (verification.md 5.6 [M]; issue 18 §3).

A closed cylindrical tube whose wall is two plies of nearly inextensible cords at +alpha and
-alpha to the axis in a soft matrix, under internal pressure p.  Netting analysis: the cords
alone carry the membrane forces, hoop p R and axial p R / 2, so equilibrium needs
tan^2 alpha = sigma_hoop / sigma_axial = 2, alpha = 54.74 deg; a tube wound at another angle
deforms until its cords reach it, at constant cord length l: L = l cos(alpha) and
R ~ sin(alpha), so L / L0 = cos(alpha) / cos(alpha0) and R / R0 = sin(alpha) / sin(alpha0)
(the pantograph kinematics).  From 5.6: at 54.74 deg length and radius stay (nearly) unchanged;
below it the tube shortens and bulges, above it it lengthens and narrows; the final angle is
54.74 deg within 1 deg for E_c / E_r >= 1e4.

Model (explicit FE, large deformation): R = 50 mm, a 2 mm wall of two 1 mm plies, L = 200 mm,
24 x 8 x 2 hexahedra; orthotropic plies with E1 = 1e4 E2 (E2 = 3 MPa, G12 = 1 MPa); the
through-thickness modulus E3 = 100 E2 keeps the 3 MPa pressure from crushing the plies (netting
involves only the in-plane constants).  The end caps' force p pi r_i^2 (r_i the current inner
radius) acts on the free end z = L, the end z = 0 is held axially.  Pressure ramped over 3 ms,
held to 10 ms, mass damping 2000 1/s; the default bulk viscosity.  Measured on the middle
elements: the cord direction F a0 and its angle to the axis, its stretch |F a0|.

The matrix carries a small share, which moves the final angle toward alpha0 by an amount that
falls as p / E_r grows (measured here: 1 MPa, 40 / 65 deg: 54.17 / 56.57 deg; 3 MPa: 54.68 /
55.56 deg).  This test first found a defect: the linear bulk viscosity paired the cords' wave
speed with the ply thickness and damped the soft through-thickness mode at several times
critical, so explicit steps at the cord layers' eigenvalue bound grew without limit within
30 steps (rutlab.fem.kernels now uses the speed of the element's highest mode).
"""

from __future__ import annotations

import numpy as np
import pytest

from rutlab.fem import (
    FemModelBuilder,
    FemOptions,
    Orthotropic,
    element_stress,
    fibre_frames,
    init_state,
    stable_time_step,
    step,
)
from rutlab.fem.box import ring_mesh
from rutlab.fem.mesh import HexMesh

NETTING = np.degrees(np.arctan(np.sqrt(2.0)))     # 54.7356 deg
R, T_WALL, L = 0.05, 2e-3, 0.2
E2, PRESSURE, DURATION, RAMP = 3e6, 3e6, 0.01, 0.003


def _inflate(alpha0_deg: float) -> dict:
    ring = ring_mesh(R - T_WALL / 2, R + T_WALL / 2, 2 * np.pi, 2, 24, L, closed=True, n_axial=8)
    x = ring.node_position
    c = x[ring.element_nodes].mean(axis=1)
    rc = np.hypot(c[:, 0], c[:, 1])
    inner = rc < R
    mesh = HexMesh(x, ring.element_nodes, {"plus": np.flatnonzero(inner), "minus": np.flatnonzero(~inner)},
                   ring.node_sets, ring.surfaces)
    radial = np.column_stack([c[:, 0] / rc, c[:, 1] / rc, np.zeros_like(rc)])
    axis = np.tile([0.0, 0.0, 1.0], (rc.size, 1))
    frames = fibre_frames(axis, radial, np.where(inner, 1.0, -1.0) * np.radians(alpha0_deg))
    ply = Orthotropic(e1=1e4 * E2, e2=E2, e3=100 * E2, g12=E2 / 3, g13=10 * E2, g23=10 * E2,
                      nu12=0.3, nu13=0.3, nu23=0.04, density=1200.0)
    b = FemModelBuilder(mesh, {"plus": ply, "minus": ply}, fibre_frame=frames, options=FemOptions(mass_damping=2000.0))
    b.add_pressure("x0", [(0.0, 0.0), (RAMP, PRESSURE)])
    b.fix("z0", "z")
    model = b.build()
    state = init_state(model)
    dt = stable_time_step(model, state)
    end = mesh.node_sets["z1"]
    end_inner = np.intersect1d(end, mesh.node_sets["x0"])
    force = np.zeros((model.node_count, 3))
    k = 0
    while state.time < DURATION:
        if k % 20 == 0:                            # the end caps' force, at the current inner radius
            p = PRESSURE * min(1.0, state.time / RAMP)
            force[end, 2] = p * np.pi * np.hypot(state.x[end_inner, 0], state.x[end_inner, 1]).mean() ** 2 / end.size
        step(model, state, dt, external_force=force)
        dt = state.time_step_limit
        k += 1
    middle = np.flatnonzero(np.abs(c[:, 2] - L / 2) < L / 8)
    _, F = element_stress(model, state)
    cord = np.einsum("eij,ej->ei", F[middle], frames[middle, 0])
    theta = np.arctan2(c[middle, 1], c[middle, 0])
    hoop = np.column_stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)])
    alpha = np.degrees(np.arctan2(np.abs(np.einsum("ei,ei->e", cord, hoop)), np.abs(cord[:, 2])))
    nodes = np.unique(mesh.element_nodes[middle])
    return {"alpha": float(alpha.mean()), "alpha_spread": float(np.ptp(alpha)),
            "length_ratio": float(state.x[end, 2].mean() / L),
            "radius_ratio": float(np.hypot(state.x[nodes, 0], state.x[nodes, 1]).mean() / R),
            "cord_stretch": float(np.linalg.norm(cord, axis=1).mean() - 1.0),
            "kinetic_energy": state.energy_kinetic, "internal_energy": state.energy_internal}


@pytest.mark.parametrize("alpha0", [NETTING, 40.0, 65.0])
def test_cords_turn_to_the_netting_angle(alpha0):
    r = _inflate(alpha0)
    print(alpha0, r)
    assert r["kinetic_energy"] < 1e-4 * r["internal_energy"]           # at rest: the equilibrium
    assert r["cord_stretch"] < 0.01                                    # nearly inextensible cords
    assert abs(r["alpha"] - NETTING) < 1.0 and r["alpha_spread"] < 0.1  # verification.md 5.6: +-1 deg
    # the pantograph kinematics at the angle reached, for cords of length (1 + s) l0, s their
    # measured stretch (0.5 %: the tube's end zones, the wall's thickness change)
    a, a0, s = np.radians(r["alpha"]), np.radians(alpha0), r["cord_stretch"]
    assert r["length_ratio"] == pytest.approx((1 + s) * np.cos(a) / np.cos(a0), rel=5e-3)
    assert r["radius_ratio"] == pytest.approx((1 + s) * np.sin(a) / np.sin(a0), rel=5e-3)
    if alpha0 == NETTING:        # length and radius stay, but for the cords' stretch (against 25-35 % below)
        assert abs(r["length_ratio"] - 1.0) < 1e-2 and abs(r["radius_ratio"] - 1.0) < 1e-2
        return
    shorter = alpha0 < NETTING                                         # below: shortens and bulges
    assert (r["length_ratio"] < 0.9) == shorter and (r["radius_ratio"] > 1.05) == shorter
    assert (r["length_ratio"] > 1.1) != shorter and (r["radius_ratio"] < 0.95) != shorter
