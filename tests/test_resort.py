"""Re-sorting the compiled scheduler's rows along a Z curve relabels rows and nothing else.

The scheduler reorders its particle rows every ``resort_every`` events. A user never sees row
numbers: states, event names and the spheres an event involved are reported by the sphere's own
index. Checked against a run that never re-sorts and against the reference scheduler (which has
no rows to reorder). Units: m, m/s, s.
"""

import numpy as np

import granframe as gf
from granframe.engine.compiled import CompiledScheduler

from conftest import random_state

SIZE = (0.06, 0.06)


def sims(resort_every, seed=3, n=30):
    state = random_state(n, SIZE, np.random.default_rng(seed))
    strategies = (gf.ConstantRestitution(0.9, -0.5), gf.RollingKineticFriction(mu_r=0.0025, mu_k=0.232),
                  gf.Walls(SIZE, alpha=0.8, beta=-0.5))
    return (gf.Simulation(state, *strategies, scheduler=CompiledScheduler(resort_every=resort_every)),
            gf.Simulation(state, *strategies, scheduler="reference"))


def physical_events(sim):
    return sum(sim.event_counts[k] for k in ("pair", "wall", "slip_end", "stop"))


def test_resorting_changes_no_trajectory_and_no_event_label():
    often, _ = sims(resort_every=3)
    never, reference = sims(resort_every=0)
    seen = 0
    while reference.time < 0.15:
        names = []
        for sim in (often, never, reference):
            before = physical_events(sim)
            while physical_events(sim) == before:  # cell and stale events are the compiled loop's own
                sim.run(until=1.0, max_events=1)
            kind, i, j = sim.last_event
            names.append((kind, {i, j}))  # the two loops may name a pair's spheres in either order
        assert names[0] == names[1] == names[2], (reference.time, names)
        np.testing.assert_array_equal(often.state.table, never.state.table)
        seen += 1
    assert seen > 60 and often.event_counts["pair"] > 5 and often.event_counts["wall"] > 0
