"""Event loops compiled ahead, in parallel worker processes, are loaded from the cache afterwards."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

import granframe as gf
from granframe.workflow.compile import compile_loops

SCRIPT = textwrap.dedent("""
    import json
    import granframe as gf
    from granframe.engine.codegen import loop_module
    from granframe.engine.compiled import kernel_map
    from granframe.workflow.compile import compile_loops

    box = gf.Walls((0.05, 0.05))
    state = gf.State([(0.01, 0.01), (0.03, 0.02)], [(0.3, 0.1), (0.0, 0.0)])
    comps = [(state, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), box),
             (state, gf.ConstantRestitution(0.9, -1.0), gf.NoSubstrate(), box),  # the same loop as the first
             (state, gf.ConstantRestitution(1.0, -1.0), gf.RollingFriction(), box),
             (state, gf.VelocityDependentRestitution(), gf.NoSubstrate(), box)]
    count = compile_loops(comps, processes=2)
    stats = [loop_module(kernel_map(*c[1:])).run.stats for c in comps]
    print(json.dumps({"count": count, "hits": [sum(s.cache_hits.values()) for s in stats],
                      "misses": [sum(s.cache_misses.values()) for s in stats]}))
""")


def test_loops_compiled_by_workers_load_from_the_cache(tmp_path):
    env = dict(os.environ, GRANFRAME_CACHE_DIR=str(tmp_path / "gf"), NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["count"] == 3
    # the first loop compiled here; the two others in workers, then loaded here from their cache entries
    assert got["misses"][0] == 1 and got["hits"][0] == 0, got
    for k in (2, 3):
        assert got["hits"][k] == 1 and got["misses"][k] == 0, got


def test_processes_must_be_a_positive_integer():
    state = gf.State([(0.01, 0.01)])
    with pytest.raises(ValueError, match=r"processes = 0 is out of range"):
        compile_loops([(state, gf.ConstantRestitution(), gf.NoSubstrate(), gf.Walls((0.05, 0.05)))], processes=0)
