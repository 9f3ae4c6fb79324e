"""The soil-bin tire test scenario: every key, its unit, default and allowed range.

A scenario file is TOML with the tables ``[run]``, ``[gravel]``, ``[bin]``, ``[bed]``,
``[tire]`` and ``[test]``; every key may be left out (its default is used) and unknown keys
are errors.  The defaults are the paper's setup (``reference/seed-paper.md`` Sections 4-5,
``reference/paper-data.md`` §2) where the paper gives a number, and stated assumptions where it
does not; ``rutlab run`` with no argument runs the reduced built-in scenario
``rutlab/data/default.toml`` instead (what it reduces is documented in that file).

    scenario = load_scenario("examples/paper.toml")   # validated, cross-checked
    print(dump_toml(scenario))                        # fully resolved copy

Coordinates: the bin floor is z = 0, the bin spans 0 <= x <= length (the travel direction, +x)
and |y| <= width / 2; the tire's axle is parallel to y.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from rutlab.contact.materials import Material
from rutlab.core.config import load_toml, validate
from rutlab.core.errors import InputError

DEFAULT_SCENARIO = Path(__file__).resolve().parents[1] / "data" / "default.toml"
"""The built-in reduced scenario that ``rutlab run`` runs with no argument."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True, frozen=True, allow_inf_nan=False)


class RunSection(_Section):
    """Numerics and output."""

    name: str = Field("soil-bin", min_length=1, max_length=100, pattern=r"^[A-Za-z0-9][A-Za-z0-9._=+-]*$",
                      description="run name: letters, digits and ._=+- (the default run directory is runs/<name>)")
    dt: float | None = Field(None, gt=0.0, le=1e-2, description="coupled time step, s; automatic: 0.7 x the coupled "
                             "stable limit (DEM Rayleigh / Hertz, sphere-tire Hertz / 10)")
    output_interval: float = Field(2.5e-3, gt=0.0, le=100.0, description="history.csv row interval, s")
    vtk_interval: float = Field(0.05, ge=0.0, le=1e4, description="ParaView snapshot interval, s (0: first and last only)")
    checkpoint_interval: float = Field(0.05, gt=0.0, le=1e4, description="checkpoint.h5 interval of simulated time, s")
    threads: int = Field(0, ge=0, le=4096, description="Numba threads (0: all cores)")
    seed: int = Field(0, ge=0, description="random seed of the bed (sizes, shapes, positions, orientations)")
    progress: bool = Field(True, description="show a progress bar")
    overlap_bound: float = Field(0.3, gt=0.0, lt=1.0, description="health check: largest sphere-sphere or "
                                 "sphere-wall overlap / smaller radius before the run stops (force chains under "
                                 "the loaded tire reach 0.2 r with softened gravel), -")


BUILT_IN_SHAPES = ("cylinder", "cone", "cube", "sphere")
"""The built-in shapes, each with its number-fraction key in ``[gravel]``."""


class TemplateFile(_Section):
    """One particle shape from a file, a ``[[gravel.templates]]`` table (docs/dem.md, "Shapes from
    files"; ``rutlab.dem.template_files``)."""

    file: str = Field(min_length=1, description="CSV of member spheres (header x, y, z, r) or a closed STL/OBJ "
                      "surface mesh filled with spheres; a relative path is relative to the scenario file; its "
                      "content (SHA-256), not its path, enters a bed's identity")
    fraction: float = Field(gt=0.0, le=1.0, description="number fraction, -, a weight normalised together with "
                            "gravel.cylinder, cone, cube and sphere (set those to 0 for file shapes only)")
    name: str = Field("", max_length=100, pattern=r"^([A-Za-z0-9][A-Za-z0-9._=+-]*)?$", description="shape name "
                      "in the bed's report (empty: the file name without its suffix); unique, not a built-in name")
    radius_min: float | None = Field(None, ge=1e-4, le=0.1, description="smallest equivalent radius of this "
                                     "shape, m; automatic: gravel.radius_min; within gravel.radius_min..radius_max")
    radius_max: float | None = Field(None, ge=1e-4, le=0.1, description="largest equivalent radius of this shape, "
                                     "m; automatic: gravel.radius_max; within gravel.radius_min..radius_max")
    fill_tolerance: float = Field(0.2, gt=0.0, lt=1.0, description="mesh only: largest shape error of the sphere "
                                  "fill, volume of (clump xor mesh) / mesh volume on the fill grid, -")
    max_spheres: int = Field(64, ge=1, le=1000, description="mesh only: most spheres the fill may use (more "
                             "needed for fill_tolerance is an error)")
    fill_resolution: int = Field(32, ge=8, le=128, description="mesh only: fill grid cells along the largest "
                                 "edge of the mesh's bounding box")

    @model_validator(mode="after")
    def _check(self):
        suffix = Path(self.file).suffix.lower()
        if suffix not in (".csv", ".stl", ".obj"):
            raise ValueError(f"file = {self.file!r} must end in .csv, .stl or .obj")
        mesh_keys = {"fill_tolerance", "max_spheres", "fill_resolution"} & self.model_fields_set
        if suffix == ".csv" and mesh_keys:
            raise ValueError(f"{', '.join(sorted(mesh_keys))} apply to a mesh file only, not to the CSV {self.file!r}")
        if self.radius_min is not None and self.radius_max is not None and self.radius_max < self.radius_min:
            raise ValueError(f"radius_max = {self.radius_max} must be >= radius_min = {self.radius_min}")
        return self

    @property
    def shape_name(self) -> str:
        """The name of the shape: ``name``, or the file name without its suffix."""
        return self.name or Path(self.file).stem


