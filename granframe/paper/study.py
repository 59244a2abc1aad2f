"""The sensitivity study of the choices the paper leaves open: ``granframe reproduce --study``.

Each *axis* is one open choice of the paper's scenario 1 (walls, friction, velocity-dependent
restitution; :mod:`granframe.paper.scenarios`): the start calibration and energy, the rolling law,
the parameters of the velocity-dependent restitution, the wall rule and its α_w/β_w, the
thermalisation length, μ_k ± 20 %, t_contact and the sustained wall contact (a pressed sphere stops
or slides along the wall). Every *variant* changes one choice and leaves the others at the scenario's
values; each is run for N = 500, 1000 and 1600 and ``SEEDS`` seeds through granframe's own sweep
(:func:`granframe.workflow.run_sweep`, Dask), so the study is resumable: running it again skips the
finished runs. The two wall rules are also run for the small sizes of the paper's Fig. 4 (C13), and
every setting's N = 500 runs are stepped event by event once more to count the sustained contacts
and the energy they remove. The observables of every run are summarised
(:mod:`granframe.paper.study_results`) into a table, a tornado figure per observable and a search
for the setting closest to the paper's numbers, which is then run as well.

SI units; the raw run files (H5MD) go to ``runs`` (not committed), the summary to ``out``.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path

import attrs
import numpy as np

from ..config import load_config, to_dict
from .scenarios import load_scenario, override

SEEDS = (1, 2, 3, 4, 5)
SIZES = (500, 1000, 1600)  #: N = 500: every observable; 1000 and 1600: time to rest and final 6 d_average/L
FRAME_EVERY = 0.02  #: s between frames of the N = 500 runs (Fig. 6 at 1.18 and 2.56 s lies on this grid)
SAMPLE_EVERY = 2e-3  #: s between observable samples (phase counts, energies): 4 % of the n_slip peak time
BYTES_PER_RUN = {500: 12e6, 1000: 4e6, 1600: 6e6}  #: upper estimates of the run files, for the disk check
WALL_RULE_AXIS = "sustained wall contact"  #: the axis of the wall rule's sustained contacts
WALL_RULE_SIZES = (50, 100, 200)  #: the further sizes of Fig. 4 (C13) at which both wall rules are run
SUSTAINED_SIZE = 500  #: N of the runs stepped event by event to count sustained contacts


@attrs.frozen
class Variant:
    """One setting of the study: ``axis`` (the open choice), ``label`` (this setting) and the dotted
    config overrides applied to the scenario (``boundary.rule`` is always given as a whole table)."""

    axis: str
    label: str
    overrides: dict = attrs.field(factory=dict)


def _scenario():
    data = load_scenario("walls_friction")
    cfg = load_config(data)
    return data, cfg


def wall_rule_table(cfg, **changes) -> dict:
    """The scenario's wall rule as a config table, with ``changes``."""
    return {**to_dict(cfg)["boundary"]["rule"], **changes}


