"""What each claim measures in the runs of the reproduction: one function per claim, returning a
:class:`Measured` (the number compared with the paper's, its spread over seeds, a description with
the numbers, and whether the claim's criterion holds).

Every function takes a :class:`Context` (plan, run results and the rows of Tables I and II). Per-seed
quantities are averaged over seeds (spread: standard deviation over seeds); the paper shows single
runs. The times to rest (C10a–c), the speed distributions (C8) and the onset of the flow (C17) pool the main
seeds and the plan's extra seeds (``rest_seeds``, runs :data:`~granframe.paper.runs.REST_RUNS`), which nothing
else reads. Times in s, speeds in m/s, energies in J.
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..analysis import velocity_field
from ..analysis.structure import mean_cluster_size
from ..config import load_config
from ..initial import expected_field_max
from .results import (collapse_note, completed, factor, first_cross, last, norm_energy, pooled_losses, rates,
                      rest_vs_speed, select, slip_window, speed_distributions, stats, window_end)
from .runs import FIELD_CELLS, FIG6_TIMES, REST_RUNS, MAIN_POINT, SPEED_TIMES, seed_list
from .scenarios import load_scenario

#: clusters: spheres whose centres are at most (1 + CLUSTER_DELTA) contact distances apart are bonded
CLUSTER_DELTA = 0.1
#: C1: the final 6 d_average/L with friction ends below this ("well below 1")
C1_LIMIT = 0.8
#: C13: at every size the seed-mean final 6 d_average/L lies more than this many standard errors below 1, its value
#: for spheres spread uniformly over the box (accumulation at the walls; :func:`accumulated`)
C13_STANDARD_ERRORS = 2.0


@attrs.frozen
class Context:
    """Everything a measurement reads: the plan, the run results and the rows of Tables I and II. A
    measurement is called as ``measure(context, claim)`` and may read the claim's paper value."""

    plan: object
    results: list
    rows1: list
    rows2: list


@attrs.frozen
class Measured:
    """value — the number compared with the paper's (None for a statement); spread — its standard
    deviation over seeds; text — what was measured; holds — the claim's criterion (for a statement) or
    its qualitative criterion (sign, ordering or shape, for a number)."""

    value: float | None
    spread: float
    text: str
    holds: bool


def _seed_stats(values):
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    return (float(v.mean()), float(v.std())) if v.size else (float("nan"), float("nan"))


def _main(ctx):
    return select(ctx.results, "walls_friction", 500)


def _main_all_seeds(ctx):
    """The main system's runs of the main seeds, then of the extra seeds (sampled alike; C8 and C17)."""
    return _main(ctx) + select(ctx.results, REST_RUNS, MAIN_POINT)


def _peak_times(rs, key):
    return [float(r["times"][int(np.nanargmax(r["series"][key]))]) for r in rs]


# ----------------------------------------------------------------------------- spatial


def wall_accumulation(ctx, claim) -> Measured:
    main = _main(ctx)
    nofric = select(ctx.results, "no_friction")
    d_final = np.array([last(r, "d_all") for r in completed(main)])
    d_nofric = np.array([last(r, "d_all") for r in completed(nofric)])
    dev = float(np.nanmax(np.abs(stats(nofric, "d_all")["mean"] - 1.0)))
    text = (f"final 6d/L: friction {d_final.mean():.3f} ± {d_final.std():.3f}; no friction {d_nofric.mean():.3f} ± "
            f"{d_nofric.std():.3f}; max |mean − 1| without friction {dev:.3f}"
            + collapse_note(select(ctx.results, "walls_friction", 500, only_completed=False)))
    return Measured(None, 0.0, text, bool(d_final.mean() < C1_LIMIT and d_final.mean() < d_nofric.mean() and dev < 0.1))


def accumulation_error(std: float, seeds: int, n: int) -> float:
    """Standard error of a seed mean of the final 6 d_average/L of n spheres over ``seeds`` seeds whose standard
    deviation (ddof 0) is ``std``; at least that of n points spread uniformly over a square box (the distance to
    the nearest wall has variance L²/72 there, so one run's 6 d_average/L has standard error √(1/(2n)))."""
    uniform = math.sqrt(0.5 / (n * seeds))
    return max(std / math.sqrt(seeds - 1), uniform) if seeds > 1 else uniform


