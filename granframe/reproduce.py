"""Reproduce the paper: every figure, both tables, each claim checked by a number.

``main(out, quick=False)`` runs the scenarios of ``examples/paper/*.toml`` for several seeds (and
system sizes), writes the figures (PNG), Tables I and II (Markdown and CSV), ``claims.csv`` and
``report.md`` into ``out``, and prints how long each part took. ``quick=True`` runs a reduced
version (2 seeds, smaller systems, shorter thermalisation) for CI. Command line:
``granframe reproduce --out DIR [--quick]`` or ``python -m granframe.reproduce --out DIR [--quick]``.

All quantities are SI (m, s, kg, J). Spread bands are min–max over seeds, lines the seed mean.
"""

from __future__ import annotations

import csv
import multiprocessing as mp
import os
import subprocess
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import attrs
import numpy as np

from . import appendix as A
from .core import layout as L
from .analysis import (
    Recorder,
    dissipation_rate,
    fit_speed_distribution,
    fluctuation_speeds,
    maxwell_boltzmann_test,
    sampling_times,
    seed_statistics,
    speed_histogram,
    velocity_field,
)
from .analysis.speeds import MODELS
from .config import load_config, parse_toml, with_overrides
from .core.errors import InelasticCollapseError
from .initial import paper_initial_state

CONFIG_DIR = Path(__file__).resolve().parents[1] / "examples" / "paper"
FIG6_TIMES = (0.0, 1.18, 2.56)  #: s, the paper's Fig. 6
FIG6_PAPER = (0.99, 0.082, 0.02)  #: m/s, largest local velocity printed in Fig. 6
SPEED_TIMES = (0.0, 0.06, 0.3, 1.18, 2.269)  #: s, P(v) evaluation times (Fig. 19 uses 0 and 2.269 s)
PAPER_REST = {500: 8.64, 1600: 2.79}  #: s, the paper's times to rest (Figs 3, 4)


@attrs.frozen
class Plan:
    """What to run. Sizes in spheres, times in s."""

    seeds: tuple = (1, 2, 3, 4, 5)
    sizes: tuple = (50, 100, 200, 500, 1000, 1600)
    periodic_sizes: tuple = (200, 500, 1000, 1600)
    big: int = 1600  #: N of Fig. 4 and of the periodic box (Figs 16–18)
    rms_sweep: tuple = (0.2, 0.4, 0.8, 1.6)  #: m/s, start energies for the time-to-rest study
    collisions_per_particle: float | None = None  #: None: as in the config files (1000)
    t_sample: float = 10.0  #: sampling window of the friction runs
    t_stop: float | None = None  #: None: the configs' stopping time (1e4 s) for the frictionless runs
    nodes: int = 48  #: Gauss–Legendre nodes per dimension of the Appendix simulation
    measure_events: int = 300_000  #: event budget of a run stepped event by event (per-collision losses)


FULL = Plan()
QUICK = Plan(seeds=(1, 2), sizes=(50, 200, 500), periodic_sizes=(200, 500), big=1000, rms_sweep=(0.2, 0.8),
             collisions_per_particle=200, t_sample=8.0, t_stop=100.0, measure_events=50_000)


# ----------------------------------------------------------------------------- configs


def load_scenario(name) -> dict:
    """The TOML data of ``examples/paper/<name>.toml`` (validated by :func:`granframe.config.load_config`)."""
    path = CONFIG_DIR / f"{name}.toml"
    if not path.exists():
        raise FileNotFoundError(f"scenario config {path} not found (granframe.reproduce needs the repository's "
                                "examples/paper directory)")
    data = parse_toml(path.read_text(encoding="utf-8"), str(path))
    load_config(data)
    return data


def override(data, *, seed=None, n=None, collisions_per_particle=None, rms_speed=None, until=None) -> dict:
    """A copy of config data with the given entries replaced (None: keep)."""
    keys = {"seed": seed, "particles.n": n, "particles.initial.collisions_per_particle": collisions_per_particle,
            "particles.initial.rms_speed": rms_speed, "run.until": until}
    return with_overrides(data, {k: v for k, v in keys.items() if v is not None})


def _initial_key(data) -> tuple:
    """Everything the thermalised start depends on except the speed scale (elastic dynamics scale)."""
    cfg = load_config(data)
    p = cfg.particles
    return (p.n, cfg.seed, cfg.boundary.periodic, tuple(cfg.boundary.size), p.diameter, p.particle_mass,
            p.initial.collisions_per_particle)


def _thermalise(data):
    """The paper's thermalised start for config ``data`` at rms speed 1 m/s (scaled later), and the CPU time."""
    t0 = time.process_time()
    cfg = load_config(data)
    p = cfg.particles
    if p.initial.kind != "paper":
        raise ValueError(f"particles.initial.kind = {p.initial.kind!r} is not supported here: use 'paper'")
    state = paper_initial_state(n=p.n, seed=cfg.seed, size=tuple(cfg.boundary.size), diameter=p.diameter,
                                rms_speed=1.0, collisions_per_particle=p.initial.collisions_per_particle,
                                periodic=cfg.boundary.periodic, mass=p.particle_mass)
    return _initial_key(data), state, time.process_time() - t0


def _scaled(state, rms_speed):
    """Elastic frictionless thermalisation is scale-free: thermalising at λ times the speed gives, in
    exact arithmetic, the same configuration with velocities and spins multiplied by λ. So each start is
    thermalised once at 1 m/s and scaled to the rms speed of the config (one start serves every energy)."""
    out = state.copy()
    out.table[:, L.VX : L.WY + 1] *= rms_speed
    return out


# ----------------------------------------------------------------------------- one run