def variants(rms_500: float) -> list[Variant]:
    """Every setting of the study, the scenario's own first. ``rms_500`` (m/s): the rms speed of the
    calibrated N = 500 starts (for the variant that runs every N at that speed)."""
    data, cfg = _scenario()
    init, rule, sub = cfg.particles.initial, cfg.collision, cfg.substrate
    vd_walls = {"type": "velocity_dependent", **{k: v for k, v in to_dict(cfg)["collision"].items() if k != "type"}}
    out = [
        Variant("paper scenario", "as in the scenario file"),
        Variant("start", f"largest sphere speed {init.max_speed:g} m/s",
                {"particles.initial.calibration": "sphere_max"}),
        Variant("start", f"field arrow {init.max_speed / 2:g} m/s",
                {"particles.initial.max_speed": init.max_speed / 2}),
        Variant("start", f"field arrow {init.max_speed * 2:g} m/s",
                {"particles.initial.max_speed": init.max_speed * 2}),
        Variant("start", f"every N at the N = 500 rms speed {rms_500:.3g} m/s",
                {"particles.initial.calibration": "rms_speed", "particles.initial.rms_speed": round(rms_500, 4)}),
        Variant("rolling law", "(5/7) μ_r g", {"substrate.rolling_law": "force"}),
        Variant("e0", f"{rule.e0 - 0.1:g}", {"collision.e0": round(rule.e0 - 0.1, 6)}),
        Variant("e0", f"{(1 + rule.e0) / 2:g}", {"collision.e0": round((1 + rule.e0) / 2, 6)}),
        Variant("v0", f"{rule.v0 / 2:.3g} m/s", {"collision.v0": rule.v0 / 2}),
        Variant("v0", f"{rule.v0 * 2:.3g} m/s", {"collision.v0": rule.v0 * 2}),
        Variant("β0", "−0.5", {"collision.beta0": -0.5}),
        Variant("β0", "0.35 (Bizon et al.)", {"collision.beta0": 0.35}),
        Variant("Walton μ", f"{rule.mu / 2:g}", {"collision.mu": rule.mu / 2}),
        Variant("Walton μ", "0.5 (Bizon et al.)", {"collision.mu": 0.5}),
        Variant("walls", "velocity-dependent (the pair rule)", {"boundary.rule": vd_walls}),
        Variant("walls", "α_w = 0.8", {"boundary.rule.alpha": 0.8}),
        Variant("walls", "α_w = 1", {"boundary.rule.alpha": 1.0}),
        Variant("walls", "β_w = −1 (smooth)", {"boundary.rule.beta": -1.0}),
        Variant("walls", "β_w = −0.5", {"boundary.rule.beta": -0.5}),
        Variant("thermalisation", "100 collisions per sphere", {"particles.initial.collisions_per_particle": 100}),
        Variant("thermalisation", "3000 collisions per sphere", {"particles.initial.collisions_per_particle": 3000}),
        Variant("μ_k", f"{sub.mu_k * 0.8:.4g} (−20 %)", {"substrate.mu_k": round(sub.mu_k * 0.8, 6)}),
        Variant("μ_k", f"{sub.mu_k * 1.2:.4g} (+20 %)", {"substrate.mu_k": round(sub.mu_k * 1.2, 6)}),
        Variant("t_contact", f"{rule.t_contact / 10:g} s (pairs and walls)",
                {"collision.t_contact": rule.t_contact / 10, "boundary.rule.t_contact": rule.t_contact / 10}),
        Variant("t_contact", f"{rule.t_contact * 10:g} s (pairs and walls)",
                {"collision.t_contact": rule.t_contact * 10, "boundary.rule.t_contact": rule.t_contact * 10}),
        Variant(WALL_RULE_AXIS, "slides along the wall (sustained_wall = slide)",
                {"boundary.rule.sustained_wall": "slide"}),
    ]
    return out


def combine(overrides: list[dict]) -> dict:
    """One override dict from several variants of different axes; a whole ``boundary.rule`` table comes
    first so that the other variants' ``boundary.rule.<key>`` entries apply to it."""
    merged = {}
    for o in overrides:
        merged.update(o)
    return dict(sorted(merged.items(), key=lambda kv: kv[0] != "boundary.rule"))


def wall_rules(points: list[Variant]) -> list[Variant]:
    """The scenario (a pressed sphere stops at the wall) and the wall-rule variant(s) among ``points``."""
    return [points[0]] + [p for p in points if p.axis == WALL_RULE_AXIS]


def calibrated_rms(n: int = 500, seeds=SEEDS) -> float:
    """Mean rms speed (m/s) of the scenario's calibrated starts of ``n`` spheres."""
    from ..workflow import build_state

    data, _ = _scenario()
    speeds = []
    for seed in seeds:
        s = build_state(load_config(override(data, n=n, seed=seed)))
        speeds.append(math.sqrt(float(np.mean(np.sum(s.velocities**2, axis=1)))))
    return float(np.mean(speeds))


