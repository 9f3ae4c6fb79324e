"""Servo-controlled walls of the calibration rigs (the triaxial cell, the shear-box platen): the
PFC wall servo (``reference/verification.md`` 6.3).

Every ``SERVO_INTERVAL`` steps a wall is given the velocity that moves it by

    dx = alpha (sigma - sigma_target) A / K

over the interval (away from the specimen when the measured stress is too high): A the wall
area, K the sum of the normal contact stiffnesses of the particles on it (Hertz
S_n = 2 E* sqrt(r delta), or the linear law's k_n, ``rutlab.contact.laws.PAIR_LAWS``), alpha
the gain.  The move is capped so that one interval changes the wall force by at most
``FORCE_STEP`` of the target force (otherwise a stiff specimen makes the servo bang between its
limits) and moves the wall by at most ``APPROACH`` of the mean particle diameter per step (the
approach speed while the wall has few contacts).
"""

from __future__ import annotations

import numpy as np

FORCE_STEP = 0.05
"""Largest change of a servo wall's force per step, as a fraction of its target force."""

APPROACH = 1e-3
"""Largest servo wall displacement per step, as a fraction of the mean particle diameter."""

SERVO_INTERVAL = 20
"""Steps between servo updates; the wall velocity is held in between, so the viscous part of the
contact forces stays steady and the servo reads the elastic response (updating every step,
the damping force of the changing wall velocity made it oscillate)."""


class ContactStiffness:
    """Normal contact stiffness of the particles of every material against one wall's material."""

    def __init__(self, model, wall: int):
        w = model.wall_material[wall]
        coeff = model.pairs.coefficients(against=w)
        self.model = model
        self.e_star = coeff.e_star
        self.linear_stiffness = np.array([coeff.normal_stiffness[m] if model.pairs.law_of(m, w).uses_stiffness
                                          else 0.0 for m in range(len(model.materials))])

    def total(self, spheres: np.ndarray, gap: np.ndarray) -> float:
        """Sum of the normal stiffnesses (N/m) of ``spheres`` at centre gaps ``gap`` from the wall."""
        r = self.model.sphere_radius[spheres]
        delta = np.clip(r - gap, 0.0, None)
        mat = self.model.sphere_material[spheres]
        k = self.linear_stiffness[mat]
        hertz = 2.0 * self.e_star[mat] * np.sqrt(r * delta)
        return float(np.where(k > 0.0, np.where(delta > 0.0, k, 0.0), hertz).sum())


def wall_contacts(model, state, wall: int) -> tuple[np.ndarray, np.ndarray]:
    """(spheres, forces on them) of the touching contacts of ``wall``."""
    rows = np.repeat(np.arange(model.sphere_count), np.diff(state.wall_start))
    sel = (state.wall_col == wall) & np.any(state.wall_force != 0.0, axis=1)
    return rows[sel], state.wall_force[sel]


def servo_displacement(sigma: float, target: float, area: float, k: float, gain: float, cap: float) -> float:
    """Wall displacement over one servo interval (m, positive away from the specimen; module
    docstring); ``cap`` the approach limit of the interval (m)."""
    if k > 0.0:
        dx = gain * (sigma - target) * area / k
        cap = min(cap, FORCE_STEP * target * area / k)
    else:
        dx = -cap                                   # no contact yet: close in
    return min(max(dx, -cap), cap)