def accumulated(mean: float, std: float, seeds: int, n: int) -> bool:
    """True if the spheres accumulate at the walls: the seed-mean final 6 d_average/L (``mean``, spread ``std``
    over ``seeds`` seeds of n spheres) lies more than C13_STANDARD_ERRORS standard errors below 1, its value for
    a uniform spread (1 + 4a/L for centres kept one radius a from the walls, so 1 is the stricter reference)."""
    return seeds > 0 and bool(mean < 1.0 - C13_STANDARD_ERRORS * accumulation_error(std, seeds, n))


def accumulation_all_sizes(ctx, claim) -> Measured:
    sizes = sorted(set(ctx.plan.sizes) | {ctx.plan.big})
    finals = {n: np.array([last(r, "d_all") for r in completed(select(ctx.results, "walls_friction", n))])
              for n in sizes}
    finals = {n: (float(v.mean()), float(v.std()), v.size) for n, v in finals.items()}
    peaks = {}
    for n in sizes:
        rs = select(ctx.results, "walls_friction", n)
        m = stats(rs, "n_slip", n)["mean"]
        peaks[n] = (float(rs[0]["times"][int(np.nanargmax(m))]), float(np.nanmax(m)))
    text = ("final 6d/L (seed mean ± standard error): "
            + ", ".join(f"N = {n}: {m:.2f} ± {accumulation_error(sd, k, n):.2g}" for n, (m, sd, k) in finals.items())
            + "; n_slip/N peak (time): " + ", ".join(f"{peaks[n][1]:.2f} ({peaks[n][0]:.2g} s)" for n in sizes))
    return Measured(None, 0.0, text, all(accumulated(m, sd, k, n) for n, (m, sd, k) in finals.items()))


def flow_onset(ctx, claim) -> Measured:
    """First time 6 d_average/L falls 5 % below its start value, per seed over the main and the extra seeds."""
    rs = _main_all_seeds(ctx)
    t = rs[0]["times"]
    d = stats(rs, "d_all")["mean"]
    onsets = [first_cross(t, r["series"]["d_all"], 0.95 * r["series"]["d_all"][0]) for r in completed(rs)]
    mean, std = _seed_stats(onsets)
    t_on = first_cross(t, d, 0.95 * d[0])
    text = (f"6d/L first 5 % below its start value at {mean:.3g} ± {std:.2g} s (per seed, {len(onsets)} seeds; "
            f"seed mean curve: {t_on:.3g} s)")
    return Measured(mean, std, text, bool(np.isfinite(mean) and factor(mean, claim.paper) <= 3))


def slip_near_walls(ctx, claim) -> Measured:
    diffs = []
    for r in _main(ctx):
        s = r["series"]
        ok = (s["n_slip"] >= 10) & (s["n_roll"] >= 10)
        diffs.append(float(np.mean(s["d_slip"][ok] - s["d_roll"][ok])) if ok.any() else float("nan"))
    diffs = np.array(diffs)
    text = (f"time-averaged 6d/L(slip) − 6d/L(roll) (times with ≥ 10 of each): {np.nanmean(diffs):.3f} ± "
            f"{np.nanstd(diffs):.3f} over seeds; negative in {int(np.sum(diffs < 0))} of {len(diffs)} seeds")
    return Measured(None, 0.0, text, bool(np.nanmean(diffs) < 0 and np.sum(diffs < 0) > len(diffs) / 2))


def constant_restitution_walls(ctx, claim) -> Measured:
    d_nofric = np.mean([last(r, "d_all") for r in completed(select(ctx.results, "no_friction"))])
    const = {name: np.array([last(r, "d_all") for r in select(ctx.results, name)])
             for name in ("constant_elastic_walls", "constant_inelastic_walls")}
    collapses = {name: sum(r["reason"] == "collapse" for r in select(ctx.results, name, only_completed=False))
                 for name in const}
    text = ("final 6d/L: " + ", ".join(f"{k.split('_')[1]} walls {v.mean():.3f} ± {v.std():.3f} "
                                       f"({collapses[k]} collapses)" for k, v in const.items())
            + f"; velocity-dependent restitution {d_nofric:.3f}")
    return Measured(None, 0.0, text, all(v.mean() < min(d_nofric, 0.9) for v in const.values()))


