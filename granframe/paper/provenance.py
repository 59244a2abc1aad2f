"""Provenance of generated results: the git commit and digests of the sources that decide every number.

Two digests: of the *simulation* sources (core, physics, engine, the Simulation and the paper's start),
which decide every trajectory, and of the *measurement* sources (analysis and this package: scenarios,
claims, measures, report template), which decide every number and verdict read from the trajectories.
The report records both and the study the first, so that a test can tell whether committed results
belong to the sources of HEAD.
"""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

#: what decides every trajectory: packages and modules of granframe
SIMULATION_SOURCES = ("core", "physics", "engine", "simulation.py", "initial.py")
#: what decides every number and verdict read from the trajectories
MEASUREMENT_SOURCES = ("analysis", "paper")
#: file endings digested (code, scenario files, report template)
SUFFIXES = (".py", ".toml", ".md")


def _root(root) -> Path:
    return Path(root) if root is not None else Path(__file__).resolve().parents[1]


def source_files(sources, root: Path | None = None) -> list[Path]:
    """The files of ``sources`` (package folders or module files of granframe under ``root``), sorted."""
    root = _root(root)
    files = []
    for name in sources:
        path = root / name
        if path.is_file():
            files.append(path)
        else:
            files += [p for p in path.rglob("*") if p.suffix in SUFFIXES and "__pycache__" not in p.parts]
    return sorted(files)


def source_digest(sources=SIMULATION_SOURCES, root: Path | None = None) -> str:
    """SHA-256 (first 16 hex digits) over the paths (relative to the granframe package) and contents of
    the files of ``sources`` under ``root`` (default: the imported granframe)."""
    root = _root(root)
    h = hashlib.sha256()
    for path in source_files(sources, root):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def digests(root: Path | None = None) -> dict:
    """{"simulation": digest, "measurement": digest} of the sources under ``root``."""
    return {"simulation": source_digest(SIMULATION_SOURCES, root),
            "measurement": source_digest(MEASUREMENT_SOURCES, root)}


def git_commit() -> str:
    """The short commit of the checkout granframe is imported from, with ``-dirty`` if its granframe
    package has uncommitted changes ("none" outside a git checkout)."""
    here = Path(__file__).resolve().parents[1]

    def git(*args):
        try:
            out = subprocess.run(["git", *args], cwd=here, capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "--short", "HEAD")
    if not commit:
        return "none"
    dirty = git("status", "--porcelain", "--", ".")
    return commit + ("-dirty" if dirty else "")
