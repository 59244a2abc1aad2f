"""Every figure of the paper (PNG), and a few supplementary ones, from the runs of the reproduction.

Lines are seed means, bands the min–max over seeds; snapshots come from the lowest seed that ended
normally. SI units on every axis.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..analysis import seed_statistics, velocity_field
from ..analysis.speeds import MODELS
from ..analysis.structure import cluster_sizes
from .results import (completed, last, norm_energy, pooled_losses, rates, rest_vs_speed, select, slip_window,
                      speed_distributions, stack, stats)
from ..config import load_config
from .measures import CLUSTER_DELTA, periodic_structure
from .runs import FIELD_CELLS, FIG6_TIMES
from .scenarios import load_scenario

PAPER_REST = {500: 8.64, 1600: 2.79}  #: s, the paper's times to rest (Figs 3, 4)


def restitution_text(name) -> str:
    """The collision and wall rules of frictionless scenario ``name``, as its config states them."""
    cfg = load_config(load_scenario(name))
    rule, walls = cfg.collision, cfg.boundary
    if type(rule).__name__ == "VelocityDependentRestitution":
        pairs = "velocity-dependent restitution"
    else:
        pairs = f"α_p = {rule.alpha:g}, β_p = {rule.beta:g}"
    elastic = walls.alpha == 1.0 and walls.beta == -1.0
    return (f"{pairs}, " + ("elastic walls" if elastic else f"walls α_w = {walls.alpha:g}, β_w = {walls.beta:g}")
            + ", no substrate friction")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt



def _band(ax, rs, key, mask, label, per=None, norm=False, colour=None):
    """Plot the seed mean and min–max band of series ``key`` at the sampling times selected by ``mask``."""
    from ..analysis.plots import plot_band

    a = norm_energy(rs, key) if norm else stack(rs, key, per)
    plot_band(ax, rs[0]["times"][mask], seed_statistics(a[:, mask]), label, colour)



def _saver(out: Path, figures: dict):
    """save(fig, name, caption): write ``out/name.png`` and remember the caption."""

    def save(fig, name, caption):
        fig.savefig(out / f"{name}.png", dpi=110, bbox_inches="tight")
        _plt().close(fig)
        figures[name] = caption

    return save


def _size_distribution(sizes, bins):
    """Fraction of the spheres in clusters of sizes within each of the logarithmic ``bins`` (spheres)."""
    weights, _ = np.histogram(sizes, bins=bins, weights=sizes)
    return np.where(weights > 0, weights / sizes.sum(), np.nan)  # empty bins left out of the log plot


def _mean_range(ax, x, values, **style):
    """Seed means at ``x`` with bars from the least to the largest seed."""
    mean = np.array([np.mean(v) for v in values])
    spread = [mean - [np.min(v) for v in values], [np.max(v) for v in values] - mean]
    ax.errorbar(x, mean, yerr=spread, capsize=2, **style)


def _periodic_clustering(plt, plan, results, save) -> None:
    """figS2: the two measures of clustering in the periodic box, each raw (start and rest vs N) and at rest
    relative to the thermalised start of the same N; the dispersion index vs t; the cluster-size
    distribution at rest."""
    fig, axs = plt.subplots(2, 3, figsize=(13, 7.2))
    structure = periodic_structure(plan, results)
    ns = list(structure)
    bins = np.unique(np.round(np.geomspace(1, max(ns) + 1, 14)))
    for n in ns:
        rs = select(results, "periodic_friction", n)
        _band(axs[0, 0], rs, "dispersion", rs[0]["times"] > 0, f"N = {n}")
        sizes = np.concatenate([cluster_sizes(r["snapshots"]["final"]["positions"], r["snapshots"]["final"]["radius"],
                                              r["size"], True, CLUSTER_DELTA) for r in completed(rs)])
        axs[1, 2].loglog(np.sqrt(bins[1:] * bins[:-1]), _size_distribution(sizes, bins), "o:", ms=4, label=f"N = {n}")
    measures = ((0, 1, "dispersion index", axs[0, 1], axs[0, 2], ""),
                (2, 3, "mean cluster size Σs²/Σs", axs[1, 0], axs[1, 1], " (decides C11b)"))
    for start, rest, name, raw, rel, note in measures:
        for k, fmt, colour, label in ((start, "o--", "0.5", "start"), (rest, "s-", "tab:blue", "at rest")):
            _mean_range(raw, ns, [structure[n][k] for n in ns], fmt=fmt, color=colour, label=label)
        _mean_range(rel, ns, [structure[n][rest] / structure[n][start] for n in ns], fmt="s-", color="tab:red",
                    label="at rest / start" + note)
        raw.set(xlabel="N", ylabel=name, yscale="log" if start else "linear")
        rel.set(xlabel="N", ylabel=f"{name}: at rest / start", yscale="log")
    axs[0, 0].set(xscale="log", xlabel="t (s)", ylabel=f"dispersion index ({FIELD_CELLS} × {FIELD_CELLS} cells)")
    axs[1, 2].set(xlabel="cluster size s (spheres, logarithmic bins)",
                  ylabel="fraction of spheres in clusters of size s")
    for ax in axs.flat:
        ax.legend(fontsize=7, title="at rest, all seeds" if ax is axs[1, 2] else None, title_fontsize=7)
    fig.tight_layout()
    save(fig, "figS2_periodic_clustering", "Periodic box with friction, two measures of clustering. Top: "
         f"variance-to-mean ratio of the sphere counts in {FIELD_CELLS} × {FIELD_CELLS} cells (1 for a random "
         "placement) vs time, and vs N at the start and at rest. Bottom: clusters of spheres within "
         f"{1 + CLUSTER_DELTA:g} contact distances (freud): weight-average cluster size vs N, the same at rest "
         "relative to the start (the criterion of C11b), and the cluster-size distribution at rest. Start = the "
         "thermalised homogeneous state of the same N; seed means, bars from the least to the largest seed.")


def write_figures(plan, results, out: Path, log=print) -> dict:
    """Every figure of the paper (and a few supplementary ones); returns {name: caption}."""
    from ..analysis.plots import plot_band, plot_quiver, plot_snapshot

    plt = _plt()
    t0 = time.perf_counter()
    figs = {}
    save = _saver(out, figs)
    main = select(results, "walls_friction", 500)
    t = main[0]["times"]
    size = main[0]["size"]
    s1 = (completed(main) or main)[0]
    t_end = max(r["time"] for r in main)
    tmask = t <= 1.05 * t_end

    def snap_fig(r, key, name, caption, title, phases=True):
        """A snapshot figure; without a substrate the phases are mere labels and are not shown."""
        s = r["snapshots"][key]
        fig, ax = plt.subplots(figsize=(4.2, 4.2))
        plot_snapshot(ax, s["positions"], s["radius"], r["size"], s["phase"] if phases else None,
                      title.format(t=s["t"], n=r["n"]))
        save(fig, name, caption)

    snap_fig(s1, 0.0, "fig02", f"Particle positions at t = 0 after thermalisation (N = 500, seed {s1['seed']}).",
             "N = {n}, t = {t:.3g} s (after thermalisation)")
    snap_fig(s1, "final", "fig03", f"Particle positions once the run stops (N = 500, seed {s1['seed']}).",
             "N = {n}, at rest, t = {t:.3f} s")
    big = select(results, "walls_friction", plan.big)
    b1 = (completed(big) or big)[0]
    snap_fig(b1, "final", "fig04", f"Particle positions at rest, N = {plan.big} with walls (seed {b1['seed']}).",
             "N = {n}, at rest, t = {t:.3f} s")

    nofric = select(results, "no_friction")
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.4))
    _band(axs[0], main, "d_all", tmask, "friction (scenario 1)")
    tn = nofric[0]["times"]
    nm = tn <= t[tmask][-1]
    _band(axs[0], nofric, "d_all", nm, "no friction (scenario 3)")
    axs[0].axhline(1.0, color="k", lw=0.6, ls=":")
    axs[0].set(xlabel="t (s)", ylabel=r"$6\,d_{average}/L$", title="(a) mean distance to the nearest wall")
    axs[0].legend(fontsize=8)
    _band(axs[1], main, "var_all", tmask, "friction")
    axs[1].set(xlabel="t (s)", ylabel=r"$\langle (d-d_{average})^2\rangle / D^2$", title="(b) fluctuation")
    axs[1].legend(fontsize=8)
    save(fig, "fig05", "(a) 6 d_average/L and (b) its mean-square fluctuation / D² vs time, N = 500 "
          f"({len(main)} seeds; band min–max).")

    fig, axs = plt.subplots(3, 2, figsize=(8, 12))
    for row, ts in enumerate(FIG6_TIMES):
        s = s1["snapshots"].get(ts)
        if s is None:
            s = s1["snapshots"]["final"]
        plot_snapshot(axs[row, 0], s["positions"], s["radius"], size, s["phase"], f"t = {s['t']:.3g} s")
        plot_quiver(axs[row, 1], velocity_field(s["positions"], s["velocities"], size, FIELD_CELLS), size,
                    f"t = {s['t']:.3g} s")
    save(fig, "fig06", f"Positions (left) and coarse-grained velocity field on a {FIELD_CELLS} × {FIELD_CELLS} grid "
          f"(right) at {', '.join(f'{ts:g}' for ts in FIG6_TIMES)} s (seed {s1['seed']}).")

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for key, lab in (("T_all", "all (N)"), ("T_near", r"within $3d$ of a wall ($N_{3d}$)"),
                     ("T_away", r"away ($N-N_{3d}$)")):
        _band(ax, main, key, tmask, lab)
    ax.set(yscale="log", xlabel="t (s)", ylabel=r"$T_g=\langle|v-\langle v\rangle|^2\rangle$ (m²/s²)")
    ax.legend(fontsize=8)
    save(fig, "fig07", "Granular temperature of all spheres, of those within 3d of a wall and of the rest.")

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, logx in zip(axs, (False, True)):
        for key, lab in (("n_slip", r"$n_{slip}$"), ("n_roll", r"$n_{roll}$"), ("n_move", r"$n_{move}$")):
            m = tmask & (t > 0) if logx else tmask
            _band(ax, main, key, m, lab)
        ax.set(xlabel="t (s)", ylabel="number of spheres", xscale="log" if logx else "linear")
        ax.legend(fontsize=8)
    save(fig, "fig08", "Numbers of slipping, rolling and moving spheres (right: logarithmic time, the "
          "paper's inset).")

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    m = tmask & (t > 0)
    for key, lab in (("d_move", r"$n_{move}$"), ("d_slip", r"$n_{slip}$"), ("d_roll", r"$n_{roll}$")):
        _band(ax, main, key, m, lab)
    ax.set(xscale="log", xlabel="t (s)", ylabel=r"$6\,d_{average}/L$")
    ax.legend(fontsize=8)
    save(fig, "fig09", "6 d_average/L of the moving, slipping and rolling spheres.")

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    win = slip_window(main)
    for ax, zoom in zip(axs, (False, True)):
        m = (t <= win[1] * 1.5) & (t > 0) if zoom else tmask
        for key, lab in (("E_tr", "translational"), ("E_rot", "rotational"), ("E_tot", "total")):
            _band(ax, main, key, m, lab, norm=True)
        ax.set(xlabel="t (s)", ylabel=r"$E/E(0)$", xscale="log" if zoom else "linear",
               yscale="linear" if zoom else "log")
        if zoom:
            ax.axvspan(*win, color="0.9", zorder=0, label=r"$n_{slip}>n_{roll}$")
        ax.legend(fontsize=8)
    save(fig, "fig10", "Normalised translational, rotational and total kinetic energy (right: the window "
          "n_slip > n_roll, shaded).")

    rate_t, rate = rates(main)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    plot_band(ax, rate_t, seed_statistics(rate), r"$-d\langle e\rangle/dt$")
    ax.set(xscale="log", yscale="log", xlabel="t (s)", ylabel=r"$-d\langle e\rangle/dt$ (m²/s³)")
    ax2 = ax.twinx()
    ax2.plot(t[m], stats(main, "n_slip")["mean"][m], color="tab:red", lw=0.8, label=r"$n_{slip}$")
    ax2.set_ylabel(r"$n_{slip}$", color="tab:red")
    ax.legend(loc="lower left", fontsize=8)
    save(fig, "fig11", "Rate of decrease of the mean kinetic energy per unit mass, ⟨e⟩ = E/(N m) (m²/s²), "
          "with n_slip (red, right axis).")

    for name, fig_name in (("no_friction", "fig12"), ("constant_elastic_walls", "fig14"),
                           ("constant_inelastic_walls", "fig15")):
        what = restitution_text(name)
        r = select(results, name)[0]
        e = r["series"]["E_tot"]
        ratio = e[np.isfinite(e)][-1] / e[0]
        end = "collapse" if r["reason"] == "collapse" else "stop"
        snap_fig(r, "final", fig_name, f"Final positions, {what} (seed {r['seed']}).",
                 "N = {n}, " + f"{end} at t = " + "{t:.4g} s" + f", E/E0 = {ratio:.2g}", phases=False)

    fig, axs = plt.subplots(1, 3, figsize=(14, 3.6))
    for name, lab in (("no_friction", "velocity-dependent, inelastic walls"),
                      ("constant_elastic_walls", "constant, elastic walls"),
                      ("constant_inelastic_walls", "constant, inelastic walls")):
        rs = select(results, name)
        tt = rs[0]["times"]
        mm = tt > 0
        _band(axs[0], rs, "d_all", mm, lab)
        _band(axs[1], rs, "var_all", mm, lab)
        _band(axs[2], rs, "E_tot", mm, lab, norm=True)
    axs[0].set(xscale="log", xlabel="t (s)", ylabel=r"$6\,d_{average}/L$", title="(a)")
    axs[1].set(xscale="log", xlabel="t (s)", ylabel=r"$\langle (d-d_{average})^2\rangle / D^2$", title="(b)")
    axs[2].set(xscale="log", yscale="log", xlabel="t (s)", ylabel=r"$E/E(0)$", title="energy")
    for ax in axs:
        ax.legend(fontsize=7)
    save(fig, "fig13", "Without substrate friction: (a) 6 d_average/L, (b) its fluctuation, and E/E0, for "
          "velocity-dependent restitution (Fig. 13) and for constant restitution (Figs 14, 15).")

    per = select(results, "periodic_friction", plan.big)
    p1 = (completed(per) or per)[0]
    snap_fig(p1, 0.0, "fig16", f"Positions, periodic box, N = {plan.big}, t = 0 (seed {p1['seed']}).",
             "periodic, N = {n}, t = {t:.3g} s")
    snap_fig(p1, "final", "fig17", f"Positions at rest, periodic box, N = {plan.big} (seed {p1['seed']}).",
             "periodic, N = {n}, at rest, t = {t:.3f} s")
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    tp = per[0]["times"]
    t_endp = max(r["time"] for r in per + big)
    mp_ = (tp <= 1.05 * t_endp) & (tp > 0)
    for rs, ls, lab in ((per, "-", "periodic"), (big, "--", "walls")):
        for key, col in (("n_slip", "tab:red"), ("n_roll", "tab:blue"), ("n_move", "k")):
            st = stats(rs, key)
            axs[0].plot(tp[mp_], st["mean"][mp_], ls, color=col, label=f"{key[2:]} ({lab})", lw=1)
            axs[0].fill_between(tp[mp_], st["min"][mp_], st["max"][mp_], color=col, alpha=0.15, lw=0)
        _band(axs[1], rs, "E_tot", mp_, lab, norm=True)
    axs[0].set(xscale="log", xlabel="t (s)", ylabel="number of spheres")
    axs[1].set(xscale="log", yscale="log", xlabel="t (s)", ylabel=r"$E/E(0)$")
    axs[0].legend(fontsize=7, ncol=2)
    axs[1].legend(fontsize=8)
    save(fig, "fig18", f"Slipping, rolling and moving spheres and E/E0, N = {plan.big}: periodic box (solid) "
          "and walls (dashed).")

    dist = speed_distributions(main)
    fig, axs = plt.subplots(1, len(dist), figsize=(3.6 * len(dist), 3.4))
    for ax, (ts, d) in zip(axs, dist.items()):
        h = d["hist"]
        ax.errorbar(h["v"], h["p"], yerr=h["err"], fmt="o", ms=3, color="k", label=f"{d['count']} speeds")
        vv = np.linspace(h["v"][0] * 0.5, h["v"][-1] * 1.05, 200)
        for model, fit in d["fits"].items():
            if np.all(np.isfinite(list(fit.params.values()))):
                tail = model == "power_law"
                x = vv[vv >= h["v"][int(np.argmax(h["p"]))]] if tail else vv
                ax.plot(x, MODELS[model][0](x, *fit.params.values()), lw=1,
                        label=f"{model.replace('_', ' ')}{' (tail)' if tail else ''} χ²/dof={fit.chi2_red:.2g}")
        ax.set(xlabel="v = |v − v_cm| (m/s)", ylabel="P(v) (s/m)", title=f"t = {ts:g} s, KS p(MB) = {d['ks_p']:.2g}")
        ax.legend(fontsize=6)
    save(fig, "fig19", "Fluctuation-speed distributions of the moving spheres (all seeds pooled) with the "
          "four fitted forms; (a) t = 0, (b) t = 2.269 s are the paper's panels.")

    # supplementary
    fig, axs = plt.subplots(1, 3, figsize=(14, 3.6))
    for n in sorted(set(plan.sizes) | {plan.big}):
        rs = select(results, "walls_friction", n)
        tt = rs[0]["times"]
        mm = tt > 0
        _band(axs[0], rs, "d_all", mm, f"N = {n}")
        _band(axs[1], rs, "E_tot", mm, f"N = {n}", norm=True)
        _band(axs[2], rs, "n_slip", mm, f"N = {n}", per=n)
    axs[0].set(xscale="log", xlabel="t (s)", ylabel=r"$6\,d_{average}/L$")
    axs[1].set(xscale="log", yscale="log", xlabel="t (s)", ylabel=r"$E/E(0)$")
    axs[2].set(xscale="log", xlabel="t (s)", ylabel=r"$n_{slip}/N$")
    for ax in axs:
        ax.legend(fontsize=7)
    save(fig, "figS1_sizes", "System sizes with walls and friction: 6 d_average/L, E/E0 and n_slip/N.")

    _periodic_clustering(plt, plan, results, save)

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    pooled = pooled_losses(select(results, "walls_friction", 500, only_completed=False))
    for k, lab in ((0, "pair"), (1, "wall")):
        sel = (pooled["kind"] == k) & (pooled["e_after"] > 0) & pooled["binary"]
        axs[0].hist(pooled["slip_loss"][sel] / pooled["e_after"][sel], bins=40, range=(0, 1), density=True,
                    histtype="step", label=f"{lab} ({sel.sum()} collisions)")
        axs[1].hist(1 - (pooled["e_after"][sel] - pooled["slip_loss"][sel]) / pooled["e_before"][sel], bins=40,
                    range=(0, 1), density=True, histtype="step", label=lab)
    axs[0].set(xlabel="slip loss / E after collision", ylabel="density", title="slip phase only")
    axs[1].set(xlabel="(collision + slip loss) / E before collision", ylabel="density", title="collision + slip")
    for ax in axs:
        ax.legend(fontsize=8)
    save(fig, "figS3_collision_losses", "Per-collision energy losses measured in scenario 1 (all seeds), by "
          "collision kind.")

    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    for n in (500, plan.big):
        speeds, tr = rest_vs_speed(results, n)
        ax.errorbar(speeds, [np.mean(x) for x in tr], yerr=[np.std(x) for x in tr], fmt="o-", label=f"N = {n}")
        if n in PAPER_REST:
            ax.axhline(PAPER_REST[n], ls=":", color=ax.lines[-1].get_color(), label=f"paper, N = {n}")
        force = [r["time"] for r in completed(select(results, "rolling_law_force", n, only_completed=False))]
        if force:
            speed0 = load_scenario("walls_friction")["particles"]["initial"]["max_speed"]
            ax.errorbar([speed0], [np.mean(force)], yerr=[np.std(force)], fmt="s", mfc="none",
                        label=f"N = {n}, rolling deceleration (5/7) μ_r g")
    ax.set(xlabel="start speed scale: longest arrow of the field at t = 0 (m/s)", ylabel="time to rest (s)",
           xscale="log", ylim=(0, None))
    ax.legend(fontsize=7)
    save(fig, "figS4_rest_time", "Time to rest vs start energy (walls, friction), with the paper's values.")
    log(f"[reproduce] figures: {len(figs)} in {time.perf_counter() - t0:.1f} s wall")
    return figs



#: what the paper says of each figure (shown beside ours in the report)
PAPER_SAYS = {
    "fig02": "particles randomly distributed at t = 0 after thermalisation.",
    "fig03": "at t = 8.64 s, at rest, accumulated near the corners and walls, a few away from them.",
    "fig04": "1600 spheres at rest at 2.79 s, accumulated at the walls.",
    "fig05": "6 d_average/L oscillates initially, then decreases steadily and approaches a plateau well below 1 "
             "(from ~2.5 s); no distinct flow direction until t ~ 1 s.",
    "fig06": "homogeneous at 0 s, flow to the walls from ~0.6 s; longest arrows 0.99, 0.082, 0.02 m/s at 0, "
             "1.18, 2.56 s.",
    "fig07": "T_g near the walls fluctuates strongly early (~0.05–0.06 s, few spheres) and falls below the rest "
             "once the flow to the walls dominates.",
    "fig08": "almost all roll up to ~1e-3 s; near 1e-1 s n_roll is minimal; later almost all moving spheres roll.",
    "fig09": "the slipping spheres are on average the closest to the walls; for 0.05–0.3 s d(slip) follows "
             "d(move), later d(roll) does.",
    "fig10": "the curves coincide except for 0 ≤ t ≤ 0.29 s (n_slip > n_roll), most visibly at t ≈ 0.06 s.",
    "fig11": "the maximum of −dE/dt coincides with the maximum of n_slip.",
    "fig12": "without substrate friction (velocity-dependent restitution) no clustering at the walls "
             "(E/E0 < 1e-10).",
    "fig13": "d_average nearly invariant, very low fluctuations: a pseudo-kinetic gas bound by four walls.",
    "fig14": "constant α_p = 0.9, β_p = −0.85, elastic walls: tendency to flow to the corners and walls.",
    "fig15": "the same with inelastic walls α_w = 0.9, β_w = −0.85.",
    "fig16": "1600 spheres without walls at 0 s.",
    "fig17": "1600 spheres without walls at rest at 3.49 s: clustering, more pronounced with increasing N.",
    "fig18": "without walls the average kinetic energy and the phase counts do not change substantially.",
    "fig19": "MB for t ≤ 0.06 s, A3 v exp[−A0(v − A1)²] for t ≥ 0.07 s, finally A0 v exp(−A3 v) or "
    "A0 v^α; "
             "at t ≥ 2.2 s the statistics do not distinguish exponential and power law.",
}
