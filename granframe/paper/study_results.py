"""The sensitivity study's results: what each run shows, the table and tornado figures, the closest setting.

:func:`observe` reads one run file (H5MD: observables every ms, frames) and returns the study's
observables; :func:`summarise` collects them for every finished run of a sweep (cached beside each
run file); :func:`closest_settings` searches the settings (one variant per axis) whose effects, added
in logarithm, come closest to the paper's numbers — a fit of the open choices to the paper, and said
so; :func:`write` writes ``study/`` (runs.csv, summary.csv, summary.json, tornado_*.png) and
:func:`section` renders the report's study section from summary.json. SI units.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..analysis import dissipation_rate, velocity_field, wall_distance_stats
from ..io.h5md import open_run, read_frames, read_observables, run_status
from ..workflow import config_of_run
from . import claims as C
from .provenance import digests, git_commit
from .results import window_end
from .runs import FIELD_CELLS, FIG6_TIMES


#: (key, size N, label, unit, claim whose paper value and tolerance it is compared with, or None)
OBSERVABLES = (
    ("t_rest", 500, "t_rest, N = 500", "s", "C10a"),
    ("t_rest", 1600, "t_rest, N = 1600", "s", "C10b"),
    ("final_d", 500, "final 6d/L, N = 500", "", None),
    ("final_d", 1000, "final 6d/L, N = 1000", "", None),
    ("final_d", 1600, "final 6d/L, N = 1600", "", None),
    ("slip_peak", 500, "n_slip peak time", "s", "C2"),
    ("rate_peak", 500, "−dE/dt peak time", "s", None),
    ("rate_ratio", 500, "−dE/dt peak / n_slip peak", "", "C3"),
    ("window_end", 500, "end of n_slip > n_roll", "s", "C4"),
    ("arrow_1", 500, f"Fig. 6 arrow at {FIG6_TIMES[1]:g} s", "m/s", "C14a"),
    ("arrow_2", 500, f"Fig. 6 arrow at {FIG6_TIMES[2]:g} s", "m/s", "C14b"),
    ("wall_pair", 500, "wall / pair loss per collision", "", None),
    ("sustained_wall", 500, "sustained wall contacts per run", "", None),
    ("sustained_pair", 500, "doublets (sustained pair contacts) per run", "", None),
    ("sustained_energy", 500, "energy of sustained contacts / E0", "", None),
    ("collapse", 1600, "inelastic collapses (of the seeds), N = 1600", "", None),
)
#: the version of :func:`observe`'s definitions: a cached summary of another version is recomputed
OBSERVE_VERSION = 3  # 2: the end of n_slip > n_roll interpolated between samples; 3: the run's wall time
#: what :func:`observe` returns (a cached summary without one of these is recomputed)
OBSERVED = {"n", "t_rest", "final_d", "e0", "rms0", "slip_peak", "rate_curve", "events", "window_end", "arrow_1",
            "arrow_2", "wall_pair", "wall_seconds"}
#: targets of the joint search: every observable with a paper value, and the pair the issue asks about
TARGETS = {"all": [o for o in OBSERVABLES if o[4]],
           "t_rest and Fig. 6": [o for o in OBSERVABLES if o[4] in ("C10a", "C10b", "C14a", "C14b")]}
CLAIMS = {c.id: c for c in C.CLAIMS}
#: sizes of the accumulation question (C1 at N = 500, C13 over all of them)
ACCUMULATION_SIZES = (50, 100, 200, 500, 1000, 1600)


#: s, the logarithmic grid (10 points per decade) on which each run's −d⟨e⟩/dt is taken; a setting's
#: −dE/dt peak is the maximum of its seed-mean curve, as in the reproduction's C3
RATE_GRID = np.geomspace(1e-3, 10.0, 41)


def rate_curve(t, e, n, m) -> list:
    """−d⟨e⟩/dt (m²/s³, ⟨e⟩ = E/(N m)) between consecutive times of RATE_GRID, from the energy samples
    ``e`` (J) at times ``t`` of ``n`` spheres of mass ``m``; 0 after the run's last sample."""
    grid = RATE_GRID[RATE_GRID <= t[-1]]
    per_mass = np.interp(grid, t, e) / (n * m)
    _, rate = dissipation_rate(grid, per_mass)
    out = np.zeros(RATE_GRID.size - 1)
    out[: rate.size] = rate
    return out.tolist()


