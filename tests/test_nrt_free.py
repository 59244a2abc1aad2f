"""The compiled event loop does no reference counting (see granframe.core.kernel).

numba's reference counts cost two thirds of the loop's cycles before the kernels were compiled
without them. These tests compile loops from scratch (numba cannot show the code of a function it
loaded from its cache) in a subprocess with empty caches, and read the LLVM IR of ``run``, which
holds every function it calls per event: no call to ``NRT_incref`` or ``NRT_decref`` may remain.
They cover the built-in strategies, the four plug-ins shipped in ``plugins/`` and the tutorial's rule
(docs/tutorial), whose kernels a user would write the same way.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import granframe as gf
from granframe.core.kernel import NRT_FREE, kernel
from granframe.engine.codegen import ReferenceCountingWarning

from conftest import tutorial_blocks

#: compositions compiled by the test: (name, Python expression of (collision, substrate, boundary, periodic))
COMPOSITIONS = {
    "paper": "gf.VelocityDependentRestitution(), gf.RollingKineticFriction(), gf.Walls((S, S), alpha=0.9, beta=-0.85)",
    "periodic_rolling": "gf.ConstantRestitution(0.8, 0.2), gf.RollingFriction(rolling_law='force'), "
                        "gf.Periodic((S, S))",
}
#: the plug-ins' and the tutorial's compositions (a leading State, where given, replaces the common start)
PLUGIN_COMPOSITIONS = {
    "tc": "granframe_tc.TCModel(1e-3, gf.ConstantRestitution(0.9, -0.5)), gf.RollingKineticFriction(), "
          "gf.Walls((S, S), rule=granframe_tc.TCModel(1e-3, gf.ConstantRestitution(0.9, -0.5)))",
    "viscoelastic": "granframe_viscoelastic.ViscoelasticRestitution(), gf.RollingKineticFriction(), "
                    "gf.Walls((S, S), alpha=0.9, beta=-0.85)",
    "spin": "granframe_spin.SpinCollision(0.9, -0.5), "
            "granframe_spin.SpinningFriction(mu_spin=0.01, inner=gf.RollingKineticFriction()), "
            "gf.Walls((S, S), rule=granframe_spin.SpinCollision(0.9, -0.5))",
    "dish": "granframe_dish.dish_state(30, granframe_dish.CircularDish(S / 2), radius=0.001, rms_speed=0.3, seed=2), "
            "gf.ConstantRestitution(0.9, -0.5), gf.RollingFriction(), granframe_dish.CircularDish(S / 2)",
    "tutorial": "granframe_threshold.ThresholdRestitution(0.9, -0.5, 0.05), gf.RollingKineticFriction(), "
                "gf.Walls((S, S), alpha=0.9, beta=-0.85)",
}

_SCRIPT = """
import importlib, json, re, sys
import granframe as gf
S = 0.02
start = gf.lattice_state(36, size=(S, S), radius=0.001, rms_speed=0.3, seed=2)
modules = {m: importlib.import_module(m) for m in json.loads(sys.argv[2])}
found = {}
for name, expr in json.loads(sys.argv[1]).items():
    parts = eval(expr, {"gf": gf, "S": S, **modules})
    if isinstance(parts[0], gf.State):
        sim = gf.Simulation(*parts)
    else:
        sim = gf.Simulation(start, *parts)
    sim.run(max_events=200)
    ir = "".join(sim.scheduler.mod.run.inspect_llvm().values())
    found[name] = sorted(set(re.findall(r"call [^\\n]*@(NRT_(?:incref|decref))\\b", ir)))
    found[name + ":size"] = len(ir)
    found[name + ":prefetches"] = len(re.findall(r"call void @llvm\\.prefetch", ir))