def periodic_structure(plan, results) -> dict:
    """{N: (dispersion at start, at rest, mean cluster size at start, at rest)} in the periodic box, each an
    array over the seeds that ended normally (cluster sizes: weight averages Σs²/Σs, bonds within
    (1 + CLUSTER_DELTA) contact distances, freud)."""
    out = {}
    for n in sorted(set(plan.periodic_sizes) | {plan.big}):
        rows = []
        for r in completed(select(results, "periodic_friction", n)):
            s0, s1 = r["snapshots"][0.0], r["snapshots"]["final"]
            rows.append((r["series"]["dispersion"][0], last(r, "dispersion"),
                         mean_cluster_size(s0["positions"], s0["radius"], r["size"], True, CLUSTER_DELTA),
                         mean_cluster_size(s1["positions"], s1["radius"], r["size"], True, CLUSTER_DELTA)))
        out[n] = tuple(np.array(rows).T)
    return out


def _structure_text(st) -> str:
    def mean(v):
        return float(np.mean(v))

    return (f"dispersion index of {FIELD_CELLS} × {FIELD_CELLS} cell counts, start → rest: "
            + ", ".join(f"N = {n}: {mean(a):.2f} → {mean(b):.2f}" for n, (a, b, _, _) in st.items())
            + f"; weight-average cluster size (bonds within {1 + CLUSTER_DELTA:g} contact distances), start → rest: "
            + ", ".join(f"N = {n}: {mean(c):.3g} → {mean(d):.3g}" for n, (_, _, c, d) in st.items()))


def periodic_clustering_appears(ctx, claim) -> Measured:
    st = periodic_structure(ctx.plan, ctx.results)
    return Measured(None, 0.0, _structure_text(st) + " (seed means)",
                    all(np.mean(b) > np.mean(a) and np.mean(d) > np.mean(c) for a, b, c, d in st.values()))


def periodic_clustering_grows(ctx, claim) -> Measured:
    """The weight-average cluster size at rest relative to the thermalised start of the same N, per seed: the
    start is the homogeneous state at the same area fraction, so the ratio removes what the density alone
    does, and since the start's own cluster size rises with N it works against the claim. The raw
    dispersion index at rest is reported beside (it does not decide)."""
    st = periodic_structure(ctx.plan, ctx.results)
    growth = {n: d / c for n, (_, _, c, d) in st.items()}
    means = [float(np.mean(g)) for g in growth.values()]
    sem = [float(np.std(g) / np.sqrt(max(1, g.size - 1))) for g in growth.values()]
    steps = [(b - a) / np.hypot(sa, sb) for a, b, sa, sb in zip(means, means[1:], sem, sem[1:])]
    disp = [float(np.mean(b)) for _, b, _, _ in st.values()]
    text = (_structure_text(st) + " (seed means); cluster size at rest / at start per seed: "
            + ", ".join(f"N = {n}: {np.mean(g):.3g} (seeds {np.min(g):.3g}–{np.max(g):.3g})"
                        for n, g in growth.items())
            + "; each step in N in standard errors of the difference: " + ", ".join(f"{z:+.1f}" for z in steps)
            + "; the raw dispersion index at rest " + ("increases" if all(np.diff(disp) > 0) else "does not increase")
            + " monotonically with N")
    return Measured(None, 0.0, text, bool(all(np.diff(means) > 0)))


# ----------------------------------------------------------------------------- phases and energy


def slip_peak_time(ctx, claim) -> Measured:
    main = _main(ctx)
    mean, std = _seed_stats(_peak_times(main, "n_slip"))
    ns = stats(main, "n_slip")["mean"]
    text = (f"peak of n_slip at {mean:.3g} ± {std:.2g} s (per seed); of the seed mean at "
            f"{float(main[0]['times'][int(np.nanargmax(ns))]):.3g} s (n_slip = {np.nanmax(ns):.0f} of {main[0]['n']})")
    return Measured(mean, std, text, bool(factor(mean, claim.paper) <= 2))


