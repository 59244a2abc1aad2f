"""Engine benchmark: what the event loop costs, per system and size; writes docs/performance.md.

Systems:

* **elastic disks** — hard disks without substrate, area fraction 0.3, periodic square box,
  square-lattice start melted for 20 N events; then ``--repeats`` windows of max(2·10⁵, 2 N)
  events, each timed on the wall clock and in process CPU time (medians are quoted);
* **paper friction** — the paper's physics (velocity-dependent restitution, rolling and kinetic
  friction, walls α = 0.9, β = −0.85) at the paper's area fraction (0.157: 500 spheres of
  d = 5 mm in 0.25 m × 0.25 m; the box grows with N), from a thermalised start (N ≤ 10⁴) to rest;
* **cell widths** — the elastic disks of ``--cell-n`` spheres with cells at least
  ``--cell-factors`` diameters wide (default 1): fewer crossings, more spheres per prediction;
* **start-up** — a cold compile of the paper's composition (empty caches, a fresh process), one more
  composition, a cached process start (import, build, first events), as medians of fresh processes,
  and ``granframe reproduce``'s compile step from empty caches (every combination it runs).

Per row it prints events/s, pair collisions/s, ns/event, events per pair collision, the fractions
of cell crossings and stale predictions, wall and CPU time. The Markdown page names the commit,
the machine, numba's version and the targets (issue 8), and says which are met::

    python benchmarks/engine.py                                  # everything (~15 min on 2 cores)
    python benchmarks/engine.py --sizes 1024 4096 --friction 500 --no-startup   # a quick look
    python benchmarks/engine.py --markdown docs/performance.md   # regenerate the page
    python benchmarks/engine.py --notes-only docs/performance.md # only the notes part, figures untouched

The machine is noisy when shared: run it alone, and read wall and CPU time together. The page
says how many processors other processes kept busy during the run (from ``/proc/stat``).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numba

import granframe as gf
from granframe.engine.compiled import CompiledScheduler

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER_PHI = 500 * math.pi * 0.0025**2 / 0.25**2  #: the paper's area fraction, 0.157

#: (system, N) -> pair collisions/s (elastic disks) or events/s (friction) wanted by issue 8
TARGETS = {("elastic disks", 1024): 1.7e6, ("elastic disks", 4096): 1.7e6, ("elastic disks", 65536): 8e5,
           ("elastic disks", 1_000_000): 3.2e5, ("paper friction", 500): 1.5e6, ("paper friction", 10_000): 1.5e6}


def elastic_disks(n, phi=0.3, seed=1, radius=0.5e-3, cell_factor=1.0):
    """N elastic hard disks on a square lattice in a periodic box at area fraction phi (cells at least
    ``cell_factor`` diameters wide)."""
    side = math.sqrt(n * math.pi * radius**2 / phi)
    state = gf.lattice_state(n, size=(side, side), radius=radius, rms_speed=1.0, seed=seed)
    scheduler = "compiled" if cell_factor == 1.0 else CompiledScheduler(cell_factor=cell_factor)
    return gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Periodic((side, side)),
                         scheduler=scheduler)


def paper_friction(n, seed=1):
    """The paper's physics for N spheres at the paper's area fraction, thermalised start."""
    side = math.sqrt(n * math.pi * 0.0025**2 / PAPER_PHI)
    start = gf.paper_initial_state(n=n, seed=seed, size=(side, side))
    return gf.Simulation(start, gf.VelocityDependentRestitution(), gf.RollingKineticFriction(),
                         gf.Walls((side, side), alpha=0.9, beta=-0.85))


def timed(sim, **run):
    """(counts, wall s, cpu s) of one sim.run(**run)."""
    c0 = sim.event_counts
    w0, p0 = time.perf_counter(), time.process_time()
    sim.run(**run)
    wall, cpu = time.perf_counter() - w0, time.process_time() - p0
    c1 = sim.event_counts
    return {k: c1[k] - c0[k] for k in c1}, wall, cpu


def row(system, n, counts, wall, cpu, extra=""):
    events = sum(counts.values())
    return {"system": system, "n": n, "events": events, "pairs": counts["pair"], "wall": wall, "cpu": cpu,
            "events/s": events / wall, "pairs/s": counts["pair"] / wall, "ns/event": 1e9 * wall / events,
            "events/s CPU": events / cpu, "pairs/s CPU": counts["pair"] / cpu,
            "events/pair": events / max(counts["pair"], 1), "crossings": counts["cell"] / events,
            "stale": counts["stale"] / events, "extra": extra}


def median_row(rows):
    out = dict(rows[0])
    for key in ("wall", "cpu", "events/s", "pairs/s", "events/s CPU", "pairs/s CPU", "ns/event", "events/pair",
                "crossings", "stale"):
        out[key] = statistics.median(r[key] for r in rows)
    out["runs"] = len(rows)
    return out


def print_row(r):
    print(f"{r['system']:15s} N={r['n']:>8d}  events/s={r['events/s']:9.3e}  pairs/s={r['pairs/s']:9.3e}  "
          f"CPU: events/s={r['events/s CPU']:9.3e}  pairs/s={r['pairs/s CPU']:9.3e}  "
          f"ns/event={r['ns/event']:6.0f}  ev/pair={r['events/pair']:5.2f}  crossings={r['crossings']:.2f}  "
          f"stale={r['stale']:.3f}  wall={r['wall']:.3f} s  cpu={r['cpu']:.3f} s  {r['extra']}", flush=True)


def bench_disks(sizes, repeats):
    """Elastic disks of every size, their windows taken in turn (size after size, ``repeats`` rounds).

    The host's speed drifts over minutes; taking the sizes round-robin spreads each size's windows
    over the whole measurement instead of one stretch of it. Each row has the median and the range.
    """
    sims = {}
    for n in sizes:
        sims[n] = elastic_disks(n)
        sims[n].run(max_events=20 * n)  # melt the lattice
    windows = {n: [] for n in sizes}
    for _ in range(repeats):
        for n in sizes:
            windows[n].append(row("elastic disks", n, *timed(sims[n], max_events=max(200_000, 2 * n))))
    out = []
    for n in sizes:
        r = median_row(windows[n])
        r["pairs/s min"] = min(w["pairs/s"] for w in windows[n])
        r["pairs/s max"] = max(w["pairs/s"] for w in windows[n])
        r["extra"] = f"pairs/s over {repeats} windows {r['pairs/s min']:.3e} - {r['pairs/s max']:.3e}"
        print_row(r)
        out.append(r)
    return out


def bench_cells(n, factors, repeats):
    """Elastic disks of size n with cells at least each of ``factors`` diameters wide (windows in turn):
    wider cells mean fewer crossings but more spheres per prediction. Rows as :func:`bench_disks`."""
    sims = {f: elastic_disks(n, cell_factor=f) for f in factors}
    for sim in sims.values():
        sim.run(max_events=20 * n)
    windows = {f: [] for f in factors}
    for _ in range(repeats):
        for f in factors:
            windows[f].append(row(f"cells ≥ {f:g} σ", n, *timed(sims[f], max_events=max(200_000, 2 * n))))
    out = []
    for f in factors:
        r = median_row(windows[f])
        r["extra"] = f"cell factor {f:g}"
        print_row(r)
        out.append(r)
    return out


def bench_friction(n, repeats):
    rows = []
    for seed in range(1, repeats + 1):
        w0 = time.perf_counter()
        sim = paper_friction(n, seed)
        start = time.perf_counter() - w0
        counts, wall, cpu = timed(sim, until_rest=True)
        rows.append(row("paper friction", n, counts, wall, cpu,
                        extra=f"start {start:.2f} s, t_rest {sim.time:.2f} s"))
        rows[-1]["start"] = start
        rows[-1]["t_rest"] = sim.time
    r = median_row(rows)
    r["start"] = statistics.median(x["start"] for x in rows)
    r["t_rest"] = statistics.median(x["t_rest"] for x in rows)
    r["extra"] = f"start {r['start']:.2f} s, run to rest at t = {r['t_rest']:.2f} s (median of {len(rows)} seeds)"
    print_row(r)
    return r


STARTUP = """
import sys, time
t0 = time.perf_counter()
import granframe as gf
from granframe.engine.compiled import CompiledScheduler
t1 = time.perf_counter()
st = gf.lattice_state(50, seed=1)
if sys.argv[1] == "paper":
    physics = gf.VelocityDependentRestitution(), gf.RollingKineticFriction()
