"""The moving active region of the soil-bin test (issue 16 §2): a box that travels with the tire;
only the particles in it, or still moving after it has passed, are integrated
(``rutlab.dem.active``).

Box (``[active]`` keys): x_rim - ``behind`` <= x <= x_rim + ``ahead``, |y| <= ``side`` (0: the
whole width) and z >= h_s - ``depth`` (0: the whole depth), for the clump centres, with x_rim
the rim's x and h_s the bed surface.  At the start of the test and after every history row:

* a clump in the box is active (one the box reaches is at rest in the undisturbed bed ahead,
  so it starts without a jump);
* a clump outside the box stays active while its kinetic energy is at least ``rest_energy`` x
  m g d (m, d: the mean particle mass and diameter), and is frozen at rest once it is below
  (never while moving).

The tire must not touch a frozen particle (it would meet an immovable body): the box is checked
against the tire's contacts at every update (``frozen_tire_contacts`` in the history, 0 when the
box is large enough).
"""

from __future__ import annotations

import numpy as np

from rutlab.dem import active as dem_active
from rutlab.rigs.soil_bin.bed import rest_threshold


def box_mask(scenario, positions: np.ndarray, x_rim: float, surface: float) -> np.ndarray:
    """(nb,) bool: the clump centres ``positions`` inside the active box (module docstring)."""
    a = scenario.active
    x = positions[:, 0]
    inside = (x >= x_rim - a.behind) & (x <= x_rim + a.ahead)
    if a.side > 0.0:
        inside &= np.abs(positions[:, 1]) <= a.side
    if a.depth > 0.0:
        inside &= positions[:, 2] >= surface - a.depth
    return inside


def rest_energy(scenario, dem_model) -> float:
    """The freezing threshold ``rest_energy`` x m g d (J)."""
    return rest_threshold(scenario.active.rest_energy, scenario, dem_model)


def update(scenario, model, state, surface: float) -> None:
    """Apply the region at the current rim position (module docstring); nothing when disabled."""
    if not scenario.active.enabled:
        return
    dm, ds = model.dem, state.dem
    dem_active.ensure(dm, ds)
    x_rim = float(state.fem.body_position[model.fem.body_index("rim"), 0])
    moving = ~dem_active.at_rest(dm, ds, rest_energy(scenario, dm))
    active = box_mask(scenario, ds.body_position, x_rim, surface) | (ds.body_active & moving)
    dem_active.set_active(dm, ds, active)


def frozen_tire_contacts(model, state) -> int:
    """Number of the tire's gravel contacts on frozen spheres (0 in a large enough box)."""
    ds = state.dem
    if getattr(ds, "sphere_active", None) is None:
        return 0
    spheres = state.coupling.contacts()["sphere"]
    return int(np.count_nonzero(~ds.sphere_active[spheres])) if spheres.size else 0
