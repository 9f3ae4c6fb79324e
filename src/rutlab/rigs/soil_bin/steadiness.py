"""Whether the steady window of a soil-bin run is steady: the trends of sinkage, vertical force
and drawbar pull against travel with their confidence intervals, and the window's length
against the tire's contact length (issue 16 §3).

Trend of a history column y against the rim's travel x over the window: the least-squares
slope b of y = a + b x, with the 95 % confidence interval b +- t_{0.975, n_eff - 2} s_b.  The
samples are serially correlated (one row per output interval, the same grains under the tread
for several rows), so the slope is fitted to **batch means** (the standard treatment of
correlated simulation output: Law & Kelton, Simulation Modeling and Analysis, 3rd ed. 2000,
section 9.5.3; Flyvbjerg & Petersen 1989, J. Chem. Phys. 91:461): the rows are averaged in
B contiguous blocks of m rows, m = 1, 2, 4, ... doubled until the lag-1 autocorrelation of the
block means' residuals is at most ``BLOCK_RHO`` (or until a further doubling would leave fewer
than ``MIN_BLOCKS`` blocks).  What correlation is left between the blocks is counted as AR(1):
the ordinary standard error s_b = sqrt(SSR / (B - 2) / Sxx) of the block fit is inflated by
sqrt((1 + rho) / (1 - rho)), rho the residuals' lag-1 autocorrelation, and the degrees of
freedom are those of the effective sample n_eff = B (1 - rho) / (1 + rho) (rho >= 0 only):
the AR(1) variance inflation and effective sample size of Wilks, Statistical Methods in the
Atmospheric Sciences (3rd ed. 2011, section 5.2.4), with rho corrected for the small-sample
bias of its estimate, E[rho_hat] = rho - (1 + 3 rho) / B (Kendall 1954, Biometrika 41:403;
Marriott & Pope 1954, Biometrika 41:390).  m = 1 is the AR(1) correction on the rows
themselves.  *Why blocks:* the rows of a soil-bin run are smooth over a few rows (the tire and
the contact respond over milliseconds) but decorrelate over about 0.1 m of travel; an AR(1)
model fitted to the lag-1 correlation of such rows (0.99, the estimator's cap) extrapolates a
correlation length of metres and an interval that no window of a few metres can narrow (the
steady scenario's 0.6 and 1.2 m windows got n_eff = 3, its floor, and t = 12.7).  Measured
coverage of the 95 % interval (1000 seeds per case, a line plus noise, 60-480 rows): 0.94-0.96
on white noise and AR(1) at rho = 0.3; 0.93 at rho = 0.6; 0.90-0.94 at rho = 0.9; 0.84-0.91 at
rho = 0.975; 0.94-0.95 on moving averages over 20 and 40 rows with 480 rows (12-24 correlation
lengths), where the AR(1)-on-rows interval was 1.6 times wider; 0.83 when the window holds
only about one correlation length (a moving average over 100 of 120 rows): liberal, as any
estimate from so few independent samples.

Criteria (each reported with its value, its interval and its threshold):

* ``window_travel``: the window is at least ``MIN_CONTACT_LENGTHS`` contact lengths of travel;
  the contact length is measured (the x-extent of the tire's gravel contacts at the end);
* ``lead_in_travel`` (when the end of the drive ramp is given, as in every run): the tire has
  rolled at least ``LEAD_IN_CONTACT_LENGTHS`` contact lengths at its test slip before the window
  starts, so that every grain under the contact at the window start entered it under the steady
  drive and the load and drive transients lie behind it (issue 16: the built-in window began when
  the gravel under the tread had been sheared by one grain; a run until steady passed with the
  window 7 mm of travel after the drive ramp, the load bounce inside it);
* ``sinkage_trend``: |b| plus the interval's half-width under ``SINKAGE_TREND`` (2 mm of
  sinkage per 0.1 m of travel);
* ``vertical_force_trend`` and ``drawbar_pull_trend``: the same under ``FORCE_TREND`` of the
  load per 0.1 m of travel.

A window is steady when every criterion holds: the trends are then shown, at 95 %, to be smaller
than their thresholds.  A noisy window whose interval straddles a threshold is reported as not
(shown) steady.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

MIN_CONTACT_LENGTHS = 2.0
LEAD_IN_CONTACT_LENGTHS = 1.0
"""Travel between the end of the drive ramp and the window start, in contact lengths."""
SINKAGE_TREND = 2e-3
"""Largest steady sinkage trend, m per 0.1 m of travel."""
FORCE_TREND = 0.02
"""Largest steady trend of the vertical force and the drawbar pull, fraction of the load per
0.1 m of travel."""
PER = 0.1
"""The travel (m) the trends are expressed per."""
LEVEL = 0.95
BLOCK_RHO = 0.2
"""Largest lag-1 autocorrelation of the block means' residuals at which the blocks stop growing."""
MIN_BLOCKS = 8
"""Fewest blocks of a trend fit (6 degrees of freedom before the AR(1) correction)."""
MIN_EFFECTIVE_SAMPLES = 4.0
"""Fewest effective samples for which :func:`mean_interval` gives a finite interval.  Below it
the window holds about one or two independent stretches of travel: the t quantile (12.7 at one
degree of freedom) times the AR(1) inflation (up to 14 at the capped lag-1 correlation 0.99)
makes an interval tens of times wider than the signal's fluctuation, which says only that the
window is too short, so the interval is reported as unknown (infinite; null in JSON)."""