class GravelSection(_Section):
    """Gravel particles: contact material and the multi-sphere particle models."""

    young: float = Field(1.0e9, ge=1e5, le=1e12, description="Young's modulus of the particles, Pa (softened "
                         "gravel, the DEM-Engine value, paper-data.md §3.1; softer gravel lets the force chains "
                         "under the plunging tire exceed the 0.3 r overlap bound)")
    poisson: float = Field(0.3, gt=-1.0, lt=0.5, description="Poisson ratio, -")
    density: float = Field(2600.0, ge=100.0, le=25000.0, description="solid density, kg/m^3")
    friction: float = Field(0.8, ge=0.0, le=10.0, description="particle-particle Coulomb friction, - "
                            "(angular gravel: the bed must bear the tire, see docs/soil-bin.md)")
    restitution: float = Field(0.3, ge=0.01, le=1.0, description="coefficient of restitution, -")
    rolling_friction: float = Field(0.0, ge=0.0, le=1.0, description="EPSD2 rolling resistance, - (paper: 0)")
    contact_law: Literal["hertz_mindlin", "hooke"] = Field(
        "hertz_mindlin", description="contact law of the particles (rutlab.contact.laws): Hertz-Mindlin "
        "(young, poisson) or the linear spring-dashpot hooke (normal_stiffness, tangential_stiffness_ratio)")
    normal_stiffness: float | None = Field(None, gt=0.0, le=1e12, description="hooke (required there): k_n of a particle-particle "
                                           "contact, N/m (a particle on a wall or the tread has 2 k_n)")
    tangential_stiffness_ratio: float = Field(2.0 / 7.0, gt=0.0, le=10.0, description="hooke: k_t / k_n, - "
                                              "(2/7: equal normal and tangential periods, Silbert et al. 2001)")
    radius_min: float = Field(0.005, ge=1e-4, le=0.1, description="smallest equivalent radius, m (paper: 5 mm)")
    radius_max: float = Field(0.007, ge=1e-4, le=0.1, description="largest equivalent radius, m (paper: 7 mm)")
    cylinder: float = Field(1.0 / 3.0, ge=0.0, le=1.0, description="number fraction of cylindrical GPMs, -")
    cone: float = Field(1.0 / 3.0, ge=0.0, le=1.0, description="number fraction of conical GPMs, -")
    cube: float = Field(1.0 / 3.0, ge=0.0, le=1.0, description="number fraction of cubical GPMs, -")
    sphere: float = Field(0.0, ge=0.0, le=1.0, description="number fraction of single spheres, -")
    templates: list[TemplateFile] = Field(default_factory=list, max_length=32, description="shapes from files, "
                                          "[[gravel.templates]] tables (none: the built-in shapes only)")

    @model_validator(mode="after")
    def _check(self):
        if self.radius_max < self.radius_min:
            raise ValueError(f"gravel.radius_max = {self.radius_max} must be >= gravel.radius_min = {self.radius_min}")
        if self.cylinder + self.cone + self.cube + self.sphere + sum(t.fraction for t in self.templates) <= 0.0:
            raise ValueError("the shape fractions cylinder + cone + cube + sphere must add up to more than 0")
        names = list(BUILT_IN_SHAPES)
        for i, t in enumerate(self.templates):
            if t.shape_name in names:
                raise ValueError(f"gravel.templates[{i}] is named {t.shape_name!r}, the name of another shape; "
                                 "give it a unique name")
            names.append(t.shape_name)
            for key in ("radius_min", "radius_max"):
                r = getattr(t, key)
                if r is not None and not self.radius_min <= r <= self.radius_max:
                    raise ValueError(f"gravel.templates[{i}].{key} = {r} must lie within gravel.radius_min .. "
                                     f"radius_max = {self.radius_min} .. {self.radius_max} (the sizes the checks "
                                     "of the bin and bed use)")
            lo, hi = self.template_radii(t)
            if hi < lo:
                raise ValueError(f"gravel.templates[{i}] has radius_max = {hi} < radius_min = {lo}")
        if self.contact_law == "hooke" and self.normal_stiffness is None:
            raise ValueError("gravel.normal_stiffness (N/m) is required with gravel.contact_law = 'hooke'")
        return self

    def fractions(self) -> dict[str, float]:
        """Normalised number fractions of the shapes present, built-in and from files (by name)."""
        raw = {k: getattr(self, k) for k in BUILT_IN_SHAPES} | {t.shape_name: t.fraction for t in self.templates}
        total = sum(raw.values())
        return {k: v / total for k, v in raw.items() if v > 0.0}

    def template_radii(self, template: TemplateFile) -> tuple[float, float]:
        """The equivalent-radius range of a file shape, m (its own, else the gravel's)."""
        return (template.radius_min if template.radius_min is not None else self.radius_min,
                template.radius_max if template.radius_max is not None else self.radius_max)

    def material(self, name: str = "gravel") -> Material:
        """The particles' contact material (law and its constants, friction, restitution)."""
        return Material(name, young=self.young, poisson=self.poisson, density=self.density, friction=self.friction,
                        restitution=self.restitution, rolling_friction=self.rolling_friction,
                        contact_law=self.contact_law, normal_stiffness=self.normal_stiffness or math.inf,
                        tangential_stiffness_ratio=self.tangential_stiffness_ratio)


