"""Contact laws as sub-models (LAMMPS ``pair granular`` style): one module per law, each a set
of stateless scalar Numba functions of one contact; the loop kernels of the solvers call them.

Registered laws (name -> kind, the small integer the models and kernels use):

==================  ====  ============================================================  ====================
name                kind  module                                                        used by
==================  ====  ============================================================  ====================
``hertz_mindlin``   0     :mod:`rutlab.contact.laws.hertz_mindlin` (Hertz normal,        sphere-sphere,
                          Mindlin tangential, restitution damping, EPSD2 rolling)       sphere-wall,
                                                                                        sphere-segment
``linear_penalty``  1     :mod:`rutlab.contact.laws.linear_penalty` (per-area penalty   node-plane (the flat
                          pressure, linear tangential spring)                           rigid ground rig)
``hooke``           2     :mod:`rutlab.contact.laws.hooke` (linear spring-dashpot,      sphere-sphere,
                          linear tangential spring, EPSD2 rolling)                      sphere-wall,
                                                                                        sphere-segment
==================  ====  ============================================================  ====================

The particle laws (``PAIR_LAWS``: every law a sphere contact may use, chosen per material pair
in :class:`rutlab.contact.materials.PairTable`) are called through the one dispatcher
:func:`rutlab.contact.laws.pair.pair_response`; each carries its restitution -> damping map and
its collision time (:class:`PairLaw`).  All tangential parts are the one Coulomb-capped
history spring of :mod:`rutlab.contact.laws.tangential`.

Adding a particle law: its module here (a ``contact_response`` with the dispatcher's result
layout, a damping map, a collision time), one entry in ``LAWS`` and ``PAIR_LAWS``, one branch
in :func:`rutlab.contact.laws.pair.pair_response`, its tests against a closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from rutlab.contact.effective import hertz_collision_time
from rutlab.contact.laws import hooke
from rutlab.contact.restitution import damping_factor
from rutlab.core.errors import InputError

HERTZ_MINDLIN = 0
LINEAR_PENALTY = 1
HOOKE = 2

LAWS = {"hertz_mindlin": HERTZ_MINDLIN, "linear_penalty": LINEAR_PENALTY, "hooke": HOOKE}
"""Registered contact laws: name -> kind."""


@dataclass(frozen=True)
class PairLaw:
    """What the model builders need of a particle law.

    damping : restitution e in (0, 1] -> the law's damping parameter (the ``damping`` of the
        pair table: the Hertz factor b, the linear damping ratio zeta).
    collision_time : (m*, R*, E*, k_n, v) -> duration of an elastic impact at speed v (s).
    collision_speed_exponent : t_c ~ v^-exponent (1/5 Hertz, 0 linear).
    uses_stiffness : the law takes the pair's k_n and k_t (``normal_stiffness`` and
        ``tangential_stiffness`` of the materials); otherwise E* and G*.
    """

    kind: int
    damping: Callable[[float], float]
    collision_time: Callable[[float, float, float, float, float], float]
    collision_speed_exponent: float
    uses_stiffness: bool


PAIR_LAWS = {
    "hertz_mindlin": PairLaw(HERTZ_MINDLIN, damping_factor,
                             lambda m, r, e, k, v: hertz_collision_time(m, r, e, v), 0.2, False),
    "hooke": PairLaw(HOOKE, hooke.damping_ratio, lambda m, r, e, k, v: hooke.collision_time(m, k), 0.0,
                     True),
}
"""The laws of sphere contacts, by name."""

PAIR_LAW_BY_KIND = {law.kind: law for law in PAIR_LAWS.values()}


def law_kind(name: str, field: str = "contact_law") -> int:
    """The kind of the law called ``name``; InputError naming ``field`` and the laws there are."""
    if name not in LAWS:
        raise InputError(field, name, f"one of {sorted(LAWS)}")
    return LAWS[name]


def pair_law(name: str, field: str = "contact_law") -> PairLaw:
    """The particle law called ``name``; InputError naming ``field`` and the particle laws."""
    if name not in PAIR_LAWS:
        raise InputError(field, name, f"one of {sorted(PAIR_LAWS)}")
    return PAIR_LAWS[name]
