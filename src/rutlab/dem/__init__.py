"""Multi-sphere discrete elements: clump templates, mass properties, neighbour search,
sphere-sphere and sphere-wall contacts, rigid-body integration.

Scripting API::

    from rutlab.dem import Material, ModelBuilder, templates, step, run
"""

from rutlab.contact.materials import Material
from rutlab.dem import templates
from rutlab.dem.model import Model, ModelBuilder
from rutlab.dem.simulation import compute_forces, run, run_until, step
from rutlab.dem.state import State

__all__ = ["Material", "Model", "ModelBuilder", "State", "compute_forces", "run", "run_until", "step", "templates"]