print(json.dumps(found))
"""


def loops_reference_counting(compositions: dict, tmp_path, modules=(), path=()) -> dict:
    """{name: NRT reference-counting functions called by the freshly compiled loop of each composition}.

    ``modules`` are imported for the compositions' expressions, from ``path`` (folders put first on the
    subprocess's PYTHONPATH) or the installed packages.
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "GRANFRAME_CACHE_DIR": str(tmp_path / "loops")}
    if path:
        env["PYTHONPATH"] = os.pathsep.join([*map(str, path), env.get("PYTHONPATH", "")])
    out = subprocess.run([sys.executable, "-c", _SCRIPT, json.dumps(compositions), json.dumps(list(modules))],
                         env=env, capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_this_numba_compiles_kernels_without_reference_counting():
    assert NRT_FREE, "numba has no _nrt option any more: see granframe/core/kernel.py"


@pytest.fixture(scope="module")
def builtin_loops(tmp_path_factory):
    return loops_reference_counting(COMPOSITIONS, tmp_path_factory.mktemp("builtin"))


def test_builtin_loops_call_no_reference_counting(builtin_loops):
    for name in COMPOSITIONS:
        assert builtin_loops[name + ":size"] > 10_000, "the loop's LLVM IR was not available (loaded from a cache?)"
        assert builtin_loops[name] == [], f"{name}: the event loop calls {builtin_loops[name]}"


def test_builtin_loops_hold_the_prefetches(builtin_loops):
    """The hints of granframe.core.prefetch reach the machine code's IR (not folded away): the loop asks
    for the next event's rows (pred_t, pred_i, P's two lines, tags, cell links) and its partner's (9 call
    sites), for the heads of the cells that event scans and for the rows of their first spheres (P, cell
    links, pred_t: 4 more)."""
    for name in COMPOSITIONS:
        assert builtin_loops[name + ":prefetches"] >= 13, f"{name}: {builtin_loops[name + ':prefetches']} prefetches"


def test_plugin_and_tutorial_loops_call_no_reference_counting(tmp_path):
    code = next(code for _, title, code in tutorial_blocks() if title == "granframe_threshold.py")
    (tmp_path / "tutorial").mkdir()
    (tmp_path / "tutorial" / "granframe_threshold.py").write_text(code, encoding="utf-8")
    found = loops_reference_counting(PLUGIN_COMPOSITIONS, tmp_path, path=[tmp_path / "tutorial"],
                                     modules=["granframe_tc", "granframe_viscoelastic", "granframe_spin",
                                              "granframe_dish", "granframe_threshold"])
    for name in PLUGIN_COMPOSITIONS:
        assert found[name + ":size"] > 10_000, "the loop's LLVM IR was not available (loaded from a cache?)"
        assert found[name] == [], f"{name}: the event loop calls {found[name]}"


def test_a_plain_njit_kernel_is_named_in_a_warning():
    from numba import njit

    from granframe.physics.collision import ConstantRestitution
    from granframe.physics.impulse import pair_impulse

    @njit
    def counted_pair(P, i, j, nx, ny, t, tlast, params):
        pair_impulse(P, i, j, nx, ny, 1.0, -1.0)

    class Counted(ConstantRestitution):
        def kernels(self):
            return {**super().kernels(), "pair": counted_pair}

    start = gf.lattice_state(4, size=(0.02, 0.02), radius=0.001, rms_speed=0.3, seed=1)
    with pytest.warns(ReferenceCountingWarning, match="collision_pair.*counted_pair.*granframe.plugin.kernel"):
        sim = gf.Simulation(start, Counted(), gf.NoSubstrate(), gf.Walls((0.02, 0.02)))
    sim.run(max_events=50)
    assert sim.event_counts["pair"] + sim.event_counts["wall"] > 0


def test_a_kernel_that_allocates_is_refused():
    @kernel(cache=False)
    def allocates(n):
        return np.zeros(n)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(Exception, match="(?i)nrt"):
            allocates(3)


def test_cached_kernels_are_stamped_with_all_compiled_sources(tmp_path):
    """A kernel's machine code bakes in the column constants it imported and the code of the kernels it calls
    from other modules (a wall's time calls roots.first_contact): its cache stamp is the digest of every
    compiled source, which changes with any of them."""
    import shutil

    from granframe.core import kernel as K
    from granframe.physics.boundary import box_wall_time
    from granframe.physics.impulse import pair_impulse

    for dispatcher in (pair_impulse, box_wall_time):
        assert dispatcher._cache._cache_file._source_stamp[1] == K.SOURCES_STAMP == K.kernel_sources_digest()
    copy = tmp_path / "granframe"
    for pattern in K.KERNEL_SOURCES:
        folder = copy / pattern.split("/")[0]
        folder.mkdir(parents=True, exist_ok=True)
        for path in K._PACKAGE.glob(pattern):
            shutil.copy(path, folder / path.name)
    base = K.kernel_sources_digest()
    original, K._PACKAGE = K._PACKAGE, copy
    try:
        assert K.kernel_sources_digest() == base
        roots = copy / "core" / "roots.py"
        roots.write_text(roots.read_text() + "\n# a change that boundary.py's cache must see\n")
        assert K.kernel_sources_digest() != base
    finally:
        K._PACKAGE = original