def _lag1(res: np.ndarray, ss: float) -> float:
    """Lag-1 autocorrelation of the residuals ``res`` (sum of squares ``ss``) with Kendall's
    small-sample bias term, clipped to [0, 0.99] (module docstring)."""
    rho = float(res[1:] @ res[:-1] / ss) if ss > 0.0 else 0.0
    return min(max(rho + (1.0 + 3.0 * rho) / res.size, 0.0), 0.99)


def _line_fit(x: np.ndarray, y: np.ndarray, level: float) -> dict:
    """Least-squares slope of y against x with the AR(1)-corrected interval (module docstring)."""
    n = x.size
    xm = x - x.mean()
    sxx = float(xm @ xm)
    b = float(xm @ (y - y.mean())) / sxx
    res = y - y.mean() - b * xm
    ssr = float(res @ res)
    rho = _lag1(res, ssr)
    n_eff = max(3.0, n * (1.0 - rho) / (1.0 + rho))
    se = math.sqrt(ssr / (n - 2) / sxx) * math.sqrt((1.0 + rho) / (1.0 - rho))
    half = float(stats.t.ppf(0.5 + 0.5 * level, n_eff - 2.0)) * se
    return {"slope": b, "half_width": half, "rho": rho, "n_eff": float(n_eff)}


def _batched(x: np.ndarray, y: np.ndarray, fit, level: float) -> dict:
    """``fit`` (x, y, level) -> dict with "rho", on the rows, then on batch means of m = 2, 4, ...
    rows until the lag-1 autocorrelation of the residuals is at most ``BLOCK_RHO`` or a further
    doubling would leave fewer than ``MIN_BLOCKS`` blocks (module docstring); "block" = m."""
    n = x.size
    m = 1
    out = fit(x, y, level)
    while out["rho"] > BLOCK_RHO and n // (2 * m) >= MIN_BLOCKS:
        m *= 2
        blocks = n // m
        tail = slice(n - blocks * m, n)                  # the latest rows, whole blocks
        out = fit(x[tail].reshape(blocks, m).mean(axis=1), y[tail].reshape(blocks, m).mean(axis=1), level)
    return {**out, "block": m}


