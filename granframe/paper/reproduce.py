"""``granframe reproduce``: every figure, both tables and each claim of the paper, checked by a number.

``main(out, quick=False)`` runs the scenarios of :mod:`granframe.paper.scenarios` for several seeds
(and system sizes), writes the figures (PNG), Tables I and II (Markdown and CSV), ``claims.csv`` (the
verdicts), ``checks.csv`` and ``report.md`` into ``out``, and prints how long each part took.
``quick=True`` runs a reduced version (2 seeds and one more for the times to rest, smaller systems,
shorter thermalisation) for CI; ``seed_offset=K`` the same over seeds raised by K, and ``compare_with``
sets the verdicts beside those of another output folder (:mod:`granframe.paper.compare`). Also
``python -m granframe.paper.reproduce --out DIR [--quick]``. All quantities are SI (m, s, kg, J).
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .claims import evaluate
from .compare import compare_verdicts, read_claims
from .figures import write_figures
from .report import write_report
from .runs import FULL, QUICK, run_all, shift_seeds
from .tables import write_tables


def main(out, quick: bool = False, processes: int | None = None, log=print, seed_offset: int = 0,
         compare_with=None) -> dict:
    """Run everything and write figures, tables, claims.csv and report.md into ``out``; returns a summary (with
    the plan and the run results). ``seed_offset`` raises every seed (another ensemble); ``compare_with`` — an
    output folder whose verdicts are set beside these in ``out/verdicts_compared.md``."""
    w0 = time.perf_counter()
    plan = shift_seeds(QUICK if quick else FULL, seed_offset)
    if compare_with is not None:
        read_claims(compare_with)  # a wrong folder is reported before the runs, not after them
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    processes = processes or max(1, min(2, os.cpu_count() or 1))
    load0 = os.getloadavg()
    results, timings = run_all(plan, processes, log)
    timings["load"] = (load0, os.getloadavg())  # 1-, 5- and 15-minute load averages before and after the runs
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # NaN means of empty groups (e.g. no slipping sphere)
        rows1, rows2 = write_tables(plan, results, out, log)
        figs = write_figures(plan, results, out, log)
        cl = evaluate(plan, results, rows1, rows2)
    wall = time.perf_counter() - w0
    write_report(plan, quick, results, rows1, rows2, figs, cl, timings, wall, out, seed_offset=seed_offset)
    for c in cl["claims"]:
        log(f"[reproduce] {c['id']}: {c['verdict']} — {c['measured']}")
    for c in cl["start"] + cl["checks"]:
        log(f"[reproduce] {c['id']}: {c['verdict']} — {c['measured']}")
    if compare_with is not None:
        text = compare_verdicts(out, compare_with)
        (out / "verdicts_compared.md").write_text(text)
        summary = next(line for line in text.splitlines() if "the same verdict" in line)
        log(f"[reproduce] against {compare_with}: {summary} ({out / 'verdicts_compared.md'})")
    log(f"[reproduce] done in {wall:.1f} s wall; report: {out / 'report.md'}")
    return {**cl, "table1": rows1, "table2": rows2, "figures": figs, "timings": timings, "wall": wall, "plan": plan,
            "results": results}


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="Reproduce the paper's figures, tables and claims.")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--quick", action="store_true", help="reduced version (CI)")
    args = parser.parse_args()
    main(args.out, quick=args.quick)
    sys.exit(0)
