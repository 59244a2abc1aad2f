"""Is the direct start equivalent to the paper's thermalised start? Two-sample Kolmogorov–Smirnov tests.

For N spheres in the paper's box (0.25 m × 0.25 m, elastic walls during the start, rms speed 0.4 m/s),
independent starts of each kind are drawn (one seed each) and their spheres pooled:

* ``paper``: lattice, random velocities, ~1000 elastic frictionless collisions per sphere (the reference);
* ``paper (other seeds)``: the same protocol with other seeds — the null row: what the test gives for
  two samples of one distribution (the spheres of one start are not independent of each other, so the
  p-values of the pooled test are only indicative; this row calibrates them);
* ``direct``: random sequential placement and Maxwell–Boltzmann velocities, then ``relax`` elastic
  collisions per sphere (0: none).

Observables per sphere: speed |v| (m/s), x and y (m), the gap to the nearest wall (m), the gap to the nearest
other sphere (m). Besides the KS statistic D and its p-value (scipy.stats.ks_2samp), two contact measures
are printed, where random placement and an equilibrium hard-disk fluid differ most: g(d⁺), the pair
correlation at contact (pairs with centre distance in [d, 1.1 d], relative to an ideal gas in the same box),
and the wall-contact density (spheres whose gap to a wall is below 0.1 d, relative to a uniform placement).

    python benchmarks/start_equivalence.py                     # 200 seeds per kind, prints the tables
    python benchmarks/start_equivalence.py --write docs/user-guide/starts.md   # the generated section
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import stats
from scipy.spatial import cKDTree

import granframe as gf
from granframe.analysis.spatial import wall_distances
from granframe.analysis.structure import radial_distribution
from provenance import git_commit, machine, write_section

BOX = (0.25, 0.25)
DIAMETER = 0.005
RMS = 0.4
OBSERVABLES = ("speed", "x", "y", "wall gap", "neighbour gap")


def starts(kind: str, seeds, n: int, relax: float = 0.0) -> list:
    """Independent starts of one kind (``paper`` or ``direct``), one per seed."""
    if kind == "paper":
        return [gf.paper_initial_state(n=n, seed=s, size=BOX, diameter=DIAMETER, rms_speed=RMS) for s in seeds]
    return [gf.direct_initial_state(n=n, seed=s, size=BOX, diameter=DIAMETER, rms_speed=RMS, relax_collisions=relax)
            for s in seeds]


def observables(state) -> dict:
    """Per-sphere observables of one start (m/s and m)."""
    pos = state.positions
    nearest, _ = cKDTree(pos).query(pos, k=2)
    return {"speed": np.hypot(*state.velocities.T), "x": pos[:, 0], "y": pos[:, 1],
            "wall gap": wall_distances(pos, BOX) - DIAMETER / 2, "neighbour gap": nearest[:, 1] - DIAMETER}


def pooled(sample: list) -> dict:
    per_start = [observables(s) for s in sample]
    return {name: np.concatenate([o[name] for o in per_start]) for name in OBSERVABLES}


def contact_measures(sample: list) -> dict:
    """Mean over the starts, and its standard error, of g(d⁺) — pairs at centre distance in [d, 1.1 d] over
    those of independent uniform points (granframe.analysis.structure.radial_distribution on the rectangle the
    centres can reach, one radius inside each wall) — and of the wall-contact density (spheres with a wall gap
    below 0.1 d over the share of uniform points there)."""
    lx, ly = BOX
    reach = (lx - DIAMETER, ly - DIAMETER)
    shell = 0.1 * DIAMETER
    uniform_near_wall = 1.0 - (reach[0] - 2 * shell) * (reach[1] - 2 * shell) / (reach[0] * reach[1])
    contact, wall = [], []
    for s in sample:
        _, g = radial_distribution(s.positions - DIAMETER / 2, reach, False, r_max=DIAMETER + shell, bins=11)
        contact.append(g[-1])
        wall.append(np.mean(wall_distances(s.positions, BOX) - DIAMETER / 2 < shell) / uniform_near_wall)
    return {name: (float(np.mean(v)), float(np.std(v, ddof=1) / math.sqrt(len(v))))
            for name, v in (("g(d+)", contact), ("wall contact", wall))}


def henderson(phi: float) -> dict:
    """Equilibrium hard disks at area fraction ``phi`` (Henderson's equation of state, an approximation good to
    ~1 % here): g(d⁺) = (1 − 7φ/16)/(1 − φ)², and the density at a hard wall over the bulk density, which
    equals the compressibility factor Z = (1 + φ²/8)/(1 − φ)² (contact theorem)."""
    return {"g(d+)": (1 - 7 * phi / 16) / (1 - phi) ** 2, "wall contact": (1 + phi**2 / 8) / (1 - phi) ** 2}


def compare(reference: dict, other: dict) -> dict:
    """KS statistic and p-value per observable."""
    return {name: stats.ks_2samp(reference[name], other[name]) for name in OBSERVABLES}


def study(n: int, seeds: int, relaxes) -> tuple[list, dict]:
    """Rows (label, samples, KS results, contact measures, wall time of the starts) against the paper start."""
    t0 = time.perf_counter()
    reference = starts("paper", range(1, seeds + 1), n)
    t_paper = (time.perf_counter() - t0) / seeds
    ref = pooled(reference)
    rows = [("paper (reference)", len(ref["speed"]), None, contact_measures(reference), t_paper)]
    t0 = time.perf_counter()
    null = starts("paper", range(seeds + 1, 2 * seeds + 1), n)
    rows.append(("paper (other seeds)", n * seeds, compare(ref, pooled(null)), contact_measures(null),
                 (time.perf_counter() - t0) / seeds))
    for relax in relaxes:
        t0 = time.perf_counter()
        direct = starts("direct", range(10_001, 10_001 + seeds), n, relax)
        label = "direct" if relax == 0 else f"direct + {relax:g} collisions/sphere"
        rows.append((label, n * seeds, compare(ref, pooled(direct)), contact_measures(direct),
                     (time.perf_counter() - t0) / seeds))
    return rows, {"n": n, "seeds": seeds}


def markdown(rows, meta, elapsed: float) -> str:
    n, seeds = meta["n"], meta["seeds"]
    phi = n * math.pi * (DIAMETER / 2) ** 2 / (BOX[0] * BOX[1])
    head = "| start | " + " | ".join(f"{o}: D (p)" for o in OBSERVABLES) + " | g(d⁺) | wall contact | s per start |"
    lines = [f"Generated by `python benchmarks/start_equivalence.py --seeds {seeds} --n {n} --write PAGE` at commit "
             f"{git_commit()} ({machine()}; {elapsed:.0f} s in all).",
             "",
             f"{n} spheres (d = {DIAMETER * 1e3:g} mm) in the paper's {BOX[0]:g} m × {BOX[1]:g} m box "
             f"(area fraction {phi:.3f}), rms speed {RMS} m/s; "
             f"{seeds} independent starts per row, {n * seeds} spheres pooled per observable; each row is tested "
             f"against the reference row with `scipy.stats.ks_2samp` (statistic D, p-value in brackets). g(d⁺) and "
             f"the wall contact are 1 for independent uniform points (in the region the centres can reach).",
             "",
             head,
             "|" + "---|" * (len(OBSERVABLES) + 4)]
    for label, _, ks, contact, seconds in rows:
        cells = ["—"] * len(OBSERVABLES) if ks is None else [f"{ks[o].statistic:.4f} ({ks[o].pvalue:.2g})"
                                                             for o in OBSERVABLES]
        measures = " | ".join(f"{contact[m][0]:.3f} ± {contact[m][1]:.3f}" for m in ("g(d+)", "wall contact"))
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {measures} | {seconds:.3g} |")
    eq = henderson(phi)
    lines += ["", f"For comparison, an equilibrium hard-disk fluid at φ = {phi:.3f} (Henderson's equation of state): "
              f"g(d⁺) = {eq['g(d+)']:.3f}, density at a wall / bulk density = {eq['wall contact']:.3f} (at contact; "
              f"the 0.1 d shell averages a little below it). ± is one standard error over the starts."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=500, help="spheres per start (default 500, the paper's)")
    ap.add_argument("--seeds", type=int, default=200, help="independent starts per row (default 200)")
    ap.add_argument("--relax", type=float, nargs="*", default=[0, 1, 2, 5, 20],
                    help="elastic collisions per sphere after the direct placement, one row each")
    ap.add_argument("--write", metavar="PAGE", help="replace the generated section of this Markdown page")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows, meta = study(args.n, args.seeds, args.relax)
    text = markdown(rows, meta, time.perf_counter() - t0)
    print(text)
    if args.write:
        write_section(args.write, "start_equivalence", text)


if __name__ == "__main__":
    main()