class BinSection(_Section):
    """The rectangular soil bin (rigid walls)."""

    length: float = Field(2.0, gt=0.0, le=100.0, description="inner length along the travel (x), m")
    width: float = Field(0.8, gt=0.0, le=20.0, description="inner width (y), m")
    wall_friction: float = Field(0.3, ge=0.0, le=10.0, description="particle-wall (sides, ends) friction, -")
    floor_friction: float = Field(0.5, ge=0.0, le=10.0, description="particle-floor friction, -")


class BedSection(_Section):
    """Preparation of the gravel bed: insertion, settling, optional compaction, trimming."""

    height: float = Field(0.2, gt=0.0, le=10.0, description="bed height after trimming, m")
    insertion_fraction: float = Field(0.25, gt=0.0, le=0.4, description="solid volume fraction of the "
                                      "particles in the insertion column, -")
    rest_energy: float = Field(1e-4, gt=0.0, le=1e3, description="settled when the mean kinetic energy per particle "
                               "is below this x m g d, -")
    max_settle_time: float = Field(2.0, gt=0.0, le=100.0, description="limit of each settling phase, s")
    deposition_friction: float | None = Field(None, ge=0.0, le=10.0, description="particle friction while "
                                              "the bed is deposited and settled, -; automatic: gravel.friction "
                                              "(a low value makes a dense bed; the test uses gravel.friction); "
                                              "when given, the deposition also runs without rolling resistance")
    deposition_young: float | None = Field(None, ge=1e5, le=1e12, description="Young's modulus of the particles "
                                           "while the bed is deposited, settled and compacted, Pa; automatic: "
                                           "gravel.young; the trim settle, the tiling and the test use "
                                           "gravel.young (a softer deposition takes a longer time step)")
    compaction_packing: float = Field(0.0, ge=0.0, lt=0.74, description="target packing fraction of a plate "
                                      "compaction (0: no compaction), -")
    compaction_pressure: float = Field(2.0e4, gt=0.0, le=1e9, description="the compaction plate stops at this "
                                       "pressure if the target packing is not reached first, Pa")
    compaction_speed: float = Field(0.1, gt=0.0, le=10.0, description="speed of the compaction plate, m/s")
    file: str = Field("", description="bed file (HDF5) to reuse; empty: prepare the bed and save it as "
                      "bed.h5 in the run directory (a relative path is relative to the scenario file)")
    checkpoint_interval: float = Field(0.05, gt=0.0, le=1e4, description="bed-checkpoint.h5 interval of simulated "
                                       "preparation time, s (the bed does not depend on it)")
    block_length: float = Field(0.0, ge=0.0, le=100.0, description="prepare one x-periodic block of the bin's width "
                                "and depth this long and tile the bin with copies of it, m (0: prepare the whole "
                                "bin); preparation then costs the block, not the bin length")
    block_file: str = Field("", description="block file (HDF5, bed-block.h5 of an earlier run) to tile instead of "
                            "preparing the block; its gravel, bin width and bed keys must match (a relative path is "
                            "relative to the scenario file)")
    resettle: bool = Field(False, description="with bed.file: a bed made with other contact keys of [gravel] "
                           "(young, poisson, restitution, friction, rolling_friction and the linear-law keys) is "
                           "rebuilt with the scenario's and settled again to bed.rest_energy (the same grains "
                           "at other contact constants, for paired studies); its shapes, sizes, bin and bed keys "
                           "must still match")

    @model_validator(mode="after")
    def _resettle_needs_a_file(self):
        if self.resettle and not self.file:
            raise ValueError("bed.resettle = true needs bed.file (the bed to settle again under the scenario's "
                             "contact keys)")
        return self


