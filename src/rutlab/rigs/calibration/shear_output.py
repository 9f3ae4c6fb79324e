"""Files of a direct shear series (:func:`rutlab.rigs.calibration.shear_box.run_series`).

Written into the output directory, each atomically:

``shear.csv``     one row per test: normal stress, peak and residual strengths, K, dilation, checks
``curves.csv``    every test's curve: shear displacement u (m), sigma, tau (Pa), dilation dh (m)
``summary.json``  the result without the curves (Mohr-Coulomb fits, per-stress means and
                  standard deviations over the seeds)
``shear.png``     tau against u for every test, with its Janosi-Hanamoto fit up to the peak, and
                  the peak and residual strengths against sigma with the Mohr-Coulomb lines
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rutlab.core.errors import InputError
from rutlab.core.output import finite_or_null, write_csv_atomic, write_json_atomic
from rutlab.rigs.soil_bin.plots import save_figure

RUN_COLUMNS = ("normal_stress_Pa", "seed", "sigma_peak_Pa", "tau_peak_Pa", "u_peak_m", "sigma_residual_Pa",
               "tau_residual_Pa", "phi_peak_c0_deg", "phi_residual_c0_deg", "K_m", "dilation_at_peak_m",
               "dilation_end_m", "sigma_mean_error", "sigma_max_error", "balance_error", "consolidated",
               "split_height_ratio", "inertial_number", "particles", "spheres", "dt_s", "steps", "wall_s")
CURVE_COLUMNS = ("normal_stress_Pa", "seed", "u_m", "sigma_Pa", "tau_Pa", "dh_m")
CURVES = ("u_m", "sigma_Pa", "tau_Pa", "dh_m")


def write_shear(result: dict, out_dir: str | os.PathLike) -> list[Path]:
    """Write the files of the module docstring for a ``run_series`` result into ``out_dir``."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("shear.out_dir", str(out), "a directory")
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "shear.csv", out / "curves.csv", out / "summary.json", out / "shear.png"]
    runs = result["runs"]
    write_csv_atomic(paths[0], RUN_COLUMNS, [[r[k] for k in RUN_COLUMNS] for r in runs])
    write_csv_atomic(paths[1], CURVE_COLUMNS, [[r["normal_stress_Pa"], r["seed"], *row]
                                               for r in runs for row in zip(*(r[c] for c in CURVES))])
    write_json_atomic(paths[2], finite_or_null({**result, "runs": [{k: v for k, v in r.items() if k not in CURVES}
                                                            for r in runs]}))
    fig = Figure(figsize=(11.0, 4.5), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    for i, r in enumerate(runs):
        colour = f"C{i % 10}"
        u, tau = 1e3 * np.asarray(r["u_m"]), 1e-3 * np.asarray(r["tau_Pa"])
        ax.plot(u, tau, "-", color=colour, lw=0.8,
                label=f"{r['normal_stress_Pa'] / 1e3:g} kPa, seed {r['seed']}: K {1e3 * r['K_m']:.2f} mm")
        if math.isfinite(r["K_m"]):
            j = np.linspace(0.0, r["u_peak_m"], 50)
            ax.plot(1e3 * j, 1e-3 * r["tau_peak_Pa"] * (1.0 - np.exp(-j / r["K_m"])), "--", color=colour, lw=1.5)
    ax.set_xlabel("shear displacement u (mm)")
    ax.set_ylabel("shear stress tau (kPa)")
    ax.set_title("direct shear (dashed: Janosi-Hanamoto fit to the peak)")
    ax.legend(fontsize=7)
    s_max = 1e-3 * max(max(r["sigma_peak_Pa"], r["sigma_residual_Pa"]) for r in runs)
    for state, marker in (("peak", "o"), ("residual", "s")):
        sig = 1e-3 * np.array([r[f"sigma_{state}_Pa"] for r in runs])
        tau = 1e-3 * np.array([r[f"tau_{state}_Pa"] for r in runs])
        fit = result[state]
        line = np.array([0.0, 1.1 * s_max])
        bx.plot(sig, tau, marker, label=f"{state}")
        bx.plot(line, 1e-3 * fit["cohesion_Pa"] + line * math.tan(math.radians(fit["phi_deg"])), "-",
                label=f"{state}: phi {fit['phi_deg']:.1f} deg, c {fit['cohesion_Pa'] / 1e3:.1f} kPa")
    bx.set_xlim(left=0.0)
    bx.set_ylim(bottom=0.0)
    bx.set_xlabel("normal stress sigma (kPa)")
    bx.set_ylabel("shear strength tau (kPa)")
    bx.set_title(f"Mohr-Coulomb, {result['shape']}")
    bx.legend(fontsize=8)
    save_figure(fig, paths[3])
    return paths
