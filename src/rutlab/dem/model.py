"""DEM Model (what does not change during a run) and its builder.

Struct-of-arrays, ``<entity>_<attr>``, SI units:

bodies (clumps), ``body_count`` of them
    body_mass (nb,) kg;  body_inertia (nb,3) principal moments kg m^2;  body_isotropic (nb,) bool
    (equal moments: exact isotropic rotation);  body_free (nb,) bool (False: held fixed);
    body_sphere_start (nb+1,) CSR into the sphere arrays (a clump's spheres are contiguous);
    body_template (nb,) index into ``templates``;  body_material (nb,) index into ``materials``.
spheres (elemental spheres), ``sphere_count``
    sphere_body (ns,) int64;  sphere_offset (ns,3) m, centre in the clump's principal frame;
    sphere_radius (ns,) m;  sphere_material (ns,) int64.
walls (planes and finite cylinders, ``rutlab.dem.walls``), ``wall_count``
    wall_material (nw,) int64;  wall_kind (nw,) int64 (PLANE, CYLINDER_INSIDE, CYLINDER_OUTSIDE);
    wall_extent (nw,2) m, axial extent of a cylinder relative to its axis point.  Their pose,
    radius and velocities live in the State (a wall may move, e.g. a compaction plate, a lifted
    or servo-controlled cylinder).
materials, ``pairs`` (:class:`rutlab.contact.materials.PairTable`), gravity (3,) m/s^2,
skin (m, Verlet skin of the neighbour list), overlap_tolerance (relative initial overlap allowed),
characteristic_speed (m/s, for the Hertz time-step estimate), parallel_threshold (spheres below
which the kernels run on one thread).
domain_origin (3,) m and domain_period (3,) m: periodic boundaries (``rutlab.dem.periodic``)
along the axes with a period > 0 (0: not periodic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rutlab.contact.materials import Material, PairOverride, PairTable
from rutlab.core.errors import InputError, require
from rutlab.core.threads import PARALLEL_MIN_ITEMS, serial_below
from rutlab.dem import periodic
from rutlab.dem.state import State
from rutlab.dem.templates import ClumpTemplate
from rutlab.dem.walls import CYLINDER_INSIDE, CYLINDER_OUTSIDE, PLANE


def _vector(field_name: str, value, shape=(3,)) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(field_name, value, f"a real array of shape {shape}") from None
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InputError(field_name, value, f"a finite real array of shape {shape}")
    return a


@dataclass(frozen=True)
class Wall:
    """A wall (``rutlab.dem.walls``): an infinite plane through ``point`` with unit ``normal``
    pointing into the domain, or a cylinder with axis point ``point``, unit axis ``normal``,
    ``radius`` (m), axial ``extent`` (s0, s1) (m, along the axis from ``point``), particles inside
    or outside (``kind``).  ``velocity`` (m/s) and ``radial_velocity`` (m/s) are initial values."""

    name: str
    point: np.ndarray
    normal: np.ndarray
    material: str
    velocity: np.ndarray
    kind: int = PLANE
    radius: float = 0.0
    extent: tuple = (-math.inf, math.inf)
    radial_velocity: float = 0.0


@dataclass(frozen=True, eq=False)
class Model:
    """Frozen DEM model; build it with :class:`ModelBuilder`."""

    materials: tuple[Material, ...]
    pairs: PairTable
    templates: tuple[ClumpTemplate, ...]
    body_mass: np.ndarray
    body_inertia: np.ndarray
    body_isotropic: np.ndarray
    body_free: np.ndarray
    body_sphere_start: np.ndarray
    body_template: np.ndarray
    body_material: np.ndarray
    sphere_body: np.ndarray
    sphere_offset: np.ndarray
    sphere_radius: np.ndarray
    sphere_material: np.ndarray
    walls: tuple[Wall, ...]
    wall_material: np.ndarray
    wall_kind: np.ndarray
    wall_extent: np.ndarray
    gravity: np.ndarray
    skin: float
    overlap_tolerance: float
    characteristic_speed: float
    parallel_threshold: int
    domain_origin: tuple = (0.0, 0.0, 0.0)
    domain_period: tuple = (0.0, 0.0, 0.0)

    @property
    def periodic(self) -> bool:
        return any(p > 0.0 for p in self.domain_period)

    @property
    def body_count(self) -> int:
        return int(self.body_mass.shape[0])

    @property
    def sphere_count(self) -> int:
        return int(self.sphere_radius.shape[0])

    @property
    def wall_count(self) -> int:
        return len(self.walls)

    @property
    def rolling_enabled(self) -> bool:
        return self.pairs.rolling_enabled

    def material_index(self, name: str) -> int:
        for k, m in enumerate(self.materials):
            if m.name == name:
                return k
        raise InputError("material", name, f"one of {[m.name for m in self.materials]}")


@dataclass
class _Particle:
    template: int
    material: str
    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    free: bool


@dataclass
class ModelBuilder:
    """Collects materials, walls and particles, then builds a frozen :class:`Model` and its
    initial :class:`rutlab.dem.state.State`.

    Example::

        b = ModelBuilder(gravity=(0, 0, -9.81))
        b.add_material(Material("glass", young=4.8e10, poisson=0.2, density=2800))
        b.add_box((0, 0, 0), (1, 1, 1), material="glass")
        b.add_particle(templates.sphere(0.01), "glass", position=(0.5, 0.5, 0.5))
        model, state = b.build()
    """

    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    skin: float | None = None
    overlap_tolerance: float = 1e-3
    characteristic_speed: float = 1.0
    parallel_threshold: int = PARALLEL_MIN_ITEMS
    _materials: list[Material] = field(default_factory=list)
    _overrides: list[PairOverride] = field(default_factory=list)
    _templates: list[ClumpTemplate] = field(default_factory=list)
    _walls: list[Wall] = field(default_factory=list)
    _particles: list[_Particle] = field(default_factory=list)
    _bulk: list[tuple] = field(default_factory=list)
    _periodic: dict = field(default_factory=dict)

    # -- materials ------------------------------------------------------------------------
    def add_material(self, material: Material) -> str:
        if not isinstance(material, Material):
            raise InputError("material", material, "a rutlab.contact.materials.Material")
        if any(m.name == material.name for m in self._materials):
            raise InputError("material.name", material.name, "a name not used by another material")
        self._materials.append(material)
        return material.name

    def set_pair(self, a: str, b: str, *, friction=None, restitution=None, rolling_friction=None,
                 contact_law=None, normal_stiffness=None, tangential_stiffness=None) -> None:
        """Explicit pair coefficients (``rutlab.contact.materials.PairOverride``; otherwise mixed
        from the two materials)."""
        self._overrides.append(PairOverride(a, b, friction, restitution, rolling_friction, contact_law,
                                            normal_stiffness, tangential_stiffness))

    def _check_material(self, name: str, field_name: str) -> None:
        if not any(m.name == name for m in self._materials):
            raise InputError(field_name, name, f"one of the added materials {[m.name for m in self._materials]}")

    # -- domain ---------------------------------------------------------------------------
    def set_periodic(self, axis: str, lower: float, upper: float) -> None:
        """Periodic boundaries along ``axis`` ('x', 'y' or 'z'): x_d and x_d + (upper - lower)
        are the same place (``rutlab.dem.periodic``); clump centres are wrapped into
        [lower, upper)."""
        require(axis in periodic.AXES and len(axis) == 1, "periodic.axis", axis, "one of 'x', 'y', 'z'")
        f = f"periodic.{axis}"
        try:
            lo, hi = float(lower), float(upper)
        except (TypeError, ValueError):
            raise InputError(f, (lower, upper), "two real coordinates lower < upper, m") from None
        require(math.isfinite(lo) and math.isfinite(hi) and hi > lo, f, (lower, upper),
                "finite coordinates lower < upper, m")
        self._periodic[axis] = (lo, hi)

    # -- walls ----------------------------------------------------------------------------
    def add_wall(self, point, normal, material: str, *, name: str | None = None, velocity=(0, 0, 0)) -> int:
        """An infinite plane; ``normal`` points into the domain (normalised here)."""
        name = name or f"wall{len(self._walls)}"
        self._check_material(material, f"wall[{name!r}].material")
        p = _vector(f"wall[{name!r}].point", point)
        n = _vector(f"wall[{name!r}].normal", normal)
        norm = float(np.linalg.norm(n))
        require(norm > 0.0, f"wall[{name!r}].normal", normal, "a non-zero vector")
        self._walls.append(Wall(name, p, n / norm, material, _vector(f"wall[{name!r}].velocity", velocity)))
        return len(self._walls) - 1

    def add_cylinder(self, point, axis, radius: float, material: str, *, inside: bool = True,
                     extent=(-math.inf, math.inf), name: str | None = None, velocity=(0, 0, 0),
                     radial_velocity: float = 0.0) -> int:
        """A cylinder of ``radius`` (m) about the line through ``point`` along ``axis``;
        particles ``inside`` (a lifting cylinder, a triaxial cell) or outside (a drum, a pile).
        ``extent`` = (s0, s1): the part of the axis (m from ``point``) where the wall acts."""
        name = name or f"wall{len(self._walls)}"
        f = f"wall[{name!r}]"
        self._check_material(material, f"{f}.material")
        p = _vector(f"{f}.point", point)
        a = _vector(f"{f}.axis", axis)
        norm = float(np.linalg.norm(a))
        require(norm > 0.0, f"{f}.axis", axis, "a non-zero vector")
        require(isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0, f"{f}.radius",
                radius, "a radius > 0 m")
        try:
            s0, s1 = (float(v) for v in extent)
        except (TypeError, ValueError):
            raise InputError(f"{f}.extent", extent, "a pair (s0, s1) of axial coordinates, m") from None
        require(s0 < s1 and not (math.isnan(s0) or math.isnan(s1)), f"{f}.extent", extent, "s0 < s1")
        require(isinstance(radial_velocity, (int, float)) and math.isfinite(radial_velocity),
                f"{f}.radial_velocity", radial_velocity, "a finite radial velocity, m/s")
        kind = CYLINDER_INSIDE if inside else CYLINDER_OUTSIDE
        self._walls.append(Wall(name, p, a / norm, material, _vector(f"{f}.velocity", velocity), kind,
                                float(radius), (s0, s1), float(radial_velocity)))
        return len(self._walls) - 1

    def add_box(self, lower, upper, material: str, *, open_top: bool = True, prefix: str = "") -> list[int]:
        """Axis-aligned box [lower, upper] as planes facing inwards (floor, 4 sides, lid if closed)."""
        lo = _vector("box.lower", lower)
        hi = _vector("box.upper", upper)
        require(bool(np.all(hi > lo)), "box.upper", upper, f"every component greater than box.lower {lower}")
        ids = [
            self.add_wall(lo, (0, 0, 1), material, name=f"{prefix}floor"),
            self.add_wall(lo, (1, 0, 0), material, name=f"{prefix}x_min"),
            self.add_wall(hi, (-1, 0, 0), material, name=f"{prefix}x_max"),
            self.add_wall(lo, (0, 1, 0), material, name=f"{prefix}y_min"),
            self.add_wall(hi, (0, -1, 0), material, name=f"{prefix}y_max"),
        ]
        if not open_top:
            ids.append(self.add_wall(hi, (0, 0, -1), material, name=f"{prefix}lid"))
        return ids

    # -- particles ------------------------------------------------------------------------
    def _template_index(self, template: ClumpTemplate) -> int:
        if not isinstance(template, ClumpTemplate):
            raise InputError("template", template, "a rutlab.dem.templates.ClumpTemplate")
        for k, t in enumerate(self._templates):
            if t is template:
                return k
        self._templates.append(template)
        return len(self._templates) - 1

    def add_particle(self, template: ClumpTemplate, material: str, position, *, quaternion=(1, 0, 0, 0),
                     velocity=(0, 0, 0), angular_velocity=(0, 0, 0), fixed: bool = False) -> int:
        """One clump with its centre of mass at ``position``; returns its body index."""
        k = len(self._particles) + sum(len(b[2]) for b in self._bulk)
        f = f"particle[{k}]"
        self._check_material(material, f"{f}.material")
        q = _vector(f"{f}.quaternion", quaternion, (4,))
        nq = float(np.linalg.norm(q))
        require(abs(nq - 1.0) < 1e-6, f"{f}.quaternion", quaternion, "a unit quaternion (w, x, y, z)")
        self._particles.append(_Particle(self._template_index(template), material,
                                         _vector(f"{f}.position", position), q / nq,
                                         _vector(f"{f}.velocity", velocity),
                                         _vector(f"{f}.angular_velocity", angular_velocity), not fixed))
        return k

    def add_particles(self, templates, material: str, position, *, quaternion=None, velocity=None,
                      angular_velocity=None) -> None:
        """Many clumps at once: ``templates`` one template or a list of one per particle."""
        pos = np.asarray(position, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
            raise InputError("particles.position", pos.shape, "a finite array of shape (n, 3)")
        n = pos.shape[0]
        self._check_material(material, "particles.material")
        if isinstance(templates, ClumpTemplate):
            tid = np.full(n, self._template_index(templates), np.int64)
        else:
            if len(templates) != n:
                raise InputError("particles.templates", len(templates), f"one template per particle ({n})")
            tid = np.array([self._template_index(t) for t in templates], np.int64)

        def arr(v, width, default):
            if v is None:
                a = np.tile(np.asarray(default, float), (n, 1))
            else:
                a = np.asarray(v, dtype=np.float64)
            if a.shape != (n, width) or not np.all(np.isfinite(a)):
                raise InputError("particles", a.shape, f"arrays of shape ({n}, {width})")
            return a

        q = arr(quaternion, 4, (1, 0, 0, 0))
        nq = np.linalg.norm(q, axis=1)
        bad = np.flatnonzero(np.abs(nq - 1) > 1e-6)
        if bad.size:
            raise InputError(f"particles.quaternion[{bad[0]}]", q[bad[0]].tolist(), "a unit quaternion")
        self._bulk.append((tid, material, pos, q / nq[:, None], arr(velocity, 3, (0, 0, 0)),
                           arr(angular_velocity, 3, (0, 0, 0))))

    # -- build ------------------------------------------------------------------------------
    def build(self):
        """Freeze the Model and create the initial State (checked for overlaps and walls)."""
        if not self._materials:
            raise InputError("materials", [], "at least one material")
        grav = _vector("gravity", self.gravity)
        mat_index = {m.name: k for k, m in enumerate(self._materials)}
        # the material pairs that can touch: particle-particle and particle-wall
        particle_mats = {mat_index[p.material] for p in self._particles} | {mat_index[b[1]] for b in self._bulk}
        touching = particle_mats | {mat_index[w.material] for w in self._walls}
        pairs = PairTable.build(self._materials, self._overrides,
                                contacts={(i, j) for i in particle_mats for j in touching})
        # concatenate single and bulk particles in insertion order (singles first, then bulk)
        tid = [np.array([p.template for p in self._particles], np.int64)]
        mat = [np.array([mat_index[p.material] for p in self._particles], np.int64)]
        pos = [np.array([p.position for p in self._particles]).reshape(-1, 3)]
        quat = [np.array([p.quaternion for p in self._particles]).reshape(-1, 4)]
        vel = [np.array([p.velocity for p in self._particles]).reshape(-1, 3)]
        omg = [np.array([p.angular_velocity for p in self._particles]).reshape(-1, 3)]
        free = [np.array([p.free for p in self._particles], bool)]
        for t, m, x, q, v, w in self._bulk:
            tid.append(t)
            mat.append(np.full(len(t), mat_index[m], np.int64))
            pos.append(x)
            quat.append(q)
            vel.append(v)
            omg.append(w)
            free.append(np.ones(len(t), bool))
        tid = np.concatenate(tid)
        body_material = np.concatenate(mat)
        nb = tid.shape[0]
        density = np.array([m.density for m in self._materials])
        counts = np.array([t.sphere_count for t in self._templates], np.int64)
        per_body = counts[tid] if nb else np.zeros(0, np.int64)
        start = np.zeros(nb + 1, np.int64)
        np.cumsum(per_body, out=start[1:])
        vol = np.array([t.volume for t in self._templates])
        ine = np.array([t.inertia_principal for t in self._templates]).reshape(-1, 3)
        body_mass = density[body_material] * vol[tid] if nb else np.zeros(0)
        body_inertia = density[body_material][:, None] * ine[tid] if nb else np.zeros((0, 3))
        iso = (np.abs(body_inertia[:, 2] - body_inertia[:, 0]) <= 1e-12 * body_inertia[:, 2]) if nb else np.zeros(0, bool)
        sphere_body = np.repeat(np.arange(nb, dtype=np.int64), per_body)
        off_t = [np.asarray(t.sphere_offset) for t in self._templates]
        rad_t = [np.asarray(t.sphere_radius) for t in self._templates]
        ns = int(start[-1])
        sphere_offset = np.empty((ns, 3))
        sphere_radius = np.empty(ns)
        for k in range(len(self._templates)):
            sel = np.flatnonzero(tid == k)
            if sel.size == 0:
                continue
            idx = (start[sel][:, None] + np.arange(counts[k])[None, :]).ravel()
            sphere_offset[idx] = np.tile(off_t[k], (sel.size, 1))
            sphere_radius[idx] = np.tile(rad_t[k], sel.size)
        skin = self.skin
        if skin is None:
            skin = 0.2 * float(sphere_radius.min()) if ns else 0.0
        require(skin >= 0.0 and math.isfinite(skin), "skin", skin, "a Verlet skin >= 0 m")
        require(self.overlap_tolerance >= 0.0, "overlap_tolerance", self.overlap_tolerance, ">= 0")
        require(self.characteristic_speed > 0.0, "characteristic_speed", self.characteristic_speed,
                "an impact speed > 0 m/s used for the Hertz time-step estimate")
        origin = [0.0, 0.0, 0.0]
        period = [0.0, 0.0, 0.0]
        for axis, (lo, hi) in self._periodic.items():
            d = periodic.AXES.index(axis)
            origin[d], period[d] = lo, hi - lo
        reach = 2.0 * float(sphere_radius.max()) + float(skin) if ns else 0.0
        periodic.check_domain(period, self._walls, reach)
        model = Model(
            materials=tuple(self._materials), pairs=pairs, templates=tuple(self._templates),
            body_mass=body_mass, body_inertia=body_inertia, body_isotropic=iso,
            body_free=np.concatenate(free), body_sphere_start=start, body_template=tid,
            body_material=body_material, sphere_body=sphere_body, sphere_offset=sphere_offset,
            sphere_radius=sphere_radius, sphere_material=body_material[sphere_body],
            walls=tuple(self._walls),
            wall_material=np.array([mat_index[w.material] for w in self._walls], np.int64),
            wall_kind=np.array([w.kind for w in self._walls], np.int64),
            wall_extent=np.array([w.extent for w in self._walls], float).reshape(-1, 2),
            gravity=grav, skin=float(skin), overlap_tolerance=float(self.overlap_tolerance),
            characteristic_speed=float(self.characteristic_speed),
            parallel_threshold=int(self.parallel_threshold),
            domain_origin=tuple(origin), domain_period=tuple(period),
        )
        for a in (model.body_mass, model.body_inertia, model.body_isotropic, model.body_free,
                  model.body_sphere_start, model.body_template, model.body_material, model.sphere_body,
                  model.sphere_offset, model.sphere_radius, model.sphere_material, model.wall_material,
                  model.wall_kind, model.wall_extent):
            a.setflags(write=False)
        with serial_below(ns, model.parallel_threshold):
            state = State.create(model, np.concatenate(pos), np.concatenate(quat), np.concatenate(vel),
                             np.concatenate(omg))
        return model, state
