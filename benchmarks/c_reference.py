"""Side by side on this machine: granframe's elastic disks against a public C event-driven hard-disk code.

The C code is the 2-D hard-disk program of the public repository l09rin/EDMD (folder ``Cylinder2D``,
``harddisks.c``). Build it outside this repository with its own Makefile (gcc -Ofast -march=native)::

    git clone https://github.com/l09rin/EDMD /tmp/EDMD && make -C /tmp/EDMD/Cylinder2D mdhdd
    python benchmarks/c_reference.py --binary /tmp/EDMD/Cylinder2D/mdhdd --c-commit $(git -C /tmp/EDMD rev-parse HEAD)

The system, in both codes: N monodisperse hard disks (N a perfect square), area fraction 0.3, periodic
square box, square-lattice start, elastic collisions, no thermostat. The C code works in units of the
diameter σ, the mass and kT (rms speed √2); granframe in SI (σ = 1 mm, rms speed 1 m/s, as
``benchmarks/engine.py``). Only the dimensionless system is the same: times are compared as t·v_rms/σ.

What is measured is pair collisions per second of wall clock (and of CPU time) of the event loop only:

* **C**: two runs from the same start (same seed) to simulated times T1 < T2 (in σ·√(m/kT)). The program
  prints its collision counter (pair collisions carried out; neighbour-list updates and discarded
  predictions are not counted) at its write times, set to 0 and the end; the rate is
  (collisions(T2) − collisions(T1)) / (wall(T2) − wall(T1)), so start-up, lattice, the melting up to T1 and the
  final output cancel. T1 = 7 (about 8 N collisions, as granframe's melting of 20 N events); T2 − T1 holds
  at least max(2·10⁵, 5 N) collisions (an Enskog estimate with a margin; checked after the run).
* **granframe**: one fresh process per measurement, as for the C code (numba's cache warmed once before,
  not timed): ``engine.elastic_disks(n)`` melted for 20 N events, then one window of the same
  dimensionless duration as T2 − T1, timed inside the process like ``engine.py``'s windows.

Per size the measurements are interleaved (C, granframe, C, granframe, ...) ``--repeats`` times; medians are
printed, with the ratio granframe / C and granframe's events per pair collision::

    python benchmarks/c_reference.py --binary /tmp/cref/mdhdd --sizes 1024 4096 --repeats 1   # a quick look
    taskset -c 1 python benchmarks/c_reference.py --binary /tmp/cref/mdhdd --markdown benchmarks/performance-notes.md

Pinning both codes to one processor (``taskset``) narrows the spread on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from engine import busy_jiffies, commit, machine, other_load, own_cpu, replace_section

HERE = os.path.dirname(os.path.abspath(__file__))
PHI = 0.3  #: area fraction, as engine.elastic_disks
SEED = 1  #: the C program's random seed (0 would mean /dev/urandom: runs T1 and T2 would differ)
T1 = 7.0  #: C melting time, σ·√(m/kT): about 8 N collisions
MARGIN = 1.2  #: T2 − T1 is this much longer than the Enskog estimate of the wanted collisions
GF_SIGMA, GF_VRMS = 1e-3, 1.0  #: granframe's diameter (m) and rms speed (m/s) in engine.elastic_disks
C_SIGMA, C_VRMS = 1.0, math.sqrt(2.0)  #: the C code's diameter and rms speed (2-D, kT = m = 1)

GRANFRAME_RUN = """
import json, sys
sys.path.insert(0, sys.argv[1])
from engine import elastic_disks, timed
n, span = int(sys.argv[2]), float(sys.argv[3])
sim = elastic_disks(n)
sim.run(max_events=20 * n)  # melt the lattice, as engine.bench_disks
counts, wall, cpu = timed(sim, until=sim.time + span)
print(json.dumps({"counts": counts, "wall": wall, "cpu": cpu}))
"""


def window_collisions(n) -> int:
    """Pair collisions wanted in the measured window: at least 2·10⁵ and 5 N."""
    return max(200_000, 5 * n)


def enskog_rate(phi=PHI) -> float:
    """Pair collisions per disk and unit time σ·√(m/kT) of hard disks at area fraction phi (Enskog, with
    Henderson's contact value g(σ) = (1 − 7φ/16) / (1 − φ)²): half of 2 n σ g √(π kT/m)."""
    g = (1 - 7 * phi / 16) / (1 - phi) ** 2
    density = 4 * phi / math.pi  # disks per σ²
    return density * g * math.sqrt(math.pi)


def c_times(n) -> tuple[float, float]:
    """(T1, T2) of the C runs, σ·√(m/kT), T2 rounded to 4 digits so the program prints it exactly."""
    span = MARGIN * window_collisions(n) / (n * enskog_rate())
    return T1, float(f"{T1 + span:.4g}")


def c_input(n, t_end) -> str:
    """The C program's input file: the system above, run to t_end, a write (which prints the collision
    count) at 0 and t_end only, one snapshot at 0 (the program always writes it) and none after."""
    return "\n".join([
        f"N_particles {n}",
        f"area_fraction {PHI}",
        "initial_configuration square",
        "size_ratio 1",
        "large_spheres_fraction 1",
        f"seed {SEED}",
        f"time {t_end:.10g}",
        f"write_interval {t_end:.10g}",
        f"snapshots {10 * t_end:.10g}",
    ]) + "\n"


def run_c(binary, n, t_end) -> tuple[int, float, float]:
    """(pair collisions at t_end, wall s, CPU s) of one C process run to t_end in a scratch folder (its
    output files are appended to, so every run has its own; in memory where /dev/shm exists)."""
    scratch = "/dev/shm" if os.path.isdir("/dev/shm") else None
    with tempfile.TemporaryDirectory(dir=scratch, prefix="c_reference_") as tmp:
        with open(os.path.join(tmp, "input.dat"), "w") as fh:
            fh.write(c_input(n, t_end))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        out = subprocess.run([os.path.abspath(binary), "input.dat"], cwd=tmp, capture_output=True, text=True)
        wall = time.perf_counter() - w0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{binary} failed ({out.returncode}):\n{out.stdout[-2000:]}{out.stderr[-2000:]}")
    lines = re.findall(r"Simtime: ([^,]+), Collisions: (\d+)", out.stdout)
    if not lines or not math.isclose(float(lines[-1][0]), t_end, rel_tol=1e-6):
        raise RuntimeError(f"no collision count at t = {t_end} in the output of {binary}:\n{out.stdout[-2000:]}")
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return int(lines[-1][1]), wall, cpu


def measure_c(binary, n) -> dict:
    """The C code's event loop between T1 and T2: differences of two runs from the same start."""
    t1, t2 = c_times(n)
    c1, w1, p1 = run_c(binary, n, t1)
    c2, w2, p2 = run_c(binary, n, t2)
    pairs = c2 - c1
    return {"pairs": pairs, "wall": w2 - w1, "cpu": p2 - p1, "pairs/s": pairs / (w2 - w1),
            "pairs/s CPU": pairs / (p2 - p1), "melt pairs": c1, "t1": t1, "t2": t2}


def measure_granframe(n, span) -> dict:
    """granframe's event loop over ``span`` seconds of simulated time after melting, in a fresh process."""
    out = subprocess.run([sys.executable, "-c", GRANFRAME_RUN, HERE, str(n), repr(span)], capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise RuntimeError(f"granframe run failed:\n{out.stderr[-3000:]}")
    res = json.loads(out.stdout.strip().splitlines()[-1])
    counts, wall, cpu = res["counts"], res["wall"], res["cpu"]
    pairs, events = counts["pair"], sum(counts.values())
    return {"pairs": pairs, "wall": wall, "cpu": cpu, "pairs/s": pairs / wall, "pairs/s CPU": pairs / cpu,
            "events/pair": events / max(pairs, 1)}


def granframe_span(n) -> float:
    """granframe's window (s): the dimensionless duration (T2 − T1)·v_rms/σ of the C window."""
    t1, t2 = c_times(n)
    return (t2 - t1) * C_VRMS / C_SIGMA * GF_SIGMA / GF_VRMS


def warm_cache():
    """Compile (or load) granframe's loop once, not timed: every measured process then loads it from the cache."""
    measure_granframe(64, 1e-4)


def bench_size(binary, n, repeats) -> dict:
    """C and granframe at size n, interleaved ``repeats`` times; medians, the ratio and the window sizes."""
    if math.isqrt(n) ** 2 != n:
        raise ValueError(f"N = {n}: the C program's square lattice needs a perfect square")
    cs, gs = [], []
    for k in range(repeats):
        cs.append(measure_c(binary, n))
        print(f"  N={n:>8d} round {k + 1}: C {cs[-1]['pairs/s']:9.3e} pair collisions/s "
              f"({cs[-1]['pairs']} in {cs[-1]['wall']:.3f} s)", flush=True)
        gs.append(measure_granframe(n, granframe_span(n)))
        print(f"  N={n:>8d} round {k + 1}: granframe {gs[-1]['pairs/s']:9.3e} pair collisions/s "
              f"({gs[-1]['pairs']} in {gs[-1]['wall']:.3f} s)", flush=True)
    med = lambda runs, key: statistics.median(r[key] for r in runs)  # noqa: E731
    r = {"n": n, "runs": repeats, "t1": cs[0]["t1"], "t2": cs[0]["t2"],
         "c melt pairs": cs[0]["melt pairs"], "c pairs": min(c["pairs"] for c in cs),
         "gf pairs": min(g["pairs"] for g in gs), "events/pair": med(gs, "events/pair")}
    for key in ("pairs/s", "pairs/s CPU"):
        r["c " + key], r["gf " + key] = med(cs, key), med(gs, key)
    r["ratio"], r["ratio CPU"] = r["gf pairs/s"] / r["c pairs/s"], r["gf pairs/s CPU"] / r["c pairs/s CPU"]
    if min(r["c pairs"], r["gf pairs"]) < window_collisions(n):
        print(f"  warning: a window holds fewer than {window_collisions(n)} collisions", flush=True)
    print(f"N={n:>8d}  C {r['c pairs/s']:9.3e}  granframe {r['gf pairs/s']:9.3e} pair collisions/s  "
          f"granframe/C = {r['ratio']:.2f} (CPU: {r['gf pairs/s CPU']:.3e} / {r['c pairs/s CPU']:.3e} = "
          f"{r['ratio CPU']:.2f})  granframe events/collision {r['events/pair']:.2f}  windows: C {r['c pairs']}, "
          f"granframe {r['gf pairs']} collisions (C T1 = {r['t1']:g}, T2 = {r['t2']:g}, "
          f"{r['c melt pairs']} collisions to T1)", flush=True)
    return r


def gcc_version(binary) -> str:
    """The compiler recorded in the binary (its .comment section), else the gcc on PATH."""
    for cmd in (["readelf", "-p", ".comment", binary], ["gcc", "--version"]):
        try:
            out = subprocess.run(cmd, capture_output=True, text=True).stdout
        except OSError:
            continue
        found = re.search(r"GCC: (.+)", out) if cmd[0] == "readelf" else re.search(r"gcc (.+)", out)
        if found:
            return "gcc " + found.group(1).strip()
    return "unknown compiler"


def provenance(args) -> str:
    cpus = sorted(os.sched_getaffinity(0))
    pinned = f"; both codes pinned to processor(s) {', '.join(map(str, cpus))}" if len(cpus) < os.cpu_count() else ""
    return (f"{machine()}; C binary {args.binary} built with {gcc_version(args.binary)}, "
            f"EDMD commit {args.c_commit or 'not given'}; granframe commit {commit()}{pinned}")


#: granframe / C wanted by issue 8: its targets over the C code's rates in its table (1.7e6 / 1.13e6,
#: 1.7e6 / 1.05e6, 8e5 / 5.65e5, 3.2e5 / 2.61e5 pair collisions/s), measured on another machine
RATIO_TARGETS = {1024: 1.7e6 / 1.13e6, 4096: 1.7e6 / 1.05e6, 65536: 8e5 / 5.65e5, 1_000_000: 3.2e5 / 2.61e5}
BEGIN, END = "<!-- c_reference: begin -->", "<!-- c_reference: end -->"


def section(rows, header, others) -> str:
    """The Markdown section: the table, and the ratios against issue 8's."""
    lines = [
        BEGIN,
        f"Generated by `python benchmarks/c_reference.py {' '.join(sys.argv[1:])}` on "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}: {header}. Other processes kept {others:.2f} processors busy "
        "on average during the run.",
        "",
        f"Hard disks at area fraction {PHI}, periodic square box, square-lattice start, elastic; the C code is "
        "l09rin/EDMD's Cylinder2D/harddisks.c (cell and neighbour lists, an event calendar). Pair collisions per "
        "second of the event loop only, medians of interleaved runs (C, granframe, ...); C from two runs to "
        "T1 < T2, granframe in a fresh process per run, melted for 20 N events, over the same dimensionless "
        "duration T2 − T1. Issue 8's targets were set on another machine as multiples of this C code's rates "
        "there; the last column compares with those multiples.",
        "",
        "| N | C pair collisions/s | granframe pair collisions/s | granframe / C | granframe / C (CPU) "
        "| granframe events/collision | collisions per window (C, granframe) | runs | wanted (issue 8) |",
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    for r in rows:
        want = RATIO_TARGETS.get(r["n"])
        verdict = "–" if want is None else (f"≥ {want:.2f}: " + ("met" if r["ratio"] >= want else
                                                                f"{100 * (1 - r['ratio'] / want):.0f} % short"))
        lines.append(f"| {r['n']} | {r['c pairs/s']:.3g} | {r['gf pairs/s']:.3g} | {r['ratio']:.2f} "
                     f"| {r['ratio CPU']:.2f} | {r['events/pair']:.2f} | {r['c pairs']}, {r['gf pairs']} | {r['runs']} "
                     f"| {verdict} |")
    lines.append(END)
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", required=True, help="the built C program (mdhdd)")
    ap.add_argument("--sizes", type=int, nargs="*", default=[1024, 4096, 65536, 1_000_000],
                    help="N (perfect squares)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds per size")
    ap.add_argument("--c-commit", help="the commit of the C repository, to quote")
    ap.add_argument("--markdown", help="replace this page's section (e.g. benchmarks/performance-notes.md, which "
                                       "benchmarks/engine.py puts into docs/performance.md)")
    args = ap.parse_args()
    header = provenance(args)
    print(f"{header}; load {', '.join(f'{x:.2f}' for x in os.getloadavg())}", flush=True)
    start, t0 = (busy_jiffies(), own_cpu()), time.perf_counter()
    warm_cache()
    rows = [bench_size(args.binary, n, args.repeats) for n in args.sizes]
    others = other_load(start, time.perf_counter() - t0)
    print(f"other processes kept {others:.2f} processors busy")
    if args.markdown:
        replace_section(args.markdown, section(rows, header, others), BEGIN, END)


if __name__ == "__main__":
    main()
