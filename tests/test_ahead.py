"""The compile helper (granframe.engine.ahead): its plan is the loop's own, and what it caches is used.

A helper process compiles the far end of a loop's kernels into numba's disk cache while the
process that needs the loop compiles the rest. The plan names kernels with argument types written
down in ``granframe.engine.compiled.ahead_plan``; a plan that drifted from the loop's calls would
compile kernels nobody loads, so these tests hold it against the loop: every planned signature is
one the loop compiles, and a loop compiled after the helper has finished compiles none of them
again, and still runs the stored trajectory bit for bit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import granframe as gf
from granframe.core.kernel import cached_for_these_sources
from granframe.engine import ahead, compiled
from granframe.engine.codegen import loop_module
from granframe.engine.compiled import ahead_plan, kernel_map

S = 0.02
#: Python expressions of (collision, substrate, boundary) whose plans are checked against their loops
COMPOSITIONS = {
    "periodic": "gf.ConstantRestitution(0.8, 0.2), gf.RollingFriction(rolling_law='force'), gf.Periodic((S, S))",
    "dish": "gf.ConstantRestitution(0.9, -0.5), gf.RollingFriction(), granframe_dish.CircularDish(S / 2)",
}


def test_no_helper_on_a_warm_cache_or_when_switched_off(monkeypatch):
    physics = gf.VelocityDependentRestitution(), gf.RollingKineticFriction(), gf.Walls((S, S), alpha=0.9, beta=-0.85)
    start = gf.lattice_state(36, size=(S, S), radius=0.001, rms_speed=0.3, seed=2)
    gf.Simulation(start, *physics).run(max_events=10)  # compiled (or loaded): the cache is warm now
    assert cached_for_these_sources(loop_module(kernel_map(*physics)).run)
    started = []
    monkeypatch.setattr(ahead, "start", started.append)
    monkeypatch.setattr(compiled, "_LOOPS_CHECKED", set())  # as in a fresh process: the cache is looked at again
    gf.Simulation(start, *physics)
    assert started == []
    monkeypatch.setenv("GRANFRAME_COMPILE_HELPER", "0")
    assert not ahead.enabled()


_SCRIPT = """
import json, sys
from numba.core import event
import granframe as gf
import granframe_dish
from granframe.engine import ahead
from granframe.engine.codegen import loop_module
from granframe.engine.compiled import ahead_plan, kernel_map
sys.path.insert(0, sys.argv[1])
import test_trajectory_digest as T

physics = gf.VelocityDependentRestitution(), gf.RollingKineticFriction(), gf.Walls((0.12, 0.12), alpha=0.9, beta=-0.85)
plan = ahead_plan(loop_module(kernel_map(*physics)))
started = ahead.start(plan) is not None
statuses = ahead.collect(wait=True)
ahead.disabled = True  # this process now compiles alone: what it does not find in the cache
compiled = []

class Seen(event.Listener):
    def on_start(self, ev):
        compiled.append((ev.data["dispatcher"], tuple(ev.data["args"])))

    def on_end(self, ev):
        pass

event.register("numba:compile", Seen())
sim = T._paper_friction()
planned = {(id(d), tuple(types)) for d, types in plan}
again = [d.py_func.__qualname__ for d, args in compiled if (id(d), args) in planned]
here = sorted({d.py_func.__qualname__ for d, _ in compiled})
# every planned signature is one the loop has: loops compiled here, with the kernels they share loaded from
# the cache, hold each kernel they call among its overloads (a loop loaded whole from the cache, as the paper's
# predict was, leaves its callees untouched). Every role's kernel is called with the same types in every loop.
S = 0.02
plans = {}
for name, expr in json.loads(sys.argv[2]).items():
    parts = eval(expr, {"gf": gf, "S": S, "granframe_dish": granframe_dish})
    if name == "dish":
        start = granframe_dish.dish_state(30, parts[2], radius=0.001, rms_speed=0.3, seed=2)
    else:
        start = gf.lattice_state(36, size=(S, S), radius=0.001, rms_speed=0.3, seed=2)
    other = gf.Simulation(start, *parts)
    other.run(max_events=200)
    plans[name] = (other, ahead_plan(other.scheduler.mod))
missing = {}
for name, (s, p) in plans.items():
    s.state  # the snapshot's Python entry
    missing[name] = [f"{d.py_func.__qualname__}{tuple(t)}" for d, t in p if tuple(t) not in d.overloads]
print(json.dumps({"started": started, "statuses": statuses, "digest": T.digest(sim), "again": again,
                  "here": here, "planned": len(plan), "missing": missing}))
"""


@pytest.mark.skipif(not hasattr(os, "fork") or (os.cpu_count() or 1) < 2,
                    reason="the helper needs fork and 2 processors")
def test_the_plan_is_the_loops_own_and_a_loop_compiled_after_the_helper_loads_it(tmp_path):
    tests = Path(__file__).parent
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "GRANFRAME_CACHE_DIR": str(tmp_path / "loops")}
    env.pop("GRANFRAME_COMPILE_HELPER", None)
    out = subprocess.run([sys.executable, "-c", _SCRIPT, str(tests), json.dumps(COMPOSITIONS)], env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["started"] and got["statuses"] == [0], got
    assert got["again"] == [], f"compiled again after the helper had cached them: {got['again']}"
    assert "run" in got["here"] and "prepare" in got["here"], got["here"]  # the rest was compiled here
    assert got["planned"] == 18
    assert got["missing"] == {"periodic": [], "dish": []}, got["missing"]
    stored = json.loads((tests / "data" / "trajectory_digests.json").read_text())
    assert got["digest"] == stored["paper_friction"]
