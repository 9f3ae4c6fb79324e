"""Rigid-plane penalty contact (rutlab.rigs.flat_ground.ground_contact) against its closed-form law.

Law (ground.py docstring): p = max(0, -k g - c v_n); f_a = A_a (p n + t_a); Coulomb cap
|t_a| <= mu p with an elastic stick predictor t* = t - k_t v_t dt.  Expected values below are
computed by hand from that law for a flat patch whose tributary areas are known exactly
(sum A_a = patch area; interior node of a regular 2x2 patch carries one full face area).
"""

import numpy as np
import pytest

from rutlab.contact.laws.linear_penalty import penalty_traction
from rutlab.core.errors import InputError
from rutlab.fem.mesh import HexMesh
from rutlab.rigs.flat_ground.ground_contact import build_ground, ground_forces, ground_state


def plate(nx=2, ny=2, size=0.1, thick=0.02, rotation=None, shift=(0.0, 0.0, 0.0)):
    """nx x ny x 1 hex plate, bottom face z=0 (surface "bottom", outward normal -z)."""
    xs = np.linspace(0.0, size * nx, nx + 1)
    ys = np.linspace(0.0, size * ny, ny + 1)
    zs = np.array([0.0, thick])
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])

    def nid(i, j, k):
        return (i * (ny + 1) + j) * 2 + k

    elems, bottom = [], []
    for i in range(nx):
        for j in range(ny):
            e = [nid(i, j, 0), nid(i + 1, j, 0), nid(i + 1, j + 1, 0), nid(i, j + 1, 0),
                 nid(i, j, 1), nid(i + 1, j, 1), nid(i + 1, j + 1, 1), nid(i, j + 1, 1)]
            elems.append(e)
            bottom.append([e[0], e[3], e[2], e[1]])
    if rotation is not None:
        pos = pos @ rotation.T
    pos = pos + np.asarray(shift)
    return HexMesh(pos, np.array(elems), surfaces={"bottom": np.array(bottom)})


def rotation_matrix(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def test_penalty_law_and_total_reaction_on_tilted_plane():
    # plate rotated so its bottom is a plane with normal R e_z; ground has that normal and the
    # plate bottom sits d below it: every bottom node penetrates by d.
    R = rotation_matrix([1.0, 2.0, 0.5], 0.7)
    n = R @ np.array([0.0, 0.0, 1.0])
    d, k = 1.5e-3, 2e8
    mesh = plate(rotation=R)
    ground = build_ground(mesh, point=d * n, normal=n, penalty=k, surface="bottom")
    state = ground_state(ground)
    res = ground_forces(ground, state, mesh.node_position, np.zeros_like(mesh.node_position), 1e-6)
    # closed form: p = k d on every node, total = k d A with A = 0.2 x 0.2 m^2
    np.testing.assert_allclose(res.pressure, k * d, rtol=1e-12)
    np.testing.assert_allclose(res.contact_area, 0.04, rtol=1e-12)
    np.testing.assert_allclose(res.reaction, k * d * 0.04 * n, rtol=1e-11, atol=1e-9)
    # tributary areas: corner a/4, edge-midside a/2, centre a (a = 0.01 m^2 face)
    np.testing.assert_allclose(np.sort(res.area), np.sort([0.0025] * 4 + [0.005] * 4 + [0.01]), rtol=1e-12)
    # top nodes are not candidates: zero force
    top = np.setdiff1d(np.arange(mesh.node_count), ground.node_index)
    assert np.all(res.force[top] == 0.0)
    np.testing.assert_allclose(res.gap, -d, rtol=1e-10)


def test_no_force_when_separated_and_history_reset():
    mesh = plate()
    ground = build_ground(mesh, point=(0, 0, -1e-4), normal=(0, 0, 1), penalty=1e9, surface="bottom",
                          friction=0.5)
    state = ground_state(ground)
    state.traction[:] = 7.0
    res = ground_forces(ground, state, mesh.node_position, np.zeros_like(mesh.node_position), 1e-6)
    assert np.all(res.force == 0.0) and np.all(res.area == 0.0) and np.all(res.pressure == 0.0)
    assert np.all(state.traction == 0.0)


def test_moving_plane_offset_and_damping():
    # plane raised by h through the state: penetration h; plane moving up at speed s and the
    # nodes at rest -> approach speed -s... p = k h + c s
    mesh = plate(nx=1, ny=1)
    k, c, h, s = 1e9, 2e5, 1e-3, 0.5
    ground = build_ground(mesh, penalty=k, damping=c, surface="bottom")
    state = ground_state(ground, offset=h, speed=s)
    res = ground_forces(ground, state, mesh.node_position, np.zeros_like(mesh.node_position), 1e-6)
    np.testing.assert_allclose(res.pressure, k * h + c * s, rtol=1e-12)
    np.testing.assert_allclose(res.reaction[2], (k * h + c * s) * 0.01, rtol=1e-12)
    # separating fast: -k g - c v_n < 0 -> clipped to zero, never pulls
    state = ground_state(ground, offset=h, speed=-10.0)
    res = ground_forces(ground, state, mesh.node_position, np.zeros_like(mesh.node_position), 1e-6)
    assert np.all(res.pressure == 0.0) and np.all(res.force == 0.0)


def test_coulomb_stick_then_slip():
    k, kt, mu, d, dt = 1e9, 5e8, 0.4, 1e-3, 1e-5
    vt = np.array([0.3, 0.0, 0.0])
    # stick: one step, |t| = kt |vt| dt = 1.5e3 Pa < mu k d = 4e5 Pa
    t = penalty_traction(-d, 0.0, *vt, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, k, 0.0, kt, mu, dt)
    np.testing.assert_allclose(t, [k * d, -kt * 0.3 * dt, 0.0, 0.0], rtol=1e-12)
    # slip: after many steps the traction saturates at mu p, opposite to the sliding direction
    mesh = plate(nx=1, ny=1)
    ground = build_ground(mesh, point=(0, 0, d), penalty=k, friction=mu, tangential_penalty=kt,
                          surface="bottom")
    state = ground_state(ground)
    v = np.zeros_like(mesh.node_position)
    v[:, 0], v[:, 1] = 0.3, 0.4
    for _ in range(2000):  # 2000 x 0.5 m/s x 1e-5 s = 10 mm of sliding >> mu p / kt = 0.8 mm
        res = ground_forces(ground, state, mesh.node_position, v, dt)
    ft = res.reaction[:2]
    np.testing.assert_allclose(np.linalg.norm(ft), mu * k * d * 0.01, rtol=1e-12)
    np.testing.assert_allclose(ft / np.linalg.norm(ft), [-0.6, -0.8], rtol=1e-12)
    np.testing.assert_allclose(res.reaction[2], k * d * 0.01, rtol=1e-12)


def test_traction_stays_in_plane():
    # a tangential velocity with a normal component: the stored traction has no normal part
    t = penalty_traction(-1e-3, 0.2, 0.1, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 1.0,
                               1e9, 0.0, 1e9, 1.0, 1e-5)
    assert t[3] == 0.0


def test_input_errors():
    mesh = plate()
    with pytest.raises(InputError, match="ground.surface"):
        build_ground(mesh, surface="nope")
    with pytest.raises(InputError, match="ground.penalty"):
        build_ground(mesh, penalty=-1.0, surface="bottom")
    with pytest.raises(InputError, match="ground.normal"):
        build_ground(mesh, normal=(0, 0, 0), surface="bottom")
    with pytest.raises(InputError, match="ground.friction"):
        build_ground(mesh, friction=-0.1, surface="bottom")
