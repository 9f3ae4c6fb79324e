"""Packing fraction of poured monosized spheres against the bulk reference values.

Reference: ``/work/shared/reference/verification.md`` section 6.2 [M; acceptance I]: random
close packing ~0.64 (0.634-0.64; frictionless isotropic compression gives about 0.64), poured
frictional spheres 0.58-0.62 (random loose packing 0.55 as mu -> inf).  Acceptance: measured in
a central region >= 5 d away from walls, phi(mu = 0, compressed) = 0.635 +- 0.01, poured
mu = 0.5 within 0.57-0.62, phi decreasing monotonically with mu.  Bulk tests are asserted
against the scatter of random packings (verification.md 0), here margins of at least three
standard deviations of the measured seed scatter (issue 18).

Specimen.  N = 839 spheres of d = 10 mm (E = 1e8 Pa, nu = 0.3, rho = 2600 kg/m^3, e = 0.5,
floor of the same material and friction), in a box periodic along x and y with period 7 d
(``rutlab.dem.periodic``: no side walls at all) on a floor z = 0.  They are placed by random
sequential addition in a column at a solid fraction of 0.3 and poured under gravity until the
mean kinetic energy is below 1e-4 m g d (checked every 50 ms, after 0.3 s).  The bed is then
~14 d deep.  "Compressed" at mu = 0 is this gravity deposition: frictionless spheres rearrange
under their weight until they jam, at the pressure of the bed above them (an anisotropic
compression, not the isotropic one of the reference; frictionless jamming is known to depend
little on the protocol).  The jammed frictionless bed has 6.0 contacts per sphere (isostatic:
an amorphous, not a crystallised, packing).

Measure: ``rutlab.dem.packing.bed_packing`` (voxels of d/12 of the union of the spheres; the
periodic images of the spheres that cross the period are added, so the measuring box is one
period wide), averaged over the layer 5 d clear of the floor and 5 d below the equivalent
height of the bed (its free surface): about 4 d x 7 d x 7 d, 240 spheres.

Contact overlaps: mean 8e-4 d in the central layer (Hertz, E = 1e8 Pa), which packs the spheres
closer than hard spheres by about 3 phi delta/d = 0.0015: inside the margins below.
"""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
import pytest

from rutlab.dem import Material, ModelBuilder, run, templates, timestep
from rutlab.dem.packing import bed_packing

pytestmark = pytest.mark.slow

G = 9.81
RADIUS = 0.005
D = 2.0 * RADIUS
PERIOD = 7                     # in diameters, along x and y
DEPTH = 14                     # bed depth (in diameters) at phi = 0.64
CLEARANCE = 5                  # in diameters: the central region (verification.md 6.2)
FILL = 0.3                     # solid fraction of the column the spheres are inserted in
REST = 1e-4                    # mean kinetic energy at rest, in m g d
SEEDS = (1, 2, 3)
FRICTIONS = (0.0, 0.2, 0.5)


