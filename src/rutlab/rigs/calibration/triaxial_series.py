"""Triaxial series: the servo-cylinder triaxial test (``rutlab.rigs.calibration.triaxial``) at several
confinements and random packings, with the Mohr-Coulomb envelope (issue 7, verification.md 6.3).

Each test of the series is :func:`rutlab.rigs.calibration.triaxial.run_test` on the same specimen recipe
(shape, size, material) at one confinement sigma_3 and one seed; the seeds give independent
random packings (particle sizes, orientations, lattice jitter).  Defaults: 25, 50 and 100 kPa
(the gravel triaxial pressures of Zeng et al. 2020, paper-data.md row 6) and seeds 0, 1, 2 (the
three random packings of verification.md 0 and 6.3).

**Confinement.** Rigid servo-controlled cylinder and platens (the rig's choice, explained in
``rutlab.rigs.calibration.triaxial``): the lateral stress is measured directly on the wall and controlled,
there is no membrane stiffness to correct for, and it is the PFC / Yade practice.

**Material.** :func:`gravel_test` takes the contact material of the scenario's ``[gravel]``
block (``rutlab.rigs.scenario.GravelSection`` defaults: E 1 GPa, nu 0.3, rho 2600 kg/m^3,
e 0.3), so a calibrated friction is valid for the scenario it is pasted into.  The rig's own
default (the seed paper's softened E = 50 MPa) is too soft for clumps: cube members (r = 0.54
r_eq) overlapped by more than the 0.2-radius health bound in a shear at 50 kPa (measured,
docs/calibration.md).

**Quasi-static check.** The inertial number (GDR MiDi 2004; verification.md 6.3)
    I = eps_dot d sqrt(rho / p)
with the axial strain rate eps_dot, the mean particle diameter d and a pressure p, must stay below
1e-3.  Two values are reported per test: ``inertial_number`` with p = sigma_3 (the rig's
definition; an upper bound, since p >= sigma_3 in compression) and ``inertial_number_peak`` with
p = (sigma_1 + 2 sigma_3) / 3 at the peak.  :data:`SERIES_INERTIAL_NUMBER` = 2.5e-4 is the
series default: at 1e-3 the rig's servo (its move per interval is capped at 5 % of the target
force over the wall's contact stiffness) cannot follow the lateral expansion of a specimen of
these stiff particles and sigma_3 runs away (measured, spheres, D0 = 8 d, 100 kPa: sigma_3
averaged 4.1x the target over 12 % strain and ended at 9.7x; docs/calibration.md); at 2.5e-4
it is held within about 7 % at the peak.
The second check is the issue's: halving the strain rate must not change the angles by more than
the scatter of the packings (docs/calibration.md).

**Mohr-Coulomb envelope** (least squares in the s-t plane).  A test at failure is the Mohr circle
with centre s = (sigma_1 + sigma_3)/2 and radius t = (sigma_1 - sigma_3)/2 (compression
positive).  The circle touches the line tau = c + sigma tan(phi) when the distance from its
centre (s, 0) to the line equals its radius:
    t = |s tan(phi) + c| / sqrt(1 + tan^2 phi) = s sin(phi) + c cos(phi).
So the envelope of the circles is the straight line t = a + b s in the s-t plane with
    sin(phi) = b,   c = a / cos(phi),
and the fit is the ordinary least-squares line t = a + b s over the circles of the series (it
minimises the sum of squared differences between each circle's radius and the radius of the
circle with the same centre tangent to the envelope).  Circles that all touch one line give
that line's c and phi back exactly.  The fit needs at least two distinct centres and
|b| < 1.  Source: e.g. Wood, "Soil behaviour and critical state soil mechanics" (1990), and the
MIT s-t stress path convention (Lambe 1964).
The c = 0 (secant) angle of one test is phi = asin(t / s) = asin(q / (sigma_1 + sigma_3)).

**Failure states.**  Peak: the sample of largest q (the rig's ``phi_peak_deg``).  Residual: the
mean sigma_1 and sigma_3 over the last 20 % of the axial strain (the rig's window; the rig's
``phi_residual_deg`` is the mean of the mobilised angle over the same window).

Per seed, the envelope is fitted over that seed's confinements; the series reports the mean and
sample standard deviation of phi and c over seeds, the envelope of all tests together, and per
confinement the mean and standard deviation of the c = 0 angle.

Files written by :func:`write_series` (each atomically, ``rutlab.core.output``):
``triaxial.csv`` one row per test; ``curves.csv`` the q, sigma_3 and eps_v against eps_a curves
of every test (long format); ``envelope.csv`` the envelopes; ``summary.json`` everything but the
curves; ``q_vs_strain.png``, ``volumetric_strain.png``, ``mohr_envelope.png``.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rutlab.contact.materials import Material
from rutlab.core.errors import InputError, require
from rutlab.core.output import write_bytes_atomic, write_csv_atomic, write_json_atomic
from rutlab.rigs.scenario import GravelSection
from rutlab.rigs.calibration.triaxial import TriaxialTest, run_test

DEFAULT_CONFINEMENTS = (25e3, 50e3, 100e3)
"""Confining stresses sigma_3 (Pa): the gravel triaxial pressures of Zeng et al. 2020."""

DEFAULT_SEEDS = (0, 1, 2)
"""Random packings per confinement (verification.md 0: bulk tests within the scatter of 3)."""

SERIES_INERTIAL_NUMBER = 2.5e-4
"""Default inertial number of the shear (see the module docstring: the servo follows the
specimen at this rate, not at 1e-3)."""

DIAMETER_RATIO = {"sphere": 8.0, "cube": 10.0, "cylinder": 13.0, "cone": 15.0, "mix": 15.0}
"""Default lattice diameter D0 / d per shape.  The particles start on a loose lattice of pitch
2.05 bounding radii (packing 0.05-0.27, lowest for the elongated cones) that the consolidation
shrinks, so these give consolidated specimens of about 5.5 d (``specimen_diameter_ratio`` of
each test; docs/calibration.md)."""

RESIDUAL_WINDOW = 0.2
"""Residual state: mean over the last 20 % of the axial strain (as ``rutlab.rigs.calibration.triaxial``)."""

DPI = 120


def gravel_material(friction: float | None = None, rolling_friction: float | None = None) -> Material:
    """The scenario's gravel contact material (``GravelSection`` defaults), friction and rolling
    friction replaced when given."""
    g = GravelSection()
    return replace(g.material("grain"), friction=g.friction if friction is None else friction,
                   rolling_friction=g.rolling_friction if rolling_friction is None else rolling_friction)


def gravel_test(shape: str = "mix", friction: float | None = None, rolling_friction: float | None = None,
                **fields) -> TriaxialTest:
    """A :class:`TriaxialTest` of the scenario's gravel (:func:`gravel_material`) with shape
    ``shape`` and any other TriaxialTest field (``axial_strain``, ``strain_rate``, ...); a field
    given as None takes the series default: ``diameter_ratio`` from :data:`DIAMETER_RATIO`,
    ``inertial_number`` :data:`SERIES_INERTIAL_NUMBER`, the rest the TriaxialTest default."""
    fields = {k: v for k, v in fields.items() if v is not None}
    fields.setdefault("inertial_number", SERIES_INERTIAL_NUMBER)
    if shape in DIAMETER_RATIO:
        fields.setdefault("diameter_ratio", DIAMETER_RATIO[shape])
    return TriaxialTest(shape=shape, material=gravel_material(friction, rolling_friction), **fields)


@dataclass(frozen=True)
class TriaxialSeries:
    """A series: ``test`` (its confinement and seed are replaced) at every confinement (Pa) and
    seed."""

    test: TriaxialTest = field(default_factory=gravel_test)
    confinements: tuple[float, ...] = DEFAULT_CONFINEMENTS
    seeds: tuple[int, ...] = DEFAULT_SEEDS

    def __post_init__(self) -> None:
        require(isinstance(self.test, TriaxialTest), "triaxial_series.test", type(self.test).__name__,
                "a rutlab.rigs.calibration.triaxial.TriaxialTest")
        conf = tuple(self.confinements)
        require(len(conf) > 0 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                      and math.isfinite(v) and v > 0 for v in conf),
                "triaxial_series.confinements", self.confinements, "one or more stresses > 0 Pa")
        require(len(set(conf)) == len(conf), "triaxial_series.confinements", self.confinements,
                "distinct stresses")
        seeds = tuple(self.seeds)
        require(len(seeds) > 0 and all(isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0
                                       for s in seeds), "triaxial_series.seeds", self.seeds,
                "one or more integers >= 0")
        require(len(set(seeds)) == len(seeds), "triaxial_series.seeds", self.seeds, "distinct seeds")
        object.__setattr__(self, "confinements", tuple(float(v) for v in conf))
        object.__setattr__(self, "seeds", tuple(int(s) for s in seeds))

    def tests(self) -> list[TriaxialTest]:
        """The tests in run order: confinement by confinement, seed by seed."""
        return [replace(self.test, confinement=c, seed=s) for c in self.confinements for s in self.seeds]


@dataclass(frozen=True)
class Envelope:
    """A fitted Mohr-Coulomb envelope tau = c + sigma tan(phi).

    phi_deg: friction angle (deg); cohesion: c (Pa); points: circles fitted; rms: root mean
    square of t - (s sin(phi) + c cos(phi)) over the circles (Pa)."""

    phi_deg: float
    cohesion: float
    points: int
    rms: float


def fit_envelope(sigma1, sigma3) -> Envelope:
    """Least-squares Mohr-Coulomb envelope of the circles (sigma1_i, sigma3_i) (Pa, compression
    positive): t = s sin(phi) + c cos(phi), s = (sigma1 + sigma3)/2, t = (sigma1 - sigma3)/2
    (derivation in the module docstring)."""
    s1 = np.asarray(sigma1, dtype=float)
    s3 = np.asarray(sigma3, dtype=float)
    require(s1.ndim == 1 and s1.shape == s3.shape, "envelope.sigma1", s1.shape,
            f"a 1-D array of the shape of sigma3 {s3.shape}")
    require(bool(np.all(np.isfinite(s1)) and np.all(np.isfinite(s3))), "envelope.sigma", "non-finite",
            "finite stresses")
    s = 0.5 * (s1 + s3)
    t = 0.5 * (s1 - s3)
    require(np.unique(s).size >= 2, "envelope.sigma3", s3.tolist(),
            "circles with at least two distinct centres (two or more confinements)")
    b, a = np.polyfit(s, t, 1)
    require(abs(b) < 1.0, "envelope slope sin(phi)", float(b), "|sin(phi)| < 1 (no real friction angle)")
    phi = math.asin(b)
    c = a / math.cos(phi)
    rms = float(np.sqrt(np.mean((t - (a + b * s)) ** 2)))
    return Envelope(math.degrees(phi), float(c), int(s.size), rms)


def secant_angle(sigma1, sigma3) -> np.ndarray:
    """The c = 0 friction angle (deg) of each circle: asin((sigma1 - sigma3)/(sigma1 + sigma3))."""
    s1 = np.asarray(sigma1, dtype=float)
    s3 = np.asarray(sigma3, dtype=float)
    return np.degrees(np.arcsin(np.clip((s1 - s3) / (s1 + s3), -1.0, 1.0)))


def failure_states(result: dict) -> dict:
    """Peak and residual stresses of one :func:`run_test` result (module docstring)."""
    eps_a = np.asarray(result["eps_a"])
    q = np.asarray(result["q_Pa"])
    s3 = np.asarray(result["sigma3_Pa"])
    eps_v = np.asarray(result["eps_v"])
    k = int(np.argmax(q))
    tail = eps_a >= (1.0 - RESIDUAL_WINDOW) * eps_a[-1]
    return {"sigma1_peak_Pa": float(q[k] + s3[k]), "sigma3_peak_Pa": float(s3[k]), "q_peak_Pa": float(q[k]),
            "eps_a_peak": float(eps_a[k]), "eps_v_peak": float(eps_v[k]), "eps_v_end": float(eps_v[-1]),
            "sigma1_residual_Pa": float(np.mean(q[tail] + s3[tail])),
            "sigma3_residual_Pa": float(np.mean(s3[tail]))}


def _solid_fraction(test: TriaxialTest, result: dict) -> float:
    """Packing fraction of the consolidated specimen: solid volume / (pi R^2 H).

    The solid volume is the sum of the clump (union) volumes of the particle sample, which
    ``run_test`` draws first from ``default_rng(seed)``; the sample is redrawn here, and its
    sphere count is checked against the run's."""
    dist = test.distribution()
    tpls = dist.particle_templates(dist.sample(int(result["particles"]), np.random.default_rng(test.seed)))
    spheres = sum(t.sphere_radius.size for t in tpls)
    if spheres != result["spheres"]:
        raise RuntimeError(f"the redrawn particle sample has {spheres} spheres, the run {result['spheres']}: "
                           "rutlab.rigs.calibration.triaxial.run_test no longer draws the sample first")
    solid = float(sum(t.volume for t in tpls))
    return solid / (math.pi * result["specimen_radius_m"] ** 2 * result["specimen_height_m"])