def observe(path) -> dict:
    """The study's observables of one finished run file (see :data:`OBSERVABLES`)."""
    cfg = config_of_run(path)
    size, n, d = tuple(cfg.boundary.size), cfg.particles.n, cfg.particles.diameter
    obs = read_observables(path)
    frames = read_frames(path)
    with open_run(path) as f:
        final_time = float(f.attrs["final_time"])
        wall_seconds = float(f.attrs.get("wall_seconds", float("nan")))
        reason = f.attrs["stop_reason"]
        reason = reason.decode() if isinstance(reason, bytes) else str(reason)
    t, slip, roll, e = obs["time"], obs["phase/slip"], obs["phase/roll"], obs["energy/kinetic"]
    mass = float(frames["mass"][0])
    pos = frames["position"][-1][:, :2]
    out = {"n": n, "t_rest": final_time if reason in ("all_rest", "energy") else float("nan"),
           "final_d": wall_distance_stats(pos, size, d)[0], "e0": float(e[0]),
           "rms0": float(np.sqrt(np.mean(np.sum(frames["velocity"][0][:, :2] ** 2, axis=1)))),
           "slip_peak": float(t[int(np.argmax(slip))]), "rate_curve": rate_curve(t, e, n, mass),
           "events": int(sum(obs[k][-1] for k in obs if k.startswith("events/"))), "wall_seconds": wall_seconds}
    out["window_end"] = window_end(t, slip, roll)
    for j, ts in ((1, FIG6_TIMES[1]), (2, FIG6_TIMES[2])):
        near = np.flatnonzero(np.abs(frames["time"] - ts) < 1e-6)
        if near.size:
            f = velocity_field(frames["position"][near[0]][:, :2], frames["velocity"][near[0]][:, :2], size,
                               FIELD_CELLS)
            out[f"arrow_{j}"] = float(np.nanmax(np.hypot(f["vx"], f["vy"])))
        else:  # at rest before ts (0), or no frames on that grid (N ≠ 500: not measured)
            out[f"arrow_{j}"] = 0.0 if final_time < ts and frames["time"].size > 2 else float("nan")
    pair_e, wall_e = obs["energy/pair_collisions"][-1], obs["energy/wall_collisions"][-1]
    pairs, walls = obs["events/pair"][-1], obs["events/wall"][-1]
    out["wall_pair"] = float((wall_e / walls) / (pair_e / (2 * pairs))) if pairs and walls and pair_e else float("nan")
    return out


def add_sustained(rows, counts, n) -> None:
    """Put the sustained-contact counts of :func:`granframe.paper.study.count_sustained` ({(axis, label,
    seed): counts}) into the rows of the same setting and seed at N = ``n``: contacts per run and
    the energy they removed as a fraction of E0 (pairs and walls apart and together)."""
    for r in rows:
        c = counts.get((r["axis"], r["label"], r["seed"]))
        if c is None or r["n"] != n:
            continue
        for kind in ("pair", "wall"):
            r[f"sustained_{kind}"] = float(c[f"sustained_{kind}"])
            r[f"sustained_{kind}_energy"] = c[f"sustained_{kind}_energy"] / c["e0"]
        r["sustained_energy"] = r["sustained_pair_energy"] + r["sustained_wall_energy"]
        r["sustained_cpu"] = c.get("cpu", float("nan"))


def accumulation(rows, rules) -> dict:
    """For each wall rule (the scenario's and its variants): final 6 d_average/L for every size and the
    verdicts of C1 (its part with friction: final 6d/L at N = 500 below M.C1_LIMIT; without friction no
    sphere is pressed against a wall, so no wall rule acts) and of C13 (accumulated at every N, M.accumulated),
    with the sustained contacts per run and the energy they remove."""
    from . import measures as M

    out = {}
    for v in rules:
        finals = {n: _stats(rows, v.axis, v.label, "final_d", n) for n in ACCUMULATION_SIZES}
        known = [s for s in finals.values() if s[2]]
        c1 = finals[500][2] > 0 and finals[500][0] < M.C1_LIMIT
        c13 = len(known) == len(finals) and all(M.accumulated(*s, n) for n, s in finals.items())
        out[v.label] = {"axis": v.axis, "final_d": {str(n): s for n, s in finals.items()},
                        "t_rest": {str(n): _stats(rows, v.axis, v.label, "t_rest", n) for n in (500, 1600)},
                        "C1": C.REPRODUCED if c1 else C.NOT_REPRODUCED,
                        "C13": (C.REPRODUCED if c13 else C.NOT_REPRODUCED) if len(known) == len(finals)
                        else C.NOT_DECIDED,
                        "sustained": {k: _stats(rows, v.axis, v.label, k, 500)
                                      for k in ("sustained_wall", "sustained_wall_energy", "sustained_pair",
                                                "sustained_pair_energy")}}
    return out