def _run(task):
    """Run one (scenario, size, seed): record the observables; optionally measure every collision."""
    t0 = time.process_time()
    cfg, state = load_config(task["cfg"]), task["state"]
    sim = cfg.build_simulation(state)
    size = tuple(cfg.boundary.size)
    rec = Recorder(size, cfg.particles.diameter, snapshot_times=task["snapshots"])
    times = task["times"]
    sim.add_observer(rec, times=times)
    until, until_rest = cfg.run.until, cfg.run.until_rest
    collapse = None
    losses = None
    try:
        if task.get("measure"):
            losses = A.measure_collision_losses(sim, until=until, until_rest=until_rest,
                                                max_events=task["measure_events"])
            reason = sim.stop_reason or "until"
            if losses["stop"].startswith("inelastic collapse"):
                collapse = sim.time
                reason = "collapse"
            elif losses["stop"] == "max_events":  # budget spent: finish the run without measuring
                reason = sim.run(until=until, until_rest=until_rest)
        else:
            reason = sim.run(until=until, until_rest=until_rest)
    except InelasticCollapseError as exc:
        collapse, reason = exc.time, "collapse"
    final = sim.state
    if reason in ("all_rest", "energy"):
        rec.pad(times, final)
    series = rec.series()
    full = {}
    for key, val in series.items():  # align on the common grid (NaN after a collapse)
        arr = np.full(len(times), np.nan)
        arr[: val.size] = val[: len(times)]
        full[key] = arr
    snaps = dict(rec.snapshots)
    snaps["final"] = {"t": sim.time, "positions": final.positions.copy(), "velocities": final.velocities.copy(),
                      "mass": final.mass.copy(), "radius": final.radius.copy(), "phase": final.phase.copy()}
    return {"name": task["name"], "n": cfg.particles.n, "seed": cfg.seed, "tag": task.get("tag"),
            "series": full, "snapshots": snaps, "time": sim.time, "reason": reason, "collapse": collapse,
            "ledger": sim.ledger, "counts": sim.event_counts, "losses": losses, "cpu": time.process_time() - t0,
            "e0": sim.initial_energy, "mass": float(final.mass[0]), "size": size, "times": times}


# ----------------------------------------------------------------------------- the plan


def _tasks(plan: Plan):
    """(name, tag, cfg, measure, times, snapshots) for every run of the reproduction."""
    cpp = plan.collisions_per_particle
    base = {name: load_scenario(name) for name in (
        "walls_friction", "no_friction", "constant_elastic_walls", "constant_inelastic_walls",
        "periodic_friction", "table1_constant_0_1", "table1_constant_1_m1")}
    friction_times = np.unique(np.concatenate((sampling_times(plan.t_sample, n_log=150, n_lin=200),
                                               FIG6_TIMES, SPEED_TIMES)))
    snaps = tuple(sorted(set(FIG6_TIMES + SPEED_TIMES)))
    out = []
    for seed in plan.seeds:
        for n in sorted(set(plan.sizes) | {500, plan.big}):
            cfg = override(base["walls_friction"], seed=seed, n=n, collisions_per_particle=cpp)
            out.append(("walls_friction", n, cfg, n == 500, friction_times, snaps))
        for name in ("no_friction", "constant_elastic_walls", "constant_inelastic_walls"):
            cfg = override(base[name], seed=seed, collisions_per_particle=cpp, until=plan.t_stop)
            t_end = cfg["run"]["until"]
            times = np.unique(np.concatenate((sampling_times(t_end, n_log=200, n_lin=100), FIG6_TIMES)))
            out.append((name, 500, cfg, False, times, ()))
        for n in sorted(set(plan.periodic_sizes) | {plan.big}):
            cfg = override(base["periodic_friction"], seed=seed, n=n, collisions_per_particle=cpp)
            out.append(("periodic_friction", n, cfg, False, friction_times, (0.0,)))
        for name in ("table1_constant_0_1", "table1_constant_1_m1"):
            cfg = override(base[name], seed=seed, collisions_per_particle=cpp)
            out.append((name, 200, cfg, True, friction_times[:2], ()))
        for n in (500, plan.big):
            cfg = with_overrides(override(base["walls_friction"], seed=seed, n=n, collisions_per_particle=cpp),
                                 {"substrate.rolling_law": "force"})
            out.append(("rolling_law_force", n, cfg, False, friction_times[:2], ()))
            for rms in plan.rms_sweep:
                if rms == base["walls_friction"]["particles"]["initial"]["rms_speed"]:
                    continue  # the main runs
                cfg = override(base["walls_friction"], seed=seed, n=n, collisions_per_particle=cpp, rms_speed=rms)
                out.append(("rms_sweep", (n, rms), cfg, False, friction_times[:2], ()))
    return out


def _warm_up(tasks) -> int:
    """Compile (or load from the cache) the event loop of every physics combination in this process,
    so that forked workers inherit it instead of each compiling it again. Returns the count."""
    from .initial import lattice_state
    from .physics.boundary import Periodic, Walls
    from .physics.collision import ConstantRestitution
    from .physics.substrate import NoSubstrate
    from .simulation import Simulation

    combos = {}
    for _, _, data, *_ in tasks:
        cfg = load_config(data)
        key = (type(cfg.collision), type(cfg.substrate), type(cfg.boundary), type(cfg.boundary.wall_rule))
        combos.setdefault(key, cfg)
        box = Periodic(cfg.boundary.size) if cfg.boundary.periodic else Walls(cfg.boundary.size)
        combos.setdefault(("thermalise", cfg.boundary.periodic), (ConstantRestitution(1.0, -1.0), NoSubstrate(), box))
    for value in combos.values():
        parts = value if isinstance(value, tuple) else (value.collision, value.substrate, value.boundary)
        sim = Simulation(lattice_state(9, seed=0), *parts)
        sim.run(max_events=20)
    return len(combos)


def _pool(processes):
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context("spawn")
    return ProcessPoolExecutor(max_workers=processes, mp_context=ctx)


