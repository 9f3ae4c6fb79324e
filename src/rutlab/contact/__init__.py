"""Contact laws shared by sphere-sphere, sphere-wall and sphere-segment contacts.

Scalar, backend-neutral Numba functions: effective properties, Hertz normal force, Mindlin
tangential spring with history, restitution damping, EPSD2 rolling resistance.
"""
