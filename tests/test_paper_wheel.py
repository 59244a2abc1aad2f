"""The paper ships with the package: from a built wheel installed in a fresh virtual environment
(outside the checkout), the scenarios and the report template are found and ``granframe reproduce`` runs.

The wheel is built without dependencies and installed with ``--no-deps`` into a venv without pip; the
dependencies come from this test's own environment through a ``.pth`` path entry (which does not
activate the editable install of the checkout). Cost: ~10 s (build and install); the full
``granframe reproduce --quick`` from the wheel (GRANFRAME_FULL=1, slow) compiles every event loop afresh
for the installed sources, several minutes on 2 cores.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from conftest import FULL

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(python, granframe script, environment) of a fresh venv holding only the built granframe wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(ROOT)],
                   check=True, capture_output=True)
    wheel = next((tmp / "dist").glob("granframe-*.whl"))
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "-q",
                    str(wheel)], check=True, capture_output=True)
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    Path(site, "test_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["MPLBACKEND"] = "Agg"
    return python, env_dir / "bin" / "granframe", env, tmp


def test_installed_wheel_has_the_scenarios_and_the_template(installed):
    python, _, env, tmp = installed
    code = ("import granframe, granframe.paper.scenarios as s, granframe.paper.report as r; "
            "[s.load_scenario(n) for n in s.NAMES]; assert '{claims_table}' in r._template(); "
            "print(granframe.__file__)")
    out = subprocess.run([str(python), "-c", code], cwd=tmp, env=env, check=True, capture_output=True, text=True)
    location = Path(out.stdout.strip()).resolve()
    assert ROOT not in location.parents, f"granframe imported from the checkout: {location}"
    assert (location.parent / "paper" / "scenarios" / "walls_friction.toml").is_file()


def test_installed_command_offers_reproduce(installed):
    _, script, env, tmp = installed
    out = subprocess.run([str(script), "reproduce", "--help"], cwd=tmp, env=env, check=True, capture_output=True,
                         text=True)
    assert "--quick" in out.stdout and "--out" in out.stdout


@pytest.mark.slow
@pytest.mark.skipif(not FULL, reason="full size only (GRANFRAME_FULL=1): compiles every event loop afresh")
def test_quick_reproduction_runs_from_the_installed_wheel(installed):
    _, script, env, tmp = installed
    env = dict(env, GRANFRAME_CACHE_DIR=str(tmp / "cache" / "granframe"), NUMBA_CACHE_DIR=str(tmp / "cache" / "numba"))
    subprocess.run([str(script), "reproduce", "--quick", "--out", str(tmp / "out")], cwd=tmp, env=env, check=True,
                   capture_output=True, timeout=3600)
    report = (tmp / "out" / "report.md").read_text()
    assert "granframe reproduce --quick" in report and (tmp / "out" / "fig06.png").stat().st_size > 10_000