def run_all(plan: Plan, processes: int = 2, log=print):
    """Thermalise every start once, run every task; returns (results, timings)."""
    tasks = _tasks(plan)
    timings = {}
    w0 = time.perf_counter()
    starts = {}
    for _, _, cfg, *_ in tasks:
        starts.setdefault(_initial_key(cfg), cfg)
    order = sorted(starts.values(), key=lambda c: -c["particles"]["n"])
    count = _warm_up(tasks)
    timings["compile"] = (time.perf_counter() - w0, time.perf_counter() - w0, count)
    log(f"[reproduce] event loops of {count} physics combinations compiled or loaded: {time.perf_counter() - w0:.1f} s")
    w0 = time.perf_counter()
    with _pool(processes) as pool:
        states = {}
        cpu = 0.0
        for key, state, t in pool.map(_thermalise, order):
            states[key] = state
            cpu += t
        timings["thermalisation"] = (cpu, time.perf_counter() - w0, len(order))
        log(f"[reproduce] thermalisation: {len(order)} starts, {cpu:.1f} s CPU, {time.perf_counter() - w0:.1f} s wall")
        jobs = []
        for name, tag, cfg, measure, times, snaps in tasks:
            state = _scaled(states[_initial_key(cfg)], cfg["particles"]["initial"]["rms_speed"])
            jobs.append({"name": name, "tag": tag, "cfg": cfg, "state": state, "measure": measure,
                         "measure_events": plan.measure_events,
                         "times": np.asarray(times), "snapshots": snaps})
        jobs.sort(key=lambda j: -(j["cfg"]["particles"]["n"] * (20 if j["measure"] else 1)))
        w1 = time.perf_counter()
        results = list(pool.map(_run, jobs))
    for name in dict.fromkeys(r["name"] for r in results):
        rs = [r for r in results if r["name"] == name]
        cpu = sum(r["cpu"] for r in rs)
        timings[name] = (cpu, max(r["cpu"] for r in rs), len(rs))
        log(f"[reproduce] {name}: {len(rs)} runs, {cpu:.1f} s CPU (longest run {max(r['cpu'] for r in rs):.2f} s)")
    timings["runs_wall"] = time.perf_counter() - w1
    log(f"[reproduce] all runs: {timings['runs_wall']:.1f} s wall")
    return results, timings


# ----------------------------------------------------------------------------- aggregation


def _select(results, name, tag=None, completed=True):
    """Runs of scenario ``name`` (and ``tag``) by seed; with ``completed`` only those that did not end in an
    inelastic collapse, unless all did."""
    rs = sorted((r for r in results if r["name"] == name and (tag is None or r["tag"] == tag)),
                key=lambda r: r["seed"])
    return (_completed(rs) or rs) if completed else rs


def _stack(rs, key, per=None):
    a = np.array([r["series"][key] for r in rs])
    return a if per is None else a / per


def _stats(rs, key, per=None):
    return seed_statistics(_stack(rs, key, per))


def _band(ax, rs, key, mask, label, per=None, norm=False, colour=None):
    """Plot the seed mean and min–max band of series ``key`` at the sampling times selected by ``mask``."""
    from .analysis.plots import plot_band

    a = _norm_energy(rs, key) if norm else _stack(rs, key, per)
    plot_band(ax, rs[0]["times"][mask], seed_statistics(a[:, mask]), label, colour)


def _norm_energy(rs, key):
    a = _stack(rs, key)
    return a / a[:, :1]


def _completed(rs):
    """The runs that ended normally (not in an inelastic collapse)."""
    return [r for r in rs if r["reason"] != "collapse"]


def _last(r, key) -> float:
    """Last finite value of series ``key`` of run ``r`` (NaN if none)."""
    v = r["series"][key]
    v = v[np.isfinite(v)]
    return float(v[-1]) if v.size else float("nan")


def _collapse_note(rs, label="") -> str:
    k = len(rs) - len(_completed(rs))
    what = f"{label}: " if label else ""
    return f" [{what}{k} of {len(rs)} seeds ended in an inelastic collapse and are excluded]" if k else ""


def _first_cross(t, y, level):
    """First time at which y ≤ level (NaN if never)."""
    k = np.flatnonzero(y <= level)
    return float(t[k[0]]) if k.size else float("nan")


def _factor(a, b):
    return float(max(a, b) / min(a, b)) if a > 0 and b > 0 else float("inf")


# ----------------------------------------------------------------------------- tables


def tables(plan: Plan, results, out: Path, log=print):
    """Tables I and II: paper value, closed form, direct simulation, measured in a run (md + csv)."""
    t0 = time.perf_counter()
    rows1 = []
    for (case, al, be), paper in A.PAPER_TABLE_I.items():
        rows1.append({"case": case, "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("pair", case, al, be),
                      "closed_form_printed_c": A.slip_loss_average("pair", case, al, be, printed_c=True),
                      "simulation": A.slip_loss_average("pair", case, al, be, method="simulation", nodes=plan.nodes),
                      "measured_in_run": float("nan"), "measured_spread": float("nan"), "collisions": 0})
    for (al, be), paper in A.PAPER_TABLE_I_SIMULATION.items():
        name = "table1_constant_0_1" if al == 0.0 else "table1_constant_1_m1"
        vals, count, merged, notes = [], 0, 0, []
        for r in _select(results, name, completed=False):
            loss = r["losses"]
            pair = (loss["kind"] == 0) & (loss["e_after"] > 0) & loss["binary"]
            merged += int(np.count_nonzero((loss["kind"] == 0) & ~loss["binary"]))
            if pair.any():
                vals.append(float(np.mean(loss["slip_loss"][pair] / loss["e_after"][pair])))
            count += int(pair.sum())
            if r["reason"] == "collapse":
                notes.append(f"seed {r['seed']} collapsed at {r['collapse']:.3g} s")
            elif loss["stop"] == "max_events":
                notes.append(f"seed {r['seed']} measured up to t = {r['time']:.3g} s (event budget)")
        if merged:
            notes.insert(0, f"{merged} pair events in sustained or multi-body contacts excluded")
        rows1.append({"case": "200-particle simulation", "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("pair", "general", al, be),
                      "closed_form_printed_c": A.slip_loss_average("pair", "general", al, be, printed_c=True),
                      "simulation": A.slip_loss_average("pair", "general", al, be, method="simulation",
                                                        nodes=plan.nodes),
                      "measured_in_run": float(np.mean(vals)) if vals else float("nan"),
                      "measured_spread": float(np.std(vals)) if vals else float("nan"),
                      "collisions": count, "note": "; ".join(notes)})
    rows2 = []
    for (case, al, be), paper in A.PAPER_TABLE_II.items():
        rows2.append({"case": case, "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("wall", case, al, be),
                      "simulation": A.slip_loss_average("wall", case, al, be, method="simulation", nodes=plan.nodes)})
    exact2 = {("normal", 0.0, 0.0): 5 / 7, ("normal", 1.0, -1.0): 40 / 49, ("normal", 1.0, 1.0): 7840 / 90209,
              ("general", 1.0, -1.0): 20 / 49}
    for r in rows2:
        r["exact"] = exact2.get((r["case"], r["alpha"], r["beta"]), float("nan"))
    _write_table(out / "table1", rows1, ["case", "alpha", "beta", "paper", "closed_form", "closed_form_printed_c",
                                         "simulation", "measured_in_run", "measured_spread", "collisions", "note"])
    _write_table(out / "table2", rows2, ["case", "alpha", "beta", "paper", "exact", "closed_form", "simulation"])
    log(f"[reproduce] Tables I and II: {time.perf_counter() - t0:.1f} s wall")
    return rows1, rows2