def rate_peak_at_slip_peak(ctx, claim) -> Measured:
    main = _main(ctx)
    t = main[0]["times"]
    ns = stats(main, "n_slip")["mean"]
    t_peak = float(t[int(np.nanargmax(ns))])
    rate_t, rate = rates(main)
    rate_mean = np.nanmean(rate, axis=0)
    t_rate = float(rate_t[int(np.nanargmax(rate_mean))])
    win = slip_window(main)
    ratio = t_rate / t_peak
    top = rate_t[rate_mean >= 0.8 * np.nanmax(rate_mean)]
    at_peak = float(np.interp(t_peak, rate_t, rate_mean) / np.nanmax(rate_mean))
    text = (f"max of the seed-mean −d⟨e⟩/dt at t = {t_rate:.3g} s, of the seed-mean n_slip at {t_peak:.3g} s "
            f"(ratio {ratio:.2f}); −d⟨e⟩/dt within 20 % of its maximum from {top.min():.3g} to {top.max():.3g} s, "
            f"at the n_slip peak {at_peak:.2f} of it; window n_slip > n_roll [{win[0]:.3g}, {win[1]:.3g}] s")
    # "coincides", read qualitatively: the n_slip peak lies on the top of −d⟨e⟩/dt (within 20 % of its
    # maximum). Not where the maximum itself falls: the top is a broad plateau whose highest sample moves
    # with the realisation (0.0029 s and 0.0073 s in two, about the 0.007 s at which n_slip > n_roll begins)
    return Measured(ratio, 0.0, text, bool(at_peak >= 0.8))


def slip_window_end(ctx, claim) -> Measured:
    main = _main(ctx)
    ends = [window_end(r["times"], r["series"]["n_slip"], r["series"]["n_roll"]) for r in main]
    exists = all(np.isfinite(ends))
    mean, std = _seed_stats(ends)
    late = float(np.mean([np.interp(1.0, r["times"], r["series"]["n_roll"])
                          / max(1.0, np.interp(1.0, r["times"], r["series"]["n_move"])) for r in main]))
    win = slip_window(main)
    text = (f"end of the first stretch with n_slip > n_roll: {mean:.3g} ± {std:.2g} s (per seed; seed-mean window "
            f"[{win[0]:.3g}, {win[1]:.3g}] s); n_roll/n_move at 1 s: {late:.3f}")
    return Measured(mean, std, text, bool(exists and late >= 0.9))


def rolling_minimum(ctx, claim) -> Measured:
    main = _main(ctx)
    t = main[0]["times"]
    mins = [float(t[int(np.nanargmin(np.where(t < 1.0, r["series"]["n_roll"], np.inf)))]) for r in main]
    mean, std = _seed_stats(mins)
    return Measured(mean, std, f"n_roll minimal (before 1 s) at {mean:.3g} ± {std:.2g} s (per seed)",
                    bool(factor(mean, claim.paper) <= 10))


def energy_disparity(ctx, claim) -> Measured:
    main = _main(ctx)
    t = main[0]["times"]
    win = slip_window(main)
    etr, erot, etot = (norm_energy(main, k) for k in ("E_tr", "E_rot", "E_tot"))
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.nanmean(np.abs(erot - etr) / etot, axis=0)
    inside = (t >= win[0]) & (t <= win[1])
    alive = np.nanmean(etot, axis=0) > 1e-6
    d_in = float(np.nanmax(delta[inside])) if inside.any() else float("nan")
    outside = ~inside & alive & (t > 0)
    d_out = float(np.nanpercentile(delta[outside], 90)) if outside.any() else float("nan")
    t_dmax = float(t[int(np.nanargmax(np.where(alive, delta, np.nan)))])
    text = (f"|E_rot/E_rot0 − E_tr/E_tr0|/(E/E0) of the seed means: largest at t = {t_dmax:.3g} s; max {d_in:.3f} "
            f"inside the window n_slip > n_roll, 90th percentile {d_out:.3f} outside (while E/E0 > 1e-6)")
    return Measured(t_dmax, 0.0, text, bool(d_in > 2 * d_out))


