"""Where the event loop's time goes, per kind of event and per step: a cycle-counter probe of the loop.

``loop_profile.py`` samples the compiled loop, but LLVM inlines nearly everything into ``run``, so
its functions do not say what an event of each kind costs. This script copies the ``granframe``
package into a temporary directory, inserts reads of the CPU's time-stamp counter (LLVM's
``readcyclecounter``) into that copy of the loop template at named places, and runs a system of
``benchmarks/engine.py`` with it in a fresh process with empty caches. The repository is not
touched. It prints, per kind of event: the counter ticks of the event's own work, of predicting the
changed spheres anew and of their queue updates; for cell crossings also the ticks of moving the
sphere between the cell lists, of scanning the three new cells and of predicting the next crossing;
the candidate spheres checked; and the loop's rate with and without the probes, run after run in
fresh processes (the probes' own cost: each read takes some ticks, printed too).

Ticks are those of the time-stamp counter (constant rate, printed in ticks per second), not core
cycles; shares and ratios between steps are what carry over. Systems as in ``loop_profile.py``::

    python benchmarks/event_cycles.py                        # elastic disks, N = 4096, 4·10⁶ events
    python benchmarks/event_cycles.py --n 65536 --events 8000000
    python benchmarks/event_cycles.py --system friction --n 10000
    python benchmarks/event_cycles.py --markdown benchmarks/performance-notes.md   # the system's section there

The probes are inserted by text: if the loop template changes where they go, the script stops and
names the place it could not find.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "benchmarks"))


def markers(system: str) -> tuple[str, str]:
    """The page markers of a system's section (one section per system)."""
    return f"<!-- cycles {system}: begin -->", f"<!-- cycles {system}: end -->"


#: event kinds as the probes number them
KINDS = ("parked", "cell crossing", "stale", "pair", "wall", "segment end")
# slots of the loop's ``result`` array the probes add to (slot 0 is the loop's own TIME); cross_cell and
# scan_cell see no result array and add to four spare slots at the end of ``settings`` (copied into
# the result slots below after the run)
BODY, PREDICT, QUEUE = 1, 2, 3  # + 3 * kind
POP, MOVE, SCAN3, CROSSING, CANDIDATES = 19, 20, 21, 22, 23
EVENTS = 24  # + kind: events of each kind
SLOTS = 30
SPARE = 4

PROBE_MODULE = '''
from llvmlite import ir
from numba import types
from numba.core.extending import intrinsic


@intrinsic
def rdtsc(typingctx):
    """The CPU's time-stamp counter (LLVM readcyclecounter), ticks."""
    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=ir.FunctionType(ir.IntType(64), []))
        return builder.call(fn, [])
    return types.int64(), codegen
'''

#: (where, what): each ``where`` must occur exactly once in the loop template
PREDICT_CALL = ("                predict(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, "
                "bnd_params, k, t)\n")