def _fmt(v, digits=4):
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(v)
    return "—" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def _write_table(stem: Path, rows, cols):
    with open(stem.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if isinstance(r.get(c), float) and not np.isfinite(r[c]) else r.get(c, "") for c in cols])
    with open(stem.with_suffix(".md"), "w") as fh:
        fh.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        for r in rows:
            fh.write("| " + " | ".join(f"{r[c]:g}" if c in ("alpha", "beta") else _fmt(r.get(c, "")) for c in cols)
                     + " |\n")


# ----------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _saver(out: Path, figures: dict):
    """save(fig, name, caption): write ``out/name.png`` and remember the caption."""

    def save(fig, name, caption):
        fig.savefig(out / f"{name}.png", dpi=110, bbox_inches="tight")
        _plt().close(fig)
        figures[name] = caption

    return save


def figures(plan: Plan, results, out: Path, log=print) -> dict:
    """Every figure of the paper (and a few supplementary ones); returns {name: caption}."""
    from .analysis.plots import plot_band, plot_quiver, plot_snapshot  # noqa: F401

    plt = _plt()
    t0 = time.perf_counter()
    figs = {}
    save = _saver(out, figs)
    main = _select(results, "walls_friction", 500)
    t = main[0]["times"]
    size = main[0]["size"]
    s1 = (_completed(main) or main)[0]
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
    big = _select(results, "walls_friction", plan.big)
    b1 = (_completed(big) or big)[0]
    snap_fig(b1, "final", "fig04", f"Particle positions at rest, N = {plan.big} with walls (seed {b1['seed']}).",
             "N = {n}, at rest, t = {t:.3f} s")

    nofric = _select(results, "no_friction")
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
        plot_quiver(axs[row, 1], velocity_field(s["positions"], s["velocities"], size, 10), size,
                    f"t = {s['t']:.3g} s")
    save(fig, "fig06", "Positions (left) and coarse-grained velocity field on a 10 × 10 grid (right) at "
          f"0, 1.18 and 2.56 s (seed {s1['seed']}).")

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
    win = _slip_window(main)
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

    rate_t, rate = _rates(main)
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    plot_band(ax, rate_t, seed_statistics(rate), r"$-d\langle e\rangle/dt$")
    ax.set(xscale="log", yscale="log", xlabel="t (s)", ylabel=r"$-d\langle e\rangle/dt$ (m²/s³)")
    ax2 = ax.twinx()
    ax2.plot(t[m], _stats(main, "n_slip")["mean"][m], color="tab:red", lw=0.8, label=r"$n_{slip}$")
    ax2.set_ylabel(r"$n_{slip}$", color="tab:red")
    ax.legend(loc="lower left", fontsize=8)
    save(fig, "fig11", "Rate of decrease of the mean kinetic energy per unit mass, ⟨e⟩ = E/(N m) (m²/s²), "
          "with n_slip (red, right axis).")

    for name, fig_name, what in (("no_friction", "fig12", "no substrate friction, velocity-dependent restitution"),
                                 ("constant_elastic_walls", "fig14", "α_p = 0.9, β_p = −0.85, elastic walls, "
                                  "no friction"),
                                 ("constant_inelastic_walls", "fig15", "α_p = 0.9, β_p = −0.85, inelastic walls "
                                  "α_w = 0.9, β_w = −0.85, no friction")):
        r = _select(results, name)[0]
        e = r["series"]["E_tot"]
        last = e[np.isfinite(e)][-1] / e[0]
        end = "collapse" if r["reason"] == "collapse" else "stop"
        snap_fig(r, "final", fig_name, f"Final positions, {what} (seed 1).",
                 "N = {n}, " + f"{end} at t = " + "{t:.4g} s" + f", E/E0 = {last:.2g}", phases=False)

    fig, axs = plt.subplots(1, 3, figsize=(14, 3.6))
    for name, lab in (("no_friction", "velocity-dependent, inelastic walls"),
                      ("constant_elastic_walls", "constant, elastic walls"),
                      ("constant_inelastic_walls", "constant, inelastic walls")):
        rs = _select(results, name)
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

    per = _select(results, "periodic_friction", plan.big)
    p1 = (_completed(per) or per)[0]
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
            st = _stats(rs, key)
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
        rs = _select(results, "walls_friction", n)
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

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    ns = sorted(set(plan.periodic_sizes) | {plan.big})
    finals = []
    for n in ns:
        rs = _select(results, "periodic_friction", n)
        tt = rs[0]["times"]
        mm = tt > 0
        _band(axs[0], rs, "dispersion", mm, f"N = {n}")
        finals.append([_last(r, "dispersion") for r in _completed(rs)])
    axs[0].set(xscale="log", xlabel="t (s)", ylabel="dispersion index (10 × 10 cells)")
    axs[0].legend(fontsize=8)
    axs[1].errorbar(ns, [np.mean(f) for f in finals], yerr=[np.std(f) for f in finals], fmt="o-")
    axs[1].set(xlabel="N", ylabel="dispersion index at rest")
    save(fig, "figS2_periodic_clustering", "Periodic box with friction: variance-to-mean ratio of the "
          "sphere counts in 10 × 10 cells (1 for a random placement) vs time, and at rest vs N.")

    fig, axs = plt.subplots(1, 2, figsize=(10, 3.6))
    pooled = _pooled_losses(_select(results, "walls_friction", 500, completed=False))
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
        rms, tr = _rest_vs_rms(results, n)
        ax.errorbar(rms, [np.mean(x) for x in tr], yerr=[np.std(x) for x in tr], fmt="o-", label=f"N = {n}")
        if n in PAPER_REST:
            ax.axhline(PAPER_REST[n], ls=":", color=ax.lines[-1].get_color(), label=f"paper, N = {n}")
        force = [r["time"] for r in _completed(_select(results, "rolling_law_force", n, completed=False))]
        if force:
            rms0 = load_scenario("walls_friction")["particles"]["initial"]["rms_speed"]
            ax.errorbar([rms0], [np.mean(force)], yerr=[np.std(force)], fmt="s", mfc="none",
                        label=f"N = {n}, rolling deceleration (5/7) μ_r g")
    ax.set(xlabel="rms speed at t = 0 (m/s)", ylabel="time to rest (s)", ylim=(0, None))
    ax.legend(fontsize=7)
    save(fig, "figS4_rest_time", "Time to rest vs start energy (walls, friction), with the paper's values.")
    log(f"[reproduce] figures: {len(figs)} in {time.perf_counter() - t0:.1f} s wall")
    return figs