def _row(test: TriaxialTest, result: dict) -> dict:
    st = failure_states(result)
    d = test.radius_min + test.radius_max
    p_peak = (st["sigma1_peak_Pa"] + 2.0 * st["sigma3_peak_Pa"]) / 3.0
    res_angle = float(secant_angle(st["sigma1_residual_Pa"], st["sigma3_residual_Pa"]))
    return {
        "shape": test.shape, "confinement_Pa": test.confinement, "seed": test.seed,
        "phi_peak_deg": float(secant_angle(st["sigma1_peak_Pa"], st["sigma3_peak_Pa"])),
        "phi_residual_deg": res_angle, "phi_residual_mobilised_deg": float(result["phi_residual_deg"]),
        **st,
        "sigma3_error_peak": st["sigma3_peak_Pa"] / test.confinement - 1.0,
        "sigma3_max_error": float(result["sigma3_max_error"]),
        "strain_rate_per_s": float(result["strain_rate"]), "inertial_number": float(result["inertial_number"]),
        "inertial_number_peak": float(result["strain_rate"]) * d * math.sqrt(test.material.density / p_peak),
        "consolidated": bool(result["consolidated"]), "packing_fraction": _solid_fraction(test, result),
        "specimen_diameter_ratio": 2.0 * result["specimen_radius_m"] / d,
        "specimen_height_m": float(result["specimen_height_m"]),
        "specimen_radius_m": float(result["specimen_radius_m"]),
        "particles": int(result["particles"]), "spheres": int(result["spheres"]), "dt_s": float(result["dt"]),
        "steps": int(result["steps"]), "wall_s": float(result["wall_s"]),
    }