def _insert(n, period, height, r, rng):
    """Random sequential addition of n spheres of radius r in [0, period)^2 x [r, height - r],
    no overlaps in the minimum image along x and y (cells of edge >= 2 r, periodic in x, y)."""
    cells = int(period // (2.0 * r))
    edge = period / cells
    grid: dict[tuple, list] = {}
    placed = []
    while len(placed) < n:
        c = (rng.uniform(0.0, period), rng.uniform(0.0, period), rng.uniform(r, height - r))
        key = (int(c[0] // edge), int(c[1] // edge), int(c[2] // edge))
        free = True
        for i in (-1, 0, 1):
            for j in (-1, 0, 1):
                for k in (-1, 0, 1):
                    for o in grid.get(((key[0] + i) % cells, (key[1] + j) % cells, key[2] + k), ()):
                        dx = (c[0] - o[0] + 0.5 * period) % period - 0.5 * period
                        dy = (c[1] - o[1] + 0.5 * period) % period - 0.5 * period
                        if dx * dx + dy * dy + (c[2] - o[2]) ** 2 < 4.0 * r * r:
                            free = False
        if free:
            grid.setdefault((key[0] % cells, key[1] % cells, key[2]), []).append(c)
            placed.append(c)
    return np.array(placed)


def _with_images(x, r, period):
    """Sphere centres plus their periodic images (x, y) that reach into [0, period)^2."""
    out = [x]
    for sx in (-period, 0.0, period):
        for sy in (-period, 0.0, period):
            if sx or sy:
                y = x + (sx, sy, 0.0)
                near = (y[:, 0] > -r) & (y[:, 0] < period + r) & (y[:, 1] > -r) & (y[:, 1] < period + r)
                out.append(y[near])
    return np.concatenate(out)


@functools.cache
def pour(friction: float, seed: int) -> dict:
    """Pour the specimen (module docstring) at particle and floor friction ``friction``;
    returns the bulk packing fraction, the time poured, the contacts per sphere."""
    period = PERIOD * D
    volume = 4.0 / 3.0 * math.pi * RADIUS**3
    n = round(0.64 * period * period * DEPTH * D / volume)
    height = n * volume / (FILL * period * period)
    rng = np.random.default_rng(seed)
    x = _insert(n, period, height, RADIUS, rng)
    b = ModelBuilder(gravity=(0.0, 0.0, -G), characteristic_speed=math.sqrt(2.0 * G * height))
    b.add_material(Material("glass", young=1e8, poisson=0.3, density=2600.0, friction=friction, restitution=0.5))
    b.set_periodic("x", 0.0, period)
    b.set_periodic("y", 0.0, period)
    b.add_wall((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), "glass", name="floor")
    b.add_particles(templates.sphere(RADIUS), "glass", x)
    model, state = b.build()
    dt = 0.8 * timestep.estimates(model)["max_stable"]
    rest = REST * model.body_mass[0] * G * D
    while state.time < 2.0:
        run(model, state, state.time + 0.05, dt)
        if state.time > 0.3 and state.body_kinetic_energy(model).mean() < rest:
            break
    else:
        raise AssertionError(f"mu = {friction}, seed {seed}: not at rest after 2 s")
    xs = _with_images(state.sphere_position, RADIUS, period)
    bp = bed_packing(xs, np.full(len(xs), RADIUS), 0.0, (0.0, period), (0.0, period), D, clearance=CLEARANCE * D)
    return {"phi": bp.packing_fraction, "time": state.time, "height": bp.height,
            "contacts": 2.0 * state.contact_count / n}


SCATTER = {0.0: 0.0025, 0.2: 0.0047, 0.5: 0.0039}
"""Standard deviation of phi between seeds, measured (Dec 2026) over seeds 1-5 of ``pour``
(mu = 0: and seeds 1-3 again after a change of the force summation order, which changes the
trajectories at round-off: 0.6414 0.6399 0.6410):

    mu = 0    0.6396 0.6373 0.6361 0.6430 0.6363 0.6414 0.6399 0.6410
                                                 mean 0.6393  sd 0.0025  (6.0 contacts/sphere)
    mu = 0.2  0.5986 0.6083 0.6019 0.6073 0.5984   mean 0.6029  sd 0.0047
    mu = 0.5  0.5911 0.5826 0.5831 0.5868 0.5816   mean 0.5850  sd 0.0039

(poured for 0.65-1.25 s at mu = 0, 0.35-0.5 s with friction; 8-28 s of wall time each on one
thread of this 2-core machine under other jobs)."""


def test_packing_fraction_of_poured_spheres():
    """verification.md 6.2, on the mean of seeds 1-3 (sigma_m = sd / sqrt(3) of ``SCATTER``;
    single seeds are not asserted: one trajectory is not a result):

    * compressed, mu = 0: the mean in verification.md's band 0.635 +- 0.01; the mean of the
      eight measured values (``SCATTER``) is 0.6393, 3.9 sigma_m inside the band's upper edge
      (about 0.637 for hard spheres after the overlap correction of the module docstring);
    * poured, mu = 0.5: the mean in the band 0.57-0.62; measured 0.5850, 6.7 sigma_m inside;
    * monotonic in mu: mean(mu = 0) > mean(0.2) > mean(0.5), each step down by more than 3
      standard deviations of the difference of two means (sqrt((sd_a^2 + sd_b^2)/3)): measured
      steps 0.0348 (> 0.0096) and 0.0173 (> 0.0106).
    The jammed frictionless bed is isostatic, 6 contacts per sphere (5.94-6.07 over 5 seeds;
    a crystallised packing would have up to 12): asserted |z - 6| < 0.3 for every seed.

    An earlier version also shrank the bands by 3 sigma_m.  With the population mean only
    0.9 sigma_m inside the shrunken band it failed on about one machine in five: the margin of
    three standard deviations belongs between the expected mean and the band, as here, not on
    top of it."""
    phi = {mu: np.array([pour(mu, s)["phi"] for s in SEEDS]) for mu in FRICTIONS}
    mean = {mu: float(v.mean()) for mu, v in phi.items()}
    msg = f"phi { {mu: v.round(4).tolist() for mu, v in phi.items()} }"
    assert 0.625 < mean[0.0] < 0.645, msg
    assert 0.57 < mean[0.5] < 0.62, msg
    for a, b in itertools.pairwise(FRICTIONS):
        sigma = math.sqrt((SCATTER[a] ** 2 + SCATTER[b] ** 2) / len(SEEDS))
        assert mean[a] - mean[b] > 3 * sigma, (msg, a, b)
    contacts = np.array([pour(0.0, s)["contacts"] for s in SEEDS])
    assert np.all(np.abs(contacts - 6.0) < 0.3), contacts
