"""The ``granframe`` command: run, resume, sweep, plot, animate, info, export, check, reproduce, plugins.

Exit code 0 on success; on a user error (bad config, missing file, ...) one line
``granframe: error: <reason>`` on standard error and exit code 1, without a traceback.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import Optional

import typer

app = typer.Typer(
    name="granframe",
    help="Exact event-driven simulation of spheres sliding and rolling on a substrate (SI units).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are shown as written: "[sweep]" is a TOML table, not markup
)


def _fail(message: str, code: int = 1):
    typer.echo(f"granframe: error: {message}", err=True)
    raise typer.Exit(code)


def _user_errors(func):
    """Turn the errors a user can cause into one-line messages and exit code 1."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from .core.errors import InelasticCollapseError

        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except BrokenPipeError:  # output piped into e.g. head: stop quietly
            import os

            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            raise typer.Exit(0) from None
        except (ValueError, OSError, KeyError, InelasticCollapseError) as exc:
            text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
            _fail(" ".join(text.split()) or type(exc).__name__)
        except KeyboardInterrupt:
            _fail("interrupted (resume with: granframe resume RUN.h5)", 130)

    return wrapper


@app.command()
@_user_errors
def run(config: Path = typer.Argument(..., help="Run configuration (TOML)."),
        out: Path = typer.Option(..., "--out", "-o", help="Output run file (H5MD/HDF5), e.g. RUN.h5."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing output file.")):
    """Run CONFIG to completion, writing trajectory, observables and checkpoints (RUN.h5.ckpt)."""
    from .config import load_config
    from .workflow import run as run_config

    path = run_config(load_config(config), out, quiet=quiet, overwrite=overwrite)
    if not quiet:
        typer.echo(_summary(path))


@app.command()
@_user_errors
def resume(path: Path = typer.Argument(..., help="Run file of an interrupted run."),
           config: Optional[Path] = typer.Option(None, "--config", "-c", help="Continue with this config (it must "
                                                 "be the run's own, unless --allow-change)."),
           allow_change: bool = typer.Option(False, "--allow-change", help="Continue with a config whose run "
                                             "control (run.*) differs from the run's own."),
           quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.")):
    """Continue an interrupted run from its last checkpoint; the result is bit-identical to an uninterrupted run."""
    from .workflow import resume as resume_run

    resume_run(path, quiet=quiet, config=config, allow_change=allow_change)
    if not quiet:
        typer.echo(_summary(path))


def _summary(path) -> str:
    from .io.h5md import open_run

    with open_run(path) as f:
        a = f.attrs
        return (f"{path}: {a.get('status')} ({a.get('stop_reason', '')}) at t = {float(a.get('final_time', 0)):.6g} s "
                f"after {int(a.get('events', 0))} events")


@app.command()
@_user_errors
def info(path: Path = typer.Argument(..., help="Run file.")):
    """Describe a run file: status, frames, time span, energies, configuration."""
    from .io import h5md

    with h5md.open_run(path) as f:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    frames = h5md.read_frames(path)
    obs = h5md.read_observables(path)
    n = frames["radius"].shape[0]
    typer.echo(f"file        {path}")
    typer.echo(f"status      {attrs.get('status')}" + (f" ({attrs['stop_reason']})" if "stop_reason" in attrs else ""))
    typer.echo(f"spheres     {n}, boundary {frames['boundary'][0] if frames['boundary'][0] != 'none' else 'walls'}")
    if len(frames["time"]):
        typer.echo(f"frames      {len(frames['time'])} from t = {frames['time'][0]:.6g} s to {frames['time'][-1]:.6g} s"
                   f" ({', '.join(k for k in h5md.FIELD_UNITS if k in frames)})")
    if len(obs["time"]):
        e = obs["energy/kinetic"]
        typer.echo(f"observables {len(obs['time'])} samples; kinetic energy {e[0]:.6g} J → {e[-1]:.6g} J")
    if "events" in attrs:
        typer.echo(f"events      {int(attrs['events'])}, wall time {float(attrs.get('wall_seconds', 0)):.3g} s")
    typer.echo(f"units       {attrs.get('units', 'SI')}")
    typer.echo("config:\n" + h5md.read_config_text(path))


@app.command()
@_user_errors
def check(config: Path = typer.Argument(..., help="Run configuration (TOML).")):
    """Validate CONFIG and print the complete resolved configuration."""
    from .config import load_config, to_toml

    typer.echo(to_toml(load_config(config)), nl=False)


@app.command()
@_user_errors
def sweep(sweep_file: Path = typer.Argument(..., metavar="SWEEP.toml", help="Base config plus a [sweep] table."),
          out: Path = typer.Option(..., "--out", "-o", help="Output folder (one run file per run)."),
          scheduler: Optional[str] = typer.Option(None, "--scheduler", help="Address of a running Dask scheduler "
                                                  "(tcp://host:8786); default: a LocalCluster."),
          workers: Optional[int] = typer.Option(None, "--workers", "-w", help="LocalCluster worker processes."),
          cache_dir: Optional[Path] = typer.Option(None, "--cache-dir", help="Shared compile cache for all workers."),
          rerun_changed: bool = typer.Option(False, "--rerun-changed", help="Rerun runs whose file holds a run of "
                                             "another config (else such a sweep is refused)."),
          time_limit: Optional[float] = typer.Option(None, "--time-limit", help="Wall-clock seconds each run may "
                                                     "take (replaces sweep.time_limit)."),
          quiet: bool = typer.Option(False, "--quiet", "-q", help="Print only failures.")):
    """Run a parameter sweep through Dask; finished runs are skipped, failed runs retried once."""
    from .workflow.sweep import run_sweep

    result = run_sweep(sweep_file, out, scheduler=scheduler, workers=workers, cache_dir=cache_dir,
                       echo=None if quiet else typer.echo, rerun_changed=rerun_changed, time_limit=time_limit)
    for name, error in result.failed.items():
        typer.echo(f"granframe: run {name} failed: {error}", err=True)
    if not quiet:
        typer.echo(f"sweep: {len(result.finished)} finished, {len(result.skipped)} skipped (already done), "
                   f"{len(result.failed)} failed; manifest {result.manifest}")
    if result.failed:
        raise typer.Exit(1)


@app.command()
@_user_errors
def aggregate(folder: Path = typer.Argument(..., help="Sweep output folder."),
              observable: str = typer.Option("energy/kinetic", "--observable", help="Observable, e.g. phase/slip."),
              out: Optional[Path] = typer.Option(None, "--out", "-o", help="Output file (default in FOLDER).")):
    """Mean ± standard deviation of an observable over seeds, per parameter point: one HDF5 file and a plot."""
    from .workflow.sweep import aggregate as aggregate_sweep

    path = aggregate_sweep(folder, observable, out=out)
    typer.echo(f"wrote {path} and {Path(path).with_suffix('.png')}")


@app.command()
@_user_errors
def plot(path: Path = typer.Argument(..., help="Run file."),
         out: Path = typer.Option(..., "--out", "-o", help="Output folder for the PNG figures.")):
    """Energy curves, energy ledger, phase counts and snapshots of a run, as PNG files."""
    from .io.figures import plot_run

    for p in plot_run(path, out):
        typer.echo(f"wrote {p}")


@app.command()
@_user_errors
def animate(path: Path = typer.Argument(..., help="Run file."),
            out: Path = typer.Option(..., "--out", "-o", help="movie.gif (or .mp4 where ffmpeg exists)."),
            fps: int = typer.Option(20, "--fps", help="Frames per second."),
            stride: int = typer.Option(1, "--stride", help="Use every STRIDE-th frame.")):
    """An animation of the spheres, coloured by phase (rest, roll, slip)."""
    from .io.figures import animate_run

    typer.echo(f"wrote {animate_run(path, out, fps=fps, stride=stride)}")


@app.command()
@_user_errors
def export(path: Path = typer.Argument(..., help="Run file."),
           out: Path = typer.Option(..., "--out", "-o", help="Output file: .xyz (extended XYZ), .gsd (HOOMD GSD) "
                                            "or .h5md (H5MD in nm for MDAnalysis)."),
           fmt: Optional[str] = typer.Option(None, "--format", "-f",
                                             help="xyz, gsd or h5md (default: from the suffix of OUT)."),
           stride: int = typer.Option(1, "--stride", help="Use every STRIDE-th frame."),
           quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar.")):
    """Export the trajectory for OVITO, ASE, HOOMD, freud (extended XYZ, GSD) or MDAnalysis (H5MD in nm)."""
    from .io.export import export as export_run

    typer.echo(f"wrote {export_run(path, out, fmt, stride=stride, quiet=quiet)}")


@app.command()
@_user_errors
def reproduce(out: Path = typer.Option(..., "--out", "-o", help="Output folder for figures, tables, report."),
              quick: bool = typer.Option(False, "--quick", help="Reduced version (fewer seeds, smaller systems)."),
              study: bool = typer.Option(False, "--study", help="Run the sensitivity study of the paper's open "
                                         "choices instead (resumable; summary into OUT/study)."),
              runs: Path = typer.Option(Path(".granframe-study"), "--runs", help="Folder for the study's run "
                                        "files (H5MD, not needed afterwards; the disk need is checked first)."),
              workers: int = typer.Option(2, "--workers", help="Dask worker processes of the study."),
              seed_offset: int = typer.Option(0, "--seed-offset", help="Raise every seed by this (integer ≥ 0): "
                                              "the same reproduction over another ensemble."),
              compare_with: Path = typer.Option(None, "--compare-with", help="Another output folder of this "
                                                "command: its verdicts beside these, in OUT/verdicts_compared.md.")):
    """Reproduce every figure and table of the paper (granframe.paper), or run its sensitivity study."""
    if study and (seed_offset or compare_with is not None):
        _fail("--seed-offset and --compare-with belong to the reproduction, not to --study")
    if study:
        try:
            from .paper.study import main as study_main
        except ImportError as exc:
            _fail(f"granframe.paper is not available ({exc})")
        study_main(out=out, runs=runs, workers=workers)
        return
    try:
        from .paper.reproduce import main
    except ImportError as exc:
        _fail(f"granframe.paper is not available ({exc})")
    main(out=out, quick=quick, seed_offset=seed_offset, compare_with=compare_with)


@app.command()
@_user_errors
def plugins():
    """List the installed strategies (built-in and plug-ins) with their parameters and units."""
    from .physics import registry

    for entry in registry.describe_all():
        origin = f"  [{entry['distribution']}]" if entry.get("distribution") else ""
        typer.echo(f"{entry['kind']}: {entry['name']}  ({entry['class']}){origin}")
        if entry.get("error"):
            typer.echo(f"    cannot load: {entry['error']}")
            continue
        if entry.get("summary"):
            typer.echo(f"    {entry['summary']}")
        for p in entry["parameters"]:
            default = "required" if p.get("required") else ("computed" if p["default"] is None else repr(p["default"]))
            units = f" [{p['units']}]" if p.get("units") else ""
            typer.echo(f"    {p['name']} = {default}{units}")


def main():  # pragma: no cover - console entry point alternative
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
