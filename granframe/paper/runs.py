"""What the reproduction runs, and running it: the plan, the thermalised starts, one run per task.

Each start (size, seed, box) is thermalised once and calibrated as each config says (scenarios
that differ only in the calibrated speed share the thermalisation); every task then runs one
scenario config from its start, recording the observables of
:class:`granframe.analysis.Recorder` at exact sampling times. Tasks run in a pool of processes.
Times in s, energies in J.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor

import attrs
import numpy as np

from ..analysis import Recorder, sampling_times
from ..config import load_config, with_overrides
from ..core.errors import InelasticCollapseError
from ..initial import calibrate_speed, paper_initial_state
from ..simulation import Simulation
from . import appendix as A
from .scenarios import NAMES, load_scenario, override

FIG6_TIMES = (0.0, 1.18, 2.56)  #: s, the times of the paper's Fig. 6
SPEED_TIMES = (0.0, 0.06, 0.3, 1.18, 2.269)  #: s, P(v) evaluation times (Fig. 19 uses 0 and 2.269 s)
#: name of the runs of the extra seeds (:attr:`Plan.rest_seeds`) that measure a time to rest (claims C10a–c) and, at
#: :data:`MAIN_POINT`, what claims C8 and C17 pool; tagged (scenario, N), only those claims read them
REST_RUNS = "rest_time"
#: the paper's main system (walls, N = 500): its runs of the extra seeds are sampled as its main runs are, with
#: their speeds kept at SPEED_TIMES, for the speed distributions (C8) and the onset of the flow (C17)
MAIN_POINT = ("walls_friction", 500)
FIELD_CELLS = 10  #: cells per side of the coarse-grained velocity field (Fig. 6) and of the dispersion index


def _disjoint(plan, attribute, value):
    if set(value) & set(plan.seeds):
        raise ValueError(f"rest_seeds {value} and seeds {plan.seeds} overlap: a seed would count twice")


@attrs.frozen
class Plan:
    """What to run. Sizes in spheres, times in s."""

    seeds: tuple = (1, 2, 3, 4, 5)
    #: more seeds for the times to rest (claims C10a–c): walls N = 500 and N = big, periodic N = big, thermalised
    #: as the main runs, run to rest and sampled at two times only (:func:`rest_points`, :data:`REST_RUNS`); at
    #: MAIN_POINT sampled as the main runs, for claims C8 and C17 too
    rest_seeds: tuple = attrs.field(default=tuple(range(6, 21)), validator=_disjoint)
    sizes: tuple = (50, 100, 200, 500, 1000, 1600)
    periodic_sizes: tuple = (200, 500, 1000, 1600)
    big: int = 1600  #: N of Fig. 4 and of the periodic box (Figs 16–18)
    speed_factors: tuple = (0.5, 2.0, 4.0)  #: start speed scales (× the configs' max_speed), N = 500, figS4
    big_speed_factors: tuple = (0.5,)  #: the same for N = big (a faster start of 1600 spheres costs minutes)
    collisions_per_particle: float | None = None  #: None: as in the config files (1000)
    t_sample: float = 10.0  #: sampling window of the friction runs
    t_stop: float | None = None  #: None: the configs' stopping time (1e4 s) for the frictionless runs
    nodes: int = 48  #: Gauss–Legendre nodes per dimension of the Appendix simulation
    measure_events: int = 300_000  #: event budget of a run stepped event by event (per-collision losses)


FULL = Plan()
QUICK = Plan(seeds=(1, 2), rest_seeds=(3,), sizes=(50, 200, 500), periodic_sizes=(200, 500), big=1000,
             speed_factors=(0.5, 2.0), big_speed_factors=(0.5,),
             collisions_per_particle=200, t_sample=8.0, t_stop=100.0, measure_events=50_000)


def shift_seeds(plan: Plan, offset: int) -> Plan:
    """The same plan over another ensemble: every seed, main and extra, raised by ``offset`` (≥ 0)."""
    if isinstance(offset, bool) or not (isinstance(offset, (int, np.integer)) and offset >= 0):
        raise ValueError(f"seed_offset = {offset!r} is out of range: allowed integer ≥ 0")
    return attrs.evolve(plan, seeds=tuple(s + int(offset) for s in plan.seeds),
                        rest_seeds=tuple(s + int(offset) for s in plan.rest_seeds))


def _initial_key(data) -> tuple:
    """Everything the thermalised start depends on (its calibration is applied afterwards)."""
    cfg = load_config(data)
    p = cfg.particles
    return (p.n, cfg.seed, cfg.boundary.periodic, tuple(cfg.boundary.size), p.diameter, p.particle_mass,
            p.initial.rms_speed, p.initial.collisions_per_particle)


def _thermalise(data):
    """The paper's thermalised start of config ``data`` before its calibration, and the CPU time: the same
    start as ``granframe run`` builds from that config (same seed, same trajectory)."""
    t0 = time.process_time()
    cfg = load_config(data)
    p = cfg.particles
    if p.initial.kind != "paper":
        raise ValueError(f"particles.initial.kind = {p.initial.kind!r} is not supported here: use 'paper'")
    state = paper_initial_state(n=p.n, seed=cfg.seed, size=tuple(cfg.boundary.size), diameter=p.diameter,
                                rms_speed=p.initial.rms_speed,
                                collisions_per_particle=p.initial.collisions_per_particle,
                                periodic=cfg.boundary.periodic, mass=p.particle_mass)
    return _initial_key(data), state, time.process_time() - t0


def start_state(thermalised, data):
    """The start of config ``data`` from its thermalised start: calibrated as the config says
    (:func:`granframe.initial.calibrate_speed`). Scenarios that differ only in the calibrated speed share
    one thermalisation."""
    cfg = load_config(data)
    init = cfg.particles.initial
    return calibrate_speed(thermalised, cfg.boundary.size, init.calibration, init.max_speed, init.field_cells)


# ----------------------------------------------------------------------------- one run


def _run(task):
    """Run one (scenario, size, seed): record the observables; optionally measure every collision."""
    t0 = time.process_time()
    cfg, state = load_config(task["cfg"]), task["state"]
    sim = Simulation.from_config(cfg, state)
    size = tuple(cfg.boundary.size)
    rec = Recorder(size, cfg.particles.diameter, snapshot_times=task["snapshots"], field_bins=FIELD_CELLS,
                   dispersion_cells=FIELD_CELLS)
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
            "e0": sim.initial_energy, "mass": float(final.mass[0]), "size": size, "times": times,
            "rms0": float(np.sqrt(np.mean(np.sum(state.velocities**2, axis=1))))}


# ----------------------------------------------------------------------------- the plan


def seed_list(seeds) -> str:
    """The seeds as text, runs of consecutive seeds as ranges: (1, 2, 3, 7) → "1–3, 7"."""
    parts, seeds = [], sorted(seeds)
    for k, s in enumerate(seeds):
        if k and s == seeds[k - 1] + 1:
            parts[-1][1] = s
        else:
            parts.append([s, s])
    return ", ".join(f"{a}" if a == b else f"{a}, {b}" if b == a + 1 else f"{a}–{b}" for a, b in parts)


def rest_points(plan: Plan) -> tuple:
    """The (scenario, N) whose times to rest the claims C10a–c compare with the paper: the tags of the runs
    :data:`REST_RUNS` of the extra seeds."""
    points = (("walls_friction", 500), ("walls_friction", plan.big), ("periodic_friction", plan.big))
    return tuple(dict.fromkeys(points))  # once each, also when big = 500


def _tasks(plan: Plan):
    """(name, tag, cfg, measure, times, snapshots) for every run of the reproduction: the main runs of
    ``plan.seeds``, then the runs of ``plan.rest_seeds`` that measure a time to rest (and, at
    :data:`MAIN_POINT`, what C8 and C17 pool)."""
    cpp = plan.collisions_per_particle
    base = {name: load_scenario(name) for name in NAMES}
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
            speed = base["walls_friction"]["particles"]["initial"]["max_speed"]
            for f in plan.speed_factors if n == 500 else plan.big_speed_factors:
                cfg = with_overrides(override(base["walls_friction"], seed=seed, n=n, collisions_per_particle=cpp),
                                     {"particles.initial.max_speed": f * speed})
                out.append(("speed_sweep", (n, f * speed), cfg, False, friction_times[:2], ()))
    for seed in plan.rest_seeds:  # the configs of the main runs at these points, with another seed
        for name, n in rest_points(plan):
            cfg = override(base[name], seed=seed, n=n, collisions_per_particle=cpp)
            if (name, n) == MAIN_POINT:
                out.append((REST_RUNS, (name, n), cfg, False, friction_times, SPEED_TIMES))
            else:
                out.append((REST_RUNS, (name, n), cfg, False, friction_times[:2], ()))
    return out


def _warm_up(tasks, processes: int) -> int:
    """Compile (or load from the cache) the event loop of every physics combination in this process,
    so that forked workers inherit it instead of each compiling it again; cold loops compile in
    ``processes`` workers at once (:func:`granframe.workflow.compile.compile_loops`). Returns the count."""
    from ..initial import lattice_state
    from ..physics.boundary import Periodic, Walls
    from ..physics.collision import ConstantRestitution
    from ..physics.substrate import NoSubstrate
    from ..workflow.compile import compile_loops

    combos = {}
    for _, _, data, *_ in tasks:
        cfg = load_config(data)
        key = (type(cfg.collision), type(cfg.substrate), type(cfg.boundary), type(cfg.boundary.wall_rule))
        combos.setdefault(key, cfg)
        box = Periodic(cfg.boundary.size) if cfg.boundary.periodic else Walls(cfg.boundary.size)
        combos.setdefault(("thermalise", cfg.boundary.periodic), (ConstantRestitution(1.0, -1.0), NoSubstrate(), box))
    compositions = []
    for value in combos.values():
        parts = value if isinstance(value, tuple) else (value.collision, value.substrate, value.boundary)
        compositions.append((lattice_state(9, seed=0), *parts))
    return compile_loops(compositions, processes)


def compile_plan(plan: Plan = FULL, processes: int = 2) -> int:
    """Compile (or load from the cache) the event loop of every physics combination ``plan`` runs, the
    thermalisations' included, cold loops in ``processes`` workers at once: the first step of
    :func:`run_all`. Returns how many loops."""
    return _warm_up(_tasks(plan), processes)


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
    count = _warm_up(tasks, processes)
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
            state = start_state(states[_initial_key(cfg)], cfg)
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
