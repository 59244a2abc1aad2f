"""Two source trees' event loops side by side: interleaved fresh processes, pinned to one processor.

The way the performance notes compare a change with the code before it (``git worktree add`` gives
the second tree). Each process imports granframe from its tree, builds the elastic disks of
``benchmarks/engine.py`` (area fraction 0.3, periodic, square-lattice start), melts them for 20 N
events and times one window of ``--events`` events; processes alternate A B A B under ``taskset``
on one processor, each tree with its own caches, compiled in a first untimed pair. Prints pair
collisions per second of each process, the medians, and the median of the pairs' ratios A/B with
its range, which is what the notes quote (the machines drift too much for anything else)::

    git worktree add /tmp/base HEAD~1
    python benchmarks/ab_loop.py . /tmp/base --n 4096 --pairs 9
    python benchmarks/ab_loop.py . /tmp/base --n 1000000 --pairs 3 --events 4000000

``--setup-a`` / ``--setup-b`` run Python statements in that tree's processes before the system is
built, e.g. one tree against itself with a module constant changed::

    python benchmarks/ab_loop.py . . --n 32768 \
        --setup-a "import granframe.engine.compiled as c; c.PREFETCH_MIN_SPHERES = 0"
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

CHILD = """
import sys, time
sys.path.insert(0, 'benchmarks')
import engine
exec(sys.argv[1])
sim = engine.elastic_disks({n})
sim.run(max_events=20 * {n})
counts, wall, cpu = engine.timed(sim, max_events={events})
print(counts['pair'] / wall, sum(counts.values()))
"""


def once(tree: str, caches: str, n: int, events: int, cpu: int, setup: str = "") -> tuple[float, int]:
    """(pair collisions/s, events) of one process running ``tree``'s loop (``setup`` run first)."""
    env = dict(os.environ, PYTHONPATH=tree, GRANFRAME_CACHE_DIR=os.path.join(caches, "gf"),
               NUMBA_CACHE_DIR=os.path.join(caches, "nb"), MPLBACKEND="Agg")
    out = subprocess.run(["taskset", "-c", str(cpu), sys.executable, "-c", CHILD.format(n=n, events=events), setup],
                         cwd=tree, env=env, capture_output=True, text=True)
    if out.returncode:
        sys.exit(f"ab_loop: the process of {tree} failed:\n{out.stderr}")
    rate, done = out.stdout.split()
    return float(rate), int(done)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", help="tree A (a granframe checkout)")
    ap.add_argument("b", help="tree B")
    ap.add_argument("--n", type=int, default=4096, help="spheres")
    ap.add_argument("--pairs", type=int, default=9, help="timed A B pairs")
    ap.add_argument("--events", type=int, help="events in each timed window (default max(4e5, 2 N))")
    ap.add_argument("--cpu", type=int, default=1, help="processor the processes are pinned to")
    ap.add_argument("--setup-a", default="", help="Python statements run in A's processes before the system is built")
    ap.add_argument("--setup-b", default="", help="the same for B's processes")
    args = ap.parse_args()
    if args.n < 1 or args.pairs < 1:
        ap.error("--n and --pairs must be at least 1")
    events = args.events if args.events is not None else max(400_000, 2 * args.n)
    trees = [os.path.abspath(t) for t in (args.a, args.b)]
    with tempfile.TemporaryDirectory() as tmp:
        caches = [os.path.join(tmp, "a"), os.path.join(tmp, "b")]
        setups = (args.setup_a, args.setup_b)
        for tree, cache, setup in zip(trees, caches, setups):  # compile both loops, untimed
            once(tree, cache, args.n, events, args.cpu, setup)
        rates, ratios = ([], []), []
        for k in range(args.pairs):
            ra, ea = once(trees[0], caches[0], args.n, events, args.cpu, setups[0])
            rb, eb = once(trees[1], caches[1], args.n, events, args.cpu, setups[1])
            rates[0].append(ra)
            rates[1].append(rb)
            ratios.append(ra / rb)
            print(f"pair {k}: A {ra:.3e}  B {rb:.3e}  A/B {ra / rb:.3f}  (events {ea}, {eb})", flush=True)
    med = statistics.median
    print(f"N = {args.n}: A median {med(rates[0]):.3e}, B median {med(rates[1]):.3e} pair collisions/s; A/B median "
          f"of {args.pairs} pairs {med(ratios):.3f} (range {min(ratios):.3f}–{max(ratios):.3f})")


if __name__ == "__main__":
    main()
