"""report.md and claims.csv: the template ``templates/report.md`` filled from the configs and the results.

The prose lives in the template; every number in it is a placeholder filled here from the scenario
configs (as loaded by :func:`granframe.load_config`) or from the computed results. The report also
names the git commit (if any) and the digests of the simulation and measurement sources it was
generated with (:mod:`granframe.paper.provenance`), so that a test can tell whether a committed report
belongs to the sources of HEAD.
"""

from __future__ import annotations

import csv
import os
import string
from importlib import resources
from pathlib import Path

import numpy as np

from .. import __version__
from ..config import load_config
from .figures import PAPER_SAYS
from .provenance import digests, git_commit
from .results import extrapolated_time, select
from .runs import REST_RUNS, rest_points, seed_list
from .scenarios import load_scenario
from .tables import table_notes

FRICTIONLESS = ("no_friction", "constant_elastic_walls", "constant_inelastic_walls")
CLAIM_COLUMNS = ["id", "statement", "figure", "paper", "unit", "value", "spread", "tolerance", "verdict", "measured",
                 "criterion"]


def _template() -> str:
    return resources.files(__package__).joinpath("templates/report.md").read_text(encoding="utf-8")


def _collision_text(rule) -> str:
    name = type(rule).__name__
    if name == "VelocityDependentRestitution":
        return (f"velocity-dependent restitution (paper: parameters unspecified), e(v_n) = 1 − (1 − e0)(v_n/v0)^(3/4) "
                f"below v0 = {rule.v0:.4f} m/s, e0 = {rule.e0:g}; Walton's tangential rule with β0 = {rule.beta0:g}, "
                f"μ = {rule.mu:g}; sustained contacts for t_contact = {rule.t_contact:g} s.")
    return f"{name} ({', '.join(f'{k} = {v:g}' for k, v in _fields(rule).items())})."


def _fields(obj) -> dict:
    import attrs

    return {f.name: getattr(obj, f.name) for f in attrs.fields(type(obj))
            if f.init and isinstance(getattr(obj, f.name), (int, float))}


def _rolling_text(substrate) -> str:
    if substrate.rolling_law == "force":
        return "rolling deceleration (5/7) μ_r g"
    return "rolling deceleration μ_r g"


def _wall_rule_text(boundary) -> str:
    rule = boundary.wall_rule
    if type(rule).__name__ == "ConstantRestitution":
        return "constant restitution"
    return f"wall rule {type(rule).__name__}"


def _number(v, unit="") -> str:
    return f"{v:.3g} {unit}".strip() if isinstance(v, float) else str(v)


def _start_text(init, results) -> str:
    """How the scenarios set the start's speed scale, and the rms speeds that came out of it."""
    rms = {}
    for r in results:
        if r["name"] == "walls_friction":
            rms.setdefault(r["n"], []).append(r["rms0"])
    speeds = ", ".join(f"N = {n}: {np.mean(v):.3g} ± {np.std(v):.2g}" for n, v in sorted(rms.items()))
    if init.calibration == "field_max":
        how = (f"each start (every N and seed) is scaled so that the longest arrow of its coarse-grained velocity "
               f"field ({init.field_cells} × {init.field_cells} cells) is {init.max_speed:g} m/s, the paper's "
               "Fig. 6 at t = 0")
    elif init.calibration == "sphere_max":
        how = f"each start is scaled so that its largest sphere speed is {init.max_speed:g} m/s"
    else:
        how = f"rms speed {init.rms_speed:g} m/s for every N"
    return f"{how}; rms speeds at t = 0 (m/s, walls): {speeds}"


def _sustained_text(results) -> str:
    """How often the sustained-contact rule acted in the runs measured event by event, and what it removed."""
    from .results import pooled_losses

    rs = select(results, "walls_friction", 500, only_completed=False)
    if not rs or rs[0]["losses"] is None:
        return "Not measured."
    pooled = pooled_losses(rs)
    lines = []
    for kind, what in ((0, "pair merged into a rigid doublet"), (1, "sphere stopped at a wall")):
        sel = pooled["sustained"] & (pooled["kind"] == kind)
        lost = pooled["e_before"][sel] - pooled["e_after"][sel]
        lines.append(f"{what}: {sel.sum() / len(rs):.1f} per run, removing {lost.sum() / len(rs):.3g} J per run "
                     f"({lost.sum() / sum(r['e0'] for r in rs):.2%} of E0)")
    return (f"In the N = 500 runs stepped event by event ({len(rs)} seeds): " + "; ".join(lines)
            + ". The rule acts on a pair or a sphere pressed together by the substrate forces so that its next "
            "bounce would come within t_contact; collisions resolved together at one instant (multi-body contacts) "
            "are recorded once, so these are lower bounds.")