def _attribute(path, name, default):
    """Attribute ``name`` of the run file ``path`` (``default`` if it or the file is missing)."""
    try:
        with open_run(path) as f:
            value = f.attrs.get(name, default)
    except (OSError, FileNotFoundError):
        return default
    return value.decode() if isinstance(value, bytes) else value


def _error(path) -> str:
    return str(_attribute(path, "error", ""))


def summarise(folder, manifest, points, log=print) -> list[dict]:
    """One row per finished run of a sweep: variant (axis, label), N, seed and :func:`observe`'s values;
    a run that ended in an inelastic collapse gives a row with ``collapse`` = 1 and no observables. Each
    run's values are cached in ``<run>.study.json`` (so a resumed study reads finished runs once)."""
    folder = Path(folder)
    rows, missing = [], 0
    sizes = sorted({r["params"]["particles.n"] for r in manifest["runs"]})
    for r in manifest["runs"]:
        path = folder / r["file"]
        status = run_status(path)
        v = points[r["point"] // len(sizes)]
        if status == "failed" and "InelasticCollapseError" in _error(path):
            rows.append({"axis": v.axis, "label": v.label, "seed": r["seed"], "run": r["name"],
                         "n": r["params"]["particles.n"], "collapse": 1.0,
                         "wall_seconds": float(_attribute(path, "wall_seconds", float("nan")))})
            continue
        if status != "finished":
            missing += 1
            continue
        cache = path.with_suffix(".study.json")
        values = json.loads(cache.read_text()) if cache.exists() else {}
        if not (OBSERVED <= set(values) and values.get("version") == OBSERVE_VERSION
                and cache.stat().st_mtime >= path.stat().st_mtime):
            values = observe(path)
            cache.write_text(json.dumps({**values, "version": OBSERVE_VERSION}))
        values.pop("version", None)
        rows.append({"axis": v.axis, "label": v.label, "seed": r["seed"], "run": r["name"], "collapse": 0.0,
                     **values})
    if missing:
        log(f"[study] {missing} runs of {folder} are not finished and are left out")
    return rows


def _stats(rows, axis, label, key, n):
    """(seed mean, standard deviation, count) of observable ``key`` of a setting at N = ``n``; the −dE/dt
    peak time is that of the seed-mean rate curve (spread: of the seeds' own peaks), and its ratio to the
    seed-mean n_slip peak time."""
    if key in ("rate_peak", "rate_ratio"):
        curves = np.array([r["rate_curve"] for r in rows if r["axis"] == axis and r["label"] == label
                           and r["n"] == n and "rate_curve" in r])
        if not curves.size:
            return float("nan"), float("nan"), 0
        mid = np.sqrt(RATE_GRID[1:] * RATE_GRID[:-1])
        peak = float(mid[int(np.argmax(curves.mean(axis=0)))])
        spread = float(np.std(mid[np.argmax(curves, axis=1)]))
        if key == "rate_peak":
            return peak, spread, len(curves)
        slip = _stats(rows, axis, label, "slip_peak", n)[0]
        return peak / slip, spread / slip, len(curves)
    v = np.array([r[key] for r in rows if r["axis"] == axis and r["label"] == label and r["n"] == n
                  and key in r], dtype=float)
    v = v[np.isfinite(v)]
    return (float(v.mean()), float(v.std()), int(v.size)) if v.size else (float("nan"), float("nan"), 0)


def summary_table(rows, points) -> list[dict]:
    """Seed mean, standard deviation and count of every observable for every setting."""
    out = []
    for axis, label in [(p.axis, p.label) for p in points] + _extra_points(rows, points):
        entry = {"axis": axis, "label": label}
        for key, n, *_ in OBSERVABLES:
            entry[f"{key}@{n}"] = _stats(rows, axis, label, key, n)
        out.append(entry)
    return out


def _extra_points(rows, points):
    known = {(p.axis, p.label) for p in points}
    return sorted({(r["axis"], r["label"]) for r in rows} - known)


def _log_target(claim):
    tol = claim.tolerance
    width = math.log(tol.factor) if tol.factor else math.log1p(tol.relative)
    return math.log(claim.paper), width


def closest_settings(rows, points) -> dict:
    """For each target set of :data:`TARGETS`: the setting (one variant per axis, or the scenario's value)
    whose predicted observables come closest to the paper's, predicting each as the scenario's seed mean
    times the product of the variants' ratios to it (effects added in logarithm). The distance is the rms
    over targets of log(predicted/paper) / log(1 + tolerance). This fits the open choices to the paper's
    numbers, within the ranges the study spans."""
    base_key = ("paper scenario", points[0].label)
    axes = {}
    for p in points[1:]:
        axes.setdefault(p.axis, []).append(p)
    out = {}
    for name, targets in TARGETS.items():
        targets = [t for t in targets if np.isfinite(_stats(rows, *base_key, t[0], t[1])[0])]
        keys = [(k, n) for k, n, *_ in targets]
        base = np.array([_stats(rows, *base_key, k, n)[0] for k, n in keys])
        goal = np.array([_log_target(CLAIMS[t[4]]) for t in targets])
        total = np.log(np.clip(base, 1e-12, None))[None, :]
        choice = np.zeros((1, 0), dtype=int)
        names = list(axes)
        for axis in names:
            eff = [np.zeros(len(keys))]
            for v in axes[axis]:
                m = np.array([_stats(rows, v.axis, v.label, k, n)[0] for k, n in keys])
                d = np.log(np.clip(m, 1e-12, None)) - np.log(np.clip(base, 1e-12, None))
                eff.append(np.where(np.isfinite(d), d, 0.0))
            eff = np.array(eff)
            total = (total[:, None, :] + eff[None, :, :]).reshape(-1, len(keys))
            choice = np.concatenate([np.repeat(choice, len(eff), axis=0),
                                     np.tile(np.arange(len(eff)), choice.shape[0])[:, None]], axis=1)
        z = (total - goal[:, 0]) / goal[:, 1]
        dist = np.sqrt(np.mean(z**2, axis=1))
        best = int(np.argmin(dist))
        chosen = [axes[a][c - 1] for a, c in zip(names, choice[best]) if c > 0]
        out[name] = {"variants": chosen, "distance": float(dist[best]),
                     "base_distance": float(np.sqrt(np.mean(((np.log(base) - goal[:, 0]) / goal[:, 1]) ** 2))),
                     "predicted": {f"{k}@{n}": float(np.exp(x)) for (k, n), x in zip(keys, total[best])},
                     "targets": [t[4] for t in targets]}
    return out


def verdicts(rows, axis, label) -> dict:
    """The claims' tolerances applied to a setting's measured observables (reproduced or not, with the
    measured seed mean ± std)."""
    out = {}
    for key, n, _, unit, cid in OBSERVABLES:
        if cid is None:
            continue
        mean, std, count = _stats(rows, axis, label, key, n)
        claim = CLAIMS[cid]
        ok = count > 0 and claim.tolerance.allows(claim.paper, mean, std)
        out[cid] = {"paper": claim.paper, "mean": mean, "std": std, "unit": unit,
                    "verdict": C.REPRODUCED if ok else "outside tolerance"}
    return out


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def tornado(rows, points, key, n, label, unit, cid, path) -> None:
    """One bar per setting from the scenario's value (black line, grey band ± 1 σ over seeds) to the
    setting's seed mean (error bar ± 1 σ), sorted by the size of the change; the paper's value dashed."""
    plt = _plt()
    base, spread, _ = _stats(rows, "paper scenario", points[0].label, key, n)
    bars = []
    for v in points[1:]:
        mean, std, count = _stats(rows, v.axis, v.label, key, n)
        if count:
            bars.append((abs(mean - base), f"{v.axis}: {v.label}", mean, std))
    bars.sort()
    fig, ax = plt.subplots(figsize=(8.5, 0.28 * len(bars) + 1.6))
    for y, (_, name, mean, std) in enumerate(bars):
        ax.barh(y, mean - base, left=base, height=0.6, color="tab:blue" if mean >= base else "tab:orange")
        ax.errorbar(mean, y, xerr=std, color="k", lw=0.8, capsize=2)
    ax.axvline(base, color="k", lw=1)
    if np.isfinite(spread):
        ax.axvspan(base - spread, base + spread, color="0.85", zorder=0)
    if cid:
        ax.axvline(CLAIMS[cid].paper, color="tab:red", ls="--", lw=1, label=f"paper {CLAIMS[cid].paper:g} {unit}")
        ax.legend(fontsize=7, loc="lower right")
    ax.set_yticks(range(len(bars)), [b[1] for b in bars], fontsize=7)
    ax.set_xlabel(f"{label} ({unit})" if unit else label)
    ax.set_title(f"{label}: scenario {base:.3g} ± {spread:.2g} (grey: ± 1 σ over seeds)", fontsize=9)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)


