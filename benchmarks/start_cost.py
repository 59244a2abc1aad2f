"""Where the time of a start goes: the paper's thermalisation against the direct start and the run to rest.

N spheres (default 10⁴) in a square box at the paper's density (granframe.box_at_density: area fraction 0.157),
rms speed 0.4 m/s, seeds 1 … ``--repeats``, the cases interleaved per seed:

* ``paper protocol``: ``granframe.paper_initial_state`` — lattice, ~``--cpp`` elastic frictionless collisions per
  sphere (1000, the paper's), spins rolling;
* ``paper protocol in a run session``: the same start through ``granframe run`` (progress bar, a checkpoint
  every 5·10⁶ events, the run file; ``run.until`` = 1 ms so that the run after it costs nothing);
* ``direct start``: ``granframe.direct_initial_state`` (random placement, Maxwell–Boltzmann velocities, 5 elastic
  collisions per sphere);
* ``run to rest``: the paper's physics (VelocityDependentRestitution, RollingKineticFriction, walls α = 0.9,
  β = −0.85) from the paper start until every sphere rests.

For each: wall time, the part of it spent in the compiled event loop (``CompiledScheduler.advance`` is timed by
wrapping it; the rest is Python between loop calls: set-up, progress, snapshots, checkpoints, files), CPU time,
events and what they are. The loops are loaded from the compile cache before anything is timed. Medians over
the seeds; this machine is shared, so the wall times carry the load printed with them.

    python benchmarks/start_cost.py                            # N = 10⁴, 3 seeds
    python benchmarks/start_cost.py --write docs/user-guide/starts.md   # the generated section
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import granframe as gf
from granframe.config import load_config
from granframe.engine.compiled import CompiledScheduler
from granframe.workflow import run as run_config
from provenance import git_commit, machine, write_section

RMS = 0.4


class LoopTimer:
    """Accumulates the wall time spent in ``CompiledScheduler.advance`` (the compiled loop and its arguments)."""

    def __init__(self):
        self.seconds = 0.0
        self._advance = CompiledScheduler.advance
        timer = self

        def advance(scheduler, *args, **kwargs):
            t0 = time.perf_counter()
            try:
                return timer._advance(scheduler, *args, **kwargs)
            finally:
                timer.seconds += time.perf_counter() - t0

        CompiledScheduler.advance = advance


def measured(loop: LoopTimer, action) -> dict:
    """Wall, loop and CPU seconds of ``action()``, which returns the event counts of its simulations."""
    loop.seconds = 0.0
    w0, c0 = time.perf_counter(), time.process_time()
    counts = action()
    return {"wall s": time.perf_counter() - w0, "loop s": loop.seconds, "CPU s": time.process_time() - c0,
            "counts": counts}


def counting(sims) -> dict:
    counts = {}
    for sim in sims:
        for kind, k in sim.event_counts.items():
            counts[kind] = counts.get(kind, 0) + k
    return counts


def paper_protocol(n, size, seed, cpp):
    protocol = gf.initial.Thermalisation(gf.lattice_state(n, size=size, rms_speed=RMS, seed=seed), gf.Walls(size),
                                         cpp)
    while not protocol.done:
        protocol.step()
    protocol.result()
    return counting([protocol.sim])


def session(n, size, seed, cpp, folder):
    data = {"seed": seed, "particles": {"n": n, "initial": {"kind": "paper", "collisions_per_particle": cpp,
                                                              "rms_speed": RMS}},
            "boundary": {"type": "walls", "size": list(size), "alpha": 0.9, "beta": -0.85},
            "run": {"until": 1e-3}, "output": {"every": 1e-3}}
    out = run_config(load_config(data), Path(folder) / f"session_{seed}.h5", quiet=True, overwrite=True)
    out.unlink()
    Path(str(out) + ".ckpt").unlink(missing_ok=True)
    return {}


def direct(n, size, seed):
    gf.direct_initial_state(n=n, seed=seed, size=size, rms_speed=RMS)
    return {}


def to_rest(n, size, seed, cpp):
    start = gf.paper_initial_state(n=n, seed=seed, size=size, rms_speed=RMS, collisions_per_particle=cpp)
    sim = gf.Simulation(start, gf.VelocityDependentRestitution(), gf.RollingKineticFriction(),
                        gf.Walls(size, alpha=0.9, beta=-0.85))
    return lambda: (sim.run(until_rest=True), counting([sim]))[1]


def warm_up(folder):
    """Load every loop of the cases from the compile cache (or compile it) before timing."""
    size = (0.1, 0.1)
    paper_protocol(50, size, 1, 2)
    session(50, size, 1, 2, folder)
    direct(50, size, 1)
    to_rest(50, size, 1, 2)()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="spheres (default 10⁴)")
    ap.add_argument("--cpp", type=float, default=1000.0, help="collisions per sphere of the paper protocol")
    ap.add_argument("--repeats", type=int, default=3, help="seeds, one timing of every case each (default 3)")
    ap.add_argument("--write", metavar="PAGE", help="replace the generated section of this Markdown page")
    args = ap.parse_args(argv)
    n, size = args.n, gf.box_at_density(args.n)
    loop = LoopTimer()
    rows = {name: [] for name in ("paper protocol", "paper protocol in a run session", "direct start", "run to rest")}
    with tempfile.TemporaryDirectory() as folder:
        warm_up(folder)
        load_before = machine()
        for seed in range(1, args.repeats + 1):
            rows["paper protocol"].append(measured(loop, lambda: paper_protocol(n, size, seed, args.cpp)))
            rows["paper protocol in a run session"].append(
                measured(loop, lambda: session(n, size, seed, args.cpp, folder)))
            rows["direct start"].append(measured(loop, lambda: direct(n, size, seed)))
            rows["run to rest"].append(measured(loop, to_rest(n, size, seed, args.cpp)))
            print(f"seed {seed}: " + ", ".join(f"{k} {v[-1]['wall s']:.2f} s" for k, v in rows.items()), flush=True)
    lines = [f"Generated by `python benchmarks/start_cost.py --n {n} --cpp {args.cpp:g} --repeats {args.repeats} "
             f"--write PAGE` at commit {git_commit()} ({load_before} before the timings; {machine()} after).", "",
             f"N = {n} in {size[0]:.3f} m × {size[1]:.3f} m (the paper's area fraction 0.157), medians over "
             f"{args.repeats} seeds. *loop*: wall time inside the compiled event loop; *outside*: the rest of the wall "
             f"time (Python between loop calls, set-up, files); events per collision count pair and wall collisions.",
             "", "| case | wall s | loop s | outside | CPU s | events | events/collision | cell crossings |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name, runs in rows.items():
        wall, loop_s, cpu = (statistics.median(r[key] for r in runs) for key in ("wall s", "loop s", "CPU s"))
        extra = "— | — | —"
        if runs[0]["counts"]:
            total = [sum(r["counts"].values()) for r in runs]
            events = statistics.median(total)
            per_collision = statistics.median(t / (r["counts"]["pair"] + r["counts"]["wall"])
                                              for t, r in zip(total, runs))
            cells = statistics.median(r["counts"]["cell"] / t for t, r in zip(total, runs))
            extra = f"{events:.3g} | {per_collision:.2f} | {100 * cells:.0f} %"
        outside = 100 * (1 - loop_s / wall)
        lines.append(f"| {name} | {wall:.3g} | {loop_s:.3g} | {outside:.1f} % | {cpu:.3g} | {extra} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        write_section(args.write, "start_cost", text)


if __name__ == "__main__":
    main()