def _study_text(out) -> str:
    from .study_results import load_summary, section

    summary = load_summary(out)
    if summary is None:
        return "Not run yet: `granframe reproduce --study --out` this folder writes it (then rerun the reproduction)."
    return section(summary)


def _box_text(scenario) -> str:
    """'walls' or 'periodic': the box of a point (scenario, N) of the extra seeds' runs."""
    return "walls" if scenario == "walls_friction" else "periodic"


def _rest_seeds_text(plan) -> str:
    """Which seeds the times to rest of claims C10a–c (and claims C8 and C17) pool."""
    if not plan.rest_seeds:
        return "The times to rest (claims C10a–c) are seed means over the same seeds."
    points = ", ".join(f"{_box_text(name)} N = {n}" for name, n in rest_points(plan))
    return (f"The times to rest (claims C10a–c) are means over {len(plan.seeds) + len(plan.rest_seeds)} seeds: "
            f"seeds {seed_list(plan.seeds)} and seeds {seed_list(plan.rest_seeds)}, the latter run only at the points "
            f"of those claims ({points}; runs `{REST_RUNS}` in the table of runs), thermalised and calibrated as the "
            "main runs, run to rest and sampled at two times only, except at walls N = 500, where they are sampled "
            "as the main runs and claims C8 (P(v)) and C17 (the onset of the flow) pool them too. No other claim, "
            "figure or table reads them; the energy-ledger check K3 lists them apart.")


def _claims_table(rows) -> str:
    lines = ["| id | the paper says | fig. | paper | measured | tolerance | verdict |", "|---|---|---|---|---|---|---|"]
    for c in rows:
        measured = "" if c["value"] == "" else _number(c["value"], c["unit"])
        if measured and c["spread"]:
            measured = f"{c['value']:.3g} ± {c['spread']:.2g} {c['unit']}".strip()
        lines.append(f"| {c['id']} | {c['statement']} | {c['figure']} | {_number(c['paper'], c['unit'])} | "
                     f"{measured or '—'} | {c['tolerance'] or '—'} | **{c['verdict']}** |")
    return "\n".join(lines)


def _claims_details(rows) -> str:
    lines = ["| id | measured | criterion (statement) or qualitative criterion (number) |", "|---|---|---|"]
    lines += [f"| {c['id']} | {c['measured']} | {c['criterion']} |" for c in rows]
    return "\n".join(lines)


def _listed_table(rows) -> str:
    lines = ["| id | item | measured | result |", "|---|---|---|---|"]
    lines += [f"| {c['id']} | {c['statement']} | {c['measured']} | {c['verdict']} |" for c in rows]
    return "\n".join(lines)


def _claims_summary(rows) -> str:
    from .claims import NOT_DECIDED, NOT_REPRODUCED, QUALITATIVE, REPRODUCED

    counts = {v: sum(c["verdict"] == v for c in rows) for v in (REPRODUCED, QUALITATIVE, NOT_REPRODUCED, NOT_DECIDED)}
    return f"Of {len(rows)} claims: " + ", ".join(f"{k} {v}" for k, v in counts.items() if v or k != NOT_DECIDED) + "."


def _tag_text(name, tag) -> str:
    """The runs table's N column: N, and what else tells the runs of a scenario apart (m/s for a start speed)."""
    if name == REST_RUNS:  # (scenario, N)
        return f"{tag[1]} ({_box_text(tag[0])})"
    if name == "speed_sweep":  # (N, max_speed)
        return f"{tag[0]} (max_speed {tag[1]:.3g} m/s)"
    return str(tag)


def _runs_table(results) -> str:
    """Every scenario and size: how its runs ended, time to rest, events, CPU time; then the collapse note."""
    lines = ["| scenario | N | seeds | ended | stop time (s) | events per run | CPU s per run |",
             "|---|---|---|---|---|---|---|"]
    groups = {}
    for r in results:
        groups.setdefault((r["name"], _tag_text(r["name"], r["tag"])), []).append(r)
    for (name, tag), rs in groups.items():
        ends = {}
        for r in rs:
            ends[r["reason"]] = ends.get(r["reason"], 0) + 1
        ended = ", ".join(f"{k} {v}" for k, v in sorted(ends.items()))
        times = np.array([r["time"] for r in rs])
        events = np.mean([sum(v for k, v in r["counts"].items() if k != "stale") for r in rs])
        lines.append(f"| {name} | {tag} | {len(rs)} | {ended} | {times.mean():.4g} ± {times.std():.2g} | "
                     f"{events:.0f} | {np.mean([r['cpu'] for r in rs]):.2f} |")
    collapsed = [r for r in results if r["reason"] == "collapse"]
    lines += ["", f"{len(collapsed)} of {len(results)} runs ended in an inelastic collapse (InelasticCollapseError); "
              "their series end there (NaN afterwards) and they are left out of the seed statistics and final-state "
              "numbers wherever a completed run exists (their collisions before the collapse do count in the "
              "per-collision measurements)."]
    return "\n".join(lines)


