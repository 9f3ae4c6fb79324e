"""Sweep plots: steady drawbar pull, torque and sinkage against a swept key (``plots/`` of a
sweep directory), e.g. the drawbar pull - slip curve of a slip sweep.

Files written, ``<x>`` being the label of the first swept key (``slip`` for ``test.slip``):

``dp_<x>.png``       steady drawbar pull (tractive force, N) against the first swept key
``torque_<x>.png``   steady drive torque (N m)
``sinkage_<x>.png``  steady sinkage (mm)

One line per combination of the other swept keys' values (the legend names them).  A
one-at-a-time sweep (rows with a :data:`FACTOR_KEY`) gets one set per swept key instead, each
through the base run: ``dp_<label>.png`` etc. of every key that was varied.  The error
bars are the 95 % confidence interval of each window mean (``<column>_ci95``, batch means of the
correlated rows, :func:`rutlab.rigs.soil_bin.steadiness.mean_interval`): the uncertainty of the
point.  Behind them, wide and pale, the signal's fluctuation over the window (+- ``<column>_std``,
the rows' standard deviation): it stays when the window is too short for a finite interval
(``<column>_ci95`` empty), so such a point still shows how much its signal wandered.  A filled marker is a run
whose window is steady by every criterion of :mod:`rutlab.rigs.soil_bin.steadiness`, an open one
a run that is not (shown) steady: its point is not a result.  Runs of an older rutlab without
these fields are drawn open and without an error bar.  Figures use the Agg canvas and are
written atomically, as the run plots of :mod:`rutlab.rigs.soil_bin.plots`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rutlab.rigs.soil_bin.plots import new_figure, save_figure

# (file stem, sweep.csv column, y label, factor from the column's unit to the plotted unit)
SWEEP_PLOTS = (
    ("dp", "tractive_force_N", "drawbar pull (N)", 1.0),
    ("torque", "torque_Nm", "torque (N m)", 1.0),
    ("sinkage", "sinkage_m", "sinkage (mm)", 1e3),
)


FACTOR_KEY = "factor"
"""Column of a one-at-a-time sweep's rows: the label of the key a run varies, or ``base``."""


def _interval(row: Mapping, key: str) -> float:
    """A row's half-width ``key``; NaN (no error bar) where it is unknown: None in a run's row,
    '' in sweep.csv (the mean had too few effective samples, or an older rutlab wrote the row)."""
    value = row.get(key)
    return math.nan if value is None or value == "" else float(value)


def plot_sweep(rows: Sequence[Mapping], keys: Sequence[tuple[str, str]], out_dir: str | os.PathLike) -> list[Path]:
    """Plot the finished runs of a sweep (:func:`sweep_figures`) into ``out_dir`` (created if
    missing); returns the paths written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return [save_figure(fig, out_dir / name) for name, fig in sweep_figures(rows, keys)]


def sweep_figures(rows: Sequence[Mapping], keys: Sequence[tuple[str, str]]) -> list[tuple[str, Figure]]:
    """The sweep's figures, one per entry of :data:`SWEEP_PLOTS`, as (file name, Figure).

    rows : one mapping per finished run: the swept keys' values, ``steady`` and, for each column
           of :data:`SWEEP_PLOTS`, its steady mean and ``<column>_ci95`` (the rows of sweep.csv)
    keys : (dotted key, label) of the swept keys; the first is the x axis (one-at-a-time: each
           in turn, through the base run)
    """
    if rows and FACTOR_KEY in rows[0]:
        return [figure for key, label in keys if any(r[FACTOR_KEY] == label for r in rows)
                for figure in sweep_figures([{k: v for k, v in r.items() if k != FACTOR_KEY} for r in rows
                                             if r[FACTOR_KEY] in ("base", label)], [(key, label)])]
    (x_key, x_label), others = keys[0], keys[1:]
    groups: dict[tuple, list[Mapping]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k, _ in others), []).append(row)
    figures = []
    for stem, column, ylabel, factor in SWEEP_PLOTS:
        fig, ax = new_figure()
        for i, (values, group) in enumerate(sorted(groups.items())):
            group = sorted(group, key=lambda r: r[x_key])
            label = ", ".join(f"{lab}={v:g}" if isinstance(v, float) else f"{lab}={v}"
                              for (_, lab), v in zip(others, values)) or None
            x = np.array([r[x_key] for r in group], dtype=float)
            y = factor * np.array([r[column] for r in group], dtype=float)
            err = factor * np.array([_interval(r, f"{column}_ci95") for r in group])
            steady = np.array([r.get("steady") is True for r in group])
            color = f"C{i % 10}"
            ax.errorbar(x, y, yerr=err, color=color, marker="none", lw=1.2, capsize=3, label=label)
            spread = factor * np.array([_interval(r, f"{column}_std") for r in group])
            ax.errorbar(x, y, yerr=spread, color=color, fmt="none", lw=4, alpha=0.2, capsize=0)
            ax.plot(x[steady], y[steady], "o", ms=5, color=color)
            ax.plot(x[~steady], y[~steady], "o", ms=5, mfc="white", color=color)
        ax.plot([], [], "o", ms=5, color="0.3", label="steady")
        ax.plot([], [], "o", ms=5, mfc="white", color="0.3", label="not steady")
        ax.plot([], [], "-", lw=4, alpha=0.2, color="0.3", label="+- window std")
        ax.set_xlabel(x_label)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="best", fontsize="small")
        figures.append((f"{stem}_{x_label}.png", fig))
    return figures
