"""House style that a reader notices: Python lines of at most 120 characters (pyproject's ruff setting)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("granframe", "plugins", "tests", "benchmarks", "examples")
LIMIT = 120


def test_no_python_line_is_longer_than_the_limit():
    long = []
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT)
            if any(part.startswith((".", "build")) or part.endswith(".egg-info") for part in rel.parts):
                continue
            for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if len(line) > LIMIT:
                    long.append(f"{rel}:{k} ({len(line)} characters)")
    assert long == []
