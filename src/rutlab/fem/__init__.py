"""Explicit large-deformation finite elements: hexahedral mesh, Mooney-Rivlin and orthotropic
materials, element forces with hourglass control, central-difference integration, follower
pressure, rigid rim, tire generator."""
