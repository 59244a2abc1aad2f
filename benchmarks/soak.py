"""Soak: many short runs of random physics, each checked for what must never happen.

Each run draws its strategies (constant or velocity-dependent restitution with α ∈ [0, 1],
β ∈ [−1, 1], sustained contacts on or off; no substrate, rolling or rolling + kinetic friction;
walls with their own α, β, at which a pressed sphere stops or slides, or a periodic box of any side
from 2 to 8 contact distances), sphere radii (equal or unequal, up to 1:2), and a layout (dilute,
dense, a touching row, a compact cluster), then runs for a short physical time in a worker process
with a wall-clock limit. Checked at ~30 sampling times and at the end:

* overlap: the largest overlap of any pair, as a fraction of its contact distance (bound 1e-9);
* NaN anywhere in the state;
* energy rise: the kinetic energy may never grow (no strategy feeds energy in);
* monotone channels: every ledger channel is ≥ 0 and never decreases;
* balance: |initial − kinetic − removed| / initial (bound 1e-9);
* momentum: without substrate in a periodic box, |ΔP| / Σ m|v| (bound 1e-9);
* determinism: every 5th run is run twice and must end bit-identical;
* hang: a run past the wall-clock limit;
* collapse: an inelastic collapse in a run with sustained contacts or velocity-dependent
  restitution (with constant restitution and no sustained contacts it is an expected end, listed).
  Each collapse is listed with what pressed its spheres together, measured in the state at the
  collapse (:func:`collapse_geometry`): a wall, the substrate, or nothing (free flight). Spheres
  pressed together bounce with v_{k+1} = e(v_k) v_k; with e(v) = 1 − (1 − e0)(v/v0)^{3/4} that is
  v_k ~ k^{−4/3}, and the bounce times 2 v_k/|A_n| sum to a finite time, for velocity-dependent
  restitution too; the engine ends such a cascade at its time resolution (``collapse_dt``) as a
  sustained contact whatever the rule, and the page counts what collapses still;
* error: any other exception, by cause.
  A start the API refuses with a clear error (a periodic box below its smallest allowed side) is
  listed by cause but is no failure.

Usage::

    python benchmarks/soak.py --runs 500 --seed 1 --markdown docs/reliability.md
    python benchmarks/soak.py --runs 20 --seed 7 --verbose        # a quick look, one line per run

The Markdown page names the commit it was run at. ``soak(...)`` is the same as a function (the
CI test runs a small fixed-seed soak through it).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

LAYOUTS = ("dilute", "dense", "row", "cluster")
BOUNDS = {"overlap": 1e-9, "balance": 1e-9, "momentum": 1e-9, "energy_rise": 1e-12, "channel_drop": 1e-12}
CHECKS = ("overlap", "nan", "energy_rise", "channel", "balance", "momentum", "determinism", "hang", "collapse",
          "error")


# ----------------------------------------------------------------------------- drawing a run


def draw(seed: int, index: int) -> dict:
    """The parameters of run ``index`` of soak ``seed`` (plain data, reproducible)."""
    rng = np.random.default_rng([seed, index])
    collision = {"type": str(rng.choice(["constant", "velocity_dependent"])),
                 "t_contact": float(rng.choice([0.0, 1e-5]))}
    if collision["type"] == "constant":
        collision.update(alpha=float(rng.uniform(0, 1)), beta=float(rng.uniform(-1, 1)))
    else:
        collision.update(e0=float(rng.uniform(0, 1)), beta0=float(rng.uniform(-1, 1)), mu=float(rng.uniform(0, 1)))
    substrate = {"type": str(rng.choice(["none", "rolling", "rolling_kinetic"]))}
    if substrate["type"] != "none":
        substrate["mu_r"] = float(10 ** rng.uniform(-4, -1.5))
    if substrate["type"] == "rolling_kinetic":
        substrate["mu_k"] = float(rng.uniform(0, 0.5))
    periodic = bool(rng.random() < 0.5)
    radius = 0.0025
    unequal = bool(rng.random() < 0.5)
    layout = str(rng.choice(LAYOUTS))
    n = int(rng.integers(2, 60))
    sides = float(rng.uniform(2, 8)) if periodic else float(rng.uniform(3, 12))
    walls = {"type": "walls", "alpha": float(rng.uniform(0, 1)), "beta": float(rng.uniform(-1, 1))}
    p = {"index": index, "seed": seed, "collision": collision, "substrate": substrate, "periodic": periodic,
         "walls": walls, "sides": sides, "radius": radius, "unequal": unequal, "layout": layout, "n": n,
         "state_seed": int(rng.integers(2**32)), "speed": float(10 ** rng.uniform(-2, 0.3))}
    if rng.random() < 0.5:  # drawn last, so that every earlier draw is that of a soak without it
        p["walls"] = {"type": "walls", "rule": {"type": "constant", "alpha": walls["alpha"], "beta": walls["beta"],
                                                "sustained_wall": "slide"}}
    return p


def build(p: dict):
    """The Simulation of drawn parameters ``p`` (None if the layout does not fit the box)."""
    import granframe as gf

    rng = np.random.default_rng(p["state_seed"])
    n = p["n"]
    a = p["radius"] * (rng.uniform(0.5, 1.0, n) if p["unequal"] else np.ones(n))
    side = p["sides"] * 2 * a.max()
    size = (side, side * float(rng.uniform(0.7, 1.4)))
    placed = _layout(p["layout"], rng, a, size, p["periodic"])
    if placed is None:
        return None
    pos, a = placed
    n = len(pos)
    vel = rng.normal(size=(n, 2)) * p["speed"]
    if n > 1:
        vel -= vel.mean(axis=0)
    spins = rng.normal(size=(n, 2)) * p["speed"] / a[:, None] * rng.random()
    state = gf.State(pos, vel, spins, radius=a)
    boundary = {"type": "periodic", "size": list(size)} if p["periodic"] else {**p["walls"], "size": list(size)}
    cfg = gf.load_config({"collision": p["collision"], "substrate": p["substrate"], "boundary": boundary,
                          "run": {"until": 1.0}})
    return gf.Simulation(state, cfg.collision, cfg.substrate, cfg.boundary)


def _layout(kind: str, rng, a, size, periodic):
    """(centres (n, 2), radii (n,)) for layout ``kind``: as many of the spheres as fit."""
    lx, ly = size
    margin = 0.0 if periodic else 1.0
    if kind == "row":  # touching spheres in a row along x, each pair exactly at contact
        x = [a[0] * (1 + margin) + 1e-12]
        for i in range(1, len(a)):
            x.append(x[-1] + (a[i - 1] + a[i]) * (1 + 1e-12))
        x = np.array(x)
        keep = x + a[: len(x)] * margin < lx - (0.0 if not periodic else a[0])
        x = x[keep]
        return (np.column_stack((x, np.full(len(x), ly / 2))), a[: len(x)]) if len(x) >= 1 else None
    placed, radii = [], []
    spread = {"dilute": 1.0, "dense": 1.0, "cluster": 0.35}[kind]
    tries = 20000 if kind != "dilute" else 2000
    for i in range(len(a)):
        for _ in range(tries // len(a) + 50):
            c = np.array([lx, ly]) * (0.5 + spread * (rng.random(2) - 0.5))
            if not periodic and not (a[i] <= c[0] <= lx - a[i] and a[i] <= c[1] <= ly - a[i]):
                continue
            c %= (lx, ly)
            ok = True
            for q, aq in zip(placed, radii):
                d = c - q
                if periodic:
                    d -= np.array(size) * np.rint(d / np.array(size))
                gap = 1e-9 if kind == "dilute" else 1e-12
                if math.hypot(*d) < (a[i] + aq) * (1 + gap):
                    ok = False
                    break
            if ok:
                placed.append(c)
                radii.append(a[i])
                break
    return (np.array(placed), np.array(radii)) if placed else None


# ----------------------------------------------------------------------------- checking a run


def _overlap(state, boundary) -> float:
    from scipy.spatial import cKDTree

    pos, a = state.positions, state.radius
    if state.n < 2:
        return 0.0
    box = np.asarray(boundary.size) if boundary.periodic else None
    pos = np.mod(pos, box) if box is not None else pos
    pairs = cKDTree(pos, boxsize=box).query_pairs(2.0 * float(a.max()), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0
    d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
    if box is not None:
        d -= box * np.rint(d / box)
    sigma = a[pairs[:, 0]] + a[pairs[:, 1]]
    return float(max(0.0, np.max((sigma - np.hypot(d[:, 0], d[:, 1])) / sigma)))


def run_checked(p: dict, until: float) -> dict:
    """Run drawn parameters ``p`` to time ``until`` (s) and measure every check."""
    import granframe as gf

    t0 = time.perf_counter()
    out = {"index": p["index"], "overlap": 0.0, "nan": False, "energy_rise": 0.0, "channel_drop": 0.0,
           "balance": 0.0, "momentum": 0.0, "events": 0, "error": "", "final": None}
    try:
        sim = build(p)
    except ValueError as exc:
        out["error"] = f"refused start: {exc}"
        return out
    if sim is None:
        out["error"] = "layout did not fit"
        return out
    e0 = sim.initial_energy
    p0 = sim.state.momentum()
    scale = float(np.sum(sim.state.mass * np.hypot(*sim.state.velocities.T))) or 1.0
    track = {"kinetic": [], "channels": []}

    def sample(s):
        state, ledger = s.state, s.ledger
        out["overlap"] = max(out["overlap"], _overlap(state, s.boundary))
        out["nan"] |= bool(np.isnan(state.table).any())
        track["kinetic"].append(ledger["kinetic"])
        track["channels"].append([ledger[k] for k in ledger if k not in ("kinetic", "initial", "balance")])
        out["balance"] = max(out["balance"], abs(ledger["balance"]) / e0 if e0 > 0 else 0.0)
        if s.boundary.periodic and p["substrate"]["type"] == "none":
            out["momentum"] = max(out["momentum"], float(np.max(np.abs(state.momentum() - p0))) / scale)

    sim.add_observer(sample, times=np.linspace(0, until, 31))
    try:
        sim.run(until=until)
        sample(sim)
    except gf.InelasticCollapseError as exc:
        out["error"] = f"collapse: {str(exc).split(':')[0]}"
        out["geometry"] = collapse_geometry(sim, exc.particles)
    except (ValueError, RuntimeError, FloatingPointError) as exc:
        out["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())[:160]}"
    kinetic = np.array(track["kinetic"])
    if len(kinetic) > 1:
        out["energy_rise"] = float(max(0.0, np.max(np.diff(kinetic)) / max(e0, 1e-300)))
    channels = np.array(track["channels"])
    if len(channels) > 1:
        drops = np.max(-np.diff(channels, axis=0), initial=0.0)
        out["channel_drop"] = float(max(drops, -np.min(channels, initial=0.0)) / max(e0, 1e-300))
    out["events"] = int(sum(sim.event_counts.values()))
    out["final"] = sim.state.table.tobytes()
    out["wall"] = time.perf_counter() - t0
    return out


def collapse_geometry(sim, particles) -> str:
    """What keeps the collapsing spheres together, measured in the state at the collapse.

    * a wall: one of them touches a wall (within 1e-6 of its radius), or the collapse is at a wall;
    * the substrate: a pair whose relative normal acceleration presses it together;
    * free flight: neither (the classic collapse of three or more spheres).
    """
    from granframe.core import layout as L

    table = sim.state.table
    i, j = particles[0], (particles[1] if len(particles) > 1 else -1)
    size = np.asarray(sim.boundary.size, dtype=float)
    if not sim.boundary.periodic:
        for k in (i, j):
            if k >= 0:
                x = table[k, [L.X, L.Y]]
                if np.min(np.concatenate([x, size - x])) <= table[k, L.RADIUS] * (1.0 + 1e-6):
                    return "a sphere pressed against a wall"
    if j < 0:
        return "a sphere pressed against a wall"
    d = table[j, [L.X, L.Y]] - table[i, [L.X, L.Y]]
    if sim.boundary.periodic:
        d -= size * np.round(d / size)
    normal_acceleration = float((table[j, [L.AX, L.AY]] - table[i, [L.AX, L.AY]]) @ (d / np.hypot(*d)))
    return "a pair pressed together by the substrate" if normal_acceleration < 0 else "spheres in free flight"


def _worker(conn):
    while True:
        task = conn.recv()
        if task is None:
            return
        conn.send(run_checked(*task))


#: extra wall-clock seconds for the first run of a strategy combination (numba compiles its event loop)
COMPILE_ALLOWANCE = 900.0


def _combination(p: dict) -> tuple:
    return (p["collision"]["type"], p["substrate"]["type"], p["periodic"])


class Runner:
    """One worker process at a time; a run past the wall-clock limit kills it and counts as a hang.

    The first run of each strategy combination may take ``COMPILE_ALLOWANCE`` s more (compilation).
    """

    def __init__(self, time_limit: float):
        self.time_limit = time_limit
        self.ctx = mp.get_context("spawn")
        self.proc = None
        self.compiled = set()

    def _start(self):
        self.conn, child = self.ctx.Pipe()
        self.proc = self.ctx.Process(target=_worker, args=(child,), daemon=True)
        self.proc.start()

    def __call__(self, p: dict, until: float) -> dict:
        if self.proc is None or not self.proc.is_alive():
            self._start()
        t0 = time.perf_counter()
        self.conn.send((p, until))
        first = _combination(p) not in self.compiled
        self.compiled.add(_combination(p))
        if self.conn.poll(self.time_limit + (COMPILE_ALLOWANCE if first else 0.0)):
            return self.conn.recv()
        self.proc.kill()
        self.proc.join()
        self.proc = None
        return {"index": p["index"], "hang": True, "wall": time.perf_counter() - t0, "error": "", "final": None,
                "overlap": 0.0, "nan": False, "energy_rise": 0.0, "channel_drop": 0.0, "balance": 0.0,
                "momentum": 0.0, "events": 0}

    def close(self):
        if self.proc is not None and self.proc.is_alive():
            self.conn.send(None)
            self.proc.join(timeout=10)


def _may_collapse(p: dict) -> bool:
    """Inelastic collapse is an expected end only for constant restitution without sustained contacts."""
    return p["collision"]["type"] == "constant" and p["collision"]["t_contact"] == 0.0


def verdicts(r: dict) -> list[str]:
    """The checks run ``r`` failed."""
    bad = []
    if r.get("hang"):
        bad.append("hang")
    if r["overlap"] > BOUNDS["overlap"]:
        bad.append("overlap")
    if r["nan"]:
        bad.append("nan")
    if r["energy_rise"] > BOUNDS["energy_rise"]:
        bad.append("energy_rise")
    if r["channel_drop"] > BOUNDS["channel_drop"]:
        bad.append("channel")
    if r["balance"] > BOUNDS["balance"]:
        bad.append("balance")
    if r["momentum"] > BOUNDS["momentum"]:
        bad.append("momentum")
    if r.get("determinism") is False:
        bad.append("determinism")
    if r["error"].startswith("collapse") and not _may_collapse(r["params"]):
        bad.append("collapse")
    elif r["error"] and not r["error"].startswith(("layout did not fit", "refused start", "collapse")):
        bad.append("error")
    return bad


def soak(runs: int, seed: int, until: float = 1.0, time_limit: float = 60.0, rerun_every: int = 5,
         echo=None) -> list[dict]:
    """Run ``runs`` drawn runs of soak ``seed``; returns one result dict per run (with ``params``)."""
    runner = Runner(time_limit)
    results = []
    try:
        for i in range(runs):
            p = draw(seed, i)
            r = runner(p, until)
            if rerun_every and i % rerun_every == 0 and r["final"] is not None:
                again = runner(p, until)
                r["determinism"] = again["final"] == r["final"]
            r["params"] = p
            r["failed"] = verdicts(r)
            results.append(r)
            if echo:
                echo(_line(r))
    finally:
        runner.close()
    return results


def _line(r: dict) -> str:
    p = r["params"]
    slide = "rule" in p["walls"] and p["walls"]["rule"].get("sustained_wall") == "slide"
    box = f"periodic {p['sides']:.2f}σ" if p["periodic"] else f"walls{'(slide)' if slide else ''} {p['sides']:.1f}σ"
    what = (f"{p['collision']['type']}{'+tc' if p['collision']['t_contact'] else ''}/{p['substrate']['type']}/"
            f"{box}/{p['layout']}/n={p['n']}{'/unequal' if p['unequal'] else ''}")
    verdict = ", ".join(r["failed"]) or "ok"
    geometry = f" ({r['geometry']})" if "geometry" in r else ""
    return (f"run {p['seed']}:{p['index']:4d} {what:70s} events {r['events']:>9d} wall {r.get('wall', 0):6.2f} s "
            f"overlap {r['overlap']:.1e} {verdict} {r['error'][:90]}{geometry}")


# ----------------------------------------------------------------------------- the page


def _cause(error: str) -> str:
    """An error message without its numbers (one row per cause on the page)."""
    text = re.sub(r"\([^)]*\d[^)]*\)", "(…)", error.split(" at t")[0])
    return re.sub(r"[-+]?\d[\d.e+-]*", "…", text)[:110]


def _collapse_summary(results: list[dict]) -> list[str]:
    """Collapses counted in the two classes of runs the soak requires to end without one."""
    def collapsed(rs):
        return sum(1 for r in rs if r["error"].startswith("collapse"))

    started = [r for r in results if not r["error"].startswith(("refused", "layout"))]
    sustained = [r for r in started if r["params"]["collision"]["t_contact"] > 0]
    vd = [r for r in started if r["params"]["collision"]["type"] == "velocity_dependent"]
    vd_off = [r for r in vd if r["params"]["collision"]["t_contact"] == 0]
    others = [r for r in started if _may_collapse(r["params"])]
    return ["## Collapses", "",
            f"Runs with sustained contacts (t_contact > 0): {collapsed(sustained)} collapses in {len(sustained)} runs. "
            f"Runs with velocity-dependent restitution: {collapsed(vd)} collapses in {len(vd)} runs, "
            f"{collapsed(vd_off)} of them in the {len(vd_off)} runs without sustained contacts (t_contact = 0). "
            f"The other runs (constant restitution, t_contact = 0): {collapsed(others)} collapses in {len(others)} "
            f"runs{', listed by cause below' if collapsed(others) else ''}. "
            "The velocity dependence, e(v) = 1 − (1 − e0)(v/v0)^{3/4}, does not end the bounces of spheres pressed "
            "together (by the substrate, or against a wall): v_{k+1} = e(v_k) v_k gives v_k ~ k^{−4/3}, and the "
            "bounce times 2 v_k/|A_n| sum to a finite time. The engine ends such a cascade at its time resolution "
            "whatever the rule: a pressed pair whose next bounce would come within collapse_dt (1e-9 s) moves on as "
            "a rigid doublet, a sphere pressed into a wall loses its normal motion there "
            "(granframe/engine/clusters.py). What pressed each collapsing pair is measured at the collapse "
            "(`collapse_geometry` in benchmarks/soak.py).", ""]


def markdown(results: list[dict], seed: int, until: float, time_limit: float) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=Path(__file__).resolve().parent).stdout.strip() or "unknown"
    n = len(results)
    walls = [r.get("wall", 0.0) for r in results]
    lines = ["# Reliability: the soak", "",
             f"Generated by `python benchmarks/soak.py --runs {n} --seed {seed} --until {until:g} "
             f"--time-limit {time_limit:g} --markdown docs/reliability.md` at commit `{commit}`.", "",
             "Each run draws random strategies, α ∈ [0, 1], β ∈ [−1, 1], equal or unequal radii, a dilute, "
             "dense, row or cluster layout, walls (at which pressed spheres stop or slide) or a periodic box of 2–8 "
             "contact distances, and runs "
             f"{until:g} s of physical time; see the docstring of `benchmarks/soak.py` for every check.", "",
             "| check | bound | runs failing | worst value |", "| --- | --- | --- | --- |"]
    worst = {"overlap": "overlap", "energy_rise": "energy_rise", "channel": "channel_drop", "balance": "balance",
             "momentum": "momentum"}
    for check in CHECKS:
        failing = [r for r in results if check in r["failed"]]
        key = worst.get(check)
        value = f"{max((abs(r[key]) for r in results), default=0.0):.2e}" if key else "—"
        bound = {"overlap": "1e-9 σ", "balance": "1e-9 E0", "momentum": "1e-9 Σm\\|v\\|", "energy_rise": "1e-12 E0",
                 "channel": "1e-12 E0"}.get(check, "none")
        lines.append(f"| {check} | {bound} | {len(failing)} of {n} | {value} |")
    events = sum(r["events"] for r in results)
    lines += ["", f"{n} runs, {events:,} events, wall time per run: median {np.median(walls):.2f} s, "
              f"largest {max(walls, default=0):.2f} s (limit {time_limit:g} s).", ""]
    errors = {}
    for r in results:
        if r["error"]:
            cause = _cause(r["error"])
            if cause.startswith("collapse"):
                c = r["params"]["collision"]
                rule = c["type"].replace("_", "-")
                cause += (f", {rule} restitution {'with' if c['t_contact'] else 'without'} sustained contacts: "
                          f"{r.get('geometry', 'not measured')}")
                if _may_collapse(r["params"]):
                    cause += " (an expected end)"
            errors.setdefault(cause, []).append(r["index"])
    lines += _collapse_summary(results)
    if errors:
        lines += ["## Runs that ended in an error, by cause", "", "| cause | runs |", "| --- | --- |"]
        for cause, idx in sorted(errors.items(), key=lambda kv: -len(kv[1])):
            lines.append(f"| {cause.replace('|', '/')} | {len(idx)}: {', '.join(map(str, idx[:12]))} |")
        lines.append("")
    failed = [r for r in results if r["failed"]]
    if failed:
        lines += ["## Failed runs", "", "Reproduce one with `python benchmarks/soak.py --seed "
                  f"{seed} --only INDEX --verbose`.", "", "```"]
        lines += [_line(r) for r in failed]
        lines += ["```", ""]
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--until", type=float, default=1.0, help="physical time of each run (s)")
    parser.add_argument("--time-limit", type=float, default=60.0, help="wall-clock seconds per run")
    parser.add_argument("--only", type=int, default=None, help="run only this index")
    parser.add_argument("--markdown", type=Path, default=None, help="write the summary page here")
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args(argv)
    echo = print if args.verbose else None
    if args.only is not None:
        p = draw(args.seed, args.only)
        print(p)
        r = run_checked(p, args.until)
        r["params"], r["failed"] = p, []
        r["failed"] = verdicts(r)
        print(_line(r))
        return
    results = soak(args.runs, args.seed, args.until, args.time_limit, echo=echo)
    page = markdown(results, args.seed, args.until, args.time_limit)
    if args.markdown:
        args.markdown.write_text(page, encoding="utf-8")
    print(page)


if __name__ == "__main__":
    sys.exit(main())
