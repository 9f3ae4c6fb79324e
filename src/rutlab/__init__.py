"""rutlab: a virtual soil-bin lab.

An off-road tire modelled with explicit large-deformation finite elements rolls over gravel
modelled as multi-sphere discrete elements (the DE-FE method of Guo et al.).  Layers, from the
bottom: ``core`` (containers, errors, I/O), ``contact`` (contact laws), ``dem`` and ``fem``
(the two solvers, independent of each other), ``coupling`` (sphere vs FE segment), ``rigs``
(test protocols) and ``cli``.

Numba threading layer: rutlab selects ``workqueue`` unless ``NUMBA_THREADING_LAYER`` is set.
With numba 0.61 the TBB layer (Numba's first choice when the ``tbb`` package is installed) leaks
about 7 kB per parallel kernel launch: a few GB over a long run (``tests/core/test_threads.py``).
``workqueue`` does not leak and was as fast in ``rutlab bench dem`` (3.31 s vs 3.42 s, 20k
spheres, 1000 steps, 2 threads).  It must not launch kernels from several Python threads at
once; run parallel studies in processes (Dask's default).
"""

import os as _os

if "NUMBA_THREADING_LAYER" not in _os.environ:
    import numba as _numba

    _numba.config.THREADING_LAYER = "workqueue"

__version__ = "0.1.0"