QUEUE_CALL = "                queue.update(key, block_min, block_arg, tree_key, tree_block, pred_t, k)\n"
PROBES = [
    ("from granframe.core.kernel import kernel\n",
     "from granframe.core.kernel import kernel\nfrom granframe.core.probe import rdtsc\n"),
    ("        if predict_all:\n            size = P.shape[0]\n",
     "        c0 = rdtsc()\n        kind = 0\n        if predict_all:\n            size = P.shape[0]\n"),
    ("            if pred_t[i, CROSSING_TIME] < pred_t[i, EVENT_TIME]:\n                counts[EV_CELL] += 1\n",
     f"            result[{POP}] += rdtsc() - c0\n"
     "            if pred_t[i, CROSSING_TIME] < pred_t[i, EVENT_TIME]:\n"
     "                kind = 1\n                counts[EV_CELL] += 1\n"),
    ("                    counts[EV_STALE] += 1\n",
     "                    kind = 2\n                    counts[EV_STALE] += 1\n"),
    ("                    counts[EV_PAIR] += 1\n",
     "                    kind = 3\n                    counts[EV_PAIR] += 1\n"),
    ("                counts[EV_WALL] += 1\n", "                kind = 4\n                counts[EV_WALL] += 1\n"),
    ("            elif pred_i[i, KIND] == SEGMENT_END:\n",
     "            elif pred_i[i, KIND] == SEGMENT_END:\n                kind = 5\n"),
    ("        for q in range(size):\n            k = np.int64(tags[q, CLUSTER])\n            if repredict:\n"
     + PREDICT_CALL + "            if not predict_all:\n" + QUEUE_CALL,
     "        c1 = rdtsc()\n        cq = 0\n"
     "        for q in range(size):\n            k = np.int64(tags[q, CLUSTER])\n            if repredict:\n"
     + PREDICT_CALL + "            if not predict_all:\n                cz = rdtsc()\n" + QUEUE_CALL
     + "                cq += rdtsc() - cz\n"
     "        c2 = rdtsc()\n"
     "        if not predict_all:  # the set-up's predictions are no event\n"
     f"            result[{BODY} + 3 * kind] += c1 - c0\n"
     f"            result[{PREDICT} + 3 * kind] += c2 - c1 - cq\n"
     f"            result[{QUEUE} + 3 * kind] += cq\n"
     f"            result[{EVENTS} + kind] += 1.0\n"),
    ("    cx, cy, dx, dy = cells.move_across(P, tags, cell_head, cell_links, pred_i, settings, settings_int, i)\n",
     "    m0 = rdtsc()\n"
     "    cx, cy, dx, dy = cells.move_across(P, tags, cell_head, cell_links, pred_i, settings, settings_int, i)\n"
     "    m1 = rdtsc()\n"),
    ("                             mi, cn, t, best, images)\n    pred_t[i, EVENT_TIME] = best\n"
     "    cells.predict_crossing(P, tags, pred_t, pred_i, settings, settings_int, i, t)\n    return False\n",
     "                             mi, cn, t, best, images)\n    pred_t[i, EVENT_TIME] = best\n"
     "    m2 = rdtsc()\n"
     "    cells.predict_crossing(P, tags, pred_t, pred_i, settings, settings_int, i, t)\n"
     "    m3 = rdtsc()\n    settings[-4] += m1 - m0\n    settings[-3] += m2 - m1\n"
     "    settings[-2] += m3 - m2\n    return False\n"),
]


def instrumented_package(tmp: str) -> str:
    """A copy of granframe under ``tmp`` with the probes in its loop template; returns the directory to import from."""
    dest = os.path.join(tmp, "pkg")
    shutil.copytree(os.path.join(ROOT, "granframe"), os.path.join(dest, "granframe"),
                    ignore=shutil.ignore_patterns("__pycache__"))
    with open(os.path.join(dest, "granframe", "core", "probe.py"), "w") as fh:
        fh.write(PROBE_MODULE)
    path = os.path.join(dest, "granframe", "engine", "loop.py")
    text = open(path).read()
    for where, what in PROBES:
        if text.count(where) != 1:
            sys.exit(f"event_cycles: the loop template (granframe/engine/loop.py) no longer has exactly one\n{where}"
                     "\n(the place of a probe): update PROBES in benchmarks/event_cycles.py")
        text = text.replace(where, what)
    # candidates: every pair check adds one to the last spare slot of ``settings``
    where = "        if j != i:\n            if images:\n"
    if text.count(where) != 1:
        sys.exit("event_cycles: scan_cell's candidate check moved: update benchmarks/event_cycles.py")
    text = text.replace(where, "        if j != i:\n            settings[-1] += 1.0\n            if images:\n")
    with open(path, "w") as fh:
        fh.write(text)
    # the copy's scheduler allocates the slots: every loop of the copy (a start protocol's too) writes them
    path = os.path.join(dest, "granframe", "engine", "compiled.py")
    text = open(path).read()
    for where, what in ((" = np.zeros(T.NSETTINGS)\n", f" = np.zeros(T.NSETTINGS + {SPARE})\n"),
                        (" = np.array([sim.time])\n", f" = np.concatenate(([sim.time], np.zeros({SLOTS - 1})))\n")):
        if text.count(where) != 1:
            sys.exit(f"event_cycles: granframe/engine/compiled.py no longer has exactly one {where.strip()!r}: "
                     "update benchmarks/event_cycles.py")
        text = text.replace(where, what)
    with open(path, "w") as fh:
        fh.write(text)
    return dest


