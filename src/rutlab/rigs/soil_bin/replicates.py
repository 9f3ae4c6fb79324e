"""Seeds as independent replications of one soil-bin test: the across-seed means of the steady
quantities with their confidence intervals, and the steadiness trends pooled over the seeds.

A sweep over ``run.seed`` (each seed its own bed and grain trajectories) gives k independent
runs of the same test.  This is the *replication/deletion* approach to steady-state simulation
output (Law & Kelton, Simulation Modeling and Analysis, 3rd ed. 2000, section 9.5.2): each run's
transient is deleted (its steady window is all that counts) and the k window means Y_i are
independent and identically distributed, so the steady mean is estimated by

    Ybar = (1/k) sum Y_i,   95 % interval  Ybar +- t_{0.975, k-1} s / sqrt(k)

with s the sample standard deviation of the Y_i.  Unlike the interval of one run's window
(:func:`rutlab.rigs.soil_bin.steadiness.mean_interval`), it needs no model of the correlation
of the rows within a run: the seeds' scatter is measured, not modelled.

Pooled trends: each run's steadiness criterion (:func:`rutlab.rigs.soil_bin.steadiness.steadiness`)
gives a slope b_i of sinkage, vertical force or drawbar pull per 0.1 m of travel.  The k slopes
are independent replications of the same statistic, so they pool as the window means do: the
trend is their mean, with the t interval t_{0.975, k-1} s_b / sqrt(k) of their sample standard
deviation s_b.  The runs' own intervals (from batch means and an AR(1) correction of the
correlated rows) are not used: with the few effective samples of a soil-bin window (n_eff 3-4)
their standard errors are themselves so uncertain that weighting the runs by them
(inverse-variance pooling, Welch-Satterthwaite degrees of freedom) covered a known trend in only
0.80 of 300 synthetic cases of three runs each (lag-1 correlation 0.9), where the across-seed
interval is exact for normal slopes.  The pooled criterion holds when |b| + half-width is under
the same threshold as one run's.  The window criteria (window and lead-in travel against the
contact length) must hold in every run.  The replicated point is steady when every pooled
criterion holds: the same test, at 95 %, as for one run, with the evidence of k runs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from scipy import stats

from rutlab.rigs.soil_bin.steadiness import LEVEL

SEED_KEY = "run.seed"
STEADY_COLUMNS = ("vertical_force_N", "tractive_force_N", "torque_Nm", "sinkage_m")
"""The steady-window quantities of ``summary.json`` that are replicated."""
TRACTION_COLUMNS = ("net_traction_ratio", "gross_traction_ratio", "motion_resistance_ratio", "tractive_efficiency")
TREND_CRITERIA = ("sinkage_trend", "vertical_force_trend", "drawbar_pull_trend")
WINDOW_CRITERIA = ("window_travel", "lead_in_travel")


def across_seeds(values: Sequence[float], level: float = LEVEL) -> dict:
    """Mean of k independent replications with the t interval of the mean (module docstring):
    mean, sd (sample standard deviation of the values), ci95 (half-width; None for fewer than
    two values), n."""
    y = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    k = y.size
    if k == 0:
        return {"mean": None, "sd": None, "ci95": None, "n": 0}
    if k == 1:
        return {"mean": float(y[0]), "sd": None, "ci95": None, "n": 1}
    sd = float(y.std(ddof=1))
    half = float(stats.t.ppf(0.5 + 0.5 * level, k - 1)) * sd / math.sqrt(k)
    return {"mean": float(y.mean()), "sd": sd, "ci95": half, "n": int(k)}


def pooled_trend(criteria: Sequence[Mapping], level: float = LEVEL) -> dict:
    """One trend criterion over independent runs (module docstring): the mean of the runs'
    slopes with its across-run t interval.  ``criteria``: each run's criterion as
    ``summary.json`` holds it (value, threshold).  Returns value, ci95 [lo, hi] (None for fewer
    than two runs), threshold, ok, runs."""
    m = across_seeds([c["value"] for c in criteria], level)
    threshold = float(criteria[0]["threshold"]) if criteria else math.nan
    if m["ci95"] is None:
        return {"value": m["mean"], "ci95": None, "threshold": threshold, "ok": False, "runs": m["n"]}
    value, half = m["mean"], m["ci95"]
    return {"value": value, "ci95": [value - half, value + half], "threshold": threshold,
            "ok": bool(abs(value) + half <= threshold), "runs": m["n"]}


def replicate(summaries: Sequence[Mapping], level: float = LEVEL) -> dict:
    """One replicated point from the ``summary.json`` of each seed's finished run: for each
    steady quantity its across-seed mean, sd, ci95 and ``window_std`` (the rms of the runs' own
    window standard deviations: the signal's fluctuation within a run); the traction ratios'
    across-seed means; the pooled trend criteria, the window criteria of every run, and
    ``steady`` (every criterion holds)."""
    out = {"runs": len(summaries)}
    for k in STEADY_COLUMNS:
        out[k] = across_seeds([s["steady"][k]["mean"] for s in summaries], level)
        stds = [s["steady"][k]["std"] for s in summaries]
        out[k]["window_std"] = float(np.sqrt(np.mean(np.square(stds)))) if stds else None
    out["traction"] = {k: across_seeds([s.get("traction", {}).get(k) for s in summaries], level)["mean"]
                       for k in TRACTION_COLUMNS}
    runs_criteria = [s.get("steadiness", {}).get("criteria", {}) for s in summaries]
    criteria = {}
    for name in WINDOW_CRITERIA:
        present = [c[name] for c in runs_criteria if name in c]
        if present:
            criteria[name] = {"ok": all(c["ok"] for c in present) and len(present) == len(summaries),
                              "value_min": min(c["value"] for c in present),
                              "threshold_max": max(c["threshold"] for c in present)}
    for name in TREND_CRITERIA:
        criteria[name] = pooled_trend([c[name] for c in runs_criteria if name in c], level)
    out["criteria"] = criteria
    out["steady"] = bool(summaries) and all(c["ok"] for c in criteria.values())
    return out


def replicate_rows(rows: Sequence[Mapping], summaries: Mapping[str, Mapping], keys: Sequence[str]) -> list[dict]:
    """Group the finished runs of a sweep by the swept keys other than ``run.seed`` and
    replicate each group (:func:`replicate`).  rows: sweep rows with the keys' values and
    ``name``; summaries: run name -> its summary.json.  Returns one flat row per group: the
    keys, ``seeds`` (their values, ';'-joined), ``runs``, for each steady quantity its mean,
    ``_sd``, ``_ci95`` and ``_std`` (the window fluctuation, for the sweep plots), the traction
    ratios, each pooled trend's value, half-width and flag, and ``steady``."""
    others = [k for k in keys if k != SEED_KEY]
    groups: dict[tuple, list[Mapping]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in others), []).append(row)
    out = []
    for values, group in groups.items():
        group = sorted(group, key=lambda r: r[SEED_KEY])
        rep = replicate([summaries[r["name"]] for r in group])
        flat = dict(zip(others, values), seeds=";".join(str(r[SEED_KEY]) for r in group), runs=rep["runs"])
        for k in STEADY_COLUMNS:
            flat[k], flat[f"{k}_sd"], flat[f"{k}_ci95"] = rep[k]["mean"], rep[k]["sd"], rep[k]["ci95"]
            flat[f"{k}_std"] = rep[k]["window_std"]
        flat.update(rep["traction"])
        for name in TREND_CRITERIA:
            c = rep["criteria"][name]
            flat[name] = c["value"]
            flat[f"{name}_ci95"] = None if c["ci95"] is None else c["ci95"][1] - c["value"]
            flat[f"{name}_ok"] = c["ok"]
        flat["steady"] = rep["steady"]
        out.append(flat)
    return out


def replicate_columns(keys: Sequence[str]) -> list[str]:
    """The columns of ``replicates.csv`` for a sweep over ``keys`` (the rows of :func:`replicate_rows`)."""
    columns = [k for k in keys if k != SEED_KEY] + ["seeds", "runs"]
    columns += [c for k in STEADY_COLUMNS for c in (k, f"{k}_sd", f"{k}_ci95", f"{k}_std")]
    columns += list(TRACTION_COLUMNS)
    columns += [c for n in TREND_CRITERIA for c in (n, f"{n}_ci95", f"{n}_ok")]
    return columns + ["steady"]