def _count_sustained(task) -> tuple[str, dict]:
    """Run one config (name, TOML text) stepped event by event to its end: sustained pair and wall contacts
    and the energy (J) they removed (:func:`granframe.paper.appendix.measure_collision_losses`)."""
    from ..config import parse_toml
    from ..simulation import Simulation
    from ..workflow import build_state
    from .appendix import measure_collision_losses

    name, text = task
    t0 = time.process_time()
    cfg = load_config(parse_toml(text, name))
    sim = Simulation.from_config(cfg, build_state(cfg))
    losses = measure_collision_losses(sim, until=cfg.run.until, until_rest=cfg.run.until_rest)
    out = {"e0": sim.initial_energy, "t_end": sim.time, "stop": losses["stop"]}
    for kind, label in ((0, "pair"), (1, "wall")):
        sel = losses["sustained"] & (losses["kind"] == kind)
        out[f"sustained_{label}"] = int(sel.sum())
        out[f"sustained_{label}_energy"] = float(np.sum(losses["e_before"][sel] - losses["e_after"][sel]))
    out["cpu"] = time.process_time() - t0
    return name, out


def count_sustained(points: list[Variant], runs: Path, workers: int = 2, log=print, seeds=SEEDS) -> dict:
    """Sustained contacts per run of every setting at N = SUSTAINED_SIZE, {(axis, label, seed): counts}:
    each run is stepped event by event (the engine does not count them) and cached as
    ``runs/sustained/<run>.json``, so a resumed study counts each run once."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from ..config import parse_toml
    from ..workflow import expand

    folder = Path(runs) / "sustained"
    folder.mkdir(parents=True, exist_ok=True)
    specs = expand(parse_toml(sweep_toml(sweep_data(points, seeds, (SUSTAINED_SIZE,))), "sustained"))
    todo = [(s.name, s.config_text) for s in specs if not (folder / f"{s.name}.json").exists()]
    t0 = time.perf_counter()
    if todo:
        ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            for name, counts in pool.map(_count_sustained, todo):
                (folder / f"{name}.json").write_text(json.dumps(counts))
    log(f"[study] sustained contacts: {len(todo)} runs stepped event by event, {len(specs) - len(todo)} already "
        f"counted, {time.perf_counter() - t0:.0f} s wall")
    out = {}
    for s in specs:
        v = points[s.point]
        out[(v.axis, v.label, s.seed)] = json.loads((folder / f"{s.name}.json").read_text())
    return out


def sweep_data(points: list[Variant], seeds=SEEDS, sizes=SIZES) -> dict:
    """The sweep file (config data with a [sweep] table) of ``points`` × ``sizes`` × ``seeds``."""
    data, cfg = _scenario()
    base = {k: v for k, v in data.items()}
    base["boundary"] = {k: v for k, v in data["boundary"].items() if k not in ("alpha", "beta")}
    base["output"] = {"every": FRAME_EVERY, "observables_every": SAMPLE_EVERY, "what": ["position", "velocity"],
                      "checkpoint_every_events": 2_000_000}
    walls = wall_rule_table(cfg)
    rows = []
    for v in points:
        for n in sizes:
            point = {"boundary.rule": walls, **v.overrides, "particles.n": n}
            if n != 500:  # frames at the start and the end only; observables every 10 ms (t_rest, final 6d/L)
                point["output.every"] = 1e3
                point["output.observables_every"] = 10 * SAMPLE_EVERY
            rows.append(point)
    return {**base, "sweep": {"seeds": list(seeds), "points": rows}}


def _toml_value(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def sweep_toml(data: dict) -> str:
    """TOML text of a sweep file from :func:`sweep_data` (tables, then [sweep] with inline points)."""
    lines = ["# The sensitivity study of granframe.paper.study (written by granframe reproduce --study). SI units."]

    def table(prefix, tab):
        scalars = {k: v for k, v in tab.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in tab.items() if isinstance(v, dict)}
        if prefix:
            lines.append(f"\n[{prefix}]")
        lines.extend(f"{json.dumps(k) if '.' in k else k} = {_toml_value(v)}" for k, v in scalars.items())
        for k, v in subs.items():
            table(f"{prefix}.{k}" if prefix else k, v)

    sweep = data["sweep"]
    table("", {k: v for k, v in data.items() if k != "sweep"})
    lines.append("\n[sweep]")
    lines.append(f"seeds = {_toml_value(sweep['seeds'])}")
    lines.append("points = [")
    lines.extend(f"  {_toml_value(p)}," for p in sweep["points"])
    lines.append("]")
    return "\n".join(lines) + "\n"


def check_disk(runs: Path, points: int, seeds: int, sizes=SIZES) -> float:
    """Bytes the study's run files need at most; raises OSError if the disk holding ``runs`` has less."""
    need = points * seeds * sum(BYTES_PER_RUN.get(n, max(BYTES_PER_RUN.values())) for n in sizes)
    runs.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(runs).free
    if free < need:
        raise OSError(f"the study needs up to {need / 1e9:.1f} GB for its run files in {str(runs)!r}, "
                      f"but only {free / 1e9:.1f} GB are free: give --runs a folder on a larger disk")
    return need


