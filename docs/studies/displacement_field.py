"""Where the gravel moves under the tire: each particle's displacement from the bed file to the
end of a soil-bin run, by depth below the bed surface and by distance from the tire's centre
plane (docs/soil-bin.md §4, "How deep and how wide the gravel moves").

    python docs/studies/displacement_field.py RUN_DIR [OUT.png]

RUN_DIR is a finished run directory (summary.json, checkpoint.h5 of the last step, and its bed:
bed.h5 there or the summary's bed file).  Only the particles that started under the part of the
track the steady window covers are counted: initial x between the axle's x at the window's start
plus one contact half-length (so that the tire's front has passed over them) and its x at the
end minus one contact half-length (so that the rear has left them too), both from summary.json.
Printed: per depth band (below the bed surface the run measured) and per band of |y|, the number
of particles, their mean displacement components (ux along the travel, |uy|, uz up) and the
median and 90th percentile of |u|, in mm; the figure shows the median |u| against depth (under
the tread, |y| < half the tire width, and beside it, |y| > half the tire width + 0.1 m) and
against |y| (over the upper half of the bed).
"""

import json
import sys
from pathlib import Path

import h5py
import matplotlib
import numpy as np

from rutlab.rigs.scenario import load_scenario

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(run_dir: Path):
    summary = json.loads((run_dir / "summary.json").read_text())
    scenario = load_scenario(run_dir / "scenario.toml")
    bed_file = run_dir / "bed.h5" if (run_dir / "bed.h5").is_file() else Path(summary["bed"]["file"])
    with h5py.File(bed_file) as f:
        start = f["state/body_position"][()]
    with h5py.File(run_dir / "checkpoint.h5") as f:
        end = f["state/dem/body_position"][()]
    return summary, scenario, start, end


def bands(values, edges):
    return [(lo, hi, (values >= lo) & (values < hi)) for lo, hi in zip(edges[:-1], edges[1:])]


def main(run_dir: Path, out: Path | None) -> None:
    summary, scenario, start, end = load(run_dir)
    half_width = 0.5 * scenario.tire.section_width
    x_end = summary["track_x_m"][1]
    window = scenario.test.steady_window
    contact_half = 0.5 * summary["steadiness"]["criteria"]["window_travel"]["contact_length_m"]
    lo_x, hi_x = x_end - window + contact_half, x_end - contact_half
    u = end - start
    depth = summary["surface_height_m"] - start[:, 2]
    y = np.abs(start[:, 1])
    track = (start[:, 0] > lo_x) & (start[:, 0] < hi_x)
    height = scenario.bed.height
    print(f"{run_dir}: {track.sum()} particles starting at x = {lo_x:.3f}-{hi_x:.3f} m; bed {height} m deep, "
          f"tire half-width {half_width} m, bin half-width {scenario.bin.width / 2} m")

    def row(label, m):
        n = np.linalg.norm(u[m], axis=1) * 1e3
        ux, uy, uz = (u[m] * 1e3).T
        return (f"| {label} | {m.sum()} | {ux.mean():.1f} | {np.abs(uy).mean():.1f} | {uz.mean():.1f} | "
                f"{np.median(n):.1f} | {np.percentile(n, 90):.1f} |")

    header = "| {} | particles | mean ux | mean abs uy | mean uz | median abs u | p90 abs u |\n|---|---|---|---|---|---|---|"
    under, beside = y < half_width, y > half_width + 0.1
    depth_edges = np.arange(0.0, height + 0.04, 0.04)
    print(header.format("depth (m), under the tread"))
    for lo, hi, m in bands(depth, depth_edges):
        print(row(f"{lo:.2f}-{hi:.2f}", track & under & m))
    print(header.format(f"depth (m), |y| > {half_width + 0.1:.3g} m"))
    for lo, hi, m in bands(depth, depth_edges):
        print(row(f"{lo:.2f}-{hi:.2f}", track & beside & m))
    y_edges = np.arange(0.0, scenario.bin.width / 2 + 0.03, 0.03)
    upper = depth < 0.5 * height
    print(header.format("abs y (m), upper half of the bed"))
    for lo, hi, m in bands(y, y_edges):
        print(row(f"{lo:.2f}-{hi:.2f}", track & upper & m))
    if out is None:
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    centres = 0.5 * (depth_edges[:-1] + depth_edges[1:])
    for m, label in ((under, "under the tread"), (beside, f"|y| > {half_width + 0.1:.2f} m")):
        med = [np.median(np.linalg.norm(u[track & m & k], axis=1)) * 1e3 if (track & m & k).any() else np.nan
               for _, _, k in bands(depth, depth_edges)]
        a.plot(med, centres, "o-", label=label)
    a.invert_yaxis()
    a.set_xlabel("median |u| (mm)")
    a.set_ylabel("initial depth below the surface (m)")
    a.legend(fontsize="small")
    a.grid(True, lw=0.4, alpha=0.5)
    centres = 0.5 * (y_edges[:-1] + y_edges[1:])
    med = [np.median(np.linalg.norm(u[track & upper & k], axis=1)) * 1e3 if (track & upper & k).any() else np.nan
           for _, _, k in bands(y, y_edges)]
    b.plot(centres, med, "o-")
    b.axvline(half_width, color="0.5", lw=0.8, ls="--")
    b.set_xlabel("|y| from the centre plane (m); dashed: the tire's side")
    b.set_ylabel("median |u| (mm), upper half of the bed")
    b.grid(True, lw=0.4, alpha=0.5)
    fig.suptitle(f"{run_dir.name}: particle displacement from the bed to the end of the run", fontsize="medium")
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]) if len(sys.argv) > 2 else None)