def temperature_near_walls(ctx, claim) -> Measured:
    main = _main(ctx)
    t = main[0]["times"]
    d_mean = stats(main, "d_all")["mean"]
    t_on = first_cross(t, d_mean, 0.95 * d_mean[0])
    ratios = []
    for r in main:
        s = r["series"]
        ok = ((t >= t_on) & (s["n_near"] >= 5) & (main[0]["n"] - s["n_near"] >= 5) & (s["T_away"] > 0)
              & (s["T_near"] > 0))
        ratios.append(float(np.mean(np.log(s["T_near"][ok] / s["T_away"][ok]))) if ok.any() else float("nan"))
    ratios = np.array(ratios)
    text = (f"after the flow onset ({t_on:.3g} s) ⟨ln(T_near/T_away)⟩ = {np.nanmean(ratios):.3f} ± "
            f"{np.nanstd(ratios):.3f} over seeds")
    return Measured(None, 0.0, text, bool(np.nanmean(ratios) < 0))


def speed_distribution(ctx, claim) -> Measured:
    """P(v): Maxwell–Boltzmann at the paper's last MB time, departed from it at the next sampled time, and
    exponential or power law at the last one (SPEED_TIMES)."""
    rs = _main_all_seeds(ctx)
    dist = speed_distributions(rs)
    t_early, t_mid, t_late = SPEED_TIMES[1], SPEED_TIMES[2], SPEED_TIMES[-1]
    early, mid, late = dist.get(t_early), dist.get(t_mid), dist.get(t_late)
    best = min(late["fits"], key=lambda m: late["fits"][m].aic) if late else "—"
    best_mid = min(mid["fits"], key=lambda m: mid["fits"][m].aic) if mid else "—"
    # Maxwell–Boltzmann at t_early as one run of the paper's N shows it (the median of the runs' own KS p: a
    # difference test on the pooled speeds would call a true Maxwell–Boltzmann law departed in 5 % of the
    # ensembles, and a tiny departure in most); departed at t_mid in the pooled shape of all runs
    p_early = float(np.median(early["ks_p_seeds"])) if early and early["ks_p_seeds"] else float("nan")
    pooled_early, p_mid = (d["ks_p"] if d else float("nan") for d in (early, mid))
    counts = ", ".join(f"{d['count']} at {ts:g} s" for ts, d in ((t_early, early), (t_mid, mid), (t_late, late)) if d)
    text = (f"KS p(MB) at {t_early:g} s: median over the runs {p_early:.2g} (pooled shape {pooled_early:.2g}); at "
            f"{t_mid:g} s of the pooled shape (each run's speeds in units of its rms speed) {p_mid:.2g} (best AIC "
            f"{best_mid}); at {t_late:g} s best AIC {best}; {len(rs)} runs ({counts} speeds)")
    holds = p_early > 0.05 and p_mid < 0.01 and best in ("exponential", "power_law")
    return Measured(None, 0.0, text, bool(holds))


def wall_dissipates_more(ctx, claim) -> Measured:
    main = _main(ctx)
    pooled = pooled_losses(select(ctx.results, "walls_friction", 500, only_completed=False))
    alive = (pooled["e_after"] > 0) & pooled["binary"]
    pair, wall = (pooled["kind"] == 0) & alive, (pooled["kind"] == 1) & alive

    def frac(sel):  # slip loss over the energy just after the collision
        return float(np.mean(pooled["slip_loss"][sel] / pooled["e_after"][sel]))

    def tot(sel):  # collision + slip loss over the energy just before the collision
        return float(np.mean(1 - (pooled["e_after"][sel] - pooled["slip_loss"][sel]) / pooled["e_before"][sel]))

    led_pair = np.mean([r["ledger"]["pair_collisions"] / (2 * r["counts"]["pair"]) for r in main])
    led_wall = np.mean([r["ledger"]["wall_collisions"] / r["counts"]["wall"] for r in main])
    text = (f"binary impacts, slip loss / E after: wall {frac(wall):.3f}, pair {frac(pair):.3f}; (collision + slip) / "
            f"E before: wall {tot(wall):.3f}, pair {tot(pair):.3f}; collisional loss per sphere per collision "
            f"(ledger): wall {led_wall:.3g} J, pair {led_pair:.3g} J ({int(wall.sum())} wall, {int(pair.sum())} pair)")
    return Measured(None, 0.0, text, bool(frac(wall) > frac(pair) and tot(wall) > tot(pair)))


