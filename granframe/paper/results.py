"""Reading the runs of the reproduction: selection by scenario, seed statistics, derived series.

Every function takes the list of run results of :func:`granframe.paper.runs.run_all` (dicts with
``name``, ``tag``, ``seed``, ``series``, ``snapshots``, ``time``, ``reason``, ...). Times in s,
energies in J, per-mass energies in m²/s².
"""

from __future__ import annotations

import numpy as np

from ..analysis import (
    dissipation_rate,
    fit_speed_distribution,
    fluctuation_speeds,
    maxwell_boltzmann_shape_test,
    maxwell_boltzmann_test,
    seed_statistics,
    speed_histogram,
)
from ..analysis.speeds import MODELS
from .runs import SPEED_TIMES
from .scenarios import load_scenario


def select(results, name, tag=None, only_completed=True):
    """Runs of scenario ``name`` (and ``tag``) by seed; with ``only_completed`` only those that did not end
    in an inelastic collapse, unless all did."""
    rs = sorted((r for r in results if r["name"] == name and (tag is None or r["tag"] == tag)),
                key=lambda r: r["seed"])
    return (completed(rs) or rs) if only_completed else rs


def stack(rs, key, per=None):
    """(seeds, times) array of series ``key`` (divided by ``per`` if given)."""
    a = np.array([r["series"][key] for r in rs])
    return a if per is None else a / per


def stats(rs, key, per=None):
    """Seed statistics (mean, min, max, ...) of series ``key``."""
    return seed_statistics(stack(rs, key, per))


def norm_energy(rs, key):
    """Energy series ``key`` divided by its value at t = 0, per seed."""
    a = stack(rs, key)
    return a / a[:, :1]


def completed(rs):
    """The runs that ended normally (not in an inelastic collapse)."""
    return [r for r in rs if r["reason"] != "collapse"]


def last(r, key) -> float:
    """Last finite value of series ``key`` of run ``r`` (NaN if none)."""
    v = r["series"][key]
    v = v[np.isfinite(v)]
    return float(v[-1]) if v.size else float("nan")


def collapse_note(rs, label="") -> str:
    k = len(rs) - len(completed(rs))
    what = f"{label}: " if label else ""
    return f" [{what}{k} of {len(rs)} seeds ended in an inelastic collapse and are excluded]" if k else ""


def first_cross(t, y, level):
    """First time at which y ≤ level (NaN if never)."""
    k = np.flatnonzero(y <= level)
    return float(t[k[0]]) if k.size else float("nan")


def factor(a, b):
    """max(a, b)/min(a, b) for positive a, b (inf otherwise)."""
    return float(max(a, b) / min(a, b)) if a > 0 and b > 0 else float("inf")


def window_end(t, slip, roll) -> float:
    """End (s) of the first stretch of sampling times ``t`` with slip > roll counts (NaN if there is none):
    the slip-dominated window of the paper, not a later moment when one last sphere slips. The end is
    interpolated linearly between the last sample inside and the first outside (where slip − roll
    crosses 0), so that it does not depend on the sampling grid."""
    d = np.asarray(slip, dtype=float) - np.asarray(roll, dtype=float)
    k = np.flatnonzero(d > 0)
    if not k.size:
        return float("nan")
    gaps = np.flatnonzero(np.diff(k) > 1)
    last = k[gaps[0]] if gaps.size else k[-1]
    if last + 1 >= len(t) or not np.isfinite(d[last + 1]):
        return float(t[last])
    return float(t[last] + (t[last + 1] - t[last]) * d[last] / (d[last] - d[last + 1]))


def slip_window(rs):
    """(first, last) sampled time at which the seed-mean n_slip exceeds the seed-mean n_roll."""
    t = rs[0]["times"]
    k = np.flatnonzero(stats(rs, "n_slip")["mean"] > stats(rs, "n_roll")["mean"])
    return (float(t[k[0]]), float(t[k[-1]])) if k.size else (float("nan"), float("nan"))


def rates(rs, t_first=1e-3, per_decade=10):
    """Interval mid-times and −d⟨e⟩/dt per seed (⟨e⟩ = E/(N m), m²/s³) over the intervals of a
    logarithmic subgrid (0, t_first, then ``per_decade`` points per decade) of the sampling times: each
    interval then holds many collisions, whose energy losses are jumps."""
    t = rs[0]["times"]
    idx = [0]
    for k in range(1, t.size):
        if t[k] >= t_first and t[k] >= t[idx[-1]] * 10 ** (1 / per_decade) and t[k] <= max(r["time"] for r in rs):
            idx.append(k)
    keep = np.array(idx)
    tt = t[keep]
    rates = []
    for r in rs:
        e = r["series"]["E_tot"][keep] / (r["n"] * r["mass"])
        mid, rate = dissipation_rate(tt, e)
        rates.append(rate)
    return mid, np.array(rates)


def speed_distributions(rs) -> dict:
    """For each time of SPEED_TIMES: pooled fluctuation speeds of the moving spheres of runs ``rs``, their
    histogram and fits; the KS p-value of each run's speeds, and of their shape pooled (each run in units of
    its own rms speed, :func:`~granframe.analysis.maxwell_boltzmann_shape_test`), with the pooled count."""
    out = {}
    for ts in SPEED_TIMES:
        speeds, ks = [], []
        for r in rs:
            s = r["snapshots"].get(ts)
            if s is None:
                continue
            moving = s["phase"] != 0
            v = fluctuation_speeds(s["velocities"], s["mass"], moving)
            speeds.append(v)
            if v.size >= 5:
                ks.append(maxwell_boltzmann_test(v)[1])
        v = np.concatenate(speeds) if speeds else np.zeros(0)
        if v.size < 10:
            continue
        fits = {m: fit_speed_distribution(v, m, bins=20, tail=m == "power_law") for m in MODELS}
        out[ts] = {"count": int(v.size), "hist": speed_histogram(v, bins=20), "fits": fits,
                   "ks_p": maxwell_boltzmann_shape_test(speeds)[1], "ks_p_seeds": ks}
    return out


def pooled_losses(rs):
    """The per-collision measurements of runs ``rs`` concatenated."""
    keys = ("kind", "e_before", "e_after", "slip_loss", "rolled_before", "sustained", "binary")
    return {k: np.concatenate([r["losses"][k] for r in rs]) for k in keys}


def rest_vs_speed(results, n):
    """(start speed scales max_speed m/s, [times to rest s per seed]) for N = n with walls and friction."""
    groups = {}
    for r in results:
        if r["name"] == "speed_sweep" and r["tag"][0] == n:
            if r["reason"] != "collapse":
                groups.setdefault(r["tag"][1], []).append(r["time"])
    speed = load_scenario("walls_friction")["particles"]["initial"]["max_speed"]
    groups[speed] = [r["time"] for r in completed(select(results, "walls_friction", n))]
    speeds = sorted(groups)
    return speeds, [groups[k] for k in speeds]


def extrapolated_time(rs, level=1e-10):
    """(power-law exponent of E/E0 over the last decade of time, time at which it would reach ``level``) s."""
    t = rs[0]["times"]
    e = np.nanmean(norm_energy(rs, "E_tot"), axis=0)
    sel = (t >= t[-1] / 10) & np.isfinite(e) & (e > 0)
    slope = np.polyfit(np.log(t[sel]), np.log(e[sel]), 1)[0]
    return float(slope), float(t[sel][-1] * (level / e[sel][-1]) ** (1 / slope)) if slope < 0 else float("inf")
