"""Long runs must not leak memory per step.

With numba 0.61 the TBB threading layer leaked about 7 kB per parallel kernel launch (measured:
7.2 kB per launch of a one-line prange kernel; 21 kB per DEM force evaluation), a few GB over a
paper-scale run.  ``import rutlab`` selects OpenMP (or workqueue where OpenMP does not load),
neither of which leaks.
"""

import os
import subprocess
import sys

CHILD = r"""
import resource
import rutlab
from rutlab.benchmarks import dem as B
from rutlab.dem import simulation as S
import numba
m, s = B.build("settle", 4000)
S.step(m, s, 1e-5)
S.stage_forces(m, s, 1e-5)
r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
for _ in range(3000):
    S.stage_forces(m, s, 1e-5)
print(numba.threading_layer(), (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - r0) / 1024.0)
"""


def test_parallel_force_evaluations_do_not_grow_memory():
    """3000 parallel DEM force evaluations (9000 kernel launches): the TBB leak would add about
    63 MB of resident memory; allow 10 MB for allocator noise."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    out = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr
    layer, growth_mb = out.stdout.split()
    assert layer in ("omp", "workqueue")
    assert float(growth_mb) < 10.0
