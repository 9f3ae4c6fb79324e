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
==================  ====  ============================================================  ====================

Both tangential parts are the one Coulomb-capped history spring of
:mod:`rutlab.contact.laws.tangential`.  Adding a law: its module here, one entry in ``LAWS``, its
tests against a closed form.
"""

from __future__ import annotations

from rutlab.core.errors import InputError

HERTZ_MINDLIN = 0
LINEAR_PENALTY = 1

LAWS = {"hertz_mindlin": HERTZ_MINDLIN, "linear_penalty": LINEAR_PENALTY}
"""Registered contact laws: name -> kind."""


def law_kind(name: str, field: str = "contact_law") -> int:
    """The kind of the law called ``name``; InputError naming ``field`` and the laws there are."""
    if name not in LAWS:
        raise InputError(field, name, f"one of {sorted(LAWS)}")
    return LAWS[name]
