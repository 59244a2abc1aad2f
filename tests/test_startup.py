"""Importing granframe loads numba's registries and freezes the collector's view once, and only then; it
leaves out what no simulation needs (scipy.linalg, h5py, the run sessions and sweeps).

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


_BLAS_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import granframe
    unloaded = [m for m in ("scipy.linalg", "h5py", "filelock", "granframe.io.h5md", "granframe.workflow.session",
                            "granframe.workflow.sweep", "granframe.workflow.build", "granframe.config", "cattrs")
                if m not in sys.modules]
    import numba
    import numba.np.arraymath as arraymath
    import numba.np.linalg as linalg
    seen = {"unloaded_at_import": unloaded,
            "probe_restored": arraymath.ensure_blas is linalg.ensure_blas
                              and linalg.ensure_blas.__module__ == "numba.np.linalg"
                              and linalg.ensure_blas.__name__ == "ensure_blas",
            "have_blas": arraymath._HAVE_BLAS}
    seen["numba_says"] = arraymath._check_blas()  # numba's own probe, run now: it imports scipy.linalg

    @numba.njit
    def blas(a, b):
        return np.dot(a, b), np.convolve(a, b)

    a = np.array([0.5, -1.25, 3.0, 2.0])
    b = np.array([1.5, 0.25, -2.0, 4.0])
    dot, conv = blas(a, b)
    seen["dot"] = [float(dot), float(a @ b)]
    seen["convolve"] = [conv.tolist(), np.convolve(a, b).tolist()]
    print(json.dumps(seen))
""")


def test_import_leaves_what_no_simulation_needs_unloaded_and_numba_blas_as_numba_decides():
    out = subprocess.run([sys.executable, "-c", _BLAS_SCRIPT], env=os.environ, capture_output=True, text=True,
                         check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    # numba's BLAS probe answered without scipy.linalg; no workflow (no files, no lock, no sweep) and no
    # configurations (no cattrs) until first used
    assert seen["unloaded_at_import"] == ["scipy.linalg", "h5py", "filelock", "granframe.io.h5md",
                                          "granframe.workflow.session", "granframe.workflow.sweep",
                                          "granframe.workflow.build", "granframe.config", "cattrs"]
    assert seen["probe_restored"]  # numba's ensure_blas is back in both of its modules
    assert seen["have_blas"] == seen["numba_says"] is True  # scipy is a dependency of granframe
    assert seen["dot"][0] == seen["dot"][1]
    assert seen["convolve"][0] == seen["convolve"][1]


def test_the_blas_probe_is_left_alone_once_numba_has_made_it():
    import numba.np.linalg as linalg

    from granframe.core.startup import _blas_probe_deferred

    real = linalg.ensure_blas
    with _blas_probe_deferred():  # granframe is imported: numba.np.arraymath is loaded already
        assert linalg.ensure_blas is real
    assert linalg.ensure_blas is real


def test_configurations_load_on_first_use():
    """``granframe.ConfigError``, ``load_config`` and ``Simulation.from_config`` work after a plain import, and
    the builder installed by the workflow replaces the stand-in that loads it."""
    script = textwrap.dedent("""
        import json, sys
        import granframe as gf
        before = "granframe.config" in sys.modules
        sim = gf.Simulation.from_config({"particles": {"n": 12, "initial": {"kind": "lattice"}},
                                         "boundary": {"type": "walls", "size": [0.04, 0.04]}})
        from granframe.workflow.build import build_simulation
        from granframe import ConfigError
        print(json.dumps({"before": before, "n": sim.state.n,
                          "installed": gf.Simulation.config_builder is build_simulation,
                          "error": ConfigError is gf.config.ConfigError,
                          "load": gf.load_config is gf.config.load_config}))
    """)
    out = subprocess.run([sys.executable, "-c", script], env=os.environ, capture_output=True, text=True, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen == {"before": False, "n": 12, "installed": True, "error": True, "load": True}