def _stats(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


def _envelopes(rows: list[dict], seeds: Sequence[int], state: str) -> dict:
    """Envelope of all tests, per-seed envelopes and their mean/std, per-confinement c = 0 angles."""
    s1 = np.array([r[f"sigma1_{state}_Pa"] for r in rows])
    s3 = np.array([r[f"sigma3_{state}_Pa"] for r in rows])
    out: dict = {}
    confs = sorted({r["confinement_Pa"] for r in rows})
    if len(confs) >= 2:
        env = fit_envelope(s1, s3)
        out.update(phi_deg=env.phi_deg, cohesion_Pa=env.cohesion, rms_Pa=env.rms)
        per_seed = []
        for seed in seeds:
            sel = [i for i, r in enumerate(rows) if r["seed"] == seed]
            e = fit_envelope(s1[sel], s3[sel])
            per_seed.append({"seed": seed, "phi_deg": e.phi_deg, "cohesion_Pa": e.cohesion, "rms_Pa": e.rms})
        out["per_seed"] = per_seed
        out["phi_deg_mean"], out["phi_deg_std"] = _stats([e["phi_deg"] for e in per_seed])
        out["cohesion_Pa_mean"], out["cohesion_Pa_std"] = _stats([e["cohesion_Pa"] for e in per_seed])
    by_conf = []
    for c in confs:
        angles = [r[f"phi_{state}_deg"] for r in rows if r["confinement_Pa"] == c]
        m, sd = _stats(angles)
        by_conf.append({"confinement_Pa": c, "phi_c0_deg_mean": m, "phi_c0_deg_std": sd, "tests": len(angles)})
    out["by_confinement"] = by_conf
    out["phi_c0_deg_mean"], out["phi_c0_deg_std"] = _stats([r[f"phi_{state}_deg"] for r in rows])
    return out


def run_series(series: TriaxialSeries, progress: Callable[[int, int, dict], None] | None = None,
               runner: Callable[[TriaxialTest], dict] = run_test) -> dict:
    """Run every test of ``series`` (``runner``: :func:`run_test`, injectable) and fit the
    envelopes.  ``progress(i, n, row)`` is called after each test.  Returns the summary
    (``tests``: the per-test rows, ``peak`` / ``residual``: the envelopes) and ``curves``."""
    tests = series.tests()
    rows, curves = [], []
    for i, test in enumerate(tests):
        result = runner(test)
        row = _row(test, result)
        rows.append(row)
        curves.append({"confinement_Pa": test.confinement, "seed": test.seed,
                       **{k: list(result[k]) for k in ("eps_a", "eps_v", "q_Pa", "sigma3_Pa")}})
        if progress is not None:
            progress(i + 1, len(tests), row)
    t = series.test
    return {
        "shape": t.shape, "friction": t.material.friction, "rolling_friction": t.material.rolling_friction,
        "young_Pa": t.material.young, "confinements_Pa": list(series.confinements), "seeds": list(series.seeds),
        "diameter_ratio": t.diameter_ratio, "column_ratio": t.column_ratio, "axial_strain": t.axial_strain,
        "inertial_number": t.inertial_number if t.strain_rate is None else None, "strain_rate_per_s": t.strain_rate,
        "peak": _envelopes(rows, series.seeds, "peak"), "residual": _envelopes(rows, series.seeds, "residual"),
        "inertial_number_max": max(r["inertial_number"] for r in rows),
        "sigma3_error_peak_max": max(abs(r["sigma3_error_peak"]) for r in rows),
        "wall_s": sum(r["wall_s"] for r in rows), "tests": rows, "curves": curves,
    }


TEST_COLUMNS = ("shape", "confinement_Pa", "seed", "phi_peak_deg", "phi_residual_deg", "phi_residual_mobilised_deg",
                "q_peak_Pa", "sigma1_peak_Pa", "sigma3_peak_Pa", "eps_a_peak", "eps_v_peak", "eps_v_end",
                "sigma1_residual_Pa", "sigma3_residual_Pa", "sigma3_error_peak", "sigma3_max_error",
                "strain_rate_per_s", "inertial_number", "inertial_number_peak", "consolidated", "packing_fraction",
                "specimen_diameter_ratio", "specimen_height_m", "specimen_radius_m", "particles", "spheres", "dt_s",
                "steps", "wall_s")
CURVE_COLUMNS = ("confinement_Pa", "seed", "eps_a", "eps_v", "q_Pa", "sigma3_Pa")
ENVELOPE_COLUMNS = ("state", "seed", "phi_deg", "cohesion_Pa", "rms_Pa")


def write_series(result: dict, out_dir: str | os.PathLike) -> list[Path]:
    """Write the CSV files, summary.json and the plots of a :func:`run_series` result into
    ``out_dir`` (created if missing); every file is written atomically.  Returns the paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("triaxial_series.out_dir", str(out), "a directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "triaxial.csv", out / "curves.csv", out / "envelope.csv", out / "summary.json"]
    write_csv_atomic(paths[0], TEST_COLUMNS, [[r[k] for k in TEST_COLUMNS] for r in result["tests"]])
    write_csv_atomic(paths[1], CURVE_COLUMNS,
                     [[c["confinement_Pa"], c["seed"], *vals] for c in result["curves"]
                      for vals in zip(c["eps_a"], c["eps_v"], c["q_Pa"], c["sigma3_Pa"])])
    env_rows = []
    for state in ("peak", "residual"):
        e = result[state]
        if "phi_deg" in e:
            env_rows.append([state, "all", e["phi_deg"], e["cohesion_Pa"], e["rms_Pa"]])
            env_rows += [[state, p["seed"], p["phi_deg"], p["cohesion_Pa"], p["rms_Pa"]] for p in e["per_seed"]]
    write_csv_atomic(paths[2], ENVELOPE_COLUMNS, env_rows)
    write_json_atomic(paths[3], {k: v for k, v in result.items() if k != "curves"})
    paths += _plots(result, out)
    return paths


def _save(fig: Figure, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", pad_inches=0.05)
    write_bytes_atomic(path, buf.getvalue())
    return path


def _plots(result: dict, out: Path) -> list[Path]:
    """q and eps_v against eps_a (one colour per confinement, one line per seed) and the Mohr
    circles at peak and residual with their fitted envelopes."""
    confs = result["confinements_Pa"]
    colour = {c: f"C{i % 10}" for i, c in enumerate(confs)}
    paths = []
    for stem, key, scale, ylabel in (("q_vs_strain", "q_Pa", 1e-3, "deviator stress q (kPa)"),
                                     ("volumetric_strain", "eps_v", 100.0,
                                      "volumetric strain eps_v (%), compression +")):
        fig = Figure(figsize=(6.0, 4.0), layout="constrained")
        ax = fig.add_subplot()
        labelled = set()
        for c in result["curves"]:
            conf = c["confinement_Pa"]
            label = None if conf in labelled else f"sigma_3 = {conf / 1e3:g} kPa"
            labelled.add(conf)
            ax.plot(100.0 * np.asarray(c["eps_a"]), scale * np.asarray(c[key]), color=colour[conf], lw=1.0,
                    label=label)
        if key == "eps_v":
            ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("axial strain eps_a (%)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{result['shape']}, mu = {result['friction']:g}, mu_r = {result['rolling_friction']:g}")
        ax.legend(fontsize=8)
        paths.append(_save(fig, out / f"{stem}.png"))
    fig = Figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    th = np.linspace(0.0, math.pi, 91)
    s_max = 0.0
    for r in result["tests"]:
        for state, ls, alpha in (("peak", "-", 0.9), ("residual", "--", 0.5)):
            s1, s3 = r[f"sigma1_{state}_Pa"] / 1e3, r[f"sigma3_{state}_Pa"] / 1e3
            s, t = 0.5 * (s1 + s3), 0.5 * (s1 - s3)
            ax.plot(s + t * np.cos(th), t * np.sin(th), ls, color=colour[r["confinement_Pa"]], lw=0.8, alpha=alpha)
            s_max = max(s_max, s1)
    sig = np.linspace(0.0, 1.05 * s_max, 2)
    for state, ls in (("peak", "-"), ("residual", "--")):
        e = result[state]
        if "phi_deg" in e:
            ax.plot(sig, e["cohesion_Pa"] / 1e3 + sig * math.tan(math.radians(e["phi_deg"])), ls, color="k", lw=1.2,
                    label=f"{state}: phi = {e['phi_deg']:.1f} deg, c = {e['cohesion_Pa'] / 1e3:.2f} kPa")
    ax.set_xlim(0.0, 1.05 * s_max)
    ax.set_ylim(bottom=0.0)
    ax.set_aspect("equal")
    ax.set_xlabel("normal stress sigma (kPa)")
    ax.set_ylabel("shear stress tau (kPa)")
    ax.set_title("Mohr circles: peak (solid), residual (dashed)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="upper left")
    paths.append(_save(fig, out / "mohr_envelope.png"))
    return paths