TIRE_MATERIALS = ("tread", "sidewall", "bead", "carcass", "belt")
"""The built-in tire's materials (``rutlab.fem.tire.materials``) a set of a mesh file may take."""
RUBBER_KEYS = ("c10", "c01", "bulk")
CORD_KEYS = ("e1", "e2", "e3", "g12", "g13", "g23", "nu12", "nu13", "nu23")


class TireSetMaterial(_Section):
    """The material of one element set of a tire mesh file, a ``[[tire.materials]]`` table: a
    built-in material, with any of its constants replaced (``rutlab.fem.tire.from_file``)."""

    set: str = Field(min_length=1, description="name of the element set in the mesh file")
    material: Literal["tread", "sidewall", "bead", "carcass", "belt"] = Field(
        description="the built-in tire's material whose constants are the defaults: Mooney-Rivlin tread, sidewall "
                    "or bead rubber, or the orthotropic carcass or belt ply (docs/fem-api.md, "
                    "rutlab.fem.tire.materials)")
    cord_angle: float | None = Field(None, ge=-90.0, le=90.0, description="carcass and belt only: cord angle "
                                     "from the circumferential direction about the layer normal, deg; automatic: "
                                     "90 (radial) for carcass, 20 for belt (give -20 for the second belt)")
    orientation: Literal["cord_angle", "file"] = Field(
        "cord_angle", description="carcass and belt only: where the fibre frames come from: the cord angle, or "
        "\"file\": per element from the mesh file (Abaqus: the *ORIENTATION of the set's *SOLID SECTION, per "
        "element through a *DISTRIBUTION; other formats: the cell data fibre_a, fibre_b), local axis 1 along the "
        "cords, 3 through the layer (rutlab.fem.mesh_orientation)")
    c10: float | None = Field(None, gt=0.0, le=1e9, description="rubber only: Mooney-Rivlin C10, Pa; automatic: the "
                              "built-in material's")
    c01: float | None = Field(None, ge=0.0, le=1e9, description="rubber only: Mooney-Rivlin C01, Pa; automatic: the "
                              "built-in material's")
    bulk: float | None = Field(None, gt=0.0, le=1e12, description="rubber only: bulk modulus K, Pa; automatic: the "
                               "built-in material's")
    e1: float | None = Field(None, gt=0.0, le=1e12, description="cord only: Young's modulus along the cords, Pa; "
                             "automatic: the built-in material's")
    e2: float | None = Field(None, gt=0.0, le=1e12, description="cord only: in-plane transverse Young's modulus, "
                             "Pa; automatic: the built-in material's")
    e3: float | None = Field(None, gt=0.0, le=1e12, description="cord only: through-thickness Young's modulus, Pa; "
                             "automatic: the built-in material's")
    g12: float | None = Field(None, gt=0.0, le=1e12, description="cord only: shear modulus G12, Pa; automatic: the "
                              "built-in material's")
    g13: float | None = Field(None, gt=0.0, le=1e12, description="cord only: shear modulus G13, Pa; automatic: the "
                              "built-in material's")
    g23: float | None = Field(None, gt=0.0, le=1e12, description="cord only: shear modulus G23, Pa; automatic: the "
                              "built-in material's")
    nu12: float | None = Field(None, gt=-1.0, lt=0.5, description="cord only: Poisson ratio nu12, -; automatic: "
                               "the built-in material's")
    nu13: float | None = Field(None, gt=-1.0, lt=0.5, description="cord only: Poisson ratio nu13, -; automatic: "
                               "the built-in material's")
    nu23: float | None = Field(None, gt=-1.0, lt=0.5, description="cord only: Poisson ratio nu23, -; automatic: "
                               "the built-in material's")
    density: float | None = Field(None, gt=0.0, le=25000.0, description="density, kg/m^3; automatic: the built-in "
                                  "material's")

    @model_validator(mode="after")
    def _check(self):
        cord = self.material in ("carcass", "belt")
        wrong = [k for k in (RUBBER_KEYS if cord else CORD_KEYS + ("cord_angle",)) if getattr(self, k) is not None]
        if not cord and self.orientation == "file":
            wrong.append("orientation")
        if wrong:
            kind = "the orthotropic " + self.material if cord else "the rubber " + self.material
            raise ValueError(f"set {self.set!r}: {', '.join(wrong)} do not apply to {kind}")
        if self.orientation == "file" and self.cord_angle is not None:
            raise ValueError(f"set {self.set!r}: give cord_angle or orientation = \"file\", not both")
        return self


