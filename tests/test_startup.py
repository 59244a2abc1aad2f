"""Importing granframe settles numba once: on a cold cache it loads numba's registries and freezes them out of
the collector's view; on a warm one it loads none, and the kernels come from the disk cache without them. It
leaves out what no simulation needs (scipy.linalg, h5py, the run sessions and sweeps).

Each check runs in a fresh Python process, whose collector has not been touched by another test.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TESTS = Path(__file__).parent


def _cold_env(tmp_path) -> dict:
    """This environment with empty granframe and numba caches."""
    return dict(os.environ, GRANFRAME_CACHE_DIR=str(tmp_path / "gf"), NUMBA_CACHE_DIR=str(tmp_path / "nb"))


def _run(script: str, env: dict, *args: str) -> dict:
    out = subprocess.run([sys.executable, "-c", script, *args], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


_COLD_SCRIPT = textwrap.dedent("""
    import gc, json, sys
    before = gc.get_freeze_count()
    import granframe as gf
    print(json.dumps({"before": before, "frozen": gc.get_freeze_count(),
                      "registries": "numba.np.arraymath" in sys.modules}))
""")


def test_a_cold_import_loads_numba_registries_and_freezes_them(tmp_path):
    seen = _run(_COLD_SCRIPT, _cold_env(tmp_path))
    assert seen["before"] == 0
    assert seen["registries"]  # loaded by the import, before the compile that needs them
    assert seen["frozen"] > 100_000  # the modules and the registries (about 1.2e5 objects with numba 0.68)


_WARM_SCRIPT = textwrap.dedent("""
    import gc, json, sys, weakref
    sys.path.insert(0, sys.argv[1])
    import granframe as gf
    registries_at_import = "numba.np.arraymath" in sys.modules
    frozen = gc.get_freeze_count()

    class Node:
        pass

    node = Node()
    node.me = node  # a cycle: only the cyclic collector frees it
    alive = weakref.ref(node)
    import test_trajectory_digest as T
    digests = {name: T.digest(make()) for name, make in sorted(T.CASES.items())}
    del node
    gc.collect()
    print(json.dumps({"registries_at_import": registries_at_import, "frozen": frozen,
                      "after_runs": gc.get_freeze_count(), "registries_after_runs": "numba.np.arraymath" in sys.modules,
                      "digests": digests, "cycle_freed": alive() is None}))
""")


def test_a_cached_process_loads_no_registries_and_runs_the_stored_trajectories():
    # the suite's caches; the first process compiles whatever is not cached yet
    _run(_WARM_SCRIPT, dict(os.environ), str(TESTS))
    seen = _run(_WARM_SCRIPT, dict(os.environ), str(TESTS))
    assert not seen["registries_at_import"] and not seen["registries_after_runs"]
    assert 10_000 < seen["frozen"] < 100_000  # the modules only
    assert seen["after_runs"] <= seen["frozen"]  # nothing more is frozen by the runs (some frozen objects die)
    assert seen["cycle_freed"]  # an object made after the import is collected as before
    # the kernels read from disk without the registries run the trajectories stored by the digest test
    assert seen["digests"] == json.loads((TESTS / "data" / "trajectory_digests.json").read_text())


_FALLBACK_SCRIPT = textwrap.dedent("""
    import json, sys
    sys.path.insert(0, sys.argv[1])
    import granframe as gf
    import granframe.core.kernel as kernel
    from granframe.core.startup import kernels_cached
    kernel.READS_WITHOUT_REGISTRIES = False  # as on a numba without the private steps of a cache read
    import test_trajectory_digest as T
    print(json.dumps({"kernels_cached": kernels_cached(), "digest": T.digest(T.CASES["paper_friction"]()),
                      "registries": "numba.np.arraymath" in sys.modules}))
""")


def test_on_a_numba_whose_cache_cannot_be_read_apart_the_kernels_load_numbas_own_way():
    _run(_WARM_SCRIPT, dict(os.environ), str(TESTS))  # the suite's caches, warm
    seen = _run(_FALLBACK_SCRIPT, dict(os.environ), str(TESTS))
    assert not seen["kernels_cached"]  # the import would load the registries, as before this reading existed
    assert seen["registries"]  # numba's own read loaded them
    assert seen["digest"] == json.loads((TESTS / "data" / "trajectory_digests.json").read_text())["paper_friction"]


_BLAS_SCRIPT = textwrap.dedent("""
    import json, sys
    import numpy as np
    import granframe
    from granframe.core.startup import load_registries
    load_registries()  # done by the import on a cold cache, by the compiled scheduler before a cold loop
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


@pytest.mark.parametrize("cache", ["cold", "warm"])
def test_import_leaves_what_no_simulation_needs_unloaded_and_numba_blas_as_numba_decides(cache, tmp_path):
    seen = _run(_BLAS_SCRIPT, _cold_env(tmp_path) if cache == "cold" else dict(os.environ))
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

    from granframe.core.startup import _blas_probe_deferred, load_registries

    load_registries()  # numba.np.arraymath is loaded: its probe is made (a cached import loads no registries)
    assert "numba.np.arraymath" in sys.modules
    real = linalg.ensure_blas
    with _blas_probe_deferred():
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
