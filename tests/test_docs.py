"""The documentation site builds with `mkdocs build --strict`: every page in the navigation, no broken link,
every API reference page importable (mkdocs.yml's validation turns each of these into a failure)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

if os.environ.get("CI") != "true":  # CI installs the docs extra and must run this test
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")


def test_mkdocs_build_strict(tmp_path):
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                         cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-4000:]
    for page in ("user-guide/output-format/index.html", "performance/index.html", "reproduction/report/index.html",
                 "reproduction/table1/index.html", "user-guide/api-reference/index.html"):
        assert (tmp_path / "site" / page).is_file(), page
    assert "ovito_snapshot.png" in (tmp_path / "site" / "user-guide/output-format/index.html").read_text()