def walls_barely_matter(ctx, claim) -> Measured:
    big = ctx.plan.big
    per = select(ctx.results, "periodic_friction", big)
    walls = select(ctx.results, "walls_friction", big)
    e_diff = float(np.nanmax(np.abs(np.nanmean(norm_energy(per, "E_tot"), 0)
                                    - np.nanmean(norm_energy(walls, "E_tot"), 0))))
    t = per[0]["times"]
    diff = {k: np.abs(stats(per, k)["mean"] - stats(walls, k)["mean"]) / big for k in ("n_slip", "n_roll", "n_move")}
    worst = max(diff, key=lambda k: np.nanmax(diff[k]))
    c_diff = float(np.nanmax(diff[worst]))
    t_worst = float(t[int(np.nanargmax(diff[worst]))])
    text = (f"N = {big}: max |ΔE/E0| = {e_diff:.3f}, max |Δn|/N = {c_diff:.3f} ({worst} at t = {t_worst:.3g} s; "
            f"periodic − walls, seed means)")
    return Measured(None, 0.0, text, bool(e_diff <= 0.1 and c_diff <= 0.1))


# ----------------------------------------------------------------------------- times to rest


def _rest_text(ctx, n) -> str:
    speeds, tr = rest_vs_speed(ctx.results, n)
    force = [r["time"] for r in completed(select(ctx.results, "rolling_law_force", n, only_completed=False))]
    out = f"; seeds {seed_list(ctx.plan.seeds)} only: other start speeds (longest arrow at t = 0): " + ", ".join(
        f"{v:.3g} m/s → {np.mean(x):.2f} s" for v, x in zip(speeds, tr) if x)
    if force:
        out += f"; rolling deceleration (5/7) μ_r g: {np.mean(force):.2f} s"
    return out


def _rest_pooled(ctx, name, n):
    """(times to rest of the runs that ended normally, all runs) of scenario ``name`` at N = ``n``: the main
    runs' seeds and the extra seeds of the plan (runs :data:`REST_RUNS`, :attr:`Plan.rest_seeds`) pooled."""
    rs = select(ctx.results, name, n, only_completed=False) + select(ctx.results, REST_RUNS, (name, n),
                                                                     only_completed=False)
    return [r["time"] for r in completed(rs)], rs


def _pooled_text(times) -> str:
    mean, std = _seed_stats(times)
    return f"{mean:.3g} ± {std:.2g} s over {len(times)} seeds"


#: a time to rest is "sooner" than another when their seed means differ by more than this many standard
#: errors of the difference (Welch: the seed variances over the seed counts, summed)
SOONER_STANDARD_ERRORS = 2.0


def _sooner(early, late) -> tuple[bool, str]:
    """(True if the times ``early`` come to rest sooner than ``late`` beyond the seeds' scatter, a text):
    mean(late) − mean(early) > :data:`SOONER_STANDARD_ERRORS` standard errors of that difference."""
    a = np.asarray(early, dtype=float)
    b = np.asarray(late, dtype=float)
    if a.size < 2 or b.size < 2:
        return False, "too few seeds to compare"
    diff = float(b.mean() - a.mean())
    se = float(np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size))
    return diff > SOONER_STANDARD_ERRORS * se, f"difference {diff:.2g} s, standard error {se:.2g} s"


def rest_time(n):
    """The measurement of the time to rest of N = ``n`` spheres with walls, over the main and the extra seeds
    (qualitative: the larger system stops sooner, as in the paper, over the same seeds and beyond their
    scatter: :func:`_sooner`)."""

    def measure(ctx, claim) -> Measured:
        sizes = sorted({500, ctx.plan.big})
        pooled = {k: _rest_pooled(ctx, "walls_friction", k) for k in {n, *sizes}}
        times, rs = pooled[n]
        mean, std = _seed_stats(times)
        sooner, diff = _sooner(pooled[sizes[-1]][0], pooled[sizes[0]][0])
        text = (f"N = {n}: {_pooled_text(times)}; "
                + ", ".join(f"N = {k}: {_pooled_text(pooled[k][0])}" for k in sizes if k != n)
                + f" ({diff})" + _rest_text(ctx, n) + collapse_note(rs))
        return Measured(mean, std, text, bool(sooner))

    measure.__name__ = f"rest_time_{n}"
    return measure


