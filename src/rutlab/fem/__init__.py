"""Explicit large-deformation finite elements: hexahedral mesh, Mooney-Rivlin and orthotropic
materials, element forces with hourglass control, central-difference integration, follower
pressure, rigid rim, tire generator.

Public API (see docs/fem-api.md): FemModelBuilder, FemOptions, FemModel, FemState, init_state,
step, run, stable_time_step, element_stress and the material classes.
"""

from rutlab.fem.builder import FemModelBuilder
from rutlab.fem.materials import LinearElastic, MooneyRivlin, Orthotropic, StVenantKirchhoff, fibre_frames
from rutlab.fem.model import RIGID_DOFS, FemModel, FemOptions
from rutlab.fem.solver import FemState, element_stress, init_state, run, stable_time_step, step, surface_nodes

__all__ = ["FemModel", "FemModelBuilder", "FemOptions", "FemState", "RIGID_DOFS", "init_state", "step", "run",
           "stable_time_step", "element_stress", "surface_nodes", "LinearElastic", "StVenantKirchhoff",
           "MooneyRivlin", "Orthotropic", "fibre_frames"]