def trend(x, y, level: float = LEVEL) -> dict:
    """Least-squares slope of y against x with its confidence interval at ``level``, fitted to
    batch means with the AR(1) correction for what correlation the blocks keep (module
    docstring).  Returns slope, half_width, rho (lag-1 autocorrelation of the block residuals),
    n (rows), block (rows per block), n_eff (effective number of blocks)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    n = x.size
    if n < 4 or np.ptp(x) <= 0.0:
        return {"slope": math.nan, "half_width": math.inf, "rho": math.nan, "n": int(n), "block": 1,
                "n_eff": float(n)}
    return {**_batched(x, y, _line_fit, level), "n": int(n)}


def _mean_fit(_x: np.ndarray, y: np.ndarray, level: float) -> dict:
    """Mean of y with the AR(1)-corrected interval: s / sqrt(n) sqrt((1 + rho) / (1 - rho)), t with
    n_eff - 1 degrees of freedom (module docstring, the same corrections as :func:`_line_fit`)."""
    n = y.size
    res = y - y.mean()
    ss = float(res @ res)
    rho = _lag1(res, ss)
    n_eff = max(2.0, n * (1.0 - rho) / (1.0 + rho))
    se = math.sqrt(ss / (n - 1) / n) * math.sqrt((1.0 + rho) / (1.0 - rho))
    half = float(stats.t.ppf(0.5 + 0.5 * level, n_eff - 1.0)) * se
    return {"mean": float(y.mean()), "half_width": half, "rho": rho, "n_eff": float(n_eff)}


def mean_interval(y, level: float = LEVEL) -> dict:
    """Mean of the window's rows y with the confidence interval at ``level`` of the mean itself
    (not the rows' scatter): batch means of the serially correlated rows, as for :func:`trend`,
    with the AR(1) variance inflation for what correlation the blocks keep.  Compare two runs'
    window means with these half-widths, sqrt(h1^2 + h2^2), not with their standard deviations.
    With fewer than ``MIN_EFFECTIVE_SAMPLES`` effective samples the half-width is infinite.
    Returns mean, half_width, rho, n (rows), block, n_eff."""
    y = np.asarray(y, dtype=float)
    y = y[np.isfinite(y)]
    n = y.size
    if n < 3:
        return {"mean": float(y.mean()) if n else math.nan, "half_width": math.inf, "rho": math.nan,
                "n": int(n), "block": 1, "n_eff": float(n)}
    out = _batched(np.arange(n, dtype=float), y, _mean_fit, level)
    if out["n_eff"] < MIN_EFFECTIVE_SAMPLES:
        out["half_width"] = math.inf
    return {**out, "n": int(n)}


def _criterion(t: dict, threshold: float, unit: str) -> dict:
    value = t["slope"] * PER
    half = t["half_width"] * PER
    return {"value": value, "ci95": [value - half, value + half], "threshold": threshold, "unit": unit,
            "ok": bool(abs(value) + half <= threshold), "autocorrelation": t["rho"], "n_eff": t["n_eff"],
            "block_rows": t["block"]}


def steadiness(history: dict, window: tuple[float, float], load: float, contact_length: float,
               drive_end: float | None = None) -> dict:
    """The steadiness report of the window (t0, t1) of ``history`` (the run's columns): every
    criterion of the module docstring and ``steady`` (all of them hold).  ``drive_end`` (s), the
    end of the drive ramp, adds the lead-in criterion."""
    t = np.asarray(history["time_s"], dtype=float)
    sel = (t >= window[0]) & (t <= window[1])
    x_all = np.asarray(history["rim_x_m"], dtype=float)
    x = x_all[sel]
    travel = float(x.max() - x.min()) if x.size else 0.0
    need = MIN_CONTACT_LENGTHS * contact_length
    criteria = {"window_travel": {"value": travel, "threshold": need, "unit": "m",
                                  "contact_length_m": contact_length, "ok": bool(travel >= need > 0.0)}}
    if drive_end is not None:
        lead = float(np.interp(window[0], t, x_all) - np.interp(drive_end, t, x_all)) if t.size else 0.0
        need = LEAD_IN_CONTACT_LENGTHS * contact_length
        criteria["lead_in_travel"] = {"value": lead, "threshold": need, "unit": "m",
                                      "ok": bool(lead >= need > 0.0)}
    per = f"per {PER:g} m of travel"
    criteria["sinkage_trend"] = _criterion(trend(x, np.asarray(history["sinkage_m"], float)[sel]),
                                           SINKAGE_TREND, f"m {per}")
    for name, column in (("vertical_force_trend", "vertical_force_N"), ("drawbar_pull_trend", "tractive_force_N")):
        criteria[name] = _criterion(trend(x, np.asarray(history[column], float)[sel]), FORCE_TREND * load,
                                    f"N {per}")
    return {"steady": all(c["ok"] for c in criteria.values()), "criteria": criteria}


def contact_length(points: np.ndarray, forces: np.ndarray) -> float:
    """x-extent (m) of the contact points that carry a force (the tire's contact length)."""
    carrying = np.linalg.norm(forces, axis=1) > 0.0 if forces.size else np.zeros(0, bool)
    return float(np.ptp(points[carrying, 0])) if carrying.sum() >= 2 else 0.0


def failed(report: dict) -> list[str]:
    """One line for each criterion that does not hold."""
    out = []
    for name, c in report["criteria"].items():
        if not c["ok"]:
            if name == "window_travel":
                out.append(f"{name}: the window covers {c['value']:.3g} m of travel, under "
                           f"{MIN_CONTACT_LENGTHS:g} contact lengths ({c['threshold']:.3g} m)")
            elif name == "lead_in_travel":
                out.append(f"{name}: the window starts {c['value']:.3g} m after the drive ramp, under "
                           f"{LEAD_IN_CONTACT_LENGTHS:g} contact length ({c['threshold']:.3g} m)")
            else:
                out.append(f"{name}: {c['value']:.3g} {c['unit']} (95 % interval {c['ci95'][0]:.3g} to "
                           f"{c['ci95'][1]:.3g}), steady means within +-{c['threshold']:.3g}")
    return out


def window_complete(history: dict, window_travel: float, drive_end: float) -> bool:
    """The last ``window_travel`` m of travel all lie after ``drive_end`` (the steady window of a
    run that may end now: ``test.until_steady``)."""
    t = np.asarray(history["time_s"], dtype=float)
    x = np.asarray(history["rim_x_m"], dtype=float)
    after = t >= drive_end
    return bool(after.any() and x[-1] - x[after][0] >= window_travel)
