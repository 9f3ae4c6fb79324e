"""The travel factor of the convergence study (docs/soil-bin.md §4, issue 17 §2): what a run of
shorter travel would have reported, read from the first metres of finished long runs.

    python docs/studies/travel_factor.py OUT.csv OUT.png RUN_DIR [RUN_DIR ...]

A soil-bin run is causal: its state at travel T does not depend on how far it will go on (the
bin beyond the active box is frozen gravel at rest, and the end wall stands ``test.end_clearance``
past the travel of the long run, further than a short run's would).  So the first T metres of a
finished run of travel 1.8 m *are* a run of travel T, and the travel factor needs no runs of its
own.  For each run and each T of ``TRAVELS``: the history cut at T metres of rim travel after the
drive ramp, the steady window its last ``WINDOW_SHARE`` of T (the share of examples/steady.toml,
1.2 of 1.8 m), and over it the means and their 95 % intervals (``steady_statistics``) and the
steadiness report with the contact length the full run measured (``steadiness``).  A window
shorter than two contact lengths, or starting less than one contact length after the drive ramp,
is not steady by those criteria: its mean is shown, not as a result.

The lead-in scan asks the other half of the question, how far the tire must roll before the
window starts: the window from ``L`` of ``LEAD_INS`` metres after the drive ramp to the end of the
run.  An interval of ``inf`` is one the window's correlated rows cannot estimate (under
``MIN_EFFECTIVE_SAMPLES`` effective samples, ``rutlab.rigs.soil_bin.steadiness``).
"""

import csv
import json
import sys
from pathlib import Path

import matplotlib
import numpy as np

from rutlab.rigs.scenario import load_scenario
from rutlab.rigs.soil_bin.steadiness import steadiness
from rutlab.rigs.soil_bin.tire_test import steady_statistics

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TRAVELS = (0.3, 0.6, 1.0, 1.4, 1.8)
"""Travels (m) of issue 17 §2 (0.3, 0.6, 1.0) and of the long runs (1.8), with 1.4 between."""

LEAD_INS = (0.15, 0.3, 0.45, 0.6, 0.9, 1.2)
"""Window starts (m of travel after the drive ramp) of the lead-in scan (0.15 m: one contact length
of the 1.8 m scenario, the steadiness test's lead-in criterion)."""

WINDOW_SHARE = 2.0 / 3.0
"""Steady window as a share of the travel (examples/steady.toml: 1.2 of 1.8 m)."""

QUANTITIES = (("vertical_force_N", "vertical force", "N", 1.0), ("tractive_force_N", "drawbar pull", "N", 1.0),
              ("torque_Nm", "torque", "N m", 1.0), ("sinkage_m", "sinkage", "mm", 1e3))


def cut(history: np.ndarray, t_end: float) -> dict:
    """The history's columns up to t_end (s)."""
    keep = history["time_s"] <= t_end + 1e-12
    return {k: history[k][keep] for k in history.dtype.names}


def travel_rows(run_dir: Path) -> list[dict]:
    summary = json.loads((run_dir / "summary.json").read_text())
    scenario = load_scenario(run_dir / "scenario.toml")
    history = np.genfromtxt(run_dir / "history.csv", delimiter=",", names=True)
    t, x = history["time_s"], history["rim_x_m"]
    drive_end = scenario.test.drive_end
    x0 = float(np.interp(drive_end, t, x))
    length = summary["steadiness"]["criteria"]["window_travel"]["contact_length_m"]
    full = float(x[-1] - x0)
    cases = [("travel", travel, WINDOW_SHARE * travel) for travel in TRAVELS if travel <= full + 1e-3]
    cases += [("lead_in", full, full - lead) for lead in LEAD_INS if lead < full]
    rows = []
    for study, travel, window in cases:
        h = cut(history, float(np.interp(x0 + travel, x, t)))
        s = scenario.model_copy(update={"test": scenario.test.model_copy(
            update={"travel": travel, "steady_window": window})})
        stats = steady_statistics(s, h)
        report = steadiness(h, tuple(stats["window_s"]), s.test.load, length, drive_end)
        row = {"run": run_dir.name, "slip": summary["slip_set"], "study": study, "travel_m": travel,
               "window_start_m": travel - window, "window_m": window, "steady": report["steady"],
               "failed": ";".join(k for k, c in report["criteria"].items() if not c["ok"])}
        for key, _, _, scale in QUANTITIES:
            row[key] = stats[key]["mean"] * scale
            row[key + "_ci95"] = stats[key]["ci95"] * scale
        rows.append(row)
    return rows


def plot(rows: list[dict], out: Path) -> None:
    fig, axes = plt.subplots(2, len(QUANTITIES), figsize=(4.2 * len(QUANTITIES), 7.0), squeeze=False)
    runs = list(dict.fromkeys(r["run"] for r in rows))
    studies = (("travel", "travel_m", "travel (m); window its last 2/3"),
               ("lead_in", "window_start_m", "window start (m after the drive ramp); end 1.8 m"))
    for axrow, (study, xkey, xlabel) in zip(axes, studies):
        for ax, (key, label, unit, _) in zip(axrow, QUANTITIES):
            for run in runs:
                rr = [r for r in rows if r["run"] == run and r["study"] == study]
                if not rr:
                    continue
                tr = np.array([r[xkey] for r in rr])
                m = np.array([r[key] for r in rr])
                e = np.array([r[key + "_ci95"] for r in rr])
                e = np.where(np.isfinite(e), e, np.nan)       # an interval the window cannot estimate
                ok = np.array([r["steady"] for r in rr])
                line = ax.errorbar(tr, m, yerr=e, capsize=3, lw=1, label=f"slip {rr[0]['slip']:g}")
                c = line[0].get_color()
                ax.plot(tr[ok], m[ok], "o", color=c)
                ax.plot(tr[~ok], m[~ok], "o", mfc="white", color=c)
            ax.set_xlabel(xlabel, fontsize=8)
            ax.set_ylabel(f"{label} ({unit})")
            ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("travel and lead-in: window means and 95 % intervals (filled: steady, open: not shown "
                 "steady; no bar: interval not estimable)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=130)


def main(argv: list[str]) -> None:
    out_csv, out_png, *runs = argv
    rows = [r for d in runs for r in travel_rows(Path(d))]
    with open(out_csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot(rows, Path(out_png))


if __name__ == "__main__":
    main(sys.argv[1:])
