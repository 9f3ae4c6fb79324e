"""rutlab: a virtual soil-bin lab.

An off-road tire modelled with explicit large-deformation finite elements rolls over gravel
modelled as multi-sphere discrete elements (the DE-FE method of Guo et al.).  Layers, from the
bottom: ``core`` (containers, errors, I/O), ``contact`` (contact laws), ``dem`` and ``fem``
(the two solvers, independent of each other), ``coupling`` (sphere vs FE segment), ``rigs``
(test protocols) and ``cli``.
"""

__version__ = "0.1.0"
