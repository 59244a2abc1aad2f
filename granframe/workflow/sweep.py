"""Parameter sweeps through Dask: a grid or list of parameter points × seeds, one run file each.

A sweep file is a normal run configuration plus a ``[sweep]`` table::

    [sweep]
    seeds = [1, 2, 3]                      # every point is run once per seed
    [sweep.grid]                           # Cartesian product of the listed values ...
    "collision.e0" = [0.8, 0.9]
    "substrate.mu_k" = [0.1, 0.232]
    # ... or an explicit list of points instead:
    # points = [{ "collision.e0" = 0.8 }, { "collision.e0" = 0.9, "substrate.mu_k" = 0.1 }]
    time_limit = 3600.0                    # optional: wall-clock seconds each run may take

Runs go to a ``dask.distributed`` cluster: a ``LocalCluster`` by default or an existing
scheduler (``scheduler="tcp://host:8786"``, e.g. one started by dask-jobqueue on SLURM/PBS).
Each run writes ``DIR/<name>.h5`` (+ checkpoint and a log). A run is identified by the digest of
its resolved config, not by its file name: starting a sweep again skips finished runs of the same
config and resumes interrupted ones from their checkpoints, and a file that holds a run of another
config (the grid was edited) is refused with a one-line error naming the changed keys, or rerun
with ``rerun_changed=True`` — never relabelled. A failed run is retried once, reported, and never
stops the others; a run past its ``time_limit`` stops checkpointed and is reported with its point.
Workers share the compile caches (``GRANFRAME_CACHE_DIR`` and ``NUMBA_CACHE_DIR``) so that the
event loop is compiled once.
"""

from __future__ import annotations

import itertools
import json
import os
import time
import traceback
from pathlib import Path

import attrs
import h5py
import numpy as np

from ..config import STRATEGY_KEY, ConfigError, load_config, parse_toml, to_dict, to_toml, with_overrides
from ..config.digest import config_digest, describe_changes, flat
from ..io import checkpoint
from ..io.h5md import read_config_text, read_observables, run_status
from .session import RunTimeLimitError, run

CACHE_VARIABLES = ("GRANFRAME_CACHE_DIR", "NUMBA_CACHE_DIR")


@attrs.frozen
class RunSpec:
    """One run of a sweep: its file name, parameter point (dotted keys), seed and resolved config."""

    name: str
    point: int
    params: dict
    seed: int
    config_text: str
    time_limit: float | None = None  #: wall-clock seconds the run may take

    @property
    def point_text(self) -> str:
        """``"collision.e0 = 0.8, seed 2"``."""
        return f"{_label(self.params)}, seed {self.seed}"

    @property
    def label(self) -> str:
        """``"p001_s2 (collision.e0 = 0.8, seed 2)"``."""
        return f"{self.name} ({self.point_text})"


@attrs.define
class SweepResult:
    finished: list = attrs.Factory(list)
    skipped: list = attrs.Factory(list)
    failed: dict = attrs.Factory(dict)
    manifest: Path | None = None


