"""Bit-exact trajectories: fixed runs must reproduce the stored digests exactly.

The engine may be restructured and made faster, but the trajectory of a given start and physics
must not change by a single bit. Each case below is a fixed run; its digest (SHA-256 of the final
particle table, the event counts, the ledger and the stop time) is stored in
``tests/data/trajectory_digests.json``. A deliberate change of the physics regenerates them, and
only then::

    python tests/test_trajectory_digest.py --regenerate

The digests are the same on every x86-64 machine: the runs use only IEEE arithmetic, ``sqrt`` and
the C library's ``pow``, never one of numpy's SIMD loops that round differently on other CPUs
(e.g. its AVX-512 ``power``); the last test checks that the digests do not change when numpy is
kept to its baseline loops.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import granframe as gf
from granframe.engine.compiled import PREFETCH_CELLS_MIN_SPHERES, PREFETCH_MIN_SPHERES, CompiledScheduler
from granframe.engine.tables import PREFETCH

DIGESTS = Path(__file__).with_name("data") / "trajectory_digests.json"


def _paper_friction(scheduler="compiled"):
    start = gf.lattice_state(200, size=(0.12, 0.12), radius=0.0025, rms_speed=0.4, seed=3)
    sim = gf.Simulation(start, gf.VelocityDependentRestitution(), gf.RollingKineticFriction(),
                        gf.Walls((0.12, 0.12), alpha=0.9, beta=-0.85), scheduler=scheduler)
    sim.run(until_rest=True)
    return sim


def _elastic_periodic(scheduler="compiled"):
    side = math.sqrt(400 * math.pi * 0.5e-3**2 / 0.3)
    start = gf.lattice_state(400, size=(side, side), radius=0.5e-3, rms_speed=1.0, seed=5)
    sim = gf.Simulation(start, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Periodic((side, side)),
                        scheduler=scheduler)
    sim.run(max_events=30_000)
    return sim


def _unequal_rough(scheduler="compiled"):
    rng = np.random.default_rng(11)
    n = 120
    radius = rng.uniform(0.0015, 0.0035, n)
    start = gf.lattice_state(n, size=(0.15, 0.15), radius=0.0035, rms_speed=0.5, seed=7)
    state = gf.State(start.positions, start.velocities, radius=radius)
    sim = gf.Simulation(state, gf.ConstantRestitution(0.8, 0.3), gf.RollingFriction(mu_r=0.01),
                        gf.Walls((0.15, 0.15), alpha=0.7, beta=0.1), scheduler=scheduler)
    sim.run(until=1.5)
    return sim


CASES = {"paper_friction": _paper_friction, "elastic_periodic": _elastic_periodic, "unequal_rough": _unequal_rough}


def digest(sim) -> str:
    state = sim.state
    h = hashlib.sha256()
    for array in (state.positions, state.velocities, state.spins, state.spin_z, state.phase):
        h.update(np.ascontiguousarray(array, dtype=array.dtype).tobytes())
    h.update(json.dumps(sim.event_counts, sort_keys=True).encode())
    h.update(np.array([sim.ledger[k] for k in sorted(sim.ledger)]).tobytes())
    h.update(np.array([sim.time]).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("case", sorted(CASES))
def test_trajectory_is_bit_identical(case):
    stored = json.loads(DIGESTS.read_text())
    assert digest(CASES[case]()) == stored[case], f"{case}: the trajectory changed (see this file's docstring)"


def test_the_stored_runs_do_not_prefetch():
    """By default the loop prefetches the next event's rows only in systems of ``PREFETCH_MIN_SPHERES`` or
    more, and the rows of that event's cells from ``PREFETCH_CELLS_MIN_SPHERES``, so the stored digests are of
    loops without prefetches; prefetch=False turns them off at any size, prefetch=True on at any size."""
    automatic = CompiledScheduler()
    assert [automatic.prefetch_level(n) for n in (400, PREFETCH_MIN_SPHERES - 1, PREFETCH_MIN_SPHERES,
                                                   PREFETCH_CELLS_MIN_SPHERES - 1, PREFETCH_CELLS_MIN_SPHERES)] == [
        0, 0, 1, 1, 2]
    assert CompiledScheduler(prefetch=False).prefetch_level(10**6) == 0
    assert CompiledScheduler(prefetch=True).prefetch_level(400) == 2


@pytest.mark.parametrize("case", sorted(CASES))
def test_prefetching_changes_no_bit(case):
    """The loop's prefetches of the next event's rows and of its cells' rows leave every trajectory exactly as
    stored."""
    stored = json.loads(DIGESTS.read_text())
    sim = CASES[case](CompiledScheduler(prefetch=True))
    assert sim.scheduler.settings_int[PREFETCH] == 2
    assert digest(sim) == stored[case], f"{case}: prefetching changed the trajectory"


def test_digests_do_not_depend_on_numpy_simd_loops():
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    found = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
    if not found:
        pytest.skip("numpy dispatches no SIMD loops beyond its baseline on this CPU: nothing to compare")
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(found))
    out = subprocess.run([sys.executable, __file__, "--print"], env=env, capture_output=True, text=True, check=True)
    assert json.loads(out.stdout) == json.loads(DIGESTS.read_text()), f"with numpy's {found} loops disabled"


if __name__ == "__main__":
    if "--print" in sys.argv:
        print(json.dumps({name: digest(make()) for name, make in sorted(CASES.items())}))
        sys.exit()
    if "--regenerate" not in sys.argv:
        sys.exit("usage: python tests/test_trajectory_digest.py --regenerate | --print")
    DIGESTS.parent.mkdir(exist_ok=True)
    DIGESTS.write_text(json.dumps({name: digest(make()) for name, make in sorted(CASES.items())}, indent=1) + "\n")
    print(DIGESTS.read_text())