def child(system: str, n: int, events: int, out: str, probed: bool) -> None:
    """Run the system in this process; write the window's event counts, wall time and probe slots."""
    import engine

    sim = engine.paper_friction(n) if system == "friction" else engine.elastic_disks(n)
    sim.run(max_events=1 if system == "friction" else 20 * n)
    sched = sim.scheduler
    if probed:
        sched.result[1:] = 0.0
        sched.settings[-SPARE:] = 0.0
    before = dict(sim.event_counts)
    t0 = time.perf_counter()
    if system == "friction":
        sim.run(until_rest=True)
    else:
        sim.run(max_events=events)
    wall = time.perf_counter() - t0
    counts = {k: int(sim.event_counts[k] - before[k]) for k in before}
    slots = [float(x) for x in sched.result] if probed else []
    if probed:
        slots[MOVE:CANDIDATES + 1] = [float(x) for x in sched.settings[-SPARE:]]
    with open(out, "w") as fh:
        json.dump({"counts": counts, "wall": wall, "slots": slots, "probed": probed}, fh)


def probe_cost() -> tuple[float, float]:
    """Ticks between two consecutive counter reads in compiled code (median of many), and the counter's
    ticks per second (over 0.5 s of wall clock)."""
    import numpy as np
    from numba import njit

    probe = {}
    exec(PROBE_MODULE, probe)  # the same counter read as the probed loop's
    rdtsc = probe["rdtsc"]

    @njit
    def gaps(out):
        for k in range(out.shape[0]):
            a = rdtsc()
            b = rdtsc()
            out[k] = b - a

    @njit
    def now():
        return rdtsc()

    out = np.zeros(100_000, dtype=np.int64)
    gaps(out)
    now()
    t0, c0 = time.perf_counter(), now()
    time.sleep(0.5)
    t1, c1 = time.perf_counter(), now()
    return float(np.median(out)), (c1 - c0) / (t1 - t0)


def run_child(pkg: str | None, system: str, n: int, events: int, tmp: str, tag: str) -> dict:
    """One fresh process on the instrumented copy ``pkg`` (None: the repository's package)."""
    out = os.path.join(tmp, f"{tag}.json")
    kind = "probed" if pkg else "plain"  # caches shared by the runs of one kind: only the first compiles
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, f"nb-{kind}"),
               GRANFRAME_CACHE_DIR=os.path.join(tmp, f"gf-{kind}"), MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (pkg or ROOT, env.get("PYTHONPATH")) if p)
    subprocess.run([sys.executable, __file__, "--child", system, str(n), str(events), out, str(int(pkg is not None))],
                   env=env, check=True)
    return json.load(open(out))


