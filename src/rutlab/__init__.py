"""rutlab: a virtual soil-bin lab.

An off-road tire modelled with explicit large-deformation finite elements rolls over gravel
modelled as multi-sphere discrete elements (the DE-FE method of Guo et al.).  Layers, from the
bottom: ``core`` (containers, errors, I/O), ``contact`` (contact laws), ``dem`` and ``fem``
(the two solvers, independent of each other), ``coupling`` (sphere vs FE segment), ``rigs``
(test protocols) and ``cli``.

Numba threading layer: unless ``NUMBA_THREADING_LAYER`` is set, rutlab takes OpenMP (``omp``)
where it loads and ``workqueue`` where it does not, never TBB.  With numba 0.61 the TBB layer
(Numba's first choice when the ``tbb`` package is installed) leaks about 7 kB per parallel kernel
launch: a few GB over a long run (``tests/core/test_threads.py``).  ``workqueue`` does not leak
but costs about 50 us per parallel kernel launch against 2-3 us for ``omp`` (measured on this
machine, one- and two-thread launches of a one-line kernel), and a coupled step launches a few
dozen: the tire-in-bed benchmark (``rutlab bench coupled``, 2 threads) steps in 15-18 ms with
``omp`` against 21-22 ms with ``workqueue``, the run-safety soil-bin case (one thread) in
3.2-3.4 ms against 6.0-7.3 ms; the results are the same bits.  ``omp`` (GNU OpenMP) is not safe
across ``fork``: run parallel studies in spawned processes (Dask's default, as ``rutlab sweep``
does).
"""

import os as _os

if "NUMBA_THREADING_LAYER" not in _os.environ:
    import numba as _numba

    _numba.config.THREADING_LAYER = "default"
    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

__version__ = "0.1.0"
