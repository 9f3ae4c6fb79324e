"""The DP-slip study of docs/soil-bin.md §4 (figure img/dp_slip_steady.png): block means, traction
ratios, the Janosi-Hanamoto fit of the gross traction and the Brixius curves.

    rutlab sweep STEADY.toml --param slip=0,0.05,0.1,0.2,0.3,0.45,0.6 --workers 2 --threads 1 --out SWEEP
    python docs/studies/dp_slip_steady.py SWEEP docs/img/dp_slip_steady.png

Per run (``SWEEP/slip=*``, finished): over the window of its summary.json, the window means and
the means of its whole 0.1 m travel blocks (twelve in the 1.2 m window of examples/steady.toml),
their standard deviation and standard error sd / sqrt(blocks).  Filled markers: runs steady by
every criterion of summary.json; open markers: runs not shown steady (not results).  Anchors:

* Brixius (1987) / ASAE D497 traction equations: GTR = 0.88 (1 - e^(-0.1 Bn)) (1 - e^(-7.5 s))
  + 0.04, MRR = 1 / Bn + 0.04 + 0.5 s / sqrt(Bn), NTR = GTR - MRR (NTR at 20 % slip 0.30 at
  Bn = 10 and 0.65 at Bn = 50, shared/reference/terramechanics.md);
* Janosi-Hanamoto shear along a uniformly loaded contact of length L (Wong, Theory of Ground
  Vehicles, 4th ed. 2008, ch. 2, c = 0): GTR = mu (1 - K / (s L) (1 - e^(-s L / K))), mu and K
  fitted to the runs' GTR at s > 0 (weights 1 / SE), L the contact length each run measured.
"""

import json
import sys
from pathlib import Path

import matplotlib
import numpy as np
from scipy.optimize import least_squares

from rutlab.rigs.scenario import load_scenario
from rutlab.rigs.soil_bin.tire_test import traction_ratios

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def brixius(s, bn):
    gtr = 0.88 * (1 - np.exp(-0.1 * bn)) * (1 - np.exp(-7.5 * s)) + 0.04
    return gtr - (1 / bn + 0.04 + 0.5 * s / np.sqrt(bn))


def janosi(p, s, length):
    mu, k = p
    u = s * length / k
    return mu * (1 - (1 - np.exp(-u)) / u)


def run_row(d: Path) -> dict:
    summary = json.loads((d / "summary.json").read_text())
    h = np.genfromtxt(d / "history.csv", delimiter=",", names=True)
    t0, t1 = summary["steady"]["window_s"]
    w = (h["time_s"] >= t0) & (h["time_s"] <= t1)
    travel = h["rim_x_m"][w] - h["rim_x_m"][w][0]
    block = np.floor(travel / 0.1 + 1e-9).astype(int)
    nb = int(np.floor(travel[-1] / 0.1 + 0.05))         # whole blocks (a last one within 5 mm counts)
    row = {"slip": summary["slip_set"],
           "contact_length": summary["steadiness"]["criteria"]["window_travel"]["contact_length_m"],
           "steady": summary["steadiness"]["steady"], "wall_s": summary["wall_s"],
           "window_m": float(travel[-1])}
    for col, scale in (("vertical_force_N", 1.0), ("tractive_force_N", 1.0), ("torque_Nm", 1.0),
                       ("sinkage_m", 1e3), ("damper_force_N", 1.0)):
        v = h[col][w] * scale
        blocks = np.array([v[block == b].mean() for b in range(nb)])
        row[col] = (v.mean(), blocks.std(ddof=1), blocks.std(ddof=1) / np.sqrt(nb))
    traction = traction_ratios(load_scenario(d / "scenario.toml"), {k: h[k] for k in h.dtype.names})
    row["efficiency"] = traction["tractive_efficiency"] if traction["tractive_efficiency"] is not None else np.nan
    return row