def expand(data: dict) -> list[RunSpec]:
    """The runs of a sweep (config data with a ``[sweep]`` table); every config is validated first."""
    if "sweep" not in data:
        raise ConfigError("sweep is missing: a sweep file needs a [sweep] table with grid or points, and seeds")
    base = {k: v for k, v in data.items() if k != "sweep"}
    sweep = data["sweep"]
    if not isinstance(sweep, dict):
        raise ConfigError("sweep = … is not a table")
    unknown = sorted(set(sweep) - {"seeds", "grid", "points", "time_limit"})
    if unknown:
        raise ConfigError(f"sweep.{unknown[0]} is not a known key: allowed keys are seeds, grid, points, time_limit")
    time_limit = sweep.get("time_limit")
    if time_limit is not None and (isinstance(time_limit, bool) or not isinstance(time_limit, (int, float))
                                   or not time_limit > 0):
        raise ConfigError(f"sweep.time_limit = {time_limit!r} is out of range: allowed time_limit > 0 (s)")
    seeds = sweep.get("seeds", [base.get("seed", 1)])
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                       for s in seeds)):
        raise ConfigError(f"sweep.seeds = {seeds!r} is not allowed: a non-empty list of integers ≥ 0")
    if "grid" in sweep and "points" in sweep:
        raise ConfigError("sweep.points: give grid or points, not both")
    if "grid" in sweep:
        grid = flat(sweep["grid"])
        for key, values in grid.items():
            if not (isinstance(values, list) and values):
                raise ConfigError(f"sweep.grid.{key} = {values!r} is not a non-empty list of values")
        keys = list(grid)
        points = [dict(zip(keys, combo)) for combo in itertools.product(*grid.values())]
    elif "points" in sweep:
        points = sweep["points"]
        if not (isinstance(points, list) and points and all(isinstance(p, dict) for p in points)):
            raise ConfigError("sweep.points is not a non-empty list of tables")
        points = [flat(p) for p in points]
    else:
        points = [{}]
    try:
        resolved = to_dict(load_config(base))
    except ConfigError as exc:
        raise ConfigError(f"sweep base config: {exc}") from None
    runs = []
    for i, point in enumerate(points):
        for seed in seeds:
            merged = with_overrides(_with_strategy_names(base, resolved, point), {**point, "seed": seed})
            try:
                cfg = load_config(merged)
            except ConfigError as exc:
                raise ConfigError(f"sweep point {i} ({_label(point)}), seed {seed}: {exc}") from None
            runs.append(RunSpec(f"p{i:03d}_s{seed}", i, point, seed, to_toml(cfg),
                                None if time_limit is None else float(time_limit)))
    return runs


def _with_strategy_names(base: dict, resolved: dict, point: dict) -> dict:
    """``base`` with the registry name of every (default) strategy table that ``point`` overrides into.

    Overriding ``substrate.mu_k`` in a base without a [substrate] table means the default substrate's
    ``mu_k``; its other parameters keep their class defaults.
    """
    out = with_overrides(base, {})
    for dotted in point:
        keys = dotted.split(".")
        raw, res = out, resolved
        for k in keys[:-1]:
            res = res.get(k) if isinstance(res, dict) else None
            if not isinstance(res, dict):
                break
            if k not in raw:
                names = {STRATEGY_KEY: res[STRATEGY_KEY]} if STRATEGY_KEY in res else {}
                raw[k] = names
            raw = raw[k]
            if not isinstance(raw, dict):
                break
    return out


def _label(point: dict) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in point.items()) or "base"


def _cache_environment(cache_dir=None) -> dict:
    env = {k: os.environ[k] for k in CACHE_VARIABLES if os.environ.get(k)}
    if cache_dir is not None:
        root = Path(cache_dir).resolve()
        env = {"GRANFRAME_CACHE_DIR": str(root / "granframe"), "NUMBA_CACHE_DIR": str(root / "numba")}
    return env


def _set_environment(env: dict) -> None:
    """On a worker: use the shared compile caches (before or after numba was imported)."""
    os.environ.update(env)
    if "NUMBA_CACHE_DIR" in env:
        import sys

        if "numba" in sys.modules:
            import numba

            numba.config.CACHE_DIR = env["NUMBA_CACHE_DIR"]


def stored_config(out: Path):
    """The config of the run in ``out`` (from its checkpoint, else its run file); None if there is none."""
    ckpt = checkpoint.checkpoint_path(out)
    if ckpt.exists():
        text = checkpoint.load(ckpt)["config"]
    elif out.exists():
        text = read_config_text(out)
    else:
        return None
    return load_config(parse_toml(text, str(out)))