def periodic_rest_time(ctx, claim) -> Measured:
    """The time to rest of N = big spheres in the periodic box, over the main and the extra seeds (qualitative:
    later than with walls beyond the seeds' scatter, :func:`_sooner`)."""
    big = ctx.plan.big
    times, rs = _rest_pooled(ctx, "periodic_friction", big)
    mean, std = _seed_stats(times)
    walls, walls_rs = _rest_pooled(ctx, "walls_friction", big)
    later, diff = _sooner(walls, times)
    text = (f"periodic N = {big}: {_pooled_text(times)}; with walls {_pooled_text(walls)} ({diff})"
            + collapse_note(rs, "periodic") + collapse_note(walls_rs, "walls"))
    return Measured(mean, std, text, bool(later))


# ----------------------------------------------------------------------------- Fig. 6


def _arrows(ctx, ts):
    """Longest arrow (m/s) of the coarse-grained velocity field (FIELD_CELLS per side) at ``ts`` s, per seed."""
    return [float(np.interp(ts, r["times"], r["series"]["v_local_max"])) for r in _main(ctx)]


def field_arrow(ts):
    """The measurement of the longest arrow of the coarse-grained field at ``ts`` s (qualitative: within a
    factor 2 of the paper's value; the start is calibrated on the t = 0 arrow)."""

    def measure(ctx, claim) -> Measured:
        mean, std = _seed_stats(_arrows(ctx, ts))
        start, _ = _seed_stats(_arrows(ctx, 0.0))
        s1 = completed(_main(ctx))[0]
        snap = s1["snapshots"].get(ts, s1["snapshots"]["final"])
        f = velocity_field(snap["positions"], snap["velocities"], s1["size"], FIELD_CELLS)
        one = float(np.nanmax(np.hypot(f["vx"], f["vy"]))) if np.any(f["count"]) else 0.0
        text = (f"longest arrow at {ts:g} s: {mean:.3g} ± {std:.2g} m/s over seeds (seed {s1['seed']}: {one:.3g}); "
                f"relative to t = 0: {mean / start:.3g}")
        return Measured(mean, std, text, bool(factor(mean, claim.paper) <= 2))

    measure.__name__ = f"field_arrow_{ts:g}"
    return measure


def start_arrow(ctx, claim) -> Measured:
    """The calibration of the start: the average longest arrow at t = 0 against the configs' max_speed."""
    main = _main(ctx)
    init = load_config(load_scenario("walls_friction")).particles.initial
    expected = [expected_field_max(r["snapshots"][0.0]["positions"], r["snapshots"][0.0]["velocities"], r["size"],
                                   init.field_cells) for r in main]
    one, _ = _seed_stats(_arrows(ctx, FIG6_TIMES[0]))
    vmax0, _ = _seed_stats([r["series"]["v_max"][0] for r in main])
    text = (f"calibration {init.calibration}: average longest arrow at t = 0 {np.mean(expected):.4g} m/s (config "
            f"max_speed {init.max_speed} m/s); the arrow of the actual starts {one:.3g} m/s; largest sphere speed "
            f"{vmax0:.3g} m/s (seed means)")
    holds = init.calibration != "field_max" or all(abs(e - init.max_speed) <= 1e-9 * init.max_speed for e in expected)
    return Measured(float(np.mean(expected)), 0.0, text, bool(holds))


def rolling_at_start(ctx, claim) -> Measured:
    """Every moving sphere rolls at t = 0 (the start sets the spins so); the fraction at 1e-3 s, where the
    paper says almost all still roll, is reported (it depends on how many collided by then)."""
    main = _main(ctx)
    start = [r["series"]["n_roll"][0] / max(1.0, r["series"]["n_move"][0]) for r in main]
    frac = float(np.mean([np.interp(1e-3, r["times"], r["series"]["n_roll"])
                          / max(1.0, np.interp(1e-3, r["times"], r["series"]["n_move"])) for r in main]))
    return Measured(frac, 0.0, f"n_roll/n_move at t = 0: {min(start):.3f} (least over seeds); at 1e-3 s: {frac:.3f}",
                    min(start) == 1.0)