def write(out, rows, points, rules, closest, combined, rms_500, wall, log=print) -> dict:
    """study/runs.csv, summary.csv, summary.json and the tornado figures under ``out``; returns the summary.
    ``rules``: the wall-rule settings compared in the accumulation table."""
    folder = Path(out) / "study"
    folder.mkdir(parents=True, exist_ok=True)
    fixed = {"axis", "label", "seed", "run", "n", "rate_curve"}
    cols = ["axis", "label", "seed", "run", "n"] + sorted({k for r in rows for k in r} - fixed)
    with open(folder / "runs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    table = summary_table(rows, points)
    with open(folder / "summary.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["axis", "setting"] + [f"{lab} mean" for _, _, lab, _, _ in OBSERVABLES]
                   + [f"{lab} std" for _, _, lab, _, _ in OBSERVABLES])
        for e in table:
            vals = [e[f"{k}@{n}"] for k, n, *_ in OBSERVABLES]
            w.writerow([e["axis"], e["label"]] + [v[0] for v in vals] + [v[1] for v in vals])
    figures = []
    for key, n, label, unit, cid in OBSERVABLES:
        if key == "collapse" or not np.isfinite(_stats(rows, points[0].axis, points[0].label, key, n)[0]):
            continue
        name = f"tornado_{key}_{n}.png"
        tornado(rows, points, key, n, label, unit, cid, folder / name)
        figures.append((name, label))

    summary = {"table": table, "observables": [list(o) for o in OBSERVABLES], "figures": figures, "wall": wall,
               "digests": digests(), "commit": git_commit(),
               "runs_wall": float(np.nansum([r.get("wall_seconds", np.nan) for r in rows])),
               "runs_timed": int(np.sum(np.isfinite([r.get("wall_seconds", np.nan) for r in rows]))),
               "stepped_cpu": float(np.nansum([r.get("sustained_cpu", np.nan) for r in rows])),
               "rms_500": rms_500, "runs": len(rows),
               "closest": {k: {**v, "variants": [[p.axis, p.label] for p in v["variants"]]}
                           for k, v in closest.items()},
               "combined": {"label": combined.label, "overrides": combined.overrides,
                            "verdicts": verdicts(rows, combined.axis, combined.label)},
               "base_verdicts": verdicts(rows, "paper scenario", points[0].label),
               "accumulation": accumulation(rows, rules)}
    (folder / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    log(f"[study] wrote {folder} ({len(rows)} runs, {len(figures)} tornado figures, {wall:.0f} s wall)")
    return summary


def _fmt(v, key="") -> str:
    mean, std, count = v
    if not count:
        return "—"
    if key == "collapse":
        return f"{round(mean * count)}/{count}"
    return f"{mean:.3g} ± {std:.2g}"


def _effects(summary) -> list[str]:
    """For each observable the two axes that move it most (largest |variant − scenario| / scenario)."""
    table = summary["table"]
    base = table[0]
    lines = []
    for key, n, label, unit, cid in summary["observables"]:
        b = base[f"{key}@{n}"][0]
        if key == "collapse" or not (b and np.isfinite(b)):
            continue
        moves = {}
        for e in table[1:]:
            if e["axis"] == "closest setting":
                continue
            m = e[f"{key}@{n}"][0]
            if np.isfinite(m):
                d = (m - b) / abs(b)
                if abs(d) > abs(moves.get(e["axis"], (0, ""))[0]):
                    moves[e["axis"]] = (d, e["label"])
        top = sorted(moves.items(), key=lambda kv: -abs(kv[1][0]))[:2]
        lines.append(f"- {label}: scenario {b:.3g} {unit}; " + ("moved most by " + "; ".join(
            f"{axis} ({lab}: {d:+.0%})" for axis, (d, lab) in top) if top else "the same for every setting"))
    return lines


def _accumulation_text(summary) -> list[str]:
    """The wall rules side by side: does the accumulation at the walls (C1, C13) survive a sliding contact?"""
    acc = summary.get("accumulation", {})
    if not acc:
        return []
    sizes = list(next(iter(acc.values()))["final_d"])
    lines = ["#### The sustained wall contact: stop or slide", "",
             "A sphere that the substrate forces press against a wall so hard that its next bounce would come within "
             "t_contact either stops there (the scenario) or keeps its motion along the wall and slides and rolls "
             "along it under the substrate law (sustained_wall = slide). Does the accumulation at the walls survive?",
             "", "| wall rule | " + " | ".join(f"final 6d/L, N = {n}" for n in sizes)
             + " | t_rest N = 500 (s) | t_rest N = 1600 (s) | sustained wall contacts per run (energy / E0) | "
             "doublets per run (energy / E0) | C1 | C13 |", "|" + "---|" * (len(sizes) + 7)]
    for label, a in acc.items():
        s = a["sustained"]
        lines.append(f"| {label} | " + " | ".join(_fmt(a["final_d"][n]) for n in sizes) + " | "
                     + " | ".join(_fmt(a["t_rest"][n]) for n in ("500", "1600"))
                     + f" | {_fmt(s['sustained_wall'])} ({_fmt(s['sustained_wall_energy'])}) | "
                     f"{_fmt(s['sustained_pair'])} ({_fmt(s['sustained_pair_energy'])}) | {a['C1']} | {a['C13']} |")
    from . import measures as M

    verdicts = [v for a in acc.values() for v in (a["C1"], a["C13"])]
    base = next(iter(acc.values()))["sustained"]
    acts = (f" The scenario's rule acts on {base['sustained_wall'][0]:.2g} wall contacts per N = 500 run (removing "
            f"{base['sustained_wall_energy'][0]:.2g} of E0), against {base['sustained_pair'][0]:.3g} doublets.")
    lines += ["", f"C1 here is its part with friction (final 6d/L < {M.C1_LIMIT:g} at N = 500; the frictionless runs "
              "press no sphere against a wall, so no wall rule acts in them); C13: final 6d/L more than "
              f"{M.C13_STANDARD_ERRORS:g} standard errors below 1 (a uniform spread) for every N. "
              + ("With every wall rule both hold: the accumulation at the walls does not depend on what a pressed "
                 "sphere does at the wall." if all(v == C.REPRODUCED for v in verdicts) else
                 "Not every wall rule keeps both: the accumulation at the walls depends on the sustained-contact "
                 "rule (see the verdicts)." if C.NOT_REPRODUCED in verdicts else
                 "Not decided: the study lacks some of the sizes.") + acts, ""]
    return lines


def _reach(summary) -> list[str]:
    """For each observable with a paper value: the single settings whose seed mean lies within the claim's
    tolerance, or the nearest one (the plain answer to "does any plausible setting match?")."""
    lines = ["#### Which single setting matches the paper", ""]
    for key, n, label, unit, cid in summary["observables"]:
        if cid is None:
            continue
        claim = CLAIMS[cid]
        found = []
        for e in summary["table"]:
            if e["axis"] == "closest setting":  # a combination, shown in its own table
                continue
            mean, std, count = e[f"{key}@{n}"]
            if count and np.isfinite(mean):
                found.append((abs(math.log(max(mean, 1e-12) / claim.paper)), e["axis"], e["label"], mean, std,
                              claim.tolerance.allows(claim.paper, mean, std)))
        named = {ok: [f"{axis}: {lab} ({mean:.3g})" for _, axis, lab, mean, _, good in found if good == ok]
                 for ok in (True, False)}
        if not found:
            text = "not measured"
        elif not named[True]:
            nearest = min(found)
            text = (f"within tolerance with none of {len(found)} settings; nearest {nearest[1]}: {nearest[2]} "
                    f"({nearest[3]:.3g} ± {nearest[4]:.2g})")
        else:
            few = min((True, False), key=lambda ok: len(named[ok]))
            text = (f"within tolerance with {len(named[True])} of {len(found)} settings"
                    + ((("; within: " if few else "; outside: ") + "; ".join(named[few])) if named[few] else ""))
        lines.append(f"- {label} ({cid}, paper {claim.paper:g} {unit}): {text}")
    comb = summary["combined"]["verdicts"]
    joint = ("C10a", "C10b", "C14a", "C14b")
    met = [cid for cid in joint if comb.get(cid, {}).get("verdict") == C.REPRODUCED]
    lines += ["", f"Jointly, the closest combination (run, above) brings {len(met)} of the {len(joint)} targets "
              f"t_rest (N = 500, 1600) and the Fig. 6 arrows within tolerance ({', '.join(met) or 'none'}): "
              + ("t_rest 8.64/2.79 s and Fig. 6 are matched together." if len(met) == len(joint) else
                 "no setting of the study matches t_rest 8.64/2.79 s and Fig. 6 together.")]
    return lines + [""]


def section(summary, prefix="study/") -> str:
    """The report's study section (Markdown) from summary.json."""
    obs = summary["observables"]
    head = "| axis | setting | " + " | ".join(o[2] for o in obs) + " |"
    lines = [head, "|" + "---|" * (len(obs) + 2)]
    for e in summary["table"]:
        lines.append(f"| {e['axis']} | {e['label']} | " + " | ".join(_fmt(e[f'{k}@{n}'], k) for k, n, *_ in obs) + " |")
    digest = summary["digests"]
    parts = [f"`granframe reproduce --study` at git commit `{summary['commit']}` (digests of the simulation sources "
             f"`{digest['simulation']}`, of the measurement sources `{digest['measurement']}`): "
             f"{summary['runs']} runs, two at a time; their event loops with output took "
             f"{summary['runs_wall'] / 3600:.1f} h of wall time summed over the {summary['runs_timed']} that ended "
             "normally (building the starts not included; a collapse records none), and the runs stepped once more "
             "to count sustained contacts "
             f"{summary['stepped_cpu'] / 60:.0f} min of CPU"
             f"; the last invocation took {summary['wall'] / 60:.0f} min wall. Every setting changes one "
             "open choice of scenario 1 and is run for N = 500, 1000 and 1600; seed means ± standard deviations "
             "over the seeds of each setting. Sustained contacts are counted in the N = 500 runs of every setting, "
             "stepped event by event once more (collisions resolved together at one "
             "instant count once: lower bounds).", "", "\n".join(lines), "", *_accumulation_text(summary),
             "#### Which choice moves what", "", *_effects(summary), "", *_reach(summary)]
    for name, data in summary["closest"].items():
        chosen = "; ".join(f"{a}: {lab}" for a, lab in data["variants"]) or "the scenario itself"
        pred = ", ".join(f"{k.split('@')[0]} (N = {k.split('@')[1]}) {v:.3g}" for k, v in data["predicted"].items())
        parts.append(f"- Closest to the paper's {name} targets ({', '.join(data['targets'])}): {chosen}; "
                     f"predicted {pred}; distance {data['distance']:.2f} (scenario {data['base_distance']:.2f}; "
                     "1 = every target at the edge of its tolerance). This is a fit of the open choices to the "
                     "paper's numbers within the study's ranges.")
    comb = summary["combined"]
    parts += ["", f"#### The closest setting, run ({comb['label']})", "",
              "| claim | paper | scenario | closest setting | verdict (closest) |", "|---|---|---|---|---|"]
    for cid, v in comb["verdicts"].items():
        b = summary["base_verdicts"][cid]
        parts.append(f"| {cid} | {v['paper']:g} {v['unit']} | {b['mean']:.3g} ± {b['std']:.2g} | "
                     f"{v['mean']:.3g} ± {v['std']:.2g} | {v['verdict']} |")
    parts += [""] + [f"![{label}]({prefix}{name})" for name, label in summary["figures"]]
    return "\n".join(parts)


def load_summary(out) -> dict | None:
    """summary.json of the study under ``out`` (None if the study has not been run)."""
    path = Path(out) / "study" / "summary.json"
    return json.loads(path.read_text()) if path.exists() else None