def run_one(spec: RunSpec, out: str, env: dict, overwrite: bool = False) -> dict:
    """Run (or resume) one sweep run on a worker; returns its summary. Appends to ``<out>.log``.

    A run past its time limit is not an error of the worker (it would be retried): its summary
    says ``"status": "time_limit"``.
    """
    _set_environment(env)
    log = Path(out + ".log")
    t0 = time.perf_counter()
    with log.open("a") as fh:
        fh.write(f"{time.strftime('%Y-%m-%dT%H:%M:%S')} attempt on pid {os.getpid()}\n")
    status = "finished"
    try:
        cfg = load_config(parse_toml(spec.config_text, out))
        run(cfg, out, quiet=True, resume=not overwrite, overwrite=True, time_limit=spec.time_limit)
    except RunTimeLimitError as exc:
        status = f"stopped at its wall-clock limit of {spec.time_limit:g} s ({exc}); resume it with a larger limit"
    except BaseException as exc:
        with log.open("a") as fh:
            fh.write(f"failed: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        raise
    wall = time.perf_counter() - t0
    with log.open("a") as fh:
        fh.write(f"{status} after {wall:.3f} s\n")
    return {"out": out, "wall_seconds": wall, "status": status}


def _plan(runs: list[RunSpec], out: Path, rerun_changed: bool, result) -> list[tuple[RunSpec, bool]]:
    """(run, overwrite) pairs still to do; finished runs of the same config are skipped.

    A file holding a run of another config is rerun from scratch with ``rerun_changed``, else the
    sweep is refused with a one-line error naming the changed keys (nothing is touched).
    """
    todo, changed = [], []
    for r in runs:
        file = out / f"{r.name}.h5"
        new = load_config(parse_toml(r.config_text, r.name))
        try:
            old = stored_config(file)
        except (OSError, ValueError) as exc:  # damaged, or a config this version cannot read
            old, reason = False, " ".join(str(exc).split())
        if old is None:
            todo.append((r, False))
        elif old is not False and config_digest(old) == config_digest(new):
            if run_status(file) == "finished":
                result.skipped.append(r.name)
            else:
                todo.append((r, False))
        elif rerun_changed:
            todo.append((r, True))
        else:
            changed.append((r, describe_changes(old, new) if old is not False else reason))
    if changed:
        r, what = changed[0]
        more = f" (and {len(changed) - 1} more runs)" if len(changed) > 1 else ""
        raise ConfigError(f"sweep run {r.label}: {str(out / (r.name + '.h5'))!r} holds a run of another config "
                          f"({what}){more}: use a new folder, or rerun changed runs (--rerun-changed)")
    return todo


def run_sweep(path, out, scheduler: str | None = None, workers: int | None = None, cache_dir=None,
              echo=None, rerun_changed: bool = False, time_limit: float | None = None) -> SweepResult:
    """Run every run of sweep file ``path`` into folder ``out``; see the module docstring.

    ``time_limit`` (s) replaces the sweep file's ``time_limit`` for every run.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read sweep file {str(path)!r}: {exc.strerror or exc}") from None
    runs = expand(parse_toml(text, str(path)))
    if time_limit is not None:
        if not time_limit > 0:
            raise ValueError(f"time_limit = {time_limit!r} is out of range: allowed time_limit > 0 (s)")
        runs = [attrs.evolve(r, time_limit=float(time_limit)) for r in runs]
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{str(out)!r} is a file: a sweep writes into a folder")
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / "sweep.json"
    result = SweepResult(manifest=manifest)
    todo = _plan(runs, out, rerun_changed, result)
    manifest.write_text(json.dumps({"sweep_file": str(path.resolve()), "runs": [
        {"name": r.name, "file": f"{r.name}.h5", "point": r.point, "params": r.params, "seed": r.seed,
         "config_digest": config_digest(load_config(parse_toml(r.config_text, r.name)))} for r in runs]}, indent=1))
    for r in runs:
        (out / f"{r.name}.toml").write_text(r.config_text)
    if not todo:
        return result
    env = _cache_environment(cache_dir)
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise ValueError(f"workers = {workers!r} is out of range: allowed integer ≥ 1")
    cluster = None
    if scheduler is None:
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)  # spawned worker processes inherit the cache locations
        try:
            cluster = LocalCluster(n_workers=workers or min(len(todo), os.cpu_count() or 1), threads_per_worker=1,
                                   processes=True, dashboard_address=None)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if env:
            client.run(_set_environment, env)
        futures = {client.submit(run_one, r, str(out / f"{r.name}.h5"), env, overwrite, key=f"granframe-{r.name}",
                                 retries=1, pure=False): r for r, overwrite in todo}
        for future in as_completed(futures):
            r = futures[future]
            try:
                summary = future.result()
            except Exception as exc:
                result.failed[r.name] = f"{r.point_text}: " + " ".join(f"{type(exc).__name__}: {exc}".split())
                continue
            if summary["status"] != "finished":
                result.failed[r.name] = f"{r.point_text}: {summary['status']}"
                continue
            result.finished.append(r.name)
            if echo:
                echo(f"finished {r.name} in {summary['wall_seconds']:.2f} s")
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return result


# ----------------------------------------------------------------------------- aggregation


def _manifest(folder: Path) -> dict:
    try:
        return json.loads((folder / "sweep.json").read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{str(folder)!r} has no sweep.json: not a sweep output folder") from None


def aggregate(folder, observable: str, out=None) -> Path:
    """Mean ± standard deviation over seeds of ``observable`` (e.g. ``"energy/kinetic"``) per point.

    Writes an HDF5 file (one group per parameter point: ``time``, ``mean``, ``std``, ``n``, the
    point as attributes) and a PNG plot beside it; returns the HDF5 path. Every run samples the same
    times; a run that stopped earlier (at rest) keeps its final value to the end of the longest one.
    Only finished runs are used.
    """
    folder = Path(folder)
    manifest = _manifest(folder)
    groups: dict[int, list] = {}
    params = {}
    for r in manifest["runs"]:
        f = folder / r["file"]
        if run_status(f) != "finished":
            continue
        obs = read_observables(f)
        if observable not in obs:
            raise KeyError(f"observable {observable!r} is not in {str(f)!r}: choose one of "
                           f"{', '.join(k for k in obs if k != 'time')}")
        groups.setdefault(r["point"], []).append((obs["time"], obs[observable]))
        params[r["point"]] = r["params"]
    if not groups:
        raise ValueError(f"{str(folder)!r} holds no finished runs to aggregate")
    out = Path(out) if out is not None else folder / f"aggregate_{observable.replace('/', '_')}.h5"
    with h5py.File(out, "w") as h:
        h.attrs["observable"] = observable
        h.attrs["spread"] = "sample standard deviation over seeds (ddof = 1; 0 for a single seed)"
        for point, series in sorted(groups.items()):
            longest = max(series, key=lambda s: len(s[0]))[0]
            grid = longest
            values = np.empty((len(series), len(grid)))
            for i, (t, v) in enumerate(series):
                values[i, :len(v)] = v[:len(grid)]
                values[i, len(v):] = v[-1]
            mean = values.mean(axis=0)
            std = values.std(axis=0, ddof=1) if len(series) > 1 else np.zeros_like(mean)
            g = h.create_group(f"point_{point:03d}")
            for key, value in params[point].items():
                g.attrs[key] = value
            g["time"], g["mean"], g["std"] = grid, mean, std
            g["time"].attrs["si_unit"] = "s"
            g.attrs["n"] = len(series)
    plot_aggregate(out, out.with_suffix(".png"))
    return out


def plot_aggregate(path, png) -> Path:
    """Plot an aggregate file: mean curves with ± std bands, one per parameter point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with h5py.File(path, "r") as h:
        observable = str(h.attrs["observable"])
        curves = [(", ".join(f"{k}={v}" for k, v in h[name].attrs.items() if k != "n") or "base",
                   int(h[name].attrs["n"]), h[name]["time"][:], h[name]["mean"][:], h[name]["std"][:]) for name in h]
    log = observable.startswith("energy/") and any(np.any(c[3] > 0) for c in curves)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for label, n, t, mean, std in curves:
        lo = mean - std
        if log:  # a band reaching zero or below cannot be drawn on a log axis: leave that part open
            mean = np.where(mean > 0, mean, np.nan)
            lo = np.where(lo > 0, lo, np.nan)
        line, = ax.plot(t, mean, label=f"{label} (n={n})")
        ax.fill_between(t, lo, mean + std, color=line.get_color(), alpha=0.25, lw=0)
    if log:
        ax.set_yscale("log")
    unit = " (J)" if observable.startswith("energy/") else ""
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"{observable}{unit}")
    ax.set_title("mean ± standard deviation over seeds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return Path(png)
