"""Global search: the skin-based candidate list never misses a contact, and only spheres near
the surface are searched.

Reference: a second coupling of the same bodies whose skin (10 m) makes every sphere a candidate
of every segment, so it is the brute-force answer of the same local search.
"""

import math

import numpy as np

from coupling_helpers import surface_model
from rutlab.contact.materials import Material
from rutlab.coupling import CouplingBuilder, coupling_forces
from rutlab.dem import ModelBuilder, templates


def _cylinder(rc=0.3, na=32, nz=6, height=0.4):
    th = np.linspace(0, 2 * np.pi, na, endpoint=False)
    zs = np.linspace(0.0, height, nz + 1)
    x = np.array([[rc * math.cos(t), rc * math.sin(t), z] for z in zs for t in th])
    quads = [[k * na + i, k * na + (i + 1) % na, k * na + (i + 1) % na + na, k * na + i + na]
             for k in range(nz) for i in range(na)]
    return surface_model(x, quads)


def _cloud(n, rng):
    """Clumps (dimers) around the cylinder wall, some touching, some far away."""
    phi = rng.uniform(0, 2 * np.pi, n)
    rad = rng.uniform(0.25, 0.9, n)
    pos = np.stack([rad * np.cos(phi), rad * np.sin(phi), rng.uniform(0.05, 0.35, n)], axis=1)
    b = ModelBuilder(gravity=(0, 0, 0), overlap_tolerance=100.0)  # only the surface contacts matter
    b.add_material(Material("gravel", young=1e8, poisson=0.3, density=2600.0))
    dimer = templates.from_spheres([(-0.008, 0, 0), (0.008, 0, 0)], [0.01, 0.01])
    for p in pos:
        b.add_particle(dimer, "gravel", p)
    return b.build()


def _per_sphere_force(state, ns):
    c = state.coupling.contacts()
    out = np.zeros((ns, 3))
    np.add.at(out, c["sphere"], c["force"])
    return out, c["force"].shape[0]


def test_candidate_list_never_misses_a_contact():
    rng = np.random.default_rng(2)
    (dm, ds), (fm, fs) = _cloud(300, rng), _cylinder()
    (dm2, ds2), (fm2, fs2) = _cloud(300, np.random.default_rng(2)), _cylinder()
    rubber = Material("rubber", young=5e6, poisson=0.45)
    model, state = CouplingBuilder(dm, fm, surface="top", material=rubber).build(ds, fs)
    ref_model, ref_state = CouplingBuilder(dm2, fm2, surface="top", material=rubber, skin=10.0).build(ds2, fs2)
    assert ref_state.coupling.domain.shape[0] == dm.sphere_count
    x0 = fs.x.copy()
    pos = ds.body_position.copy()
    total_contacts = 0
    builds = state.coupling.builds
    for k in range(150):
        # the cylinder turns, breathes and wobbles; the clumps random-walk
        ang = 0.002 * k
        rot = np.array([[math.cos(ang), -math.sin(ang), 0], [math.sin(ang), math.cos(ang), 0], [0, 0, 1]])
        xk = x0 @ rot.T
        xk[:, :2] *= 1.0 + 0.05 * math.sin(0.05 * k)
        xk += rng.normal(0.0, 2e-4, xk.shape)
        pos += rng.normal(0.0, 1e-3, pos.shape) - 0.002 * pos * (np.linalg.norm(pos[:, :2], axis=1) > 0.32)[:, None]
        for st, mdl, x_nodes in ((state, model, xk), (ref_state, ref_model, xk)):
            st.fem.x[:] = x_nodes
            st.dem.body_position[:] = pos
            st.dem.place_spheres(mdl.dem)
            if st.dem.needs_rebuild(mdl.dem):
                st.dem.rebuild_neighbours(mdl.dem)
            st.dem.body_force[:] = 0.0
            st.dem.body_torque[:] = 0.0
            coupling_forces(mdl, st, 0.0)
        f, n = _per_sphere_force(state, dm.sphere_count)
        f_ref, n_ref = _per_sphere_force(ref_state, dm.sphere_count)
        assert n == n_ref
        np.testing.assert_allclose(f, f_ref, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(f_ref).max()))
        total_contacts += n
    assert total_contacts > 300                 # the test exercised real contacts
    assert state.coupling.builds > builds + 3   # and rebuilds
    # the domain holds only the spheres near the cylinder, not the whole cloud
    assert state.coupling.domain.shape[0] < 0.8 * dm.sphere_count
