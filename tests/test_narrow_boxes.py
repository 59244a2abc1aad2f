"""Periodic boxes of every side the API accepts: no sphere passes through another, both schedulers agree.

A box only 3–4 contact distances wide has 3 cells per axis, so two images of one sphere lie in
neighbouring cells; spheres used to pass through each other there (a pair predicted on its
receding image was never predicted again). Boxes narrower than 3 contact distances are refused.
The runs are short: two schedulers whose round-off differs part ways after a few dozen
collisions of hard disks, which amplify differences by a factor of a few per collision.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import granframe as gf

RADIUS = 0.0025
SIGMA = 2 * RADIUS


def min_image_gaps(state, side):
    pos = state.positions
    d = pos[:, None, :] - pos[None, :, :]
    d -= side * np.rint(d / side)
    dist = np.hypot(d[..., 0], d[..., 1])
    iu = np.triu_indices(state.n, 1)
    return dist[iu] - SIGMA


def run(start, side, scheduler, until):
    sim = gf.Simulation(start, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Periodic((side, side)),
                        scheduler=scheduler)
    worst = []
    sim.add_observer(lambda s: worst.append(min_image_gaps(s.state, side).min()), every=until / 400)
    sim.run(until=until)
    return sim, min(worst)


def test_the_issue_example_collides():
    side = 0.016
    start = gf.State([[3e-4, 0.008], [3e-4 + 1.9 * side / 3, 0.008]], [[0.1, 0.0], [0.0, 0.0]], radius=RADIUS)
    for scheduler in ("compiled", "reference"):
        sim, worst = run(start, side, scheduler, 0.12)
        assert sim.event_counts["pair"] == 2, scheduler
        assert worst > -1e-9 * SIGMA, scheduler


@pytest.mark.parametrize("factor", [2.0, 2.5, 2.99])
def test_boxes_narrower_than_three_contact_distances_are_refused(factor):
    side = factor * SIGMA
    start = gf.State([[side / 4, side / 2]], [[0.1, 0.0]], radius=RADIUS)
    for scheduler in ("compiled", "reference"):
        with pytest.raises(ValueError, match="at least 3"):
            gf.Simulation(start, gf.ConstantRestitution(), gf.NoSubstrate(), gf.Periodic((side, side)),
                          scheduler=scheduler)


def random_start(factor, seed):
    """2 (3 from 4 contact distances) spheres at random, non-overlapping, speed 0.1 m/s."""
    side = factor * SIGMA
    rng = np.random.default_rng(seed)
    n = 2 if factor < 4 else 3
    while True:
        pos = rng.uniform(0, side, (n, 2))
        if min_image_gaps(gf.State(pos, radius=RADIUS), side).min() > 0.05 * SIGMA:
            break
    angle = rng.uniform(0, 2 * math.pi, n)
    return side, gf.State(pos, 0.1 * np.column_stack((np.cos(angle), np.sin(angle))), radius=RADIUS)


FACTORS = [3.0, 3.2, 3.5, 3.99, 4.0, 5.0, 6.0]


@pytest.mark.parametrize("factor", FACTORS)
@pytest.mark.parametrize("seed", range(3))
def test_collision_by_collision_as_the_reference(factor, seed):
    """The same pairs collide at the same times (to round-off grown by the chaos of hard disks)."""
    side, start = random_start(factor, seed)
    sims = [gf.Simulation(start, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Periodic((side, side)),
                          scheduler=k) for k in ("compiled", "reference")]
    for _ in range(6):
        seen = []
        for sim in sims:
            target = sim.event_counts["pair"] + 1
            while sim.event_counts["pair"] < target:
                assert sim.run(until=sim.time + 1e3 * side / 0.1, max_events=1) != "until", "no collision"
            seen.append((sim.time, set(sim.last_event[1:]), sim.state.velocities))
        (tc, pc, vc), (tr, pr, vr) = seen
        assert pc == pr
        assert tc == pytest.approx(tr, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(vc, vr, atol=1e-9)


@pytest.mark.parametrize("factor", FACTORS)
def test_no_sphere_passes_through_another_in_a_long_run(factor):
    side, start = random_start(factor, 7)
    sim, worst = run(start, side, "compiled", 200 * side / 0.1)
    assert sim.event_counts["pair"] > 10
    assert worst > -1e-9 * SIGMA
