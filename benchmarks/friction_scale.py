"""The paper's physics at scale: N = 10⁴ … 10⁶ spheres at the paper's density, from the direct start to rest.

Physics as in the paper: VelocityDependentRestitution, RollingKineticFriction (defaults: μ_k = 0.232,
μ_r = 0.0025), walls α = 0.9, β = −0.85; spheres of d = 5 mm in a square box at the area fraction of the paper's
500 spheres in 0.25 m × 0.25 m (0.157: granframe.box_at_density, L = 0.25 m × √(N/500)); the direct start
(granframe.direct_initial_state: random placement, Maxwell–Boltzmann velocities at rms 0.4 m/s, spins rolling,
5 elastic collisions per sphere). The paper's thermalisation (1000 collisions per sphere) costs ~20 times the run
to rest in CPU time at N = 10⁴ (benchmarks/start_cost.py); the events of both grow as N.

Every (N, seed) runs in a fresh process, so that its peak resident memory is its own; the loops are loaded from
the compile cache (or compiled) on a 50-sphere system before anything is timed. Printed per N (medians over the
seeds): wall time of the start and of the run to rest, their sum, CPU time of the run, events and events/s (wall
and CPU), the time to rest t_rest, and memory: peak RSS / N and (peak RSS − RSS before the start) / N. The
machine is shared (2 cores): the load average is printed with each run.

    python benchmarks/friction_scale.py                           # N = 1e4, 1e5, 1e6, one seed each
    python benchmarks/friction_scale.py --sizes 10000 100000 --seeds 3
    python benchmarks/friction_scale.py --write docs/user-guide/starts.md   # the generated section
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

GOAL_SECONDS = 600.0  #: start + run to rest at N = 10⁶ on this machine (issue 8)


def rss_bytes() -> float:
    """Resident memory now, bytes (Linux /proc)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def one_run(n: int, seed: int) -> dict:
    """Start and run one system in this process; the figures as a dict."""
    import granframe as gf

    def physics(size):
        return gf.VelocityDependentRestitution(), gf.RollingKineticFriction(), gf.Walls(size, alpha=0.9, beta=-0.85)

    small = gf.box_at_density(50)
    gf.Simulation(gf.direct_initial_state(n=50, seed=0, size=small), *physics(small)).run(until_rest=True)
    size = gf.box_at_density(n)
    load = os.getloadavg()[0]
    before = rss_bytes()
    w0 = time.perf_counter()
    start = gf.direct_initial_state(n=n, seed=seed, size=size)
    w1 = time.perf_counter()
    sim = gf.Simulation(start, *physics(size))
    del start
    w2, c2 = time.perf_counter(), time.process_time()
    reason = sim.run(until_rest=True)
    w3, c3 = time.perf_counter(), time.process_time()
    counts = sim.event_counts
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
    return {"n": n, "seed": seed, "start_s": w1 - w0, "build_s": w2 - w1, "run_s": w3 - w2, "run_cpu_s": c3 - c2,
            "events": sum(counts.values()), "counts": counts, "t_rest": sim.time, "stop": reason,
            "peak_rss": peak, "rss_before": before, "load_start": load, "load_end": os.getloadavg()[0]}


def child(n: int, seed: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(n), str(seed)], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"N = {n}, seed {seed} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--seeds", type=int, default=1, help="seeds per N (medians over them; default 1)")
    ap.add_argument("--write", metavar="PAGE", help="replace the generated section of this Markdown page")
    ap.add_argument("--child", type=int, nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(one_run(*args.child)))
        return
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from provenance import git_commit, machine, write_section

    import granframe as gf

    t0 = time.perf_counter()
    commit, before = git_commit(), machine()
    print(f"benchmarks/friction_scale.py at commit {commit}; {before}", flush=True)
    head = ("| N | box m | start s | run s | start + run s | run CPU s | events | events/s (wall) | events/s (CPU) "
            "| t_rest s | peak RSS / N | (peak − before) / N | load |")
    table = [head, "|" + "---:|" * (head.count("|") - 1)]
    notes = []
    for n in args.sizes:
        runs = []
        for seed in range(1, args.seeds + 1):
            r = child(n, seed)
            runs.append(r)
            print(f"N={n} seed={seed}: start {r['start_s']:.1f} s, run {r['run_s']:.1f} s "
                  f"(CPU {r['run_cpu_s']:.1f} s), "
                  f"{r['events']} events ({', '.join(f'{k} {v}' for k, v in r['counts'].items())}), stop {r['stop']}, "
                  f"t_rest {r['t_rest']:.2f} s, peak RSS {r['peak_rss'] / 2**20:.0f} MiB, "
                  f"load {r['load_start']:.1f} → {r['load_end']:.1f}", flush=True)

        def med(key):
            return statistics.median(r[key] for r in runs)

        start, run = med("start_s"), med("run_s")
        total = statistics.median(r["start_s"] + r["build_s"] + r["run_s"] for r in runs)
        side = gf.box_at_density(n)[0]
        table.append(f"| {n} | {side:.2f} | {start:.3g} | {run:.3g} | {total:.3g} | {med('run_cpu_s'):.3g} | "
                     f"{med('events'):.3g} | {med('events') / run:.3g} | {med('events') / med('run_cpu_s'):.3g} | "
                     f"{med('t_rest'):.2f} | {med('peak_rss') / n:.0f} B | "
                     f"{statistics.median((r['peak_rss'] - r['rss_before']) / n for r in runs):.0f} B | "
                     f"{statistics.median(r['load_start'] for r in runs):.1f} |")
        stops = sorted({r["stop"] for r in runs})
        if stops != ["all_rest"]:
            notes.append(f"N = {n}: the runs stopped by {', '.join(stops)}.")
        if n == 1_000_000:
            verdict = "met" if total < GOAL_SECONDS else "missed"
            notes.append(f"Goal for N = 10⁶ (issue 8): start + run to rest < {GOAL_SECONDS / 60:.0f} min; measured "
                         f"{total / 60:.1f} min: {verdict}.")
    sizes = " ".join(str(n) for n in args.sizes)
    text = "\n".join([f"Generated by `python benchmarks/friction_scale.py --sizes {sizes} --seeds {args.seeds} "
                      f"--write PAGE` at commit {commit} ({before} before the runs; {machine()} after; "
                      f"{time.perf_counter() - t0:.0f} s in all).", "",
                      f"Medians over {args.seeds} seed(s) per N, each run in a fresh process; *start*: "
                      f"`direct_initial_state` (placement, velocities, 5 elastic collisions per sphere); *run*: "
                      f"`sim.run(until_rest=True)` with the paper's physics; *load*: the 1-min load average when the "
                      f"run began (2 cores, shared).", "", *table, "", *notes])
    print(text)
    if args.write:
        write_section(args.write, "friction_scale", text)


if __name__ == "__main__":
    main()
