"""Would neighbour lists with a skin cut the events per collision? Counts from the exact trajectory.

The engine finds partners in cells one contact distance σ wide: a full prediction looks at the
spheres of 3 × 3 cells, and a sphere that leaves its cell is an event (a crossing, with a scan of
the three new cells). A neighbour-list code instead gives each sphere the list of spheres within
σ + skin of it, built when its own displacement since the last build exceeds skin/2 (an event:
the rebuild, with a scan of the cells around it and a full prediction), and predicts against its
list only. This script runs the elastic disks of ``benchmarks/engine.py`` (area fraction 0.3,
periodic, melted for 20 N events) and samples the exact state every ``1/steps`` of a sphere's mean
free time. It prints, per skin: the rebuilds per pair collision (from the sampled displacements,
so slightly fewer than the exact count), the mean list length (neighbours within σ + skin), and
beside them what the cells give (crossings per pair collision, from the run's own counts, and the
spheres in 3 × 3 cells). It builds no neighbour list into the engine::

    python benchmarks/neighbour_lists.py                  # N = 4096
    python benchmarks/neighbour_lists.py --n 16384 --skins 0.1 0.3
"""

from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np
from scipy.spatial import cKDTree

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import engine  # noqa: E402  (benchmarks/engine.py: the systems)


def _image(d, side):
    """Minimum image of displacements d (m) in a periodic square box of side ``side`` (m)."""
    return d - side * np.round(d / side)


def main(n: int, skins, free_times: float, steps: int) -> None:
    sim = engine.elastic_disks(n)
    sim.run(max_events=20 * n)
    side = sim.boundary.size[0]
    sigma = 2.0 * float(sim.state.radius[0])
    c0, t0 = dict(sim.event_counts), sim.time
    sim.run(max_events=5 * n)  # the mean free time from the run itself
    pairs = sim.event_counts["pair"] - c0["pair"]
    tau = (sim.time - t0) * n / (2 * pairs)  # each pair collision ends a free flight of two spheres
    c0, t0 = dict(sim.event_counts), sim.time
    pos = sim.state.positions.copy()
    ref = {s: pos.copy() for s in skins}
    rebuilds = dict.fromkeys(skins, 0)
    neighbours = {s: [] for s in skins}
    for k in range(int(free_times * steps)):
        sim.run(until=t0 + (k + 1) * tau / steps)
        pos = sim.state.positions
        for s in skins:
            far = np.hypot(*_image(pos - ref[s], side).T) > 0.5 * s * sigma
            rebuilds[s] += int(far.sum())
            ref[s][far] = pos[far]
        if k % steps == 0:
            tree = cKDTree(np.mod(pos, side), boxsize=side)
            for s in skins:
                neighbours[s].append(2.0 * len(tree.query_pairs((1.0 + s) * sigma)) / n)
    counts = {key: sim.event_counts[key] - c0[key] for key in c0}
    pairs = counts["pair"]
    width = side / math.floor(side / sigma)
    cells9 = 9.0 * width * width * n / (side * side) - 1.0
    print(f"elastic disks, N = {n}, area fraction 0.3: mean free time {tau:.3g} s, sampled every {1 / steps:g} of it "
          f"over {free_times:g} free times ({pairs} pair collisions)")
    print(f"cells (the engine): {counts['cell'] / pairs:.2f} crossings per pair collision; a full prediction looks "
          f"at {cells9:.2f} other spheres (3 × 3 cells of {width / sigma:.3f} σ)")
    print("| skin (σ) | rebuilds per pair collision | list length | list length / 3 × 3 cells |")
    print("| ---: | ---: | ---: | ---: |")
    for s in skins:
        length = float(np.mean(neighbours[s]))
        print(f"| {s:g} | {rebuilds[s] / pairs:.2f} | {length:.2f} | {length / cells9:.2f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="spheres")
    ap.add_argument("--skins", type=float, nargs="*", default=[0.05, 0.1, 0.2, 0.3, 0.5],
                    help="skins, in contact distances σ")
    ap.add_argument("--free-times", type=float, default=10.0, help="mean free times sampled")
    ap.add_argument("--steps", type=int, default=50, help="samples per mean free time")
    args = ap.parse_args()
    main(args.n, args.skins, args.free_times, args.steps)