def report(system: str, n: int, probed: list[dict], plain: list[dict], gap: float, hz: float) -> list[str]:
    import statistics

    import engine

    r = probed[-1]
    counts, slots, wall = r["counts"], r["slots"], r["wall"]
    total = sum(slots[BODY + 3 * k] + slots[PREDICT + 3 * k] + slots[QUEUE + 3 * k] for k in range(len(KINDS)))
    per = {name: slots[EVENTS + k] for k, name in enumerate(KINDS)}
    if per["pair"] != counts["pair"] or per["cell crossing"] != counts["cell"]:
        sys.exit("event_cycles: the probes' event counts disagree with the loop's: the probes are misplaced")
    pairs = counts["pair"]
    events = sum(per.values())
    def rate(runs):  # events per second (the loop's counts: parked events are not among them)
        return statistics.median(sum(x["counts"].values()) / x["wall"] for x in runs)

    lines = [f"{'Paper friction' if system == 'friction' else 'Elastic disks'}, N = {n}: the loop with time-stamp "
             f"counter probes (this CPU's counter: {hz:.3g} ticks/s; two consecutive reads {gap:.0f} ticks apart; "
             f"the probed steps cover {total / (hz * wall):.0%} of the loop's wall time), in a fresh process. "
             f"Rates, medians of {len(plain)} runs each, run after run: "
             f"{rate(plain):.3g} events/s without the probes, {rate(probed):.3g} with them. Ticks per event of each "
             "kind (its own work, from the queue's top to its end; predicting the changed spheres anew; their "
             "queue updates), and per pair collision:",
             "",
             "| event | events per pair collision | own work | new predictions | queue updates "
             "| ticks per pair collision | share |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for k, name in enumerate(KINDS):
        m = per[name]
        if not m:
            continue
        b, p, q = (slots[s + 3 * k] for s in (BODY, PREDICT, QUEUE))
        lines.append(f"| {name} | {m / pairs:.3g} | {b / m:.0f} | {p / m:.0f} | {q / m:.0f} | "
                     f"{(b + p + q) / pairs:.0f} | {(b + p + q) / total:.1%} |")
    lines.append(f"| all | {events / pairs:.3g} | | | | {total / pairs:.0f} | 100 % |")
    cross = per["cell crossing"]
    full = 2 * counts["pair"] + counts["stale"] + counts["wall"] + per["segment end"]
    lines += ["", f"Reading the queue's top: {slots[POP] / events:.0f} ticks an event (in the events' own work)."]
    if cross:
        lines.append(f"A cell crossing's own work: moving the sphere between cell lists {slots[MOVE] / cross:.0f}, "
                     f"scanning the three new cells {slots[SCAN3] / cross:.0f}, predicting the next crossing "
                     f"{slots[CROSSING] / cross:.0f} ticks (a probe's read included in each).")
    lines.append(f"Candidate spheres checked (pair times computed): {slots[CANDIDATES] / pairs:.3g} per pair "
                 f"collision; full predictions (pair, stale, wall and segment-end events): {full / pairs:.3g} per "
                 "pair collision.")
    return lines


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        system, n, events, out, probed = sys.argv[2:7]
        child(system, int(n), int(events), out, probed == "1")
        return
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--system", choices=("disks", "friction"), default="disks", help="what to probe")
    ap.add_argument("--n", type=int, nargs="+", default=[4096], help="spheres (one table each)")
    ap.add_argument("--events", type=int, default=4_000_000, help="events measured after the melt (disks)")
    ap.add_argument("--runs", type=int, default=3, help="runs with and without the probes (interleaved)")
    ap.add_argument("--markdown", help="replace the cycles section of this page (between its markers)")
    args = ap.parse_args()
    import engine

    sizes = " ".join(map(str, args.n))
    system = " --system friction" if args.system == "friction" else ""
    events = "" if args.system == "friction" else f" --events {args.events}"
    begin, end = markers(args.system)
    lines = [begin, f"Generated by `python benchmarks/event_cycles.py{system} --n {sizes}{events} --runs {args.runs} "
                    f"--markdown benchmarks/performance-notes.md` at {engine.commit()} ({engine.machine()})."]
    with tempfile.TemporaryDirectory() as tmp:
        pkg = instrumented_package(tmp)
        gap, hz = probe_cost()
        for n in args.n:
            probed, plain = [], []
            for k in range(args.runs):
                plain.append(run_child(None, args.system, n, args.events, tmp, f"plain{n}-{k}"))
                probed.append(run_child(pkg, args.system, n, args.events, tmp, f"probed{n}-{k}"))
            lines += [""] + report(args.system, n, probed, plain, gap, hz)
    lines.append(end)
    engine.publish_section("\n".join(lines), args.markdown, begin, end)


if __name__ == "__main__":
    main()
