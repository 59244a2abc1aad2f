"""Tables I and II of the paper: printed value, closed form, direct simulation, measured in a run.

Written as Markdown and CSV; the notes explain what can and cannot be matched. Energies are
dimensionless ratios (slip loss over the kinetic energy just after the collision).
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np

from . import appendix as A
from .results import select

#: Table II entries with a closed fraction (physics notes): (case, α, β) -> value, and how it is written
EXACT_TABLE_II = {("normal", 0.0, 0.0): 5 / 7, ("normal", 1.0, -1.0): 40 / 49, ("normal", 1.0, 1.0): 7840 / 90209,
                  ("general", 1.0, -1.0): 20 / 49}
EXACT_NAMES = {("normal", 0.0, 0.0): "5/7", ("normal", 1.0, -1.0): "40/49", ("normal", 1.0, 1.0): "7840/90209",
               ("general", 1.0, -1.0): "20/49"}


def write_tables(plan, results, out: Path, log=print):
    """Tables I and II: paper value, closed form, direct simulation, measured in a run (md + csv)."""
    t0 = time.perf_counter()
    rows1 = []
    for (case, al, be), paper in A.PAPER_TABLE_I.items():
        rows1.append({"case": case, "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("pair", case, al, be),
                      "closed_form_printed_c": A.slip_loss_average("pair", case, al, be, printed_c=True),
                      "simulation": A.slip_loss_average("pair", case, al, be, method="simulation", nodes=plan.nodes),
                      "measured_in_run": float("nan"), "measured_spread": float("nan"), "collisions": 0})
    for (al, be), paper in A.PAPER_TABLE_I_SIMULATION.items():
        name = "table1_constant_0_1" if al == 0.0 else "table1_constant_1_m1"
        vals, count, merged, notes = [], 0, 0, []
        for r in select(results, name, only_completed=False):
            loss = r["losses"]
            pair = (loss["kind"] == 0) & (loss["e_after"] > 0) & loss["binary"]
            merged += int(np.count_nonzero((loss["kind"] == 0) & ~loss["binary"]))
            if pair.any():
                vals.append(float(np.mean(loss["slip_loss"][pair] / loss["e_after"][pair])))
            count += int(pair.sum())
            if r["reason"] == "collapse":
                notes.append(f"seed {r['seed']} collapsed at {r['collapse']:.3g} s")
            elif loss["stop"] == "max_events":
                notes.append(f"seed {r['seed']} measured up to t = {r['time']:.3g} s (event budget)")
        if merged:
            notes.insert(0, f"{merged} pair events in sustained or multi-body contacts excluded")
        rows1.append({"case": "200-particle simulation", "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("pair", "general", al, be),
                      "closed_form_printed_c": A.slip_loss_average("pair", "general", al, be, printed_c=True),
                      "simulation": A.slip_loss_average("pair", "general", al, be, method="simulation",
                                                        nodes=plan.nodes),
                      "measured_in_run": float(np.mean(vals)) if vals else float("nan"),
                      "measured_spread": float(np.std(vals)) if vals else float("nan"),
                      "collisions": count, "note": "; ".join(notes)})
    rows2 = []
    for (case, al, be), paper in A.PAPER_TABLE_II.items():
        rows2.append({"case": case, "alpha": al, "beta": be, "paper": paper,
                      "closed_form": A.slip_loss_average("wall", case, al, be),
                      "simulation": A.slip_loss_average("wall", case, al, be, method="simulation", nodes=plan.nodes)})
    for r in rows2:
        r["exact"] = EXACT_TABLE_II.get((r["case"], r["alpha"], r["beta"]), float("nan"))
    write_table(out / "table1", rows1, ["case", "alpha", "beta", "paper", "closed_form", "closed_form_printed_c",
                                         "simulation", "measured_in_run", "measured_spread", "collisions", "note"])
    write_table(out / "table2", rows2, ["case", "alpha", "beta", "paper", "exact", "closed_form", "simulation"])
    log(f"[reproduce] Tables I and II: {time.perf_counter() - t0:.1f} s wall")
    return rows1, rows2


def fmt(v, digits=4):
    if isinstance(v, str):
        return v
    if isinstance(v, (int, np.integer)):
        return str(v)
    return "—" if v is None or not np.isfinite(v) else f"{v:.{digits}f}"


def write_table(stem: Path, rows, cols):
    with open(stem.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if isinstance(r.get(c), float) and not np.isfinite(r[c]) else r.get(c, "") for c in cols])
    with open(stem.with_suffix(".md"), "w") as fh:
        fh.write("| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        for r in rows:
            fh.write("| " + " | ".join(f"{r[c]:g}" if c in ("alpha", "beta") else fmt(r.get(c, "")) for c in cols)
                     + " |\n")


QUADRATURE_POINTS = (2, 40)  #: range of quadrature points tried by the Table I search


def _quadrature_search():
    """Could a coarse quadrature in γ explain the printed normal-impact rows of Table I? Tries left, right,
    midpoint and trapezoid rules with QUADRATURE_POINTS points, with the model's and the printed c. Returns
    the best (max deviation from the three printed rows, rule, points, c variant)."""
    printed = [A.PAPER_TABLE_I[("normal", al, be)] for al, be in ((0.0, 0.0), (1.0, -1.0), (1.0, 1.0))]
    best = (np.inf, "", 0, "")
    for printed_c in (False, True):
        for n in range(QUADRATURE_POINTS[0], QUADRATURE_POINTS[1] + 1):
            k = np.arange(n)
            h = (np.pi / 2) / n
            rules = {"left": (np.pi / 2 + k * h, np.ones(n)), "right": (np.pi / 2 + (k + 1) * h, np.ones(n)),
                     "midpoint": (np.pi / 2 + (k + 0.5) * h, np.ones(n)),
                     "trapezoid": (np.pi / 2 + np.arange(n + 1) * h, np.r_[0.5, np.ones(n - 1), 0.5])}
            for rule, (g, w) in rules.items():
                vals = [np.sum(w * A.pair_ratio(0.0 * g, g, al, be, printed_c=printed_c)) / w.sum()
                        for al, be in ((0.0, 0.0), (1.0, -1.0), (1.0, 1.0))]
                dev = max(abs(v - p) for v, p in zip(vals, printed))
                if dev < best[0]:
                    best = (dev, rule, n, "printed c" if printed_c else "c = (1+β)/(1+q)")
    return best


def _table2_note(rows2) -> str:
    """What the computed Table II rows show (closed form, direct simulation, exact fractions, print)."""
    sim = max(abs(r["closed_form"] - r["simulation"]) for r in rows2)
    exact = max(abs(r["closed_form"] - r["exact"]) for r in rows2 if np.isfinite(r["exact"]))
    printed = max(abs(round(r["closed_form"], 3) - r["paper"]) for r in rows2)
    fractions = ", ".join(EXACT_NAMES[k] for k in EXACT_NAMES)
    agree = sim < 1e-9 and exact < 1e-12 and printed < 1e-9
    head = ("**Table II is reproduced**: the printed values are the model's own result"
            if agree else "**Table II is not reproduced in every row**")
    return (f"- {head} ((A10)–(A12); 14/49 is an unreduced 2/7). Normal impact is the head-on rolling sphere, the "
            "general case the uniform average over the angle θ between the velocity and the wall. Largest "
            f"differences: closed form − direct simulation with the engine's `wall_impulse` and kinetic-friction "
            f"kernels {sim:.1e}; closed form − exact fractions ({fractions}) {exact:.1e}; closed form rounded to "
            f"three decimals − printed {printed:.1e}.")


def table_notes(rows1, rows2) -> str:
    """The notes under the tables: what the computed rows show, with every number computed here."""
    pn = {(r["case"], r["alpha"], r["beta"]): r for r in rows1}
    r_n = pn[("normal", 1.0, -1.0)]
    printed_n = A.PAPER_TABLE_I[("normal", 1.0, -1.0)]
    printed_s = A.PAPER_TABLE_I[("equal_spin", 1.0, -1.0)]
    best = _quadrature_search()
    cf_sim = max(abs(r["closed_form"] - r["simulation"]) for r in rows1)
    cf_printed_c = max(abs(r["closed_form_printed_c"] - r["simulation"]) for r in rows1)
    g = np.pi / 2 + np.arange(5) * (np.pi / 2) / 5  # a 5-point left Riemann sum over γ ∈ (π/2, π]
    left5 = float(np.mean(np.cos(g) ** 2))
    lo, hi = QUADRATURE_POINTS
    return "\n".join([
        "### What can and cannot be matched",
        "",
        _table2_note(rows2),
        "- **(A7)–(A9) describe the model only with c = (1 + β)/(1 + q)**: with the printed c = (1 + β)/(2(1 + q)) "
        f"the closed form differs from the simulated slip loss by up to {cf_printed_c:.3f} (column "
        "`closed_form_printed_c`); with the corrected c the closed form and the direct simulation with "
        f"`pair_impulse` differ by at most {cf_sim:.1e}. The formula holds for rolling pairs with (v_i + v_j)·t̂ = 0 "
        "and only where cos²γ + (b/2a)² ≤ 1; we average uniformly over that physical domain (its area is 1 in "
        "(b/2a, γ)).",
        f"- **The printed Table I cannot follow from these formulas with one averaging.** For α = 1, β = −1 the "
        f"ratio is (40/49) cos²γ for every b, so any uniform average over γ gives 20/49 = {r_n['closed_form']:.4f} "
        f"for normal impact (printed {printed_n:g}) and the average over the physical (b, γ) domain gives 40/147 = "
        f"{A.slip_loss_average('pair', 'general', 1.0, -1.0):.4f}; the printed pair {printed_n:g} and {printed_s:g} "
        f"would need ⟨cos²γ⟩ = {printed_n * 49 / 40:.3f} and {printed_s * 49 / 40:.3f}. A coarse quadrature in γ "
        f"could shift the average (a 5-point left Riemann sum gives ⟨cos²γ⟩ = {left5:.3f}), but no left, right, "
        f"midpoint or trapezoid rule with {lo}–{hi} points, with either c, reproduces the three printed "
        f"normal-impact rows together: the best ({best[1]}, {best[2]} points, {best[3]}) still misses one by "
        f"{best[0]:.3f}. So we adopt none, and report the model's values beside the printed ones.",
        "- The equal-spin case adds the rolling energy of the equal normal spin component to the post-collision "
        "energy (the slip does not change it).",
        "- **'200-particle simulation' rows**: measured in runs of 200 spheres with constant restitution for pairs "
        "and walls (substrate friction on): the mean over the isolated binary pair impacts of (slip loss if the "
        "slip runs to completion) / (energy of the pair just after the collision), first per seed, then mean ± "
        "standard deviation over seeds. Events the rule resolves as sustained or multi-body contacts are "
        "excluded (counted in the note). Their closed-form and simulation columns give the rolling-before-impact "
        "average over the physical (b, γ) domain for the same (α, β); spheres in a run are often still slipping "
        "when they collide, so the measured value differs from it. Where the runs end in an inelastic collapse "
        "(see the Runs table) the value uses the collisions before it.",
    ])
