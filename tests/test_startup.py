"""Importing granframe loads numba's registries and freezes the collector's view once, and only then.

Each check runs in a fresh Python process, whose collector has not been touched by another test.
"""

import json
import os
import subprocess
import sys
import textwrap

_SCRIPT = textwrap.dedent("""
    import gc, json, sys, weakref
    before = gc.get_freeze_count()
    import granframe as gf
    registries = "numba.np.arraymath" in sys.modules  # read before any compiled call could load them

    class Node:
        pass

    node = Node()
    node.me = node  # a cycle: only the cyclic collector frees it
    alive = weakref.ref(node)
    frozen = gc.get_freeze_count()
    # the process's first simulation, made after the import
    sim = gf.Simulation(gf.lattice_state(20, seed=1), gf.ConstantRestitution(0.9, -0.5), gf.RollingFriction(),
                        gf.Walls((0.25, 0.25), alpha=0.9, beta=-0.85))
    sim.run(max_events=50)
    del node
    gc.collect()
    print(json.dumps({"before": before, "frozen": frozen, "after_run": gc.get_freeze_count(),
                      "registries": registries, "cycle_freed": alive() is None}))
""")


def test_import_freezes_numba_registries_and_later_objects_are_still_collected():
    # the suite's caches: the check is on the collector, whether the loop is compiled or loaded
    out = subprocess.run([sys.executable, "-c", _SCRIPT], env=os.environ, capture_output=True, text=True, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen["before"] == 0
    assert seen["registries"]  # numba's registries were loaded by the import, before any compiled call
    assert seen["frozen"] > 10_000  # the modules and the registries (about 1.2e5 objects with numba 0.68)
    assert seen["after_run"] <= seen["frozen"]  # nothing more is frozen by the first compiled calls (some frozen die)
    assert seen["cycle_freed"]  # an object made after the import is collected as before
