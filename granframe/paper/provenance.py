"""Provenance of generated results: the git commit and a digest of the sources that decide every number."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

#: the packages whose sources decide every simulated number (digested into the report)
ENGINE_PACKAGES = ("core", "physics", "engine")


def source_digest(root: Path | None = None) -> str:
    """SHA-256 (first 16 hex digits) over the paths and contents of the ``.py`` files of granframe's
    core, physics and engine packages under ``root`` (default: the imported granframe)."""
    root = Path(root) if root is not None else Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for pkg in ENGINE_PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
    return h.hexdigest()[:16]


def git_commit() -> str:
    """The short commit of the checkout granframe is imported from ("none" outside a git checkout)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                             timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "none"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "none"
