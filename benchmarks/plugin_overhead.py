"""Events per second with plug-in strategies against the equivalent built-ins (same trajectory).

Three pairs, each run on an identical start for the same number of events, the plug-in's
parameters chosen so that the physics is exactly the built-in's (the final states are compared
bit for bit):

* TC wrapper (granframe-tc, a KernelSource around the built-in rule) with ``t_c = 0`` against the
  bare ``ConstantRestitution(0.9, -0.85)``; 500 spheres, the paper's substrate and walls.
* The tutorial's elastic-threshold rule (docs/tutorial; a plain user kernel) with ``v_elastic = 0``
  against ``ConstantRestitution(0.95, -1, t_contact=0)``; 2000 spheres, free flight, periodic box.
* Vertical spin (granframe-spin) with ``beta = -1`` and ``mu_spin = 0``: ``SpinCollision`` and the
  ``SpinningFriction`` wrapper around the paper's substrate, against the built-ins; 500 spheres.

Each variant is compiled and warmed up first; then ``--repeats`` runs alternate between the
variants and the median events/s (all events, cell crossings included) is printed with the ratio
plug-in / built-in. Run: ``python benchmarks/plugin_overhead.py [--events N] [--repeats R]``;
``--markdown benchmarks/performance-notes.md`` also puts the table in its section of that page.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import granframe as gf

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- plugin overhead: begin -->", "<!-- plugin overhead: end -->"
#: most a plug-in may cost against the equivalent built-in (issue 8): plug-in / built-in events/s ≥ this
BOUND = 0.9


def tutorial_rule():
    """Import the tutorial's rule module from the code block in docs/tutorial (as a reader would save it)."""
    text = (ROOT / "docs" / "tutorial" / "write-your-own-collision-rule.md").read_text(encoding="utf-8")
    code = re.search(r'```python title="granframe_threshold.py"\n(.*?)```', text, re.S).group(1)
    folder = Path(tempfile.gettempdir()) / "granframe-tutorial-benchmark"
    folder.mkdir(exist_ok=True)
    path = folder / "granframe_threshold.py"
    if not path.exists() or path.read_text() != code:
        path.write_text(code)
    sys.path.insert(0, str(folder))
    from granframe_threshold import ThresholdRestitution

    return ThresholdRestitution


def scenarios():
    from granframe_spin import SpinCollision, SpinningFriction
    from granframe_tc import TCModel

    paper = gf.lattice_state(500, size=(0.25, 0.25), seed=7)
    paper.set_rolling()
    box = (0.25, 0.25)
    sub = gf.RollingKineticFriction()
    const = gf.ConstantRestitution(0.9, -0.85)
    tc = TCModel(0.0, const)
    gas = gf.lattice_state(2000, size=(0.4, 0.4), seed=8)
    threshold = tutorial_rule()(0.95, -1.0, 0.0)
    plain = gf.ConstantRestitution(0.95, -1.0, t_contact=0.0)
    smooth = gf.ConstantRestitution(0.9, -1.0)
    spin = SpinCollision(0.9, -1.0)
    spin_sub = SpinningFriction(mu_spin=0.0, inner=sub)
    return [
        ("TC wrapper, t_c = 0", paper,
         (const, sub, gf.Walls(box, rule=const)), (tc, sub, gf.Walls(box, rule=tc))),
        ("tutorial threshold rule, v_elastic = 0", gas,
         (plain, gf.NoSubstrate(), gf.Periodic((0.4, 0.4))), (threshold, gf.NoSubstrate(), gf.Periodic((0.4, 0.4)))),
        ("vertical spin, beta = -1, mu_spin = 0", paper,
         (smooth, sub, gf.Walls(box, rule=smooth)), (spin, spin_sub, gf.Walls(box, rule=spin))),
    ]


def timed(start, strategies, events):
    sim = gf.Simulation(start, *strategies)
    t0 = time.perf_counter()
    sim.run(max_events=events)
    wall = time.perf_counter() - t0
    n = sum(sim.event_counts.values())
    return n / wall, sim.state.table, n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--events", type=int, default=400_000, help="events per run (default 400000)")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per variant (default 7)")
    ap.add_argument("--markdown", metavar="PAGE", help="put the table in its section of this Markdown page")
    args = ap.parse_args(argv)
    print(f"{'case':42s} {'built-in ev/s':>14s} {'plug-in ev/s':>14s} {'ratio':>7s}  trajectory")
    rows = []
    for name, start, builtin, plugin in scenarios():
        _, ref, n_ref = timed(start, builtin, args.events)  # compile + warm up
        _, alt, n_alt = timed(start, plugin, args.events)
        same = n_ref == n_alt and np.array_equal(ref, alt)
        rates = {"builtin": [], "plugin": []}
        for _ in range(args.repeats):
            rates["builtin"].append(timed(start, builtin, args.events)[0])
            rates["plugin"].append(timed(start, plugin, args.events)[0])
        b = statistics.median(rates["builtin"])
        p = statistics.median(rates["plugin"])
        print(f"{name:42s} {b:14.4g} {p:14.4g} {p / b:7.3f}  {'identical' if same else 'DIFFERENT'}")
        rows.append((name, b, p, same))
    if args.markdown:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        import engine  # the page's provenance and section writer

        lines = [BEGIN, f"Generated by `python benchmarks/plugin_overhead.py --events {args.events} --repeats "
                        f"{args.repeats} --markdown benchmarks/performance-notes.md` at {engine.commit()} "
                        f"({engine.machine()}).", "",
                 "Plug-in strategies against the built-ins they reduce to (the same trajectory, compared bit for "
                 f"bit; events/s of {args.events} events, medians of {args.repeats} alternating runs). Issue 8 "
                 f"bounds the cost of a plug-in at 10 %: plug-in / built-in ≥ {BOUND}.", "",
                 "| case | built-in events/s | plug-in events/s | plug-in / built-in | trajectory | within the bound |",
                 "| --- | ---: | ---: | ---: | --- | --- |"]
        lines += [f"| {name} | {b:.3g} | {p:.3g} | {p / b:.3f} | {'identical' if same else 'different'} | "
                  f"{'yes' if p / b >= BOUND else 'no'} |" for name, b, p, same in rows]
        lines.append(END)
        engine.publish_section("\n".join(lines), args.markdown, BEGIN, END)


if __name__ == "__main__":
    main()