def _figures(figs) -> str:
    lines = []
    for name, caption in figs.items():
        key = name.split("_")[0]
        lines += [f"### {name}", "", f"![{name}]({name}.png)", "", f"*Ours:* {caption}", ""]
        if key in PAPER_SAYS:
            lines += [f"*Paper:* {PAPER_SAYS[key]}", ""]
    return "\n".join(lines).rstrip()


def _timings_table(timings, wall) -> str:
    lines = ["| part | runs | CPU s | longest run s |", "|---|---|---|---|"]
    for k, v in timings.items():
        if isinstance(v, tuple) and k != "load":
            lines.append(f"| {k} | {v[2]} | {v[0]:.1f} | {v[1]:.2f} |")
    lines += ["", f"Runs: {timings['runs_wall']:.1f} s wall; total {wall:.1f} s wall."]
    if "load" in timings:  # the machine may be shared: wall times scale with its load
        before, after = (" / ".join(f"{x:.1f}" for x in v) for v in timings["load"])
        lines.append(f"Load average of the machine (1, 5, 15 min) before the runs {before}, after {after}.")
    return "\n".join(lines)


def values(plan, quick, results, rows1, rows2, figs, cl, timings, wall, out: Path, seed_offset: int = 0) -> dict:
    """Every placeholder of the report template, from the scenario configs and the results."""
    cfg = load_config(load_scenario("walls_friction"))
    main = select(results, "walls_friction", 500)
    e0 = np.array([r["e0"] for r in main])
    cpp = plan.collisions_per_particle or cfg.particles.initial.collisions_per_particle
    frictionless = load_config(load_scenario("no_friction"))
    t_stop = plan.t_stop or frictionless.run.until
    extrapolation = "; ".join(f"{name.replace('_', ' ')} t^{p:.2f} → {tx:.2g} s" for name in FRICTIONLESS
                              for p, tx in [extrapolated_time(select(results, name))])
    lx, ly = cfg.boundary.size
    return {
        "command": "granframe reproduce" + (" --quick" if quick else "")
        + (f" --seed-offset {seed_offset}" if seed_offset else ""),
        "version": __version__, "commit": git_commit(), "wall": wall,
        **{f"{kind}_digest": value for kind, value in digests().items()},
        "cores": os.cpu_count(),
        "quick_note": (" **Quick mode**: fewer seeds, smaller systems, shorter thermalisation — not the reference "
                       "numbers." if quick else "")
        + (f" **Another ensemble**: every seed raised by {seed_offset}, to see which verdicts turn on the seeds "
           "drawn." if seed_offset else ""),
        "seeds": ", ".join(map(str, plan.seeds)), "rest_seeds": _rest_seeds_text(plan), "collisions_per_particle": cpp,
        "start_energy": _start_text(cfg.particles.initial, results),
        "e0_mean": e0.mean(), "e0_std": e0.std(), "n_main": cfg.particles.n,
        "diameter_mm": cfg.particles.diameter * 1e3, "density": cfg.particles.density or 7850.0,
        "lx": lx, "ly": ly, "alpha_w": cfg.boundary.alpha, "beta_w": cfg.boundary.beta,
        "wall_rule": _wall_rule_text(cfg.boundary), "collision_text": _collision_text(cfg.collision),
        "mu_r": cfg.substrate.mu_r, "mu_k": cfg.substrate.mu_k, "rolling_text": _rolling_text(cfg.substrate),
        "stop_ratio": frictionless.run.stop_ratio, "t_stop": t_stop, "extrapolation": extrapolation,
        "claims_table": _claims_table(cl["claims"]), "claims_details": _claims_details(cl["claims"]),
        "claims_summary": _claims_summary(cl["claims"]), "start_table": _listed_table(cl["start"]),
        "checks_table": _listed_table(cl["checks"]), "sustained": _sustained_text(results),
        "study": _study_text(out),
        "runs_table": _runs_table(results), "figures": _figures(figs),
        "table1": (out / "table1.md").read_text().rstrip(), "table2": (out / "table2.md").read_text().rstrip(),
        "table_notes": table_notes(rows1, rows2), "timings_table": _timings_table(timings, wall),
    }


def write_report(plan, quick, results, rows1, rows2, figs, cl, timings, wall, out: Path,
                 seed_offset: int = 0) -> None:
    """Write report.md (the filled template), claims.csv and checks.csv into ``out``."""
    text = string.Formatter().vformat(_template(), (), values(plan, quick, results, rows1, rows2, figs, cl,
                                                               timings, wall, out, seed_offset))
    (out / "report.md").write_text(text)
    with open(out / "claims.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CLAIM_COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(cl["claims"])
    with open(out / "checks.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["id", "statement", "measured", "verdict"])
        w.writeheader()
        w.writerows(cl["start"] + cl["checks"])
