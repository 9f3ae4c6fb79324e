"""DEM benchmark: the peers' standard problems (``shared/peers/README.md``) timed in rutlab.

Problems (identical initial states to LIGGGHTS / LAMMPS / Yade):

* ``settle``: spheres r = 6 mm on an FCC lattice (nearest-neighbour distance 2 r 1.001,
  footprint 80 x 50 sites, 2000 spheres per layer, 0.1 mm clear of the walls) in an open box,
  falling under gravity onto the floor.  The peers' beds grow in depth with N (5 layers at
  10,000 spheres, 100 at 200,000); ``layers`` keeps the depth and grows the plan instead
  (:func:`footprint`), so that the cost per sphere can be compared across N.  Generated here with the same formula as
  ``peers/gen_pack.py`` (checked against its data file in the tests), or read from ``--data``.
* ``clumps``: 4-sphere tetrahedral clumps (edge r), read from the ``clumps_N.data`` file that
  ``peers/gen_pack.py`` writes (found in ``--data``, or generated with ``--peers DIR``).  rutlab
  gives each clump its union-volume mass and inertia (the peers use the naive sum).

Material (grains and walls): E = 50 MPa, nu = 0.3, rho = 2600 kg/m^3, mu = 0.5, e = 0.3, no
rolling resistance; dt = 1e-5 s; Verlet skin 0.2 r (the peers' ``neighbor 0.0012 bin``).
Timed: exactly ``steps`` steps after one warm-up step (start-up and JIT compilation excluded).
"""

from __future__ import annotations

import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np
import psutil

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError
from rutlab.dem import templates, timestep
from rutlab.dem.model import ModelBuilder
from rutlab.dem.quaternion import quaternion_from_rotation
from rutlab.dem.simulation import compute_forces, step

R = 0.006
RHO = 2600.0
SPACING = 1.001
CLEAR = 1.0e-4
DT = 1.0e-5
MATERIAL = Material("grain", young=50e6, poisson=0.3, density=RHO, friction=0.5, restitution=0.3)


PEER_FOOTPRINT = (80, 50)
"""Lattice sites along x and y of the peers' settle problem (2,000 spheres per layer)."""