def _slip_window(rs):
    """(first, last) sampled time at which the seed-mean n_slip exceeds the seed-mean n_roll."""
    t = rs[0]["times"]
    k = np.flatnonzero(_stats(rs, "n_slip")["mean"] > _stats(rs, "n_roll")["mean"])
    return (float(t[k[0]]), float(t[k[-1]])) if k.size else (float("nan"), float("nan"))


def _rates(rs, t_first=1e-3, per_decade=10):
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
    """For each time of SPEED_TIMES: pooled fluctuation speeds of the moving spheres, histogram, fits, KS."""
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
                   "ks_p": maxwell_boltzmann_test(v)[1], "ks_p_seeds": ks}
    return out


def _pooled_losses(rs):
    keys = ("kind", "e_before", "e_after", "slip_loss", "rolled_before", "sustained", "binary")
    return {k: np.concatenate([r["losses"][k] for r in rs]) for k in keys}


def _rest_vs_rms(results, n):
    """(rms speeds m/s, [times to rest s per seed]) for N = n with walls and friction."""
    groups = {}
    for r in results:
        if r["name"] == "rms_sweep" and r["tag"][0] == n:
            if r["reason"] != "collapse":
                groups.setdefault(r["tag"][1], []).append(r["time"])
    rms0 = load_scenario("walls_friction")["particles"]["initial"]["rms_speed"]
    groups[rms0] = [r["time"] for r in _completed(_select(results, "walls_friction", n))]
    rms = sorted(groups)
    return rms, [groups[k] for k in rms]


# ----------------------------------------------------------------------------- claims