else:  # another composition: what one more costs once the shared kernels are cached
    physics = gf.ConstantRestitution(0.9, -0.5), gf.RollingFriction()
sim = gf.Simulation(st, *physics, gf.Walls((0.25, 0.25), alpha=0.9, beta=-0.85))
sim.run(max_events=100)
print(t1 - t0, time.perf_counter() - t1, flush=True)
from granframe.engine import ahead
ahead.collect(wait=True)  # a compile helper's time counts in this process's wall and CPU time
"""


def child_env(**extra) -> dict:
    """The environment of a timed start-up process: this one's, with Python's bytecode cache on (a default
    Python writes and reads ``__pycache__``; ``PYTHONDONTWRITEBYTECODE``, set on some build machines, would
    have every process compile granframe's modules from source), plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(extra)
    return env


def timed_child(code: str, env: dict, *args: str) -> tuple[float, float, str]:
    """(wall s, CPU s, standard output) of a fresh Python process running ``code`` with ``args``."""
    w = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True, text=True, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return time.perf_counter() - w, cpu, out.stdout


def bench_startup(repeats):
    """Medians over fresh processes, each (wall s, CPU s): the paper's composition compiled with empty
    caches, one more composition compiled once the shared kernels are cached, a process that loads
    everything from the cache; and, in that last process, the wall seconds of ``import granframe`` and of
    building and running the simulation. Then two floors of a numba process (:func:`bare_numba_process`,
    :func:`cached_numba_process`) and ``granframe reproduce``'s compile step (:func:`bench_reproduce_compile`)."""
    def once(env, composition):
        wall, cpu, out = timed_child(STARTUP, env, composition)
        return wall, cpu, *map(float, out.split()[:2])

    colds, more, warms = [], [], []
    for _ in range(max(1, repeats // 2)):
        with tempfile.TemporaryDirectory() as tmp:
            env = child_env(GRANFRAME_CACHE_DIR=os.path.join(tmp, "gf"), NUMBA_CACHE_DIR=os.path.join(tmp, "nb"))
            colds.append(once(env, "paper"))
            more.append(once(env, "other"))
            warms += [once(env, "paper") for _ in range(repeats)]
    med = [tuple(statistics.median(x[k] for x in runs) for k in range(2)) for runs in (colds, more, warms)]
    imp = statistics.median(w[2] for w in warms)
    build = statistics.median(w[3] for w in warms)
    bare, called = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):  # interleaved
            bare.append(bare_numba_process())
            called.append(cached_numba_process(tmp))
    floor = tuple(statistics.median(x) for x in (bare, called))
    print(f"start-up (wall s, CPU s): cold process {med[0][0]:.1f}, {med[0][1]:.1f}; one more composition "
          f"{med[1][0]:.1f}, {med[1][1]:.1f}; cached process {med[2][0]:.2f}, {med[2][1]:.2f} (import {imp:.2f} s, "
          f"build and run {build:.2f} s); a process that only imports numba {floor[0]:.2f} s, one that also calls "
          f"one function from numba's cache {floor[1]:.2f} s",
          flush=True)
    return med[0], med[1], med[2], imp, build, floor, bench_reproduce_compile()


REPRODUCE_COMPILE = """
from granframe.paper.runs import compile_plan
print(compile_plan(processes=2))
"""


def bench_reproduce_compile() -> tuple[float, float, int]:
    """(wall s, CPU s, loops) of ``granframe reproduce``'s first step in a fresh process with empty caches:
    the event loops of every physics combination it runs, cold ones in 2 worker processes at once."""
    with tempfile.TemporaryDirectory() as tmp:
        env = child_env(GRANFRAME_CACHE_DIR=os.path.join(tmp, "gf"), NUMBA_CACHE_DIR=os.path.join(tmp, "nb"))
        wall, cpu, out = timed_child(REPRODUCE_COMPILE, env)
    loops = int(out.split()[-1])
    print(f"granframe reproduce's compile step, empty caches: {loops} loops in {wall:.1f} s wall, {cpu:.1f} s CPU "
          f"({wall / loops:.1f} s wall per loop)", flush=True)
    return wall, cpu, loops


def bare_numba_process() -> float:
    """Wall seconds of a fresh Python process that imports numba and exits."""
    w = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numba"], env=child_env(), check=True)
    return time.perf_counter() - w


CACHED_CALL = """
import numba, numpy
@numba.njit(cache=True)
def first(a):
    return a[0] + 1.0
first(numpy.zeros(3))
"""


def cached_numba_process(tmp) -> float:
    """Wall seconds of a fresh Python process that imports numba and calls one trivial function from numba's
    cache (filled by a first, untimed process in ``tmp``): what a plain numba code pays for a cached start,
    numba's registries included."""
    module = os.path.join(tmp, "cached_call.py")
    env = child_env(NUMBA_CACHE_DIR=os.path.join(tmp, "nb"))
    if not os.path.exists(module):
        with open(module, "w") as fh:
            fh.write(CACHED_CALL)
        subprocess.run([sys.executable, module], env=env, check=True)
    w = time.perf_counter()
    subprocess.run([sys.executable, module], env=env, check=True)
    return time.perf_counter() - w


def machine() -> str:
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as fh:
            model = next(line.split(":", 1)[1].strip() for line in fh if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, numba {numba.__version__}"


def commit() -> str:
    try:
        out = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        dirty = subprocess.run(["git", "-C", ROOT, "status", "--porcelain", "granframe", "benchmarks"],
                               capture_output=True, text=True).stdout.strip()
        return out.stdout.strip() + (" (with uncommitted changes)" if dirty else "")
    except OSError:
        return "unknown"


def busy_jiffies() -> int:
    """CPU time (clock ticks, all processors) the machine spent outside idle and iowait since boot."""
    with open("/proc/stat") as fh:
        fields = [int(x) for x in fh.readline().split()[1:]]
    return sum(fields) - fields[3] - fields[4]


def own_cpu() -> float:
    """CPU seconds of this process and of the children it waited for."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def other_load(start, wall) -> float:
    """Mean number of processors that other processes kept busy since ``start`` = (jiffies, own CPU s)."""
    ticks = os.sysconf("SC_CLK_TCK")
    busy = (busy_jiffies() - start[0]) / ticks - (own_cpu() - start[1])
    return max(0.0, busy / wall)


def markdown(rows, startup, load, path, args, others=None):
    fmt = "| {system} | {n} | {events/s:.3g} | {pairs/s:.3g} | {events/s CPU:.3g} | {pairs/s CPU:.3g} " \
          "| {ns/event:.0f} | {events/pair:.2f} | {crossings:.2f} | {stale:.3f} | {wall:.2f} | {cpu:.2f} |"
    lines = [
        "# Performance of the engine",
        "",
        f"Generated by `python benchmarks/engine.py {' '.join(sys.argv[1:])}` at commit `{commit()}` on "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}: {machine()}. Load average before the run: {load}; "
        f"other processes kept {others:.2f} processors busy on average during it"
        f"{' (an idle machine)' if others < 0.1 else ': the figures are low'}. "
        "Do not edit by hand: rerun the script.",
        "",
        "Elastic disks: hard disks without substrate at area fraction 0.3 in a periodic box, square-lattice start "
        "melted for 20 N events, medians of the measurement windows. Paper friction: the paper's physics at its "
        f"area fraction {PAPER_PHI:.3f} (the box grows with N), thermalised start (about 1000 elastic collisions per "
        "sphere, not timed in the rates), run to rest; medians over seeds. *Events* include cell crossings and "
        "discarded (stale) predictions; *pair collisions* count only those. Rows *cells ≥ f σ*: the elastic disks "
        "with cells at least f contact distances wide instead of 1 (fewer crossings, more spheres per prediction). "
        "Rates are per second of wall clock and, beside them, per second of the process's CPU time. "
        "On this 2-core virtual machine a second busy process slows the loop a great deal (CPU time included: "
        "the two share caches and the host's cores), so the page says how busy the other processes kept the "
        "machine; the elastic-disk windows are taken size after size in turn, and the range over windows is shown. "
        "Rates from different hours are not comparable, and comparisons with another code are made only in "
        "interleaved runs (A B A B).",
        "",
        "| system | N | events/s | pair collisions/s | events/s (CPU) | pair collisions/s (CPU) | ns/event "
        "| events/collision | crossings | stale | wall s | CPU s |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    lines += [fmt.format(**r) for r in rows]
    spread = [r for r in rows if "pairs/s min" in r]
    if spread:
        lines += ["", "Elastic disks, pair collisions/s over the windows (min – max): " + "; ".join(
            f"N = {r['n']}: {r['pairs/s min']:.3g} – {r['pairs/s max']:.3g}" for r in spread) + "."]
    if any(r["system"] == "paper friction" for r in rows):
        lines += ["", "Paper friction runs: " + "; ".join(f"N = {r['n']}: {r['extra']}" for r in rows
                                                          if r["system"] == "paper friction") + "."]
    if startup:
        cold, more, warm, imp, build, floor, study = startup
        lines += ["", f"Start-up (fresh processes with Python's bytecode cache on; wall s, CPU s): the paper's "
                      f"composition compiled with empty caches "
                      f"{cold[0]:.1f} s, {cold[1]:.1f} s (the kernels every loop shares included; a compile helper "
                      f"process, `granframe.engine.ahead`, compiles part of them beside it, and the CPU time is "
                      f"both processes'); one more composition, the shared kernels cached, {more[0]:.1f} s, "
                      f"{more[1]:.1f} s; a process that loads "
                      f"everything from the cache {warm[0]:.2f} s, {warm[1]:.2f} s, of which `import granframe` "
                      f"is {imp:.2f} s and building and running the simulation {build:.2f} s (numba's typing and "
                      f"lowering registries are not loaded: granframe's kernels are read from the cache without "
                      f"them, `granframe.core.startup`); the rest is Python's own start and exit. A fresh "
                      f"process that only imports numba and exits takes {floor[0]:.2f} s, the floor under any cached "
                      f"start of granframe; one that also calls a one-line function from numba's cache "
                      f"{floor[1]:.2f} s (numba loads its registries first). "
                      f"`granframe reproduce` compiles the loops of its {study[2]} physics combinations first, "
                      f"cold ones in 2 worker processes at once: with empty caches, in a fresh process, "
                      f"{study[0]:.1f} s wall, {study[1]:.1f} s CPU."]
    lines += ["", "## Against the targets (issue 8)", "",
              "| target | measured | met? |", "| --- | --- | --- |"]
    def verdict(value, want, at_most=False):
        ok = value <= want if at_most else value >= want
        return "yes" if ok else f"no: {100 * abs(1 - value / want):.0f} % {'over' if at_most else 'short'}"

    for (system, n), want in TARGETS.items():
        got = next((r for r in rows if r["system"] == system and r["n"] == n), None)
        key = "pairs/s" if system == "elastic disks" else "events/s"
        what = "pair collisions/s" if system == "elastic disks" else "events/s"
        if got is None:
            lines.append(f"| {system}, N = {n}: ≥ {want:.2g} {what} | not measured in this run | – |")
        else:
            lines.append(f"| {system}, N = {n}: ≥ {want:.2g} {what} | wall {got[key]:.3g}; CPU {got[key + ' CPU']:.3g} "
                         f"| wall {verdict(got[key], want)}; CPU {verdict(got[key + ' CPU'], want)} |")
    if startup:
        per_loop = study[0] / study[2]
        lines.append(f"| compile ≤ 10 s per composition | first {cold[0]:.1f} s wall, {cold[1]:.1f} s CPU; one more "
                     f"{more[0]:.1f} s wall, {more[1]:.1f} s CPU; `granframe reproduce`'s {study[2]} in {study[0]:.1f} "
                     f"s wall ({per_loop:.1f} s each, 2 workers) | first: {verdict(cold[0], 10, True)}; one more: "
                     f"{verdict(more[0], 10, True)}; reproduce: {verdict(per_loop, 10, True)} (wall) |")
        lines.append(f"| cached process start ≤ 0.5 s | {warm[0]:.2f} s wall, {warm[1]:.2f} s CPU (a process that "
                     f"only imports numba: {floor[0]:.2f} s) | wall {verdict(warm[0], 0.5, True)}; CPU "
                     f"{verdict(warm[1], 0.5, True)}; above that floor {warm[0] - floor[0]:.2f} s |")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n\n" + notes_section() + "\n")
    print(f"wrote {path}")


NOTES = os.path.join(ROOT, "benchmarks", "performance-notes.md")  #: the page's prose, profiles and comparisons
NOTES_BEGIN = "<!-- notes: begin -->"
NOTES_END = "<!-- notes: end -->"


def notes_section() -> str:
    """benchmarks/performance-notes.md between the page's notes markers, with the commit it was read at."""
    body = open(NOTES).read().strip() if os.path.exists(NOTES) else ""
    return (f"{NOTES_BEGIN}\n*Below: `benchmarks/performance-notes.md` at commit `{commit()}`.*\n\n{body}\n"
            f"{NOTES_END}")


def refresh_notes(path):
    """Put the notes as they are now into the page at ``path`` and leave its measured part as it was."""
    page = open(path).read()
    if NOTES_BEGIN not in page:
        sys.exit(f"{path} has no notes markers ({NOTES_BEGIN}): regenerate it with --markdown")
    replace_section(path, notes_section(), NOTES_BEGIN, NOTES_END)


def replace_section(path, text, begin, end):
    """Put ``text`` (a section from the marker ``begin`` to ``end``) in place of that section of the page at
    ``path``, or at its end if it has none (a new page if there is none)."""
    page = open(path).read() if os.path.exists(path) else ""
    if begin in page:
        head, rest = page.split(begin, 1)
        page = head + text + rest.split(end, 1)[1]
    else:
        page = page.rstrip("\n") + ("\n\n" if page else "") + text + "\n"
    with open(path, "w") as fh:
        fh.write(page)
    print(f"wrote {path}")


def publish_section(text, path, begin, end):
    """Print a generated section and, if ``path`` is given, put it in place of its section of that page."""
    print(text)
    if path:
        replace_section(path, text, begin, end)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="*", default=[1024, 4096, 65536, 1_000_000],
                    help="N of the elastic-disk runs")
    ap.add_argument("--friction", type=int, nargs="*", default=[500, 10_000], help="N of the paper friction runs")
    ap.add_argument("--repeats", type=int, default=5, help="windows (disks) or seeds (friction) per size")
    ap.add_argument("--cell-factors", type=float, nargs="*", default=[1.5, 2.0],
                    help="also run the elastic disks of --cell-n with cells at least this many diameters wide")
    ap.add_argument("--cell-n", type=int, default=4096, help="N of the cell-width runs")
    ap.add_argument("--no-startup", action="store_true", help="skip the start-up measurement")
    ap.add_argument("--markdown", help="write the page (e.g. docs/performance.md)")
    ap.add_argument("--notes-only", metavar="PAGE",
                    help="measure nothing: put benchmarks/performance-notes.md as it is now into PAGE, a page this "
                         "script wrote, and leave its figures as they were")
    args = ap.parse_args()
    if args.notes_only:
        refresh_notes(args.notes_only)
        return
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    print(f"{machine()}; commit {commit()}; load {load}")
    start, t0 = (busy_jiffies(), own_cpu()), time.perf_counter()
    elastic_disks(64).run(max_events=10)  # compile or load the loops before timing
    paper_friction(20).run(max_events=10)
    rows = bench_disks(args.sizes, args.repeats)
    if args.cell_factors:
        rows += bench_cells(args.cell_n, args.cell_factors, args.repeats)
    rows += [bench_friction(n, args.repeats) for n in args.friction]
    startup = None if args.no_startup else bench_startup(args.repeats)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    others = other_load(start, time.perf_counter() - t0)
    print(f"peak memory of this process: {peak:.0f} MB; other processes kept {others:.2f} processors busy")
    if args.markdown:
        markdown(rows, startup, load, args.markdown, args, others)


if __name__ == "__main__":
    main()