def footprint(n: int, layers: int) -> tuple[int, int]:
    """Lattice sites (nx, ny) of a settle bed of ``n`` spheres in ``layers`` layers: nx ny = 2 n /
    layers, the divisor pair whose ratio nx / ny is closest to the peers' 80 / 50.  With 25 layers
    the bed is the peers' 50,000-sphere bed scaled in plan only, so its depth, and with it the
    contacts per sphere, stays the same at every n (a self-similar problem)."""
    if not (isinstance(layers, int) and layers >= 1):
        raise InputError("--layers", layers, "an integer >= 1")
    sites = 2 * n / layers
    if n <= 0 or sites != int(sites) or int(sites) < 2:
        raise InputError("--n", n, f"a positive multiple of {layers} with 2 n / layers an integer >= 2 "
                                   f"(sites per layer) for {layers} layers")
    sites = int(sites)
    ratio = PEER_FOOTPRINT[0] / PEER_FOOTPRINT[1]
    pairs = [(nx, sites // nx) for nx in range(1, sites + 1) if sites % nx == 0]
    return min(pairs, key=lambda p: abs(math.log(p[0] / p[1] / ratio)))


def fcc_lattice(n: int, layers: int | None = None) -> tuple[np.ndarray, float, float]:
    """The peers' settle lattice: positions (n,3) and box LX, LY (gen_pack.py ``spheres``).
    With ``layers``: the same lattice in that many layers on the plan of :func:`footprint`."""
    nx, ny = PEER_FOOTPRINT
    per_layer = nx * ny // 2
    if layers is not None:
        nx, ny = footprint(n, layers)
        per_layer = n // layers
    elif n <= 0 or n % per_layer:
        raise InputError("--n", n, f"a positive multiple of {per_layer} for the settle problem")
    nz = n // per_layer
    h = math.sqrt(2.0) * R * SPACING
    x0 = R + CLEAR
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    m = ((i + j + k) % 2) == 0
    pos = np.column_stack([x0 + i[m] * h, x0 + j[m] * h, x0 + k[m] * h])
    if pos.shape[0] != n:
        raise InputError("--n", n, f"a count the {nx} x {ny} x {nz} lattice fills (it holds {pos.shape[0]}: "
                                   f"nx ny must be even)")
    lx = 2 * (R + CLEAR) + (nx - 1) * h
    ly = 2 * (R + CLEAR) + (ny - 1) * h
    return pos, lx, ly


def read_data(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, tuple]:
    """Read a LAMMPS data file of the peers: positions, radii, molecule ids (or None), box."""
    if not path.is_file():
        raise InputError("--data", str(path), "an existing LAMMPS data file written by peers/gen_pack.py")
    lines = path.read_text().splitlines()
    box = []
    atoms, mols = [], {}
    section = None
    for ln in lines:
        s = ln.strip()
        if not s:
            continue
        if s.endswith(("xlo xhi", "ylo yhi", "zlo zhi")):
            box += [float(v) for v in s.split()[:2]]
            continue
        if s in ("Atoms", "Molecules"):
            section = s
            continue
        if section == "Atoms":
            f = s.split()
            atoms.append((int(f[0]), float(f[2]), float(f[4]), float(f[5]), float(f[6])))
        elif section == "Molecules":
            f = s.split()
            mols[int(f[0])] = int(f[1])
    a = np.array(atoms)
    order = np.argsort(a[:, 0])
    a = a[order]
    mol = np.array([mols[int(i)] for i in a[:, 0]]) if mols else None
    return a[:, 2:5], 0.5 * a[:, 1], mol, tuple(box)


def _clump_model(pos, radius, mol, box):
    ids, first = np.unique(mol, return_index=True)
    per = np.bincount(np.searchsorted(ids, mol))
    if not np.all(per == per[0]):
        raise InputError("--data", "clumps of different sizes", "equal clumps (peers' clumps problem)")
    k = int(per[0])
    order = np.argsort(mol, kind="stable")
    cen = pos[order].reshape(-1, k, 3)
    rad = radius[order][:k]
    tpl, p0, q0 = templates.from_spheres_posed(cen[0], rad, "tetra4")
    # pose of every clump by the Kabsch fit of the template's members onto its spheres
    off = np.asarray(tpl.sphere_offset)
    c_mean = cen.mean(axis=1)
    w = cen - c_mean[:, None, :]
    t = off - off.mean(axis=0)
    hmat = np.einsum("ki,nkj->nij", t, w)
    u, _, vt = np.linalg.svd(hmat)
    d = np.sign(np.linalg.det(np.einsum("nij,njk->nik", vt.transpose(0, 2, 1), u.transpose(0, 2, 1))))
    dm = np.zeros((len(d), 3, 3))
    dm[:, 0, 0] = 1
    dm[:, 1, 1] = 1
    dm[:, 2, 2] = d
    rot = np.einsum("nji,njk,nlk->nil", vt, dm, u)
    com = c_mean - np.einsum("nij,j->ni", rot, off.mean(axis=0))
    quat = np.array([quaternion_from_rotation(r) for r in rot])
    return tpl, com, quat


def build(problem: str, n: int, data: Path | None = None, layers: int | None = None):
    """Model and State of a benchmark problem (``layers``: the settle bed of
    :func:`footprint`)."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81), skin=0.2 * R)
    b.add_material(MATERIAL)
    if problem == "settle":
        if data is not None:
            pos, radius, _, box = read_data(data)
            lx, ly = box[1], box[3]
        else:
            pos, lx, ly = fcc_lattice(n, layers)
        b.add_particles(templates.sphere(R), "grain", pos)
    elif problem == "clumps":
        if data is None:
            raise InputError("--data", None, "the clumps_N.data file of peers/gen_pack.py (or --peers DIR)")
        pos, radius, mol, box = read_data(data)
        if mol is None:
            raise InputError("--data", str(data), "a data file with a Molecules section (clumps)")
        tpl, com, quat = _clump_model(pos, radius, mol, box)
        lx, ly = box[1], box[3]
        b.add_particles(tpl, "grain", com, quaternion=quat)
    else:
        raise InputError("--problem", problem, "settle or clumps")
    b.add_box((0.0, 0.0, 0.0), (lx, ly, 10.0), "grain")
    return b.build()


def generate_peer_data(problem: str, n: int, peers: Path, workdir: Path) -> Path:
    """Run ``peers/gen_pack.py`` (once) and return the data file it wrote."""
    kind = "spheres" if problem == "settle" else "clumps"
    out = workdir / f"{kind}_{n}.data"
    if not out.is_file():
        script = peers / "gen_pack.py"
        if not script.is_file():
            raise InputError("--peers", str(peers), "the folder holding gen_pack.py (shared/peers)")
        workdir.mkdir(parents=True, exist_ok=True)
        subprocess.run([sys.executable, str(script), kind, str(n), str(workdir)], check=True,
                       stdout=subprocess.DEVNULL)
    return out


def run(problem: str = "settle", n: int = 10000, steps: int = 2000, threads: int | None = None,
        data: Path | None = None, layers: int | None = None) -> dict:
    """Time ``steps`` steps of a benchmark problem; returns the figures measured.  ``layers``
    (settle only, no ``data``): the self-similar bed of :func:`footprint` instead of the peers'
    fixed plan."""
    if layers is not None and (problem != "settle" or data is not None):
        raise InputError("--layers", layers, "only for the settle problem generated here (no --data)")
    if threads is not None:
        numba.set_num_threads(int(threads))
    _warm_up()
    rss0 = psutil.Process().memory_info().rss / 2**20
    model, state = build(problem, n, data, layers)
    compute_forces(model, state, 0.0)
    step(model, state, DT)  # warm-up (compilation, first neighbour list)
    state.stage_seconds.clear()
    builds0 = state.neighbour_builds
    t0 = time.perf_counter()
    for _ in range(steps):
        step(model, state, DT)
    wall = time.perf_counter() - t0
    ns, nb = model.sphere_count, model.body_count
    est = timestep.estimates(model)
    contacts = state.contact_count
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "code": "rutlab",
        "problem": problem,
        "layers": layers,
        "particles": nb,
        "spheres": ns,
        "steps": steps,
        "dt": DT,
        "threads": numba.get_num_threads(),
        "wall_s": wall,
        "sphere_steps_per_s": ns * steps / wall,
        "particle_steps_per_s": nb * steps / wall,
        "contacts": contacts,
        "contacts_per_sphere": contacts / ns,
        "wall_contacts": int(np.count_nonzero(np.any(state.wall_force != 0, axis=1))),
        "neighbour_builds": state.neighbour_builds - builds0,
        "mean_z": float(state.body_position[:, 2].mean()),
        "kinetic_energy": float(0.5 * (model.body_mass * (state.body_velocity**2).sum(1)).sum()),
        "stage_seconds": {k: round(v, 4) for k, v in state.stage_seconds.items()},
        "peak_rss_mb": rss,
        "baseline_rss_mb": rss0,
        "rss_bytes_per_sphere": (rss - rss0) * 2**20 / ns,
        "dt_rayleigh": est["rayleigh"],
        "dt_collision": est["collision"],
        "bytes_per_sphere_state": _state_bytes(state) / ns,
        "pid": os.getpid(),
    }


def _warm_up() -> None:
    """Compile the kernels on a tiny model so that memory and time exclude compilation."""
    b = ModelBuilder(gravity=(0.0, 0.0, -9.81), skin=0.2 * R, parallel_threshold=0)
    b.add_material(MATERIAL)
    b.add_box((0.0, 0.0, 0.0), (0.1, 0.1, 1.0), "grain")
    b.add_particles(templates.sphere(R), "grain", [[0.02, 0.02, R], [0.02 + 2 * R, 0.02, R]])
    model, state = b.build()
    for _ in range(3):
        step(model, state, DT)


def _state_bytes(state) -> int:
    return int(sum(v.nbytes for v in vars(state).values() if isinstance(v, np.ndarray)))