def run(points: list[Variant], runs: Path, workers: int = 2, log=print, name: str = "study", seeds=SEEDS,
        sizes=SIZES) -> dict:
    """Run ``points`` (each for ``sizes`` and ``seeds``) as one sweep in ``runs/<name>``; returns the manifest."""
    from ..workflow import run_sweep

    folder = Path(runs) / name
    need = check_disk(folder, len(points), len(seeds), sizes)
    path = folder / "sweep.toml"
    path.write_text(sweep_toml(sweep_data(points, seeds, sizes)))
    (folder / "variants.json").write_text(json.dumps([attrs.asdict(v) for v in points], indent=1))
    log(f"[study] {name}: {len(points)} settings × {len(sizes)} sizes × {len(seeds)} seeds into {folder} "
        f"(at most {need / 1e9:.1f} GB)")
    t0 = time.perf_counter()
    result = run_sweep(path, folder / "runs", workers=workers, echo=None)
    log(f"[study] {name}: {len(result.finished)} runs finished, {len(result.skipped)} already done, "
        f"{len(result.failed)} failed, {time.perf_counter() - t0:.0f} s wall")
    for run_name, error in result.failed.items():
        log(f"[study] failed: {run_name}: {error}")
    return json.loads((folder / "runs" / "sweep.json").read_text())


def check_provenance(runs: Path) -> str:
    """The simulation-source digest the run files under ``runs`` were made with (recorded in
    ``runs/provenance.json`` by the first study there); refuses, with a one-line error, to add to or
    resume runs made with other simulation sources, whose results would be mixed up with these."""
    from .provenance import digests

    now = digests()["simulation"]
    path = Path(runs) / "provenance.json"
    if path.exists():
        made = json.loads(path.read_text())["simulation"]
        if made != now:
            raise ValueError(f"the study runs in {str(runs)!r} were made with simulation sources {made}, these are "
                               f"{now}: give --runs a new folder (or remove this one) to run the study afresh")
    else:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"simulation": now}))
    return now


def main(out, runs=None, workers: int = 2, log=print, seeds=SEEDS, sizes=SIZES, axes=None) -> dict:
    """The whole study: the variants, their summary, the closest setting (run as well), into ``out``.
    ``seeds``, ``sizes`` and ``axes`` (a set of axis names, None: all) reduce it, for a trial."""
    from . import study_results as SR

    out = Path(out)
    runs = Path(runs) if runs is not None else Path(".granframe-study")
    out.mkdir(parents=True, exist_ok=True)
    check_provenance(runs)
    t0 = time.perf_counter()
    rms_500 = calibrated_rms(seeds=seeds)
    points = [p for k, p in enumerate(variants(rms_500)) if k == 0 or axes is None or p.axis in axes]
    manifest = run(points, runs, workers, log, seeds=seeds, sizes=sizes)
    rows = SR.summarise(runs / "study" / "runs", manifest, points, log)
    rules = wall_rules(points)
    manifest = run(rules, runs, workers, log, name="wall_rule", seeds=seeds, sizes=WALL_RULE_SIZES)
    rows += SR.summarise(runs / "wall_rule" / "runs", manifest, rules, log)
    SR.add_sustained(rows, count_sustained(points, runs, workers, log, seeds=seeds), SUSTAINED_SIZE)
    closest = SR.closest_settings(rows, points)
    best = closest["all"]["variants"]
    combined = Variant("closest setting", "; ".join(f"{v.axis}: {v.label}" for v in best),
                       combine([v.overrides for v in best]))
    manifest2 = run([combined], runs, workers, log, name="closest", seeds=seeds, sizes=sizes)
    rows += SR.summarise(runs / "closest" / "runs", manifest2, [combined], log)
    wall = time.perf_counter() - t0
    return SR.write(out, rows, points, rules, closest, combined, rms_500, wall, log)