class TireSection(_Section):
    """The FE tire (37x12.5R16.5 smooth tread, or lugged, or a mesh file) and its contact with
    the gravel."""

    outer_radius: float = Field(0.445, gt=0.1, le=2.0, description="unloaded outer radius, m (paper: 445 mm); "
                                "lugs stand tire.lug_height above it; with tire.mesh the largest radius of the "
                                "outer surface, which the file must match within 1 %")
    section_width: float = Field(0.310, gt=0.05, le=1.5, description="section width, m (paper: 310 mm); with "
                                 "tire.mesh the mesh's width along the axle, which the file must match within 1 %")
    elements: int = Field(4320, ge=500, le=500000, description="approximate number of hexahedra of the generated "
                          "tire (not used with tire.mesh)")
    circumferential_elements: int = Field(0, ge=0, le=2000, description="generated tire: elements round the "
                                          "circumference (0: from tire.elements); with it, tire.elements sets the "
                                          "cross-section only, so that the mesh can be refined round the tire alone "
                                          "(a convergence study: 36 and 72 round the same section)")
    lug_count: int = Field(0, ge=0, le=200, description="generated tire: number of tread lugs round the tire (0: the "
                           "paper's smooth tread); the lugs are extra hexahedra of tread rubber on the tread's outer "
                           "faces (rutlab.fem.tire.lugs)")
    lug_height: float = Field(0.02, gt=0.0, le=0.2, description="generated tire: lug height above the tread, m")
    lug_width: float = Field(0.05, gt=0.0, le=1.0, description="generated tire: lug width along the circumference, "
                             "m; the lug is the tread faces whose centres lie within it, so it must span at least one "
                             "element along the circumference")
    lug_angle: float = Field(0.0, ge=-60.0, le=60.0, description="generated tire: angle of the lugs to the axial "
                             "direction, deg (0: straight across the tread)")
    mesh: str = Field("", description="tire mesh file: Abaqus .inp, Gmsh .msh or any format meshio reads, with "
                      "8-node hexahedra, element sets, the bead node set and the inner surface, the rim axis the y "
                      "axis and the mid-plane y = 0 (docs/fem-api.md, 'Tire models from files'); a relative path is "
                      "relative to the scenario file; empty: the generated tire")
    mesh_scale: float = Field(1.0, gt=0.0, le=1.0, description="tire.mesh: metres per file unit (1e-3 for a mesh "
                              "in mm), -")
    materials: list[TireSetMaterial] = Field(default_factory=list, max_length=64, description="tire.mesh: the "
                                             "material of each element set, [[tire.materials]] tables (none: the "
                                             "sets named tread, sidewall, bead, carcass, belt1 and belt2 get the "
                                             "generated tire's materials and cord angles); together the sets must "
                                             "hold every element once")
    bead_set: str = Field("bead", min_length=1, description="tire.mesh: the node set the rigid rim holds, a ring "
                          "round the rim axis")
    inner_surface: str = Field("inner", min_length=1, description="tire.mesh: the surface of the inflation "
                               "pressure (the cavity wall)")
    outer_surface: str = Field("", description="tire.mesh: the surface of the gravel contact; empty: the free faces "
                               "not in the inner surface and not wholly on bead nodes")
    mass_scaling_time_step: float = Field(0.0, ge=0.0, le=1e-3, description="selective mass scaling of the element "
                                          "sets tire.mass_scaling_sets to this FE time step, s (0: none); the added "
                                          "mass is reported")
    mass_scaling_sets: list[str] = Field(
        default_factory=lambda: ["bead", "carcass", "belt1", "belt2"], min_length=1,
        description="element sets the mass scaling may raise, of tread, sidewall, bead, carcass, belt1, belt2 (the "
                    "deforming bead elements next to the rim have the tire's smallest step; the cord layers' "
                    "eigenvalue-bound step is above the rubber's, rutlab.fem.wave_speed); with tire.mesh, sets of "
                    "tire.materials (names the file lacks are skipped; none left is an error)")
    rim_mass: float = Field(20.0, ge=0.0, le=1e4, description="rigid rim mass, kg (assumed HMMWV 16.5 x 8.25 rim)")
    inflation_damping: float = Field(300.0, ge=0.0, le=1e5, description="relative damping of the tire's deformation "
                                     "until the end of the drive ramp (inflation, load, spin-up), 1/s")
    damping: float = Field(100.0, ge=0.0, le=1e5, description="relative damping of the tire's deformation afterwards "
                           "(about 12 % of critical at the tread ring's 65 Hz mode), 1/s")
    hourglass: float = Field(0.1, ge=0.0, le=1.0, description="hourglass coefficient, -")
    hourglass_form: Literal["stiffness", "bending"] = Field(
        "stiffness", description="hourglass control: stiffness (Flanagan-Belytschko, hourglass for every mode) or "
                                 "bending (the bending modes of the rubber elements with their exact elastic "
                                 "stiffness in the co-rotated element frame, rutlab.fem.hourglass; about 40 % "
                                 "more FE cost)")
    tread_young: float = Field(2.0e7, ge=1e5, le=1e12, description="contact modulus of the tread surface against "
                               "gravel, Pa (within the 2e6-2e7 Pa used for rubber-gravel contact by Chrono, "
                               "paper-data.md §3.1; the coarse FE tread cannot resolve a gravel dent, so this Hertz "
                               "modulus is the sub-element compliance; 3 x the tread's 1.5 MPa shear modulus lets "
                               "gravel sink over 0.6 r into the tread while the loaded tire plunges)")
    tread_layer: bool = Field(True, description="the gravel-tread Hertz contact stiffens as the dent reaches the "
                              "cord layers under the rubber (Hertz on a bonded incompressible layer, Dimitriadis et "
                              "al. 2002, with the rubber thickness under each segment from the mesh: 12 mm on the "
                              "crown); false: Hertz on a half-space")
    tread_poisson: float = Field(0.49, gt=-1.0, lt=0.5, description="contact Poisson ratio of the tread, -")
    tread_friction: float = Field(0.8, ge=0.0, le=10.0, description="gravel-tire friction, -")
    tread_restitution: float = Field(0.3, ge=0.01, le=1.0, description="gravel-tire restitution, -")
    overlap_bound: float = Field(1.8, gt=0.0, lt=2.0, description="health check: largest sphere-tire overlap "
                                 "/ sphere radius before the run stops (the contact holds until the centre is one "
                                 "radius behind the surface, 2; the corner sphere of a cube of 8 carries its load "
                                 "alone until 1.54 r deep into the soft tread, where its three neighbours touch; a "
                                 "run also stops where a grain has pressed through the rubber layer to the cords), -")

    @model_validator(mode="after")
    def _check(self):
        if not self.mesh:
            built_in = ("tread", "sidewall", "bead", "carcass", "belt1", "belt2")
            bad = [n for n in self.mass_scaling_sets if n not in built_in]
            if bad:
                raise ValueError(f"tire.mass_scaling_sets names {bad}: the generated tire's sets are "
                                 f"{', '.join(built_in)}")
            if self.materials:
                raise ValueError("tire.materials apply to a tire mesh file (tire.mesh) only")
        elif self.lug_count:
            raise ValueError("tire.lug_count applies to the generated tire; a tire.mesh file has its own tread")
        elif self.circumferential_elements:
            raise ValueError("tire.circumferential_elements applies to the generated tire; a tire.mesh file has its "
                             "own elements")
        if 0 < self.circumferential_elements < 12:
            raise ValueError(f"tire.circumferential_elements = {self.circumferential_elements}: 0 (from tire.elements) "
                             "or at least 12 (the generator's least)")
        sets = [m.set for m in self.materials]
        if len(set(sets)) < len(sets):
            raise ValueError(f"tire.materials name a set twice: {sorted(n for n in set(sets) if sets.count(n) > 1)}")
        return self


