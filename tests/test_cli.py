"""The granframe command: help, exit codes, one-line errors, run/info/check/plot/animate/export, progress."""

import io
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

import granframe as gf
import granframe.config as C
from granframe.cli import app
from granframe.io import h5md
from granframe.workflow.progress import Progress

SMALL = """
seed = 2
[particles]
n = 16
[particles.initial]
kind = "paper"
collisions_per_particle = 10
[boundary]
type = "walls"
size = [0.04, 0.04]
alpha = 0.9
beta = -0.85
[run]
until_rest = true
[output]
every = 0.05
"""
runner = CliRunner()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "granframe.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    cfg = d / "small.toml"
    cfg.write_text(SMALL)
    res = runner.invoke(app, ["run", str(cfg), "--out", str(d / "run.h5")])
    assert res.exit_code == 0, res.output
    return cfg, d / "run.h5", res.output


def test_help_of_every_command():
    res = runner.invoke(app, ["--help"])
    assert res.exit_code == 0
    for command in ("run", "resume", "sweep", "plot", "animate", "info", "export", "check", "aggregate",
                    "reproduce", "plugins"):
        assert command in res.output
        sub = runner.invoke(app, [command, "--help"])
        assert sub.exit_code == 0 and "Usage" in sub.output, command
    assert "--scheduler" in runner.invoke(app, ["sweep", "--help"]).output


def test_bad_config_exits_1_with_one_line_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("alpha = 0.9", "alpha = 1.5"))
    res = _cli("run", bad, "--out", tmp_path / "x.h5")
    assert res.returncode == 1
    assert res.stderr == "granframe: error: boundary.alpha = 1.5 is out of range: allowed 0 ≤ alpha ≤ 1\n"
    assert not (tmp_path / "x.h5").exists()
    for args, start in ((["run", tmp_path / "nope.toml", "--out", tmp_path / "y.h5"], "cannot read config file"),
                        (["info", tmp_path / "nope.h5"], "no such run file"),
                        (["check", bad], "boundary.alpha = 1.5")):
        res = runner.invoke(app, list(map(str, args)))
        assert res.exit_code == 1
        line = res.output.strip()
        assert line.startswith(f"granframe: error: {start}") and "\n" not in line, line


def test_run_info_check_and_refusal_to_overwrite(small_run):
    cfg, out, output = small_run
    assert "finished (all_rest)" in output
    assert h5md.run_status(out) == "finished"
    info = runner.invoke(app, ["info", str(out)])
    assert info.exit_code == 0
    assert "status      finished (all_rest)" in info.output and "spheres     16" in info.output
    assert C.load_config(C.parse_toml(info.output.split("config:\n", 1)[1])) == C.load_config(cfg)
    check = runner.invoke(app, ["check", str(cfg)])
    assert check.exit_code == 0 and check.output == C.to_toml(C.load_config(cfg))
    again = runner.invoke(app, ["run", str(cfg), "--out", str(out)])
    assert again.exit_code == 1 and "exists" in again.output


def test_plot_animate_export(small_run, tmp_path):
    _, out, _ = small_run
    res = runner.invoke(app, ["plot", str(out), "--out", str(tmp_path / "figs")])
    assert res.exit_code == 0, res.output
    from PIL import Image

    for name in ("energy", "ledger", "phases", "snapshots"):
        with Image.open(tmp_path / "figs" / f"{name}.png") as im:
            assert im.format == "PNG" and im.size[0] > 300
    frames = h5md.read_frames(out)
    res = runner.invoke(app, ["animate", str(out), "--out", str(tmp_path / "m.gif"), "--stride", "3"])
    assert res.exit_code == 0, res.output
    with Image.open(tmp_path / "m.gif") as im:
        assert im.format == "GIF" and im.n_frames == len(range(0, len(frames["time"]), 3))
    res = runner.invoke(app, ["animate", str(out), "--out", str(tmp_path / "m.avi")])
    assert res.exit_code == 1 and "must end in .gif or .mp4" in res.output
    res = runner.invoke(app, ["export", str(out), "--out", str(tmp_path / "r.xyz")])
    assert res.exit_code == 0 and (tmp_path / "r.xyz").read_text().count("Lattice=") == len(frames["time"])


def test_plugins_lists_the_builtin_strategies():
    res = runner.invoke(app, ["plugins"])
    assert res.exit_code == 0
    for line in ("collision: constant", "collision: velocity_dependent", "substrate: rolling_kinetic",
                 "boundary: walls", "boundary: periodic", "mu_k = 0.232", "size = required"):
        assert line in res.output, line


def test_reproduce_missing_is_a_one_line_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "granframe.paper.reproduce", None)  # makes the import fail
    res = runner.invoke(app, ["reproduce", "--out", "x", "--quick"])
    assert res.exit_code == 1 and res.output.startswith("granframe: error: granframe.paper is not available")


def test_reproduce_calls_main_with_out_and_quick(monkeypatch, tmp_path):
    calls = []
    fake = type(sys)("granframe.paper.reproduce")
    fake.main = lambda out, quick, seed_offset, compare_with: calls.append((Path(out), quick, seed_offset,
                                                                            compare_with))
    monkeypatch.setitem(sys.modules, "granframe.paper.reproduce", fake)
    assert runner.invoke(app, ["reproduce", "--out", str(tmp_path), "--quick"]).exit_code == 0
    assert runner.invoke(app, ["reproduce", "--out", str(tmp_path), "--seed-offset", "100", "--compare-with",
                               "docs/reproduction"]).exit_code == 0
    assert calls == [(tmp_path, True, 0, None), (tmp_path, False, 100, Path("docs/reproduction"))]
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path), "--study", "--seed-offset", "3"])
    assert res.exit_code == 1 and "belong to the reproduction, not to --study" in res.output and len(calls) == 2


def test_reproduce_checks_the_seed_offset_and_the_folder_to_compare_before_running(tmp_path):
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path / "a"), "--seed-offset", "-1"])
    assert res.exit_code == 1 and "seed_offset = -1 is out of range: allowed integer ≥ 0" in res.output
    res = runner.invoke(app, ["reproduce", "--out", str(tmp_path / "a"), "--compare-with", str(tmp_path)])
    assert res.exit_code == 1 and "no claims.csv there" in res.output
    assert not (tmp_path / "a").exists()  # nothing run, nothing written


def test_progress_is_silent_off_terminal_and_shows_rate_on_one(small_run):
    cfg, _, _ = small_run
    sim = gf.Simulation.from_config(cfg)

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    quiet, tty, pipe = Terminal(), Terminal(), io.StringIO()
    with Progress(sim, until=0.5, quiet=True, stream=quiet) as a, Progress(sim, until=0.5, stream=tty) as b, \
            Progress(sim, until=0.5, stream=pipe) as c:
        sim.run(until=0.2)
        for bar in (a, b, c):
            bar.update(sim)
    assert quiet.getvalue() == "" and pipe.getvalue() == ""
    assert "events/s" in tty.getvalue() and "0.2 s" in tty.getvalue() and "40%" in tty.getvalue()


def test_run_without_quiet_off_terminal_prints_only_the_summary(small_run, tmp_path):
    cfg, _, _ = small_run
    res = _cli("run", cfg, "--out", tmp_path / "r.h5")
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("\n") == 1 and "finished (all_rest)" in res.stdout and res.stderr == ""
