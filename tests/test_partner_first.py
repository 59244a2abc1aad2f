"""A pair contact that comes after the partner's own next event is left to the partner.

When sphere i is predicted and finds its earliest contact with j at t_ij, but j's own next event
(a collision, a wall, a segment end) comes first, i does not hold the pair: j's event predicts j
anew, and that prediction finds the pair again (the loop's rule in
:func:`granframe.engine.loop.scan_cell`). Checked against closed forms and the reference scheduler
(which has no such rule): the collisions still happen, at the right times, and no prediction is
discarded as stale. A cell crossing is not an event of that kind: it does not predict the sphere
anew, so a partner about to cross a cell must not keep a pair from being held. Units: m, m/s, s.
"""

import numpy as np

import granframe as gf

A = 0.0025  # m, the paper's sphere radius
BOX = (0.1, 0.1)  # m


def test_partner_crossing_cells_first_keeps_the_pair():
    """Elastic and smooth, no substrate: side by side at 1 m/s along y; i bounces off the left wall
    at t = 0.015 s and turns towards j at 0.1 m/s.

    From then on, j crosses a row of cells every 5 ms, long before the contact, and neither
    sphere's crossing looks at the other again (the new row lies ahead of both), so only i's
    prediction after the wall can hold the pair. Closed form: the gap 2 mm closes at 0.1 m/s,
    t = 0.035 s; equal masses exchange their normal (x) velocities, so at t = 0.045 s the centres
    are at x = 0.0045 and 0.0105 m, y = 0.075 m.
    """
    state = gf.State([[0.004, 0.03], [0.0095, 0.03]], [[-0.1, 1.0], [0.0, 1.0]], radius=A)
    sim = gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Walls(BOX, alpha=1, beta=-1))
    sim.run(until=0.0349)
    assert (sim.event_counts["wall"], sim.event_counts["pair"]) == (1, 0)
    assert sim.event_counts["cell"] >= 6  # both crossed three rows before the contact
    sim.run(until=0.045)
    assert sim.event_counts["pair"] == 1 and sim.event_counts["stale"] == 0
    np.testing.assert_allclose(sim.state.positions, [[0.0045, 0.075], [0.0105, 0.075]], rtol=0, atol=1e-13)
    np.testing.assert_allclose(sim.state.velocities, [[0.0, 1.0], [0.1, 1.0]], rtol=0, atol=1e-13)


def test_partner_hit_first_holds_the_pair_itself():
    """Elastic and smooth, no substrate: i runs at 0.2 m/s towards j at rest, 1.5 mm away (contact
    at 7.5 ms if nothing else happened), but k hits j from below at 3.3 ms and sends it up at 0.3 m/s.

    Rows j, i, k: j is predicted first and holds its contact with k, so i, predicted next, finds
    its contact with j after j's own event and leaves it to j. j's prediction after the hit finds
    the (now oblique) contact with i. The compiled loop agrees with the reference scheduler event
    for event, and no prediction is ever discarded as stale (one held by i would have been).
    """
    y = 0.0475
    state = gf.State([[0.0265, y], [0.02, y], [0.0265, y - 0.006]], [[0.0, 0.0], [0.2, 0.0], [0.0, 0.3]], radius=A)
    sims = [gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Walls(BOX, alpha=1, beta=-1),
                          scheduler=s) for s in ("compiled", "reference")]
    compiled, reference = sims
    hit = 0.001 / 0.3  # s: k closes the 1 mm gap at 0.3 m/s
    for t in (0.5 * hit, 1.01 * hit, 0.007, 0.008, 0.0085, 0.0095, 0.012):
        for sim in sims:
            sim.run(until=t)
        assert compiled.event_counts["pair"] == reference.event_counts["pair"], t
        np.testing.assert_allclose(compiled.state.positions, reference.state.positions, rtol=0, atol=1e-13)
        np.testing.assert_allclose(compiled.state.velocities, reference.state.velocities, rtol=0, atol=1e-12)
        if t < hit:
            assert compiled.event_counts["pair"] == 0
        elif t < 0.0085:  # j and k exchanged their velocities: k rests, j moves up
            assert compiled.event_counts["pair"] == 1
            np.testing.assert_allclose(compiled.state.velocities[[0, 2]], [[0.0, 0.3], [0.0, 0.0]], rtol=0,
                                       atol=1e-13)
    assert compiled.event_counts["pair"] == 2  # the oblique contact of i and j, near 9 ms
    assert compiled.event_counts["stale"] == 0