class TestSection(_Section):
    """The test protocol (paper Section 4): inflate, load, drive at a slip, steady travel."""

    pressure: float = Field(0.35e6, ge=0.0, le=5e6, description="inflation pressure, Pa")
    inflation_time: float = Field(0.010, gt=0.0, le=100.0, description="pressure ramp 0 -> pressure over 0..this, s")
    load: float = Field(10163.0, ge=0.0, le=1e6, description="vertical load on the rim, N")
    load_start: float = Field(0.010, ge=0.0, le=100.0, description="start of the load ramp, s")
    load_end: float = Field(0.012, gt=0.0, le=100.0, description="end of the load ramp, s")
    drive_start: float = Field(0.012, ge=0.0, le=100.0, description="start of the velocity and spin ramp, s")
    drive_end: float = Field(0.015, gt=0.0, le=100.0, description="end of the velocity and spin ramp, s")
    vertical_damping: float = Field(0.0, ge=0.0, le=1e7, description="viscous damper of the loading carriage on the "
                                    "rim's vertical motion, N s/m (0: the paper's free rim)")
    damper_release: float | None = Field(None, gt=0.0, le=100.0, description="the vertical damper is released "
                                         "(carries no force) from this time on, s, so that the steady window carries "
                                         "the whole load through the gravel; automatic: never released")
    velocity: float = Field(1.0, ge=0.01, le=20.0, description="forward rim velocity, m/s (paper: not given)")
    slip: float = Field(0.2, ge=-1.0, le=0.9, description="slip s = 1 - v / (omega R), -")
    reference_radius: float | None = Field(None, gt=0.0, le=2.0, description="R in the slip, m; automatic: "
                                           "tire.outer_radius (the unloaded radius)")
    travel: float = Field(1.0, gt=0.0, le=100.0, description="distance travelled after the velocity ramp, m")
    duration: float | None = Field(None, gt=0.0, le=100.0, description="total simulated time, s; overrides travel")
    steady_window: float = Field(0.3, gt=0.0, le=100.0, description="the last this many metres of travel are the steady window, m")
    until_steady: bool = Field(False, description="end the run at the first history row whose steady window (the "
                               "last steady_window m, all after the drive ramp) is steady (summary.json "
                               "'steadiness'); test.travel is then the longest travel")
    start_gap: float = Field(0.0, ge=0.0, le=0.2, description="gap between the tire's lowest point and the bed surface "
                             "at the start (0: touching; the rim is free vertically, so the inflation growth lifts it), m")
    end_clearance: float = Field(0.1, ge=0.0, le=10.0, description="clearance between the contact zone and the bin's "
                                 "end walls, at the start and the end of the travel, m")

    @model_validator(mode="after")
    def _order(self):
        if self.load_end <= self.load_start:
            raise ValueError(f"test.load_end = {self.load_end} must be > test.load_start = {self.load_start}")
        if self.drive_end <= self.drive_start:
            raise ValueError(f"test.drive_end = {self.drive_end} must be > test.drive_start = {self.drive_start}")
        if self.damper_release is not None and self.damper_release < self.load_end:
            raise ValueError(f"test.damper_release = {self.damper_release} must be >= test.load_end = "
                             f"{self.load_end} (release the damper after the load bounce)")
        if self.duration is not None and self.duration <= self.drive_end:
            raise ValueError(f"test.duration = {self.duration} must be > test.drive_end = {self.drive_end}")
        return self


