"""Small coupled models for the DE-FE contact tests."""

from __future__ import annotations

import numpy as np

from rutlab.contact.materials import Material
from rutlab.coupling import CouplingBuilder, coupling_forces
from rutlab.dem import ModelBuilder, templates
from rutlab.fem import FemModelBuilder, LinearElastic, init_state
from rutlab.fem.box import box_mesh
from rutlab.fem.mesh import HexMesh

GRAVEL = Material("gravel", young=1e8, poisson=0.3, density=2600.0, friction=0.5, restitution=0.5)
PLATE = Material("plate", young=1e8, poisson=0.3, friction=0.5, restitution=0.5)


def fixed_plate(shape=(4, 4), size=(1.0, 1.0), thickness=0.1, surface="z1"):
    """FE plate [0, size] x [0, thickness] meshed shape[0] x shape[1] x 1, all nodes fixed; the
    contact surface is its top face (z = 0)."""
    mesh = box_mesh((shape[0], shape[1], 1), (size[0], size[1], thickness), (0.0, 0.0, -thickness))
    b = FemModelBuilder(mesh, {"all": LinearElastic(youngs=1e8, poisson=0.3, density=1000.0)})
    b.fix(np.arange(mesh.node_count), "xyz")
    model = b.build()
    return model, init_state(model)


def surface_model(node_position, quads, *, fixed=True):
    """A one-element-thick FE shell under the given quads (extruded 0.1 along -normal)."""
    quads = np.asarray(quads, np.int64)
    x = np.asarray(node_position, float)
    n = x.shape[0]
    normals = np.zeros_like(x)
    for q in quads:
        a, b, c, d = x[q]
        nrm = np.cross(c - a, d - b)
        normals[q] += nrm / np.linalg.norm(nrm)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    below = x - 0.1 * normals
    pos = np.vstack([below, x])
    elems = np.hstack([quads[:, [0, 1, 2, 3]], quads[:, [0, 1, 2, 3]] + n])
    mesh = HexMesh(pos, elems, {"all": np.arange(len(quads))}, {}, {"top": quads + n})
    b = FemModelBuilder(mesh, {"all": LinearElastic(youngs=1e8, poisson=0.3, density=1000.0)})
    if fixed:
        b.fix(np.arange(mesh.node_count), "xyz")
    model = b.build()
    return model, init_state(model)


def v_groove(alpha):
    """Two fixed quads inclined +-alpha to the horizontal meeting along the y axis (concave)."""
    t = np.tan(alpha)
    x = np.array([[-1.0, 0.0, t], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 1.0, t],
                  [1.0, 0.0, t], [1.0, 1.0, t]])
    return surface_model(x, [[0, 1, 2, 3], [1, 4, 5, 2]])


def one_sphere(radius, position, *, material=GRAVEL, velocity=(0, 0, 0), gravity=(0, 0, 0), fixed=False,
               template=None):
    b = ModelBuilder(gravity=gravity)
    b.add_material(material)
    b.add_particle(template or templates.sphere(radius), material.name, position, velocity=velocity,
                   fixed=fixed)
    return b.build()


def couple(dem, fem, surface, *, material=PLATE, **kw):
    (dm, ds), (fm, fs) = dem, fem
    builder = CouplingBuilder(dm, fm, surface=surface, material=material, **kw)
    return builder.build(ds, fs)


def place(model, state, position, velocity=(0, 0, 0), dt=0.0):
    """Move the (first) clump kinematically and evaluate the coupling forces."""
    ds = state.dem
    ds.body_position[0] = position
    ds.body_velocity[0] = velocity
    ds.place_spheres(model.dem)
    if ds.needs_rebuild(model.dem):      # as a DEM step would (the coupling lists follow it)
        ds.rebuild_neighbours(model.dem)
    ds.body_force[:] = 0.0
    ds.body_torque[:] = 0.0
    coupling_forces(model, state, dt)
    return state.coupling.contacts()
