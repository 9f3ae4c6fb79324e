"""Multi-sphere discrete elements: clump templates, mass properties, neighbour search,
sphere-sphere and sphere-wall contacts, rigid-body integration."""