class ActiveSection(_Section):
    """The moving active region (issue 16 §2): only the particles near the tire move."""

    enabled: bool = Field(False, description="move only the particles in a box that travels with the tire; the "
                          "others are frozen at rest (rutlab.dem.active)")
    ahead: float = Field(0.6, gt=0.0, le=100.0, description="the box reaches this far ahead of the axle, m")
    behind: float = Field(0.6, gt=0.0, le=100.0, description="the box reaches this far behind the axle, m")
    side: float = Field(0.0, ge=0.0, le=100.0, description="half-width of the box about the tire's centre plane, m "
                        "(0: the whole bin width)")
    depth: float = Field(0.0, ge=0.0, le=100.0, description="the box reaches this far below the bed surface, m "
                         "(0: the whole bed depth)")
    rest_energy: float = Field(1e-3, gt=0.0, le=1e3, description="a particle the box has left is frozen once its "
                               "kinetic energy is below this x m g d (m, d: mean particle mass and diameter), -")


class Scenario(_Section):
    """A soil-bin tire test (see the module docstring)."""

    run: RunSection = Field(default_factory=RunSection, description="numerics and output")
    gravel: GravelSection = Field(default_factory=GravelSection, description="gravel particles")
    bin: BinSection = Field(default_factory=BinSection, description="soil bin")
    bed: BedSection = Field(default_factory=BedSection, description="bed preparation")
    tire: TireSection = Field(default_factory=TireSection, description="FE tire")
    test: TestSection = Field(default_factory=TestSection, description="test protocol")
    active: ActiveSection = Field(default_factory=ActiveSection, description="moving active region")

    @field_validator("*", mode="before")
    @classmethod
    def _tables(cls, v, info):
        if not isinstance(v, (dict, BaseModel)):
            raise ValueError(f"[{info.field_name}] must be a TOML table")
        return v

    # derived quantities ------------------------------------------------------------------
    def tread_material(self) -> Material:
        """The tread's contact material against the gravel: the tread keys, and the gravel's law.
        Under the linear law its spring is rigid (the FE tread carries its own compliance), so a
        particle on the tread has its half-spring 2 k_n alone (``rutlab.contact.materials``)."""
        t = self.tire
        return Material("tread", young=t.tread_young, poisson=t.tread_poisson, friction=t.tread_friction,
                        restitution=t.tread_restitution, contact_law=self.gravel.contact_law)

    @property
    def reference_radius(self) -> float:
        return self.test.reference_radius or self.tire.outer_radius

    @property
    def spin(self) -> float:
        """Steady angular velocity omega = v / ((1 - s) R), rad/s."""
        return self.test.velocity / ((1.0 - self.test.slip) * self.reference_radius)

    @property
    def end_time(self) -> float:
        t = self.test
        return t.duration if t.duration is not None else t.drive_end + t.travel / t.velocity

    def travel_distance(self) -> float:
        """Rim travel from t = 0 to the end, m (half the ramp time at full speed plus the rest)."""
        t = self.test
        return t.velocity * (0.5 * (t.drive_end - t.drive_start) + (self.end_time - t.drive_end))

    def contact_half_length(self) -> float:
        """Estimate of half the contact length, m: sqrt(2 R z) for a sinkage z of 0.15 R or the
        bed height, whichever is smaller (a geometric upper bound for a rigid wheel)."""
        z = min(0.15 * self.tire.outer_radius, self.bed.height)
        return math.sqrt(2.0 * self.tire.outer_radius * z)

    def start_x(self) -> float:
        """Axle position at the start, m."""
        return self.test.end_clearance + self.contact_half_length()


