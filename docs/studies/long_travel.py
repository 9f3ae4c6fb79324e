"""The long-travel study of docs/soil-bin.md §4 (figure img/long_travel_steady.png): 0.1 m block
means of sinkage, drawbar pull, torque and vertical force against travel for runs of one
scenario on several seeds, each run's steadiness, and the seeds pooled as replications.

    rutlab run SCENARIO_SEED0.toml --out RUN0      # and the other seeds
    python docs/studies/long_travel.py docs/img/long_travel_steady.png RUN0 RUN1 ...

Per run (finished, with summary.json): the steady window of its summary and the block means of
``history.csv`` per 0.1 m of travel from the start of the drive (the rim's x at t = 0).  Pooled
(:func:`rutlab.rigs.soil_bin.replicates.replicate`): the across-seed means with their t interval
and the pooled trends with the steady flag, over the runs' own windows.  Printed as Markdown.
"""

import json
import sys
from pathlib import Path

import matplotlib
import numpy as np

from rutlab.rigs.scenario import load_scenario
from rutlab.rigs.soil_bin.replicates import replicate

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

BLOCK = 0.1
COLUMNS = (("sinkage_m", "sinkage (mm)", 1e3), ("tractive_force_N", "drawbar pull (N)", 1.0),
           ("torque_Nm", "torque (N m)", 1.0), ("vertical_force_N", "vertical force (N)", 1.0))


def blocks(h) -> tuple[np.ndarray, dict]:
    """Travel at each block's centre and the block means of each column."""
    travel = h["rim_x_m"] - h["rim_x_m"][0]
    n = int(np.floor(travel.max() / BLOCK + 1e-9))
    index = np.floor(travel / BLOCK + 1e-9).astype(int)
    centre = (np.arange(n) + 0.5) * BLOCK
    return centre, {c: np.array([h[c][index == b].mean() * f for b in range(n)]) for c, _, f in COLUMNS}


def main(out: str, runs: list[str]) -> None:
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9.0), sharex=True)
    summaries = []
    for i, d in enumerate(map(Path, runs)):
        summary = json.loads((d / "summary.json").read_text())
        summaries.append(summary)
        seed = load_scenario(d / "scenario.toml").run.seed
        h = np.genfromtxt(d / "history.csv", delimiter=",", names=True)
        centre, means = blocks(h)
        t0, t1 = summary["steady"]["window_s"]
        x0 = np.interp(t0, h["time_s"], h["rim_x_m"]) - h["rim_x_m"][0]
        x1 = np.interp(t1, h["time_s"], h["rim_x_m"]) - h["rim_x_m"][0]
        st = summary["steadiness"]
        print(f"\n{d.name}: seed {seed}, wall {summary['wall_s']:.0f} s, window "
              f"{x0:.2f}-{x1:.2f} m of travel, steady {st['steady']}")
        for name, c in st["criteria"].items():
            ci = c.get("ci95")
            ci = f", ci95 {ci[0]:.4g} to {ci[1]:.4g}" if ci else ""
            print(f"  {name}: {c['value']:.4g}{ci} (threshold {c['threshold']:.4g}, ok {c['ok']})")
        print("| travel (m) | " + " | ".join(label for _, label, _ in COLUMNS) + " |")
        print("|---" * (len(COLUMNS) + 1) + "|")
        for b, x in enumerate(centre):
            print(f"| {x - BLOCK / 2:.1f}-{x + BLOCK / 2:.1f} | "
                  + " | ".join(f"{means[c][b]:,.1f}" if f > 1 else f"{means[c][b]:,.0f}" for c, _, f in COLUMNS) + " |")
        for ax, (c, label, f) in zip(axes, COLUMNS):
            ax.plot(centre, means[c], "o-", ms=3, lw=1, color=f"C{i}", label=f"seed {seed}")
            ax.axvspan(x0, x1, color=f"C{i}", alpha=0.06)
            ax.set_ylabel(label)
            ax.grid(True, lw=0.4, alpha=0.5)
    if len(summaries) > 1:
        rep = replicate(summaries)
        print(f"\npooled over {rep['runs']} seeds: steady {rep['steady']}")
        for c, label, f in COLUMNS:
            m = rep[c]
            print(f"  {label}: {m['mean'] * f:,.4g} +- {m['ci95'] * f:,.3g} (sd {m['sd'] * f:,.3g})")
        for name, c in rep["criteria"].items():
            print(f"  {name}: {c}")
    axes[0].legend(fontsize="small")
    axes[-1].set_xlabel(f"travel (m), means per {BLOCK:g} m (shaded: steady windows)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