def claims(plan: Plan, results, rows1, rows2) -> list[dict]:
    """Every claim of the paper as (statement, figure, measured, criterion, pass)."""
    out = []

    def claim(cid, statement, fig, measured, criterion, ok):
        out.append({"id": cid, "statement": statement, "figure": fig, "measured": measured,
                    "criterion": criterion, "pass": bool(ok)})

    main = _select(results, "walls_friction", 500)
    nofric = _select(results, "no_friction")
    t = main[0]["times"]
    d_final = np.array([_last(r, "d_all") for r in _completed(main)])
    d_nofric = np.array([_last(r, "d_all") for r in _completed(nofric)])
    dn_stats = _stats(nofric, "d_all")
    dev = float(np.nanmax(np.abs(dn_stats["mean"] - 1.0)))
    claim("C1", "With friction and walls the spheres accumulate at walls and corners: 6 d_average/L ends well "
          "below 1 and below the frictionless run; without friction it stays near 1.", "5, 3, 12, 13",
          f"final 6d/L: friction {d_final.mean():.3f} ± {d_final.std():.3f}; no friction {d_nofric.mean():.3f} ± "
          f"{d_nofric.std():.3f}; max |mean − 1| without friction {dev:.3f}"
          + _collapse_note(_select(results, "walls_friction", 500, completed=False)),
          "friction final < 0.8 and < no-friction final; no friction within 1 ± 0.1 at all times",
          d_final.mean() < 0.8 and d_final.mean() < d_nofric.mean() and dev < 0.1)

    ns = _stats(main, "n_slip")["mean"]
    k_peak = int(np.nanargmax(ns))
    t_peak = float(t[k_peak])
    claim("C2", "n_slip peaks near 0.06 s.", "8", f"peak of seed-mean n_slip at t = {t_peak:.3g} s "
          f"(n_slip = {ns[k_peak]:.0f} of {main[0]['n']})", "within a factor 2 of 0.06 s",
          _factor(t_peak, 0.06) <= 2)

    rate_t, rate = _rates(main)
    rate_mean = np.nanmean(rate, axis=0)
    t_rate = float(rate_t[int(np.nanargmax(rate_mean))])
    at_peak = float(np.interp(t_peak, rate_t, rate_mean) / np.nanmax(rate_mean))
    claim("C3", "The maximum of −dE/dt coincides with the peak of n_slip.", "11, 8",
          f"max of −d⟨e⟩/dt at t = {t_rate:.3g} s; n_slip peak at {t_peak:.3g} s "
          f"(ratio {_factor(t_rate, t_peak):.2f}); "
          f"at the n_slip peak −d⟨e⟩/dt is {at_peak:.2f} of its maximum",
          "times within a factor 1.5", _factor(t_rate, t_peak) <= 1.5)

    win = _slip_window(main)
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

    etr, erot, etot = (_norm_energy(main, k) for k in ("E_tr", "E_rot", "E_tot"))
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
          d_in > 2 * d_out and _factor(t_dmax, t_peak) <= 2)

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

    d_mean = _stats(main, "d_all")["mean"]
    t_on = _first_cross(t, d_mean, 0.95 * d_mean[0])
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

    pooled = _pooled_losses(_select(results, "walls_friction", 500, completed=False))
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

    rest = {n: np.array([r["time"] for r in _completed(_select(results, "walls_friction", n))])
            for n in (500, plan.big)}
    e0 = np.mean([r["e0"] for r in main])
    force = {n: [r["time"] for r in _completed(_select(results, "rolling_law_force", n, completed=False))]
             for n in (500, plan.big)}
    sweep = {n: _rest_vs_rms(results, n) for n in (500, plan.big)}
    sweep_txt = "; ".join(f"N = {n}: " + ", ".join(f"{v:g} m/s → {np.mean(x):.2f} s" for v, x in zip(*sweep[n]) if x)
                          for n in sweep)
    force_txt = ", ".join(f"N = {n}: {np.mean(x):.2f} s" for n, x in force.items() if x)
    claim("C10", "Time to rest: 8.64 s for N = 500 and 2.79 s for N = 1600 (the larger system stops sooner).",
          "3, 4", f"N = 500: {rest[500].mean():.2f} ± {rest[500].std():.2f} s; N = {plan.big}: "
          f"{rest[plan.big].mean():.2f} ± {rest[plan.big].std():.2f} s; start: rms speed 0.4 m/s, E0 = {e0:.4g} J "
          f"for N = 500 (the paper does not give E0). Other start energies (figS4): {sweep_txt}. With the rolling "
          f"deceleration (5/7) μ_r g instead of μ_r g: {force_txt}"
          + _collapse_note(_select(results, "walls_friction", 500, completed=False), "N = 500")
          + _collapse_note(_select(results, "walls_friction", plan.big, completed=False), f"N = {plan.big}"),
          f"ordering t_rest({plan.big}) < t_rest(500) as in the paper (absolute values depend on E0)",
          plan.big > 500 and rest[plan.big].mean() < rest[500].mean())

    ns_p = sorted(set(plan.periodic_sizes) | {plan.big})
    disp, grow = [], []
    for n in ns_p:
        rs = _completed(_select(results, "periodic_friction", n))
        disp.append(np.mean([_last(r, "dispersion") for r in rs]))
        grow.append(np.mean([_last(r, "dispersion") / r["series"]["dispersion"][0] for r in rs]))
    claim("C11", "Periodic box: clustering appears as the system cools and becomes more pronounced with "
          "increasing N.", "16, 17, S2",
          "dispersion index of 10 × 10 cell counts at rest: "
          + ", ".join(f"N = {n}: {d:.2f}" for n, d in zip(ns_p, disp))
          + "; at rest relative to the homogeneous start of the same N (whose index falls with N by excluded "
          "volume): " + ", ".join(f"{g:.2f}" for g in grow),
          "the growth relative to the start increases monotonically with N",
          all(b > a for a, b in zip(grow, grow[1:])))

    per = _select(results, "periodic_friction", plan.big)
    big = _select(results, "walls_friction", plan.big)
    e_diff = float(np.nanmax(np.abs(np.nanmean(_norm_energy(per, "E_tot"), 0)
                                    - np.nanmean(_norm_energy(big, "E_tot"), 0))))
    c_diff = max(float(np.nanmax(np.abs(_stats(per, k)["mean"] - _stats(big, k)["mean"]))) / plan.big
                 for k in ("n_slip", "n_roll", "n_move"))
    claim("C12", "Without walls the kinetic energy and the numbers of slipping, rolling and moving spheres barely "
          "change.", "18", f"N = {plan.big}: max |ΔE/E0| = {e_diff:.3f}, max |Δn|/N = {c_diff:.3f} "
          "(periodic − walls, "
          "seed means)", "both ≤ 0.1", e_diff <= 0.1 and c_diff <= 0.1)

    sizes = sorted(set(plan.sizes) | {plan.big})
    finals = {n: np.mean([_last(r, "d_all") for r in _completed(_select(results, "walls_friction", n))])
              for n in sizes}
    peaks = {}
    for n in sizes:
        rs = _select(results, "walls_friction", n)
        m = _stats(rs, "n_slip", n)["mean"]
        peaks[n] = (float(rs[0]["times"][int(np.nanargmax(m))]), float(np.nanmax(m)))
    claim("C13", "Accumulation at the walls is seen for all system sizes; results do not change much with size.",
          "4, S1", "final 6d/L: " + ", ".join(f"N = {n}: {finals[n]:.2f}" for n in sizes) + "; n_slip/N peak (time): "
          + ", ".join(f"{peaks[n][1]:.2f} ({peaks[n][0]:.2g} s)" for n in sizes),
          "final 6d/L < 0.9 for every N", all(v < 0.9 for v in finals.values()))

    s1 = (_completed(main) or main)[0]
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

    rs_min = _stats(main, "n_roll")["mean"]
    t_rmin = float(t[int(np.nanargmin(np.where(t < 1.0, rs_min, np.inf)))])
    claim("C15", "Near 0.1 s the number of rolling spheres is minimal (almost all moving spheres slide).", "8",
          f"seed-mean n_roll minimal at t = {t_rmin:.3g} s", "within a factor 3 of 0.1 s", _factor(t_rmin, 0.1) <= 3)

    const = {name: np.array([_last(r, "d_all") for r in _select(results, name)])
             for name in ("constant_elastic_walls", "constant_inelastic_walls")}
    collapses = {name: sum(r["reason"] == "collapse" for r in _select(results, name, completed=False))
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


# ----------------------------------------------------------------------------- report


def _git_commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=CONFIG_DIR, capture_output=True,
                              text=True, timeout=5).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def report(plan, quick, results, rows1, rows2, figs, cl, timings, wall, out: Path) -> None:
    """Write report.md: set-up, the claims with pass/fail, every figure beside the paper's statement, tables."""
    from .physics.collision import VelocityDependentRestitution

    main = _select(results, "walls_friction", 500)
    vd = VelocityDependentRestitution()
    e0 = np.array([r["e0"] for r in main])
    cpp = (plan.collisions_per_particle
           or load_scenario("walls_friction")["particles"]["initial"]["collisions_per_particle"])
    t_stop = plan.t_stop or load_scenario("no_friction")["run"]["until"]
    lines = [
        "# Reproduction of “Effects of surface friction on a two-dimensional granular system: cooling bound "
        "system”",
        "",
        f"Generated by `granframe reproduce{' --quick' if quick else ''}` (granframe.reproduce.main) at commit "
        f"`{_git_commit()}`; {wall:.0f} s wall on {os.cpu_count()} cores. Every number below is computed by that "
        "command; nothing is edited by hand."
        + (" **Quick mode**: fewer seeds, smaller systems, shorter thermalisation — not the reference numbers."
           if quick else ""),
        "",
        "## Set-up and choices",
        "",
        f"- Seeds {', '.join(map(str, plan.seeds))} for every scenario (lines: seed mean; bands: min–max over "
        "seeds); "
        "snapshots from the lowest seed that ended normally. The paper shows single runs.",
        f"- Start: the paper's protocol (lattice, random velocities, zero momentum, {cpp:g} elastic frictionless "
        "collisions per sphere, spins set to rolling). **Start energy** (not given fully by the paper): rms speed "
        f"0.4 m/s, so that the largest of 500 Maxwell–Boltzmann speeds is ≈ 1 m/s (Fig. 6: 0.99 m/s); "
        f"E0 = {e0.mean():.4g} ± {e0.std():.2g} J for N = 500 steel spheres (d = 5 mm, 7850 kg/m³). Every N uses "
        "the same rms speed.",
        "- Box 0.25 m × 0.25 m for all N; walls α_w = 0.9, β_w = −0.85 (constant).",
        "- Velocity-dependent restitution (paper: unspecified; granframe default): "
        "e(v_n) = 1 − (1 − e0)(v_n/v0)^(3/4) "
        f"below v0 = {vd.v0:.4f} m/s, e0 = {vd.e0}, Walton tangential rule with β0 = {vd.beta0}, μ = {vd.mu}.",
        "- Substrate: μ_r = 0.0025 (rolling deceleration μ_r g), μ_k = 0.232 (kinetic friction only while "
        "slipping).",
        f"- Frictionless runs (scenarios 3, 4) cannot reach E/E0 < 1e-10 (E decays roughly as a power of t): they "
        f"stop at t = {t_stop:g} s; their E/E0 there is shown in Fig. 13 and in the figure titles. Extrapolating "
        "the power law of the last decade, E/E0 = 1e-10 would come at: "
        + "; ".join(f"{name.replace('_', ' ')} t^{p:.2f} → {tx:.2g} s" for name in
                    ("no_friction", "constant_elastic_walls", "constant_inelastic_walls")
                    for p, tx in [_extrapolated_time(_select(results, name))]) + ".",
        "- Phases: *slip* = contact point slides on the substrate, *roll* = rolling without slipping, *move* = both.",
        "- P(v): fluctuation speeds |v − v_cm| of the moving spheres, all seeds pooled; KS test against the 2-D "
        "Maxwell–Boltzmann (Rayleigh) law with σ² = ⟨v²⟩/2.",
        "",
        "## Claims",
        "",
        "| id | paper | figure | measured | criterion | result |",
        "|---|---|---|---|---|---|",
    ]
    for c in cl:
        lines.append(f"| {c['id']} | {c['statement']} | {c['figure']} | {c['measured']} | {c['criterion']} | "
                     f"{'**pass**' if c['pass'] else '**fail**'} |")
    lines += ["", f"{sum(c['pass'] for c in cl)} of {len(cl)} claims pass.", ""]
    lines += _runs_table(results)
    lines += ["## Figures", ""]
    paper_says = _paper_statements()
    for name, caption in figs.items():
        key = name.split("_")[0]
        lines += [f"### {name}", "", f"![{name}]({name}.png)", "", f"*Ours:* {caption}", ""]
        if key in paper_says:
            lines += [f"*Paper:* {paper_says[key]}", ""]
    lines += ["## Table I (particle–particle)", "", (out / "table1.md").read_text(), "",
              "## Table II (particle–wall)", "", (out / "table2.md").read_text(), "", _table_notes(rows1, rows2), "",
              "## Timings", "", "| part | runs | CPU s | longest run s |", "|---|---|---|---|"]
    for k, v in timings.items():
        if isinstance(v, tuple):
            lines.append(f"| {k} | {v[2]} | {v[0]:.1f} | {v[1]:.2f} |")
    lines += ["", f"Runs: {timings['runs_wall']:.1f} s wall; total {wall:.1f} s wall."]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    with open(out / "claims.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["id", "statement", "figure", "measured", "criterion", "pass"])
        w.writeheader()
        w.writerows(cl)


def _extrapolated_time(rs, level=1e-10):
    """(power-law exponent of E/E0 over the last decade of time, time at which it would reach ``level``) s."""
    t = rs[0]["times"]
    e = np.nanmean(_norm_energy(rs, "E_tot"), axis=0)
    sel = (t >= t[-1] / 10) & np.isfinite(e) & (e > 0)
    slope = np.polyfit(np.log(t[sel]), np.log(e[sel]), 1)[0]
    return float(slope), float(t[sel][-1] * (level / e[sel][-1]) ** (1 / slope)) if slope < 0 else float("inf")


def _runs_table(results) -> list[str]:
    """Markdown lines: every scenario and size, how its runs ended, time to rest, collapses."""
    lines = ["## Runs", "", "| scenario | N | seeds | ended | stop time (s) | events per run | CPU s per run |",
             "|---|---|---|---|---|---|---|"]
    groups = {}
    for r in results:
        groups.setdefault((r["name"], str(r["tag"])), []).append(r)
    for (name, tag), rs in groups.items():
        ends = {}
        for r in rs:
            ends[r["reason"]] = ends.get(r["reason"], 0) + 1
        ended = ", ".join(f"{k} {v}" for k, v in sorted(ends.items()))
        times = np.array([r["time"] for r in rs])
        events = np.mean([sum(v for k, v in r["counts"].items() if k != "stale") for r in rs])
        lines.append(f"| {name} | {tag} | {len(rs)} | {ended} | {times.mean():.4g} ± {times.std():.2g} | "
                     f"{events:.0f} | {np.mean([r['cpu'] for r in rs]):.2f} |")
    collapsed = [r for r in results if r["reason"] == "collapse"]
    lines += ["", f"{len(collapsed)} of {len(results)} runs ended in an inelastic collapse (InelasticCollapseError); "
              "their series end there (NaN afterwards) and they are left out of the seed statistics and final-state "
              "numbers wherever a completed run exists (their collisions before the collapse do count in the "
              "per-collision measurements).", ""]
    return lines


def _paper_statements() -> dict:
    return {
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


def _quadrature_search():
    """Could a coarse quadrature in γ explain the printed normal-impact rows of Table I? Tries left, right,
    midpoint and trapezoid rules with 2–40 points, with the model's and the printed c. Returns the best
    (max deviation from the three printed rows, rule, points, c variant)."""
    printed = [A.PAPER_TABLE_I[("normal", al, be)] for al, be in ((0.0, 0.0), (1.0, -1.0), (1.0, 1.0))]
    best = (np.inf, "", 0, "")
    for printed_c in (False, True):
        for n in range(2, 41):
            k = np.arange(n)
            h = (np.pi / 2) / n
            rules = {"left": (np.pi / 2 + k * h, np.ones(n)), "right": (np.pi / 2 + (k + 1) * h, np.ones(n)),
                     "midpoint": (np.pi / 2 + (k + 0.5) * h, np.ones(n)),
                     "trapezoid": (np.pi / 2 + np.arange(n + 1) * h, np.r_[0.5, np.ones(n - 1), 0.5])}
            for rule, (g, w) in rules.items():
                vals = [np.sum(w * A.pair_ratio(0.0 * g, g, al, be, printed_c=printed_c)) / w.sum()
                        for al, be in ((0.0, 0.0), (1.0, -1.0), (1.0, 1.0))]
                dev = max(abs(v - p) for v, p in zip(vals, printed))
                if dev < best[0]:
                    best = (dev, rule, n, "printed c" if printed_c else "c = (1+β)/(1+q)")
    return best


def _table_notes(rows1, rows2) -> str:
    pn = {(r["case"], r["alpha"], r["beta"]): r for r in rows1}
    r_n = pn[("normal", 1.0, -1.0)]
    best = _quadrature_search()
    return "\n".join([
        "### What can and cannot be matched",
        "",
        "- **Table II is reproduced exactly**: (A10)–(A12) are the model's own result (14/49 is an unreduced 2/7); "
        "normal impact is the head-on rolling sphere, the general case the uniform average over the angle θ "
        "between the velocity and the wall. The closed forms, the direct simulation with the engine's "
        "`wall_impulse` and kinetic-friction kernels, the exact fractions (5/7, 40/49, 7840/90209, 20/49) and "
        "the printed three-decimal values all agree.",
        "- **(A7)–(A9) describe the model only with c = (1 + β)/(1 + q)**; with the printed c = (1 + β)/(2(1 + q)) "
        "the closed form no longer equals the simulated slip loss (column `closed_form_printed_c`). With the "
        "corrected c the closed form and the direct simulation with `pair_impulse` agree to round-off at every "
        "node. The formula holds for rolling pairs with (v_i + v_j)·t̂ = 0 and only where cos²γ + (b/2a)² ≤ 1; "
        "we average uniformly over that physical domain (its area is 1 in (b/2a, γ)).",
        f"- **The printed Table I cannot follow from these formulas with one averaging.** For α = 1, β = −1 the "
        f"ratio is (40/49) cos²γ for every b, so any uniform average over γ gives 20/49 = {r_n['closed_form']:.4f} "
        "for normal impact (printed 0.326) and the average over the physical (b, γ) domain gives 40/147 = "
        f"{A.slip_loss_average('pair', 'general', 1.0, -1.0):.4f}; the printed "
        f"pair 0.326 and 0.270 would need ⟨cos²γ⟩ = {0.326 * 49 / 40:.3f} and {0.270 * 49 / 40:.3f}. A coarse "
        "quadrature in γ could shift the average (a 5-point left Riemann sum gives ⟨cos²γ⟩ = 0.4 exactly), but "
        "no left, right, midpoint or trapezoid rule with 2–40 points, with either c, reproduces the three "
        f"printed normal-impact rows together: the best ({best[1]}, {best[2]} points, {best[3]}) still "
        f"misses one by {best[0]:.3f}. So we adopt none, and report the model's values beside the printed ones.",
        "- The equal-spin case adds the rolling energy of the equal normal spin component to the post-collision "
        "energy (the slip does not change it); the printed equal-spin rows are not reproduced either.",
        "- **'200-particle simulation' rows**: measured in runs of 200 spheres with constant restitution for pairs "
        "and walls (substrate friction on): the mean over the isolated binary pair impacts of (slip loss if the "
        "slip runs to completion) / (energy of the pair just after the collision), first per seed, then mean ± "
        "standard deviation over seeds. Events the rule resolves as sustained or multi-body contacts are "
        "excluded (counted in the note). Their closed-form and simulation columns give the rolling-before-impact "
        "average over the physical (b, γ) domain for the same (α, β); spheres in a run are often still slipping "
        "when they collide, so the measured value differs from it. Where the runs end in an inelastic collapse "
        "(see the Runs table) the value uses the collisions before it.",
    ])


# ----------------------------------------------------------------------------- entry point


def main(out, quick: bool = False, processes: int | None = None, log=print) -> dict:
    """Run everything and write figures, tables, claims.csv and report.md into ``out``; returns a summary."""
    w0 = time.perf_counter()
    plan = QUICK if quick else FULL
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    processes = processes or max(1, min(2, os.cpu_count() or 1))
    results, timings = run_all(plan, processes, log)
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # NaN means of empty groups (e.g. no slipping sphere)
        rows1, rows2 = tables(plan, results, out, log)
        figs = figures(plan, results, out, log)
        cl = claims(plan, results, rows1, rows2)
    wall = time.perf_counter() - w0
    report(plan, quick, results, rows1, rows2, figs, cl, timings, wall, out)
    for c in cl:
        log(f"[reproduce] {c['id']}: {'pass' if c['pass'] else 'FAIL'} — {c['measured']}")
    log(f"[reproduce] done in {wall:.1f} s wall; report: {out / 'report.md'}")
    return {"claims": cl, "table1": rows1, "table2": rows2, "figures": figs, "timings": timings, "wall": wall}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Reproduce the paper's figures, tables and claims.")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--quick", action="store_true", help="reduced version (CI)")
    args = parser.parse_args()
    main(args.out, quick=args.quick)
    sys.exit(0)