def main(sweep: Path, figure: Path) -> None:
    runs = sorted((d for d in sweep.glob("slip=*") if json.loads((d / "status.json").read_text())["status"]
                   == "finished"), key=lambda d: float(d.name.split("=")[1]))
    rows = [run_row(d) for d in runs]
    s = np.array([r["slip"] for r in rows])
    col = lambda k, i: np.array([r[k][i] for r in rows])  # noqa: E731
    fz, (dp, dp_sd, dp_se), (tq, tq_sd, tq_se) = col("vertical_force_N", 0), *(
        (col(k, 0), col(k, 1), col(k, 2)) for k in ("tractive_force_N", "torque_Nm"))
    z, z_sd, z_se = (col("sinkage_m", i) for i in range(3))
    radius = 0.445                                  # the slip's R (tire.outer_radius of steady.toml)
    ntr, gtr = dp / fz, tq / (radius * fz)
    print("slip  Fz(N)  DP(N) sd se  T(Nm) sd se  z(mm) sd se  NTR GTR MRR TE  damper(N)  steady  wall(s)")
    for i, r in enumerate(rows):
        print(f"{s[i]:.2f} {fz[i]:7.0f} {dp[i]:6.0f} {dp_sd[i]:4.0f} {dp_se[i]:4.0f} {tq[i]:6.0f} {tq_sd[i]:4.0f} "
              f"{tq_se[i]:4.0f} {z[i]:5.1f} {z_sd[i]:4.1f} {z_se[i]:4.1f} {ntr[i]:6.3f} {gtr[i]:6.3f} "
              f"{gtr[i] - ntr[i]:6.3f} {r['efficiency']:5.3f} {r['damper_force_N'][0]:6.0f} {r['steady']} {r['wall_s']:.0f}")
    pos = s > 0
    length = np.array([r["contact_length"] for r in rows])
    fit = least_squares(lambda p: (janosi(p, s[pos], length[pos]) - gtr[pos]) / (tq_se[pos] / (radius * fz[pos])),
                        x0=[0.5, 0.02], bounds=([0.01, 1e-4], [5.0, 1.0]))
    cov = np.linalg.inv(fit.jac.T @ fit.jac) * (fit.fun @ fit.fun) / max(pos.sum() - 2, 1)
    mu, k = fit.x
    print(f"Janosi-Hanamoto: mu = {mu:.3f} +- {np.sqrt(cov[0, 0]):.3f} (phi {np.degrees(np.arctan(mu)):.1f} deg), "
          f"K = {1e3 * k:.1f} +- {1e3 * np.sqrt(cov[1, 1]):.1f} mm")

    fig, axs = plt.subplots(2, 2, figsize=(10, 7.5))
    ss = np.linspace(0.0, 0.6, 121)
    steady = np.array([r["steady"] for r in rows])
    ax = axs[0, 0]
    ax.errorbar(s, ntr, yerr=2 * dp_se / fz, fmt="-", color="C0", capsize=3, label="rutlab NTR = DP / W")
    ax.errorbar(s, gtr, yerr=2 * tq_se / (radius * fz), fmt="--", color="C1", capsize=3,
                label="rutlab GTR = T / (R W)")
    ax.plot(s, gtr - ntr, ":", color="C3", label="rutlab MRR = GTR - NTR")
    for y, color, marker in ((ntr, "C0", "o"), (gtr, "C1", "s"), (gtr - ntr, "C3", "^")):
        ax.plot(s[steady], y[steady], marker, color=color, ms=5)
        ax.plot(s[~steady], y[~steady], marker, color=color, ms=5, mfc="white")
    for bn, ls in ((10, ":"), (20, "--"), (50, "-.")):
        ax.plot(ss, brixius(ss, bn), ls, color="0.4", lw=1, label=f"Brixius NTR, Bn = {bn}")
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xlabel="slip", ylabel="traction ratio", title="(a) traction ratios")
    ax.legend(fontsize="x-small")
    for ax, (m, sd, se), color, ylabel, title in (
            (axs[0, 1], (dp, dp_sd, dp_se), "C0", "drawbar pull (N)", "(b) drawbar pull"),
            (axs[1, 0], (tq, tq_sd, tq_se), "C1", "drive torque (N m)", "(c) torque"),
            (axs[1, 1], (z, z_sd, z_se), "C2", "rim sinkage (mm)", "(d) sinkage (paper: 53.6 mm at 20 %, other gravel)")):
        ax.errorbar(s, m, yerr=2 * se, fmt="-", color=color, capsize=3, label="mean, +-2 SE of the 0.1 m blocks")
        ax.plot(s[steady], m[steady], "o", color=color, ms=5, label="steady")
        ax.plot(s[~steady], m[~steady], "o", color=color, ms=5, mfc="white", label="not shown steady")
        ax.fill_between(s, m - sd, m + sd, color=color, alpha=0.15, label="+-1 sd of the 0.1 m blocks")
        ax.set(xlabel="slip", ylabel=ylabel, title=title)
        if ax is not axs[1, 1]:
            ax.axhline(0, color="k", lw=0.5)
    axs[0, 1].legend(fontsize="x-small")
    for ax in axs.flat:
        ax.grid(lw=0.3)
        ax.title.set_fontsize("small")
    window = np.mean([r["window_m"] for r in rows])
    fig.suptitle(f"{sweep.name}: one trajectory per slip on one bed, window the last {window:.1f} m of travel; "
                 f"{steady.sum()} of {len(rows)} steady (filled), open: not shown steady", fontsize="small")
    fig.tight_layout()
    fig.savefig(figure, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
