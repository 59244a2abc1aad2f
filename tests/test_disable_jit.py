"""With ``NUMBA_DISABLE_JIT=1`` the compiled scheduler's loop runs as plain Python, kernels included.

That is how a plug-in's kernels are debugged (a ``breakpoint()`` or a ``print`` inside them works).
The same loop executed by Python must give the trajectory the machine code gives, bit for bit: a
difference would mean that numba's compilation changed a result (a fused multiply-add, a reordered
sum), or that the Python run is not the code that runs compiled.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

_SCRIPT = """
import hashlib, json, sys
import granframe as gf
from granframe.engine.compiled import CompiledScheduler

S = 0.05
start = gf.lattice_state(16, size=(S, S), radius=0.0025, rms_speed=0.4, seed=3)
physics = {
    "paper": (gf.VelocityDependentRestitution(), gf.RollingKineticFriction(), gf.Walls((S, S), alpha=0.9, beta=-0.85)),
    "periodic": (gf.ConstantRestitution(0.8, 0.2), gf.RollingFriction(rolling_law="force"), gf.Periodic((S, S))),
}[sys.argv[1]]
sim = gf.Simulation(start, *physics, scheduler=CompiledScheduler(prefetch=True))
sim.run(max_events=400)
table, phase, ledger = sim.scheduler.snapshot(sim.time)
print(json.dumps({"jit": not __import__("numba").config.DISABLE_JIT, "time": sim.time.hex(),
                  "table": hashlib.sha256(table.tobytes()).hexdigest(), "ledger": ledger.tolist(),
                  "counts": [int(c) for c in sim.scheduler.counts]}))
"""


def run(case: str, tmp_path, disable_jit: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    env["GRANFRAME_CACHE_DIR"] = str(tmp_path / ("plain" if disable_jit else "compiled"))
    if disable_jit:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = subprocess.run([sys.executable, "-c", _SCRIPT, case], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.parametrize("case", ["paper", "periodic"])
def test_plain_python_loop_is_the_compiled_loop(case, tmp_path):
    plain = run(case, tmp_path, disable_jit=True)
    compiled = run(case, tmp_path, disable_jit=False)
    assert not plain.pop("jit") and compiled.pop("jit")
    assert sum(plain["counts"]) == 400 and plain["counts"][0] > 0, plain["counts"]  # pair collisions happened
    assert plain == compiled
