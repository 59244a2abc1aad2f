"""A small fixed-seed soak (benchmarks/soak.py) in CI: random physics, layouts and boxes, each run
checked for overlaps, NaN, energy rises, decreasing ledger channels, balance, momentum and
determinism. Runs in-process (the compiled loops are shared with the other tests); about 30 s.
The 500-run record is docs/reliability.md, made by the script itself."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"
SEED = 2024
RUNS = 16


def _soak_module():
    spec = importlib.util.spec_from_file_location("granframe_soak", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_small_fixed_seed_soak_finds_nothing():
    soak = _soak_module()
    results, failures = [], {}
    for i in range(RUNS):
        p = soak.draw(SEED, i)
        r = soak.run_checked(p, 0.1)
        r["params"] = p
        if i % 4 == 0 and r["final"] is not None:
            r["determinism"] = soak.run_checked(p, 0.1)["final"] == r["final"]
        results.append(r)
        if soak.verdicts(r):
            failures[i] = (soak.verdicts(r), r["error"], p)
    assert failures == {}
    simulated = [r for r in results if r["final"] is not None]
    assert len(simulated) >= RUNS // 2 and sum(r["events"] for r in simulated) > 1000  # not a vacuous soak
    assert any(r.get("determinism") for r in results)
