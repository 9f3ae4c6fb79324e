"""DE-FE coupling: elemental spheres against the quadrilateral faces of the FE mesh's
hexahedra (inside-outside classification point-to-facet / -edge / -node, de-duplicated per
sphere), Hertz-Mindlin forces to the clumps and, through the shape functions, to the nodes.

Scripting API::

    from rutlab.coupling import CouplingBuilder, step, run
"""

from rutlab.coupling.model import CoupledModel, CoupledState, CouplingBuilder, CouplingModel, CouplingState
from rutlab.coupling.simulation import coupling_forces, current_forces, run, step
from rutlab.coupling.timestep import time_step_estimates

__all__ = ["CoupledModel", "CoupledState", "CouplingBuilder", "CouplingModel", "CouplingState",
           "coupling_forces", "current_forces", "run", "step", "time_step_estimates"]
