"""The paper's claims, each checked by a number from the runs of the reproduction."""

from __future__ import annotations

import numpy as np

from ..analysis import velocity_field
from .results import (collapse_note, completed, factor, first_cross, last, norm_energy, pooled_losses, rates,
                      rest_vs_rms, select, slip_window, speed_distributions, stats)
from .runs import FIG6_TIMES

FIG6_PAPER = (0.99, 0.082, 0.02)  #: m/s, largest local velocity printed in Fig. 6


def evaluate(plan, results, rows1, rows2) -> list[dict]:
    """Every claim of the paper as (statement, figure, measured, criterion, pass)."""
    out = []

    def claim(cid, statement, fig, measured, criterion, ok):
        out.append({"id": cid, "statement": statement, "figure": fig, "measured": measured,
                    "criterion": criterion, "pass": bool(ok)})

    main = select(results, "walls_friction", 500)
    nofric = select(results, "no_friction")
    t = main[0]["times"]
    d_final = np.array([last(r, "d_all") for r in completed(main)])
    d_nofric = np.array([last(r, "d_all") for r in completed(nofric)])
    dn_stats = stats(nofric, "d_all")
    dev = float(np.nanmax(np.abs(dn_stats["mean"] - 1.0)))
    claim("C1", "With friction and walls the spheres accumulate at walls and corners: 6 d_average/L ends well "
          "below 1 and below the frictionless run; without friction it stays near 1.", "5, 3, 12, 13",
          f"final 6d/L: friction {d_final.mean():.3f} ± {d_final.std():.3f}; no friction {d_nofric.mean():.3f} ± "
          f"{d_nofric.std():.3f}; max |mean − 1| without friction {dev:.3f}"
          + collapse_note(select(results, "walls_friction", 500, only_completed=False)),
          "friction final < 0.8 and < no-friction final; no friction within 1 ± 0.1 at all times",
          d_final.mean() < 0.8 and d_final.mean() < d_nofric.mean() and dev < 0.1)

    ns = stats(main, "n_slip")["mean"]
    k_peak = int(np.nanargmax(ns))
    t_peak = float(t[k_peak])
    claim("C2", "n_slip peaks near 0.06 s.", "8", f"peak of seed-mean n_slip at t = {t_peak:.3g} s "
          f"(n_slip = {ns[k_peak]:.0f} of {main[0]['n']})", "within a factor 2 of 0.06 s",
          factor(t_peak, 0.06) <= 2)

    rate_t, rate = rates(main)
    rate_mean = np.nanmean(rate, axis=0)
    t_rate = float(rate_t[int(np.nanargmax(rate_mean))])
    at_peak = float(np.interp(t_peak, rate_t, rate_mean) / np.nanmax(rate_mean))
    claim("C3", "The maximum of −dE/dt coincides with the peak of n_slip.", "11, 8",
          f"max of −d⟨e⟩/dt at t = {t_rate:.3g} s; n_slip peak at {t_peak:.3g} s "
          f"(ratio {factor(t_rate, t_peak):.2f}); "
          f"at the n_slip peak −d⟨e⟩/dt is {at_peak:.2f} of its maximum",
          "times within a factor 1.5", factor(t_rate, t_peak) <= 1.5)

    win = slip_window(main)
    roll_frac = lambda rs, tq: float(np.mean([np.interp(tq, r["times"], r["series"]["n_roll"]) /  # noqa: E731
                                              max(1.0, np.interp(tq, r["times"], r["series"]["n_move"])) for r in rs]))
    early = roll_frac(main, 1e-3)
    late_t = 1.0
    late = roll_frac(main, late_t)
    after = roll_frac(main, 2 * win[1]) if np.isfinite(win[1]) else float("nan")
    claim("C4", "Almost all spheres roll up to ~1e-3 s and again after the slip-dominated window.", "8",
          f"n_roll/n_move = {early:.3f} at 1e-3 s, {late:.3f} at {late_t:g} s ({after:.3f} at twice the end of the "
          f"window n_slip > n_roll, which is [{win[0]:.3g}, {win[1]:.3g}] s; paper: up to 0.29 s)",
          "≥ 0.9 at 1e-3 s and at 1 s", early >= 0.9 and late >= 0.9)

    etr, erot, etot = (norm_energy(main, k) for k in ("E_tr", "E_rot", "E_tot"))
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = np.nanmean(np.abs(erot - etr) / etot, axis=0)
    inside = (t >= win[0]) & (t <= win[1])
    alive = np.nanmean(etot, axis=0) > 1e-6
    d_in = float(np.nanmax(delta[inside])) if inside.any() else float("nan")
    outside = ~inside & alive & (t > 0)
    d_out = float(np.nanpercentile(delta[outside], 90)) if outside.any() else float("nan")
    t_dmax = float(t[int(np.nanargmax(np.where(alive, delta, np.nan)))])
    claim("C5", "Translational, rotational and total energy curves coincide except while n_slip > n_roll; the "
          "disparity is largest near the n_slip maximum.", "10",
          f"|E_rot/E_rot0 − E_tr/E_tr0|/(E/E0): max {d_in:.3f} inside the window, 90th percentile {d_out:.3f} "
          "outside (while E/E0 > 1e-6); largest "
          f"at t = {t_dmax:.3g} s (n_slip peak {t_peak:.3g} s)",
          "inside > 2 × outside, and the largest disparity within a factor 2 of the n_slip peak",
          d_in > 2 * d_out and factor(t_dmax, t_peak) <= 2)

    diffs = []
    for r in main:
        s = r["series"]
        ok = (s["n_slip"] >= 10) & (s["n_roll"] >= 10)
        diffs.append(float(np.mean(s["d_slip"][ok] - s["d_roll"][ok])) if ok.any() else float("nan"))
    diffs = np.array(diffs)
    claim("C6", "Slipping spheres are on average closer to the walls than rolling ones.", "9",
          f"time-averaged 6d/L(slip) − 6d/L(roll) (times with ≥ 10 of each): {np.nanmean(diffs):.3f} ± "
          f"{np.nanstd(diffs):.3f} over seeds; negative in {int(np.sum(diffs < 0))} of {len(diffs)} seeds",
          "mean < 0 and negative in a majority of seeds", np.nanmean(diffs) < 0 and np.sum(diffs < 0) > len(diffs) / 2)

    d_mean = stats(main, "d_all")["mean"]
    t_on = first_cross(t, d_mean, 0.95 * d_mean[0])
    ratios = []
    for r in main:
        s = r["series"]
        ok = ((t >= t_on) & (s["n_near"] >= 5) & (main[0]["n"] - s["n_near"] >= 5) & (s["T_away"] > 0)
              & (s["T_near"] > 0))
        ratios.append(float(np.mean(np.log(s["T_near"][ok] / s["T_away"][ok]))) if ok.any() else float("nan"))
    ratios = np.array(ratios)
    claim("C7", "Once the flow to the walls sets in, T_g near the walls falls below T_g away from them.", "7",
          f"flow onset (seed-mean 6d/L below 95 % of its start value) at {t_on:.3g} s; afterwards "
          f"⟨ln(T_near/T_away)⟩ = {np.nanmean(ratios):.3f} ± {np.nanstd(ratios):.3f} over seeds",
          "⟨ln(T_near/T_away)⟩ < 0 (seed mean)", np.nanmean(ratios) < 0)

    dist = speed_distributions(main)
    p0 = dist[0.0]["ks_p_seeds"]
    late = {ts: d for ts, d in dist.items() if ts >= 0.3}
    late_txt = "; ".join(f"t = {ts:g} s: KS p = {d['ks_p']:.2g}, "
                         f"best AIC {min(d['fits'], key=lambda m: d['fits'][m].aic)}"
                         for ts, d in late.items())
    t_late = 1.18 if 1.18 in dist else max(dist)
    claim("C8", "P(v) is Maxwell–Boltzmann at early times and later departs from it.", "19",
          f"t = 0: KS p-values per seed {', '.join(f'{p:.2f}' for p in p0)}; {late_txt}",
          "median KS p > 0.05 at t = 0, and pooled KS p < 0.01 at t = 1.18 s",
          np.median(p0) > 0.05 and dist[t_late]["ks_p"] < 0.01)

    pooled = pooled_losses(select(results, "walls_friction", 500, only_completed=False))
    alive = (pooled["e_after"] > 0) & pooled["binary"]
    pair, wall = (pooled["kind"] == 0) & alive, (pooled["kind"] == 1) & alive
    def frac(sel):  # slip loss over the energy just after the collision
        return float(np.mean(pooled["slip_loss"][sel] / pooled["e_after"][sel]))

    def tot(sel):  # collision + slip loss over the energy just before the collision
        return float(np.mean(1 - (pooled["e_after"][sel] - pooled["slip_loss"][sel]) / pooled["e_before"][sel]))

    led_pair = np.mean([r["ledger"]["pair_collisions"] / (2 * r["counts"]["pair"]) for r in main])
    led_wall = np.mean([r["ledger"]["wall_collisions"] / r["counts"]["wall"] for r in main])
    claim("C9", "Particle–wall collisions dissipate more per collision than particle–particle ones.", "Appendix",
          f"binary impacts, slip loss / E after: wall {frac(wall):.3f}, pair {frac(pair):.3f}; "
          "(collision + slip) / E before: wall "
          f"{tot(wall):.3f}, pair {tot(pair):.3f}; collisional loss per sphere per collision (ledger): wall "
          f"{led_wall:.3g} J, pair {led_pair:.3g} J ({int(wall.sum())} wall, {int(pair.sum())} pair collisions)",
          "wall > pair for the slip fraction and for the total fraction",
          frac(wall) > frac(pair) and tot(wall) > tot(pair))

    rest = {n: np.array([r["time"] for r in completed(select(results, "walls_friction", n))])
            for n in (500, plan.big)}
    e0 = np.mean([r["e0"] for r in main])
    force = {n: [r["time"] for r in completed(select(results, "rolling_law_force", n, only_completed=False))]
             for n in (500, plan.big)}
    sweep = {n: rest_vs_rms(results, n) for n in (500, plan.big)}
    sweep_txt = "; ".join(f"N = {n}: " + ", ".join(f"{v:g} m/s → {np.mean(x):.2f} s" for v, x in zip(*sweep[n]) if x)
                          for n in sweep)
    force_txt = ", ".join(f"N = {n}: {np.mean(x):.2f} s" for n, x in force.items() if x)
    claim("C10", "Time to rest: 8.64 s for N = 500 and 2.79 s for N = 1600 (the larger system stops sooner).",
          "3, 4", f"N = 500: {rest[500].mean():.2f} ± {rest[500].std():.2f} s; N = {plan.big}: "
          f"{rest[plan.big].mean():.2f} ± {rest[plan.big].std():.2f} s; start: rms speed 0.4 m/s, E0 = {e0:.4g} J "
          f"for N = 500 (the paper does not give E0). Other start energies (figS4): {sweep_txt}. With the rolling "
          f"deceleration (5/7) μ_r g instead of μ_r g: {force_txt}"
          + collapse_note(select(results, "walls_friction", 500, only_completed=False), "N = 500")
          + collapse_note(select(results, "walls_friction", plan.big, only_completed=False), f"N = {plan.big}"),
          f"ordering t_rest({plan.big}) < t_rest(500) as in the paper (absolute values depend on E0)",
          plan.big > 500 and rest[plan.big].mean() < rest[500].mean())

    ns_p = sorted(set(plan.periodic_sizes) | {plan.big})
    disp, grow = [], []
    for n in ns_p:
        rs = completed(select(results, "periodic_friction", n))
        disp.append(np.mean([last(r, "dispersion") for r in rs]))
        grow.append(np.mean([last(r, "dispersion") / r["series"]["dispersion"][0] for r in rs]))
    claim("C11", "Periodic box: clustering appears as the system cools and becomes more pronounced with "
          "increasing N.", "16, 17, S2",
          "dispersion index of 10 × 10 cell counts at rest: "
          + ", ".join(f"N = {n}: {d:.2f}" for n, d in zip(ns_p, disp))
          + "; at rest relative to the homogeneous start of the same N (whose index falls with N by excluded "
          "volume): " + ", ".join(f"{g:.2f}" for g in grow),
          "the growth relative to the start increases monotonically with N",
          all(b > a for a, b in zip(grow, grow[1:])))

    per = select(results, "periodic_friction", plan.big)
    big = select(results, "walls_friction", plan.big)
    e_diff = float(np.nanmax(np.abs(np.nanmean(norm_energy(per, "E_tot"), 0)
                                    - np.nanmean(norm_energy(big, "E_tot"), 0))))
    c_diff = max(float(np.nanmax(np.abs(stats(per, k)["mean"] - stats(big, k)["mean"]))) / plan.big
                 for k in ("n_slip", "n_roll", "n_move"))
    claim("C12", "Without walls the kinetic energy and the numbers of slipping, rolling and moving spheres barely "
          "change.", "18", f"N = {plan.big}: max |ΔE/E0| = {e_diff:.3f}, max |Δn|/N = {c_diff:.3f} "
          "(periodic − walls, "
          "seed means)", "both ≤ 0.1", e_diff <= 0.1 and c_diff <= 0.1)

    sizes = sorted(set(plan.sizes) | {plan.big})
    finals = {n: np.mean([last(r, "d_all") for r in completed(select(results, "walls_friction", n))])
              for n in sizes}
    peaks = {}
    for n in sizes:
        rs = select(results, "walls_friction", n)
        m = stats(rs, "n_slip", n)["mean"]
        peaks[n] = (float(rs[0]["times"][int(np.nanargmax(m))]), float(np.nanmax(m)))
    claim("C13", "Accumulation at the walls is seen for all system sizes; results do not change much with size.",
          "4, S1", "final 6d/L: " + ", ".join(f"N = {n}: {finals[n]:.2f}" for n in sizes) + "; n_slip/N peak (time): "
          + ", ".join(f"{peaks[n][1]:.2f} ({peaks[n][0]:.2g} s)" for n in sizes),
          "final 6d/L < 0.9 for every N", all(v < 0.9 for v in finals.values()))

    s1 = (completed(main) or main)[0]
    vloc = []
    for ts in FIG6_TIMES:
        s = s1["snapshots"].get(ts, s1["snapshots"]["final"])
        f = velocity_field(s["positions"], s["velocities"], s1["size"], 10)
        vloc.append(float(np.nanmax(np.hypot(f["vx"], f["vy"]))) if np.any(f["count"]) else 0.0)
    vmax0 = np.mean([r["series"]["v_max"][0] for r in main])
    claim("C14", "Largest local velocities " + ", ".join(map(str, FIG6_PAPER)) + " m/s at "
          + ", ".join(map(str, FIG6_TIMES)) + " s (Fig. 6).", "6",
          f"largest sphere speed at t = 0: {vmax0:.3f} m/s (seed mean); largest 10 × 10-cell mean velocity "
          f"(seed {s1['seed']}): "
          + ", ".join(f"{v:.3g}" for v in vloc) + " m/s",
          "largest sphere speed at t = 0 within 20 % of 0.99 m/s (the start-energy choice); later values reported",
          abs(vmax0 - 0.99) <= 0.2 * 0.99)

    rs_min = stats(main, "n_roll")["mean"]
    t_rmin = float(t[int(np.nanargmin(np.where(t < 1.0, rs_min, np.inf)))])
    claim("C15", "Near 0.1 s the number of rolling spheres is minimal (almost all moving spheres slide).", "8",
          f"seed-mean n_roll minimal at t = {t_rmin:.3g} s", "within a factor 3 of 0.1 s", factor(t_rmin, 0.1) <= 3)

    const = {name: np.array([last(r, "d_all") for r in select(results, name)])
             for name in ("constant_elastic_walls", "constant_inelastic_walls")}
    collapses = {name: sum(r["reason"] == "collapse" for r in select(results, name, only_completed=False))
                 for name in const}
    claim("C16", "With constant restitution (α_p = 0.9, β_p = −0.85) and no friction the spheres tend to flow to "
          "the corners and walls, for elastic and inelastic walls.", "14, 15",
          "final 6d/L: " + ", ".join(f"{k.split('_')[1]} walls {v.mean():.3f} ± {v.std():.3f} "
                                     f"({collapses[k]} collapses)" for k, v in const.items())
          + f"; velocity-dependent restitution {d_nofric.mean():.3f}",
          "both below the velocity-dependent frictionless value",
          all(v.mean() < d_nofric.mean() for v in const.values()))

    ok2 = all(abs(r["closed_form"] - r["simulation"]) < 1e-9 for r in rows2)
    exact = all(abs(r["closed_form"] - r["exact"]) < 1e-12 for r in rows2 if np.isfinite(r["exact"]))
    printed = all(abs(round(r["closed_form"], 3) - r["paper"]) <= 0.0011 for r in rows2)
    claim("T2", "Table II (wall): ⟨ΔE/E⟩ for normal impact and the general case.", "Table II",
          "; ".join(f"{r['case']} ({r['alpha']:g}, {r['beta']:g}): {r['closed_form']:.4f} (paper {r['paper']})"
                    for r in rows2),
          "closed form = direct simulation (1e-9), = exact fractions (1e-12), = printed values to 3 decimals",
          ok2 and exact and printed)
    ok1 = all(abs(r["closed_form"] - r["simulation"]) < 1e-6 for r in rows1)
    match = sum(abs(r["closed_form"] - r["paper"]) <= 0.0015 for r in rows1 if r["case"] != "200-particle simulation")
    claim("T1a", "Table I (pairs), analytic rows: closed form (A7)–(A9) with c = (1+β)/(1+q) against the direct "
          "simulation with the engine's kernels.", "Table I",
          "max |closed form − simulation| = " + f"{max(abs(r['closed_form'] - r['simulation']) for r in rows1):.1e}"
          + f"; rows matching the printed value to 3 decimals: {match} of 6",
          "closed form = direct simulation within 1e-6 (the printed values are not expected to match: see text)", ok1)
    meas = [r for r in rows1 if r["case"] == "200-particle simulation"]
    claim("T1b", "Table I, '200-particle simulation' rows: 0.050 for (α, β) = (0, 1) and 0.231 for (1, −1).",
          "Table I", "; ".join(f"({r['alpha']:g}, {r['beta']:g}): {r['measured_in_run']:.3f} ± "
                               f"{r['measured_spread']:.3f} over {r['collisions']} pair collisions"
                               + (f" [{r['note']}]" if r.get("note") else "") for r in meas),
          "within 0.02 of the printed value", all(abs(r["measured_in_run"] - r["paper"]) <= 0.02 for r in meas))
    return out
