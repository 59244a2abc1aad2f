"""Where a benchmark's figures come from (commit, numba, machine, load) and their section of a docs page.

A generated section sits between ``<!-- NAME: begin -->`` and ``<!-- NAME: end -->`` lines of a Markdown
page; :func:`write_section` replaces what is between them and leaves the hand-written rest alone.
"""

from __future__ import annotations

import os
import platform
import re
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent


def git_commit() -> str:
    """Short commit of this checkout, marked if the code (granframe/, benchmarks/) has uncommitted changes
    ("unknown" outside git); a docs page being generated does not count."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE, capture_output=True, text=True,
                                check=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", "../granframe", "."],
                               cwd=HERE, capture_output=True, text=True, check=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"`{commit}`" + (" (with uncommitted changes)" if dirty else "")


def machine() -> str:
    """numba version, CPU, cores and the load average (1 and 15 min) now."""
    import numba

    one, _, fifteen = os.getloadavg()
    return (f"numba {numba.__version__}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"load average {one:.1f} (1 min) / {fifteen:.1f} (15 min)")


def write_section(path, name: str, text: str) -> None:
    """Replace the generated section ``name`` of the Markdown page ``path`` by ``text``."""
    begin, end = f"<!-- {name}: begin -->", f"<!-- {name}: end -->"
    page = Path(path).read_text(encoding="utf-8")
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    if not pattern.search(page):
        raise SystemExit(f"{path}: no generated section ({begin} … {end})")
    Path(path).write_text(pattern.sub(lambda _: f"{begin}\n{text.rstrip()}\n{end}", page), encoding="utf-8")
