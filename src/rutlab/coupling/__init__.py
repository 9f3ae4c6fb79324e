"""DE-FE coupling: elemental spheres against the quadrilateral faces of the tire's hexahedra
(inside-outside classification). Built by the coupling issue."""