def maxwell_at_start(ctx, claim) -> Measured:
    p0 = speed_distributions(_main(ctx))[0.0]["ks_p_seeds"]
    return Measured(None, 0.0, "KS p(MB) per seed at t = 0: " + ", ".join(f"{p:.2f}" for p in p0),
                    bool(np.median(p0) > 0.05))


# ----------------------------------------------------------------------------- Tables I and II


def table2_printed(ctx, claim) -> Measured:
    dev = max(abs(round(r["closed_form"], 3) - r["paper"]) for r in ctx.rows2)
    text = "; ".join(f"{r['case']} ({r['alpha']:g}, {r['beta']:g}): {r['closed_form']:.4f} (paper {r['paper']})"
                     for r in ctx.rows2)
    return Measured(dev, 0.0, text + f"; largest |rounded − printed| {dev:.4f}", True)


def table1_printed(ctx, claim) -> Measured:
    rows = [r for r in ctx.rows1 if r["case"] != "200-particle simulation"]
    dev = max(abs(r["closed_form"] - r["paper"]) for r in rows)
    match = sum(abs(r["closed_form"] - r["paper"]) <= 0.0015 for r in rows)
    text = (f"closed form (A7)–(A9) with c = (1+β)/(1+q): rows matching the printed value to 3 decimals: {match} of "
            f"{len(rows)}; largest deviation {dev:.3f} (see the notes under Table I)")
    return Measured(dev, 0.0, text, False)


def table1_runs(ctx, claim) -> Measured:
    meas = [r for r in ctx.rows1 if r["case"] == "200-particle simulation"]
    dev = max(abs(r["measured_in_run"] - r["paper"]) for r in meas)
    text = "; ".join(f"({r['alpha']:g}, {r['beta']:g}): {r['measured_in_run']:.3f} ± {r['measured_spread']:.3f} "
                     f"over {r['collisions']} pair collisions (paper {r['paper']})"
                     + (f" [{r['note']}]" if r.get("note") else "") for r in meas)
    printed = np.argsort([r["paper"] for r in meas])
    ordered = bool(np.all(np.diff([meas[k]["measured_in_run"] for k in printed]) > 0))
    return Measured(dev, 0.0, text + f"; largest deviation {dev:.3f}", ordered)


def table2_closed_form_is_the_simulation(ctx, claim) -> Measured:
    dev = max(abs(r["closed_form"] - r["simulation"]) for r in ctx.rows2)
    exact = max(abs(r["closed_form"] - r["exact"]) for r in ctx.rows2 if np.isfinite(r["exact"]))
    return Measured(dev, 0.0, f"max |closed form − simulation| = {dev:.1e}; max |closed form − exact fraction| "
                              f"= {exact:.1e}", bool(dev < 1e-9 and exact < 1e-12))


def table1_closed_form_is_the_simulation(ctx, claim) -> Measured:
    dev = max(abs(r["closed_form"] - r["simulation"]) for r in ctx.rows1)
    return Measured(dev, 0.0, f"max |closed form − simulation| = {dev:.1e}", bool(dev < 1e-6))


def ledger_balance(ctx, claim) -> Measured:
    """Over the main runs, then over the runs of the extra seeds of the times to rest (:data:`REST_RUNS`)."""
    def worst(rs):
        return max((abs(r["ledger"]["balance"]) / r["e0"] for r in rs if r["e0"] > 0), default=0.0)

    main = [r for r in ctx.results if r["name"] != REST_RUNS]
    extra = [r for r in ctx.results if r["name"] == REST_RUNS]
    text = f"largest |balance|/E0 over {len(main)} runs: {worst(main):.1e}"
    if extra:
        text += f"; over the {len(extra)} runs of the extra seeds of the times to rest: {worst(extra):.1e}"
    value = max(worst(main), worst(extra))
    return Measured(value, 0.0, text, value < 1e-9)