def check_consistency(s: Scenario) -> None:
    """Cross-field checks that the schema cannot express; one :class:`InputError` each."""
    g, t, b = s.gravel, s.test, s.bin
    need = 2.0 * s.start_x() + s.travel_distance()
    if b.length < need:
        raise InputError("bin.length", b.length, f">= {need:.4g} m for a travel of {s.travel_distance():.4g} m "
                         f"(2 x (end_clearance {t.end_clearance:g} m + contact half-length "
                         f"{s.contact_half_length():.3g} m) + travel); shorten test.travel or lengthen the bin")
    d_max = 2.0 * g.radius_max
    need_w = s.tire.section_width + 4.0 * d_max
    if b.width < need_w:
        raise InputError("bin.width", b.width, f">= {need_w:.4g} m (tire width {s.tire.section_width} m + "
                         f"2 particle diameters on each side)")
    if s.bed.height < 3.0 * d_max:
        raise InputError("bed.height", s.bed.height, f">= {3 * d_max:.4g} m (3 particle diameters)")
    if b.length < 6 * d_max or b.width < 6 * d_max:
        raise InputError("bin.length", b.length, f"a bin at least 6 particle diameters ({6 * d_max:.3g} m) long and wide")
    window_travel = t.velocity * (s.end_time - t.drive_end)
    if t.steady_window > window_travel:
        raise InputError("test.steady_window", t.steady_window, f"<= the travel at full speed, "
                         f"{window_travel:.4g} m")
    if t.drive_start < t.load_start:
        raise InputError("test.drive_start", t.drive_start, f">= test.load_start = {t.load_start} s "
                         "(drive a loaded tire)")
    if s.bed.block_length > b.length:
        raise InputError("bed.block_length", s.bed.block_length, f"<= bin.length = {b.length:g} m (0: no blocks)")
    if 0.0 < s.bed.block_length < 6 * d_max:
        raise InputError("bed.block_length", s.bed.block_length, f"0 (no blocks) or a block at least 6 particle "
                         f"diameters ({6 * d_max:.3g} m) long")
    if s.bed.block_file and not s.bed.block_length:
        raise InputError("bed.block_file", s.bed.block_file, "empty unless bed.block_length > 0 (the block's length)")
    if s.test.start_gap + 0.0 > s.tire.outer_radius:
        raise InputError("test.start_gap", t.start_gap, "< tire.outer_radius")


def absolute_paths(scenario, scenario_dir: Path | None):
    """The scenario with ``bed.file``, ``bed.block_file``, every ``gravel.templates[].file`` and
    ``tire.mesh`` made absolute (relative paths are relative to the scenario file), so that the run
    directory's scenario.toml works from anywhere (resume, sweeps)."""
    if scenario_dir is None:
        return scenario

    def absolute(f: str) -> str:
        return f if not f or Path(f).is_absolute() else str((scenario_dir / f).resolve())

    bed = scenario.bed.model_copy(update={key: absolute(getattr(scenario.bed, key)) for key in ("file", "block_file")})
    templates = [t.model_copy(update={"file": absolute(t.file)}) for t in scenario.gravel.templates]
    return scenario.model_copy(update={"bed": bed, "gravel": scenario.gravel.model_copy(update={"templates": templates}),
                                       "tire": scenario.tire.model_copy(update={"mesh": absolute(scenario.tire.mesh)})})


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read, validate and cross-check a scenario file (``None``: the built-in default)."""
    p = DEFAULT_SCENARIO if path is None else Path(path)
    scenario = validate(Scenario, load_toml(p), str(p))
    check_consistency(scenario)
    return scenario


def scenario_from_dict(data: dict) -> Scenario:
    """Validate and cross-check a scenario given as a dict (the TOML tables)."""
    scenario = validate(Scenario, data)
    check_consistency(scenario)
    return scenario


def scenario_reference() -> str:
    """The Markdown table of every scenario key (docs/scenario.md)."""
    from rutlab.core.config import reference_table

    return "\n".join(["| key | default | meaning (unit, allowed range) |", "|---|---|---|",
                      *reference_table(Scenario)])
