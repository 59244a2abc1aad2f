"""Start-up cost of the compiled loop: first compile vs. a later process loading it from cache.

Runs the same small simulation in fresh subprocesses: once with empty caches (numba compiles
every kernel and the generated loop), then several times with warm caches. Prints the medians.
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time

SNIPPET = """
import time
t0 = time.perf_counter()
import granframe as gf
t1 = time.perf_counter()
st = gf.lattice_state(50, seed=1)
sim = gf.Simulation(st, gf.VelocityDependentRestitution(), gf.RollingKineticFriction(),
                    gf.Walls((0.25, 0.25), 0.9, -0.85))
sim.run(until=0.01)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""


def once(env):
    out = subprocess.run([sys.executable, "-c", SNIPPET], env=env, capture_output=True, text=True, check=True)
    imp, first = map(float, out.stdout.split())
    return imp, first


def main(repeats=5):
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, GRANFRAME_CACHE_DIR=os.path.join(tmp, "gf"), NUMBA_CACHE_DIR=os.path.join(tmp, "nb"))
        t = time.perf_counter()
        imp, cold = once(env)
        print(f"cold (empty caches): import {imp:.2f} s, build + first run {cold:.2f} s "
              f"(process {time.perf_counter() - t:.2f} s)")
        warm = [once(env) for _ in range(repeats)]
        print(f"warm (cached), median of {repeats}: import {statistics.median(w[0] for w in warm):.2f} s, "
              f"build + first run {statistics.median(w[1] for w in warm):.3f} s")


if __name__ == "__main__":
    main()
