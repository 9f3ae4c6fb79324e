"""Files of an angle-of-repose test over seeds (:func:`rutlab.rigs.calibration.repose.run_seeds`).

Written into the output directory, each atomically:

``repose.csv``    one row per seed: the angle, the heap, the fit and the run figures
``profiles.csv``  the free-surface profile of every seed: bin centre r (m), highest sphere top z (m)
``summary.json``  the result without the profiles (material, angles, mean and sample standard
                  deviation); a fit that had too few bins has the angle null
``profile.png``   the profiles with their fitted lines, the fit range marked, the mean angle in the title
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from rutlab.core.errors import InputError
from rutlab.core.output import finite_or_null, write_csv_atomic, write_json_atomic
from rutlab.rigs.soil_bin.plots import new_figure, save_figure

RUN_COLUMNS = ("seed", "angle_deg", "heap_height_m", "fit_bins", "fit_intercept_m", "fit_r_min_m", "fit_r_max_m",
               "particles", "spheres", "cylinder_radius_m", "fill_height_m", "settled", "rested", "dt", "simulated_s",
               "steps", "wall_s")
PROFILE_COLUMNS = ("seed", "r_m", "z_m")


def write_repose(result: dict, out_dir: str | os.PathLike) -> list[Path]:
    """Write the files of the module docstring for a ``run_seeds`` result (the runs must keep
    their profiles) into ``out_dir`` (created if missing); returns their paths."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("repose.out_dir", str(out), "a directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "repose.csv", out / "profiles.csv", out / "summary.json", out / "profile.png"]
    runs = result["runs"]
    write_csv_atomic(paths[0], RUN_COLUMNS, [[r[k] for k in RUN_COLUMNS] for r in runs])
    write_csv_atomic(paths[1], PROFILE_COLUMNS, [[r["seed"], x, z] for r in runs
                                                 for x, z in zip(r["profile_r_m"], r["profile_z_m"])
                                                 if math.isfinite(z)])
    write_json_atomic(paths[2], finite_or_null({**result, "runs": [{k: v for k, v in r.items() if not k.startswith("profile_")}
                                                            for r in runs]}))
    fig, ax = new_figure()
    for i, r in enumerate(runs):
        colour = f"C{i % 10}"
        rr, zz = 1e3 * np.asarray(r["profile_r_m"]), 1e3 * np.asarray(r["profile_z_m"], dtype=float)
        ax.plot(rr, zz, ".-", color=colour, lw=0.8, ms=3, label=f"seed {r['seed']}: {r['angle_deg']:.1f} deg")
        if r["fit_bins"]:
            slope = -math.tan(math.radians(r["angle_deg"]))
            line = np.array([r["fit_r_min_m"], r["fit_r_max_m"]])
            ax.plot(1e3 * line, 1e3 * (r["fit_intercept_m"] + slope * line), "-", color=colour, lw=2.0, alpha=0.6)
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_aspect("equal")
    ax.set_xlabel("distance from the axis r (mm)")
    ax.set_ylabel("free surface z (mm)")
    ax.set_title(f"angle of repose, {result['shape']}: {result['angle_deg_mean']:.1f} +- "
                 f"{result['angle_deg_std']:.1f} deg (thick: fitted lines)")
    ax.legend(fontsize=8)
    save_figure(fig, paths[3])
    return paths
