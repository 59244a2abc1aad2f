"""Many-sphere dynamics with the compiled scheduler: overlaps, conservation laws, the ledger,
determinism, resting contacts, unequal spheres (SI units). Pressed cascades and the inelastic
collapse: tests/test_unresolved_bounces.py.

References: geometry (no overlap beyond 1e-9 of a diameter, checked after every event and at
observer times, minimum image in periodic boxes), conservation of in-plane momentum in a
periodic box without substrate and of energy for elastic smooth disks, the energy balance
(kinetic + Σ ledger channels = initial), closed-form collision times and 1-D impulse results.
"""

import math

import numpy as np
import pytest

import granframe as gf
from granframe.core import layout as L

from conftest import A, G, full_or, pair_gaps, random_state, wall_gaps

SUBSTRATES = {
    "none": gf.NoSubstrate(),
    "rolling": gf.RollingFriction(mu_r=0.0025),
    "rolling_kinetic": gf.RollingKineticFriction(mu_r=0.0025, mu_k=0.232),
}


def boundary(kind, size, alpha=0.9, beta=-0.85):
    return gf.Periodic(size) if kind == "periodic" else gf.Walls(size, alpha=alpha, beta=beta)


def run_pairs(sim, npairs, chunk=5000, max_chunks=1000):
    """Run until at least ``npairs`` particle–particle collisions have happened."""
    for _ in range(max_chunks):
        if sim.event_counts["pair"] >= npairs:
            return
        sim.run(max_events=chunk)
    raise AssertionError(f"only {sim.event_counts['pair']} pair collisions in {chunk * max_chunks} events")


def worst_overlap(state, size, periodic):
    """Largest overlap found, in units of the pair's (or the sphere's) diameter; ≤ 0 means none."""
    gaps = pair_gaps(state, size, periodic)
    a = state.radius
    sig = (a[:, None] + a[None, :])[np.triu_indices(state.n, 1)]
    worst = float(np.max(-gaps / sig)) if gaps.size else -np.inf
    if not periodic:
        worst = max(worst, float(np.max(-wall_gaps(state, size) / (2 * a))))
    return worst


# ----------------------------------------------------------------------------- overlaps


@pytest.mark.parametrize("substrate", list(SUBSTRATES))
@pytest.mark.parametrize("kind", ["walls", "periodic"])
@pytest.mark.parametrize("n, bidisperse", [(30, False), (60, False), (40, True)])
def test_no_overlap_after_any_event(substrate, kind, n, bidisperse):
    size = (0.06, 0.06)
    rng = np.random.default_rng(n + 7 * bidisperse + (kind == "periodic"))
    radius = rng.choice([0.5 * A, 1.5 * A], n) if bidisperse else A
    state = random_state(n, size, rng, radius=radius, periodic=kind == "periodic", rolling=False)
    sim = gf.Simulation(state, gf.ConstantRestitution(0.8, 0.2), SUBSTRATES[substrate], boundary(kind, size))
    worst = 0.0
    steps = full_or(800, 20_000)
    for _ in range(steps):
        reason = sim.run(max_events=1, until=5.0, until_rest=True)
        worst = max(worst, worst_overlap(sim.state, size, kind == "periodic"))
        if reason != "max_events":
            break
    assert worst <= 1e-9
    assert sim.event_counts["pair"] > 50


@pytest.mark.parametrize("kind", ["walls", "periodic"])
def test_no_overlap_at_observer_times_until_rest(kind):
    """The paper's physics from a random start to rest, sampled at exact observer times."""
    size = (0.08, 0.08)
    rng = np.random.default_rng(11)
    state = random_state(80, size, rng, periodic=kind == "periodic")
    rule = gf.VelocityDependentRestitution() if kind == "walls" else gf.ConstantRestitution(0.9, -0.85)
    sim = gf.Simulation(state, rule, SUBSTRATES["rolling_kinetic"], boundary(kind, size))
    seen = []
    sim.add_observer(lambda s: seen.append((s.time, worst_overlap(s.state, size, kind == "periodic"))), every=2e-3)
    assert sim.run(until_rest=True) == "all_rest"
    times = np.array([t for t, _ in seen])
    np.testing.assert_allclose(times, 2e-3 * np.arange(len(times)), rtol=1e-12, atol=0)
    assert max(w for _, w in seen) <= 1e-9
    assert worst_overlap(sim.state, size, kind == "periodic") <= 1e-9
    assert len(seen) > 100


# ----------------------------------------------------------------------------- conservation


@pytest.mark.parametrize("alpha, beta", [(1.0, -1.0), (0.8, -0.3), (0.9, 1.0), (0.5, 0.4)])
@pytest.mark.parametrize("bidisperse", [False, True])
def test_momentum_conserved_in_periodic_box(alpha, beta, bidisperse):
    size = (0.08, 0.08)
    rng = np.random.default_rng(3)
    n = 60
    radius = rng.uniform(0.5 * A, 1.5 * A, n) if bidisperse else A
    mass = rng.uniform(1e-4, 1e-3, n) if bidisperse else None
    state = random_state(n, size, rng, radius=radius, mass=mass, periodic=True, rolling=False)
    state.velocities[:] += [0.05, -0.02]  # a net drift
    p0 = state.momentum()
    scale = float(np.sum(state.mass * np.hypot(*state.velocities.T)))
    sim = gf.Simulation(state, gf.ConstantRestitution(alpha, beta, t_contact=0.0), SUBSTRATES["none"],
                        gf.Periodic(size))
    momenta = []
    sim.add_observer(lambda s: momenta.append(s.state.momentum()), every=0.01)
    sim.run(until=full_or(2.0, 50.0))  # an inelastic gas cools: collisions become rare, the drift stays
    momenta.append(sim.state.momentum())
    assert sim.event_counts["pair"] > 300
    np.testing.assert_allclose(np.array(momenta), np.broadcast_to(p0, (len(momenta), 2)), rtol=0,
                               atol=1e-12 * scale)


@pytest.mark.parametrize("t_contact", [0.0, pytest.param(None, id="default-t_contact")])
@pytest.mark.parametrize("kind", ["walls", "periodic"])
def test_elastic_smooth_disks_conserve_energy(kind, t_contact):
    n = full_or(120, 400)
    side = 0.1 * math.sqrt(n / 120)  # area fraction ≈ 0.2
    size = (side, side)
    rng = np.random.default_rng(5)
    state = random_state(n, size, rng, periodic=kind == "periodic", rolling=False, gap=1e-5)
    rule = gf.ConstantRestitution(1.0, -1.0) if t_contact is None else gf.ConstantRestitution(1.0, -1.0, t_contact)
    sim = gf.Simulation(state, rule, SUBSTRATES["none"], boundary(kind, size, alpha=1.0, beta=-1.0))
    e0 = state.kinetic_energy()
    run_pairs(sim, full_or(20_000, 1_000_000), chunk=20_000)
    assert sim.state.kinetic_energy() == pytest.approx(e0, rel=1e-12)
    led = sim.ledger
    assert abs(led["pair_collisions"]) < 1e-12 * e0 and abs(led["wall_collisions"]) < 1e-12 * e0
    # spins are untouched by smooth collisions
    np.testing.assert_array_equal(sim.state.spins, state.spins)


def test_elastic_squeeze_of_three_spheres():
    """Two spheres hit a resting one from both sides at once: elastic, smooth, in a line.

    Exact result (sequential binary collisions, equal masses): the outer spheres leave with
    exchanged speeds, −v and +v, the middle one rests; the energy is unchanged.
    """
    v = 0.2
    y = 0.05
    state = gf.State([[0.03, y], [0.05, y], [0.07, y]], [[v, 0.0], [0.0, 0.0], [-v, 0.0]])
    sim = gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), SUBSTRATES["none"], gf.Periodic((0.2, 0.1)))
    sim.run(until=0.1)
    np.testing.assert_allclose(sim.state.velocities[:, 0], [-v, 0.0, v], atol=1e-12)
    assert sim.state.kinetic_energy() == pytest.approx(state.kinetic_energy(), rel=1e-12)


COMBOS = [(c, s, b) for c in ("constant",) for s in SUBSTRATES for b in ("walls", "periodic")]
COMBOS.append(("velocity_dependent", "rolling_kinetic", "walls"))


@pytest.mark.parametrize("collision, substrate, kind", COMBOS)
def test_ledger_closes(collision, substrate, kind):
    size = (0.06, 0.06)
    rng = np.random.default_rng(21)
    state = random_state(40, size, rng, periodic=kind == "periodic", rolling=False)
    rule = (gf.ConstantRestitution(0.9, 0.3) if collision == "constant" else gf.VelocityDependentRestitution())
    sim = gf.Simulation(state, rule, SUBSTRATES[substrate], boundary(kind, size))
    e0 = sim.ledger["initial"]
    balances = []
    sim.add_observer(lambda s: balances.append(s.ledger["balance"]), every=0.05)
    reason = sim.run(until=full_or(3.0, 30.0), until_rest=True)
    led = sim.ledger
    assert max(abs(b) for b in balances + [led["balance"]]) <= 1e-12 * e0
    channels = {k: led[k] for k in L.LEDGER_NAMES}
    assert all(v >= -1e-14 * e0 for v in channels.values()), channels
    assert led["kinetic"] + sum(channels.values()) == pytest.approx(e0 + (sim.total_energy - e0), rel=1e-12)
    assert led["pair_collisions"] > 0
    if kind == "periodic":
        assert led["wall_collisions"] == 0.0
    else:
        assert led["wall_collisions"] > 0
    if substrate == "none":
        assert led["kinetic_friction"] == led["rolling_friction"] == 0.0
        assert reason == "until"
    if substrate == "rolling":
        assert led["kinetic_friction"] == 0.0
    if substrate == "rolling_kinetic":
        assert led["kinetic_friction"] > led["rolling_friction"] > 0
        assert reason == "all_rest"
        assert led["kinetic"] == 0.0


def test_stop_ratio_ends_the_run_early():
    size = (0.06, 0.06)
    state = random_state(30, size, np.random.default_rng(2))
    sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), SUBSTRATES["rolling_kinetic"], gf.Walls(size),
                        stop_ratio=1e-2)
    assert sim.run(until_rest=True) == "energy"
    led = sim.ledger
    assert led["kinetic"] <= 1e-2 * led["initial"] * (1 + 1e-12)
    assert np.any(sim.state.phase != L.REST)



@pytest.mark.parametrize("ratio", [0.0, 1e-10])
def test_stop_ratio_zero_asks_the_scheduler_for_rest_only(ratio):
    """stop_ratio = 0 stops only when every sphere rests: the energy left is known from the ledger to
    round-off of E0 only, so a stop at E ≤ 0 would come by chance (a Zeno sequence against a wall once
    ended that way with 3.6e-17 E0 left). Any other ratio is passed on as ratio × E0 (J)."""
    size = (0.06, 0.06)
    sim = gf.Simulation(random_state(10, size, np.random.default_rng(3)), gf.ConstantRestitution(0.9, -0.85),
                        SUBSTRATES["rolling_kinetic"], gf.Walls(size), stop_ratio=ratio)
    seen, advance = [], sim.scheduler.advance
    sim.scheduler.advance = lambda s, until, events, stop_energy, **kw: (seen.append(stop_energy),
                                                                          advance(s, until, events, stop_energy,
                                                                                  **kw))[1]
    sim.run(until_rest=True, max_events=50)
    sim.run(until=sim.time + 1e-3)
    assert seen[0] == (ratio * sim.initial_energy if ratio else -1.0) and seen[-1] == -1.0


# ----------------------------------------------------------------------------- determinism


def paper_like(seed, n=50):
    size = (0.1, 0.1)
    state = gf.lattice_state(n, size=size, rms_speed=0.4, seed=seed)
    state.set_rolling()
    return gf.Simulation(state, gf.VelocityDependentRestitution(), SUBSTRATES["rolling_kinetic"],
                         gf.Walls(size, alpha=0.9, beta=-0.85))


def test_same_seed_same_trajectory():
    a, b, c = paper_like(4), paper_like(4), paper_like(5)
    for sim in (a, b, c):
        sim.run(until=0.3)
    np.testing.assert_array_equal(a.state.table, b.state.table)
    np.testing.assert_array_equal(a.state.phase, b.state.phase)
    assert a.event_counts == b.event_counts
    assert a.ledger == b.ledger
    assert not np.array_equal(a.state.positions, c.state.positions)


def test_chunked_runs_are_bit_identical():
    one, two, obs = paper_like(6), paper_like(6), paper_like(6)
    one.run(until=2.0)
    two.run(until=1.0)
    two.run(until=2.0)
    obs.add_observer(lambda s: s.state, every=0.0137)  # many chunks, the state is read at each
    obs.run(until=2.0)
    for other in (two, obs):
        assert other.time == one.time == 2.0
        np.testing.assert_array_equal(other.state.table, one.state.table)
        assert other.event_counts == one.event_counts
        assert other.ledger == one.ledger


# ----------------------------------------------------------------------------- exact events


def test_rolling_sphere_hits_resting_sphere_at_closed_form_time():
    v, gap, alpha = 0.1, 0.01, 0.7
    d = 0.0025 * G
    state = gf.State([[0.05, 0.05], [0.05 + 2 * A + gap, 0.05]], [[v, 0.0], [0.0, 0.0]])
    state.set_rolling()
    sim = gf.Simulation(state, gf.ConstantRestitution(alpha, -1.0), SUBSTRATES["rolling_kinetic"],
                        gf.Walls((0.2, 0.1)))
    while sim.event_counts["pair"] == 0:
        sim.run(max_events=1)
    t_hit = (v - math.sqrt(v * v - 2 * d * gap)) / d  # gap = v t − d t²/2
    assert sim.time == pytest.approx(t_hit, rel=1e-12)
    vc = v - d * t_hit
    s = sim.state
    np.testing.assert_allclose(s.velocities, [[(1 - alpha) / 2 * vc, 0.0], [(1 + alpha) / 2 * vc, 0.0]],
                               rtol=1e-12, atol=1e-16)
    # smooth impact: spins are untouched, sphere 0 keeps its rolling spin, sphere 1 none
    np.testing.assert_allclose(A * s.spins, [[0.0, vc], [0.0, 0.0]], rtol=1e-12, atol=1e-16)
    assert list(s.phase) == [L.SLIP, L.SLIP]


@pytest.mark.parametrize("alpha", [1.0, 0.6])
def test_unequal_masses_head_on(alpha):
    m1, m2, a1, a2 = 3e-4, 1e-3, 0.002, 0.004
    v1, v2 = 0.3, -0.1
    state = gf.State([[0.03, 0.05], [0.07, 0.05]], [[v1, 0.0], [v2, 0.0]], radius=[a1, a2], mass=[m1, m2])
    sim = gf.Simulation(state, gf.ConstantRestitution(alpha, 0.5), SUBSTRATES["none"], gf.Periodic((0.1, 0.1)))
    while sim.event_counts["pair"] == 0:
        sim.run(max_events=1)
    assert sim.time == pytest.approx((0.04 - a1 - a2) / (v1 - v2), rel=1e-12)
    u = v1 - v2
    want = [v1 - (1 + alpha) * m2 / (m1 + m2) * u, v2 + (1 + alpha) * m1 / (m1 + m2) * u]
    np.testing.assert_allclose(sim.state.velocities[:, 0], want, rtol=1e-12)
    np.testing.assert_allclose(sim.state.velocities[:, 1], 0.0, atol=1e-17)


# ----------------------------------------------------------------------------- resting contacts


def test_resting_spheres_in_contact_produce_no_events():
    """A touching row against the left wall and a touching triangle, all at rest."""
    pos = [[A, 0.05], [3 * A, 0.05], [5 * A, 0.05], [0.05, 0.05], [0.05 + 2 * A, 0.05],
           [0.05 + A, 0.05 + math.sqrt(3) * A]]
    state = gf.State(pos)
    for sub in ("rolling_kinetic", "none"):
        sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), SUBSTRATES[sub], gf.Walls((0.1, 0.1)))
        assert sim.run(until=10.0) == "until"
        assert sum(sim.event_counts.values()) == 0
        np.testing.assert_array_equal(sim.state.positions, state.positions)


@pytest.mark.parametrize("rule", ["constant", "velocity_dependent"])
def test_sphere_rolling_into_a_resting_row_comes_to_rest(rule):
    """Spheres pushed into touching contact by friction settle in finitely many events."""
    row = [[0.05 + 2 * A * k, 0.05] for k in range(5)] + [[0.0095, 0.05]]
    state = gf.State(row, [[0.0, 0.0]] * 5 + [[0.25, 0.0]])
    state.set_rolling()
    coll = gf.ConstantRestitution(0.9, -0.85) if rule == "constant" else gf.VelocityDependentRestitution()
    sim = gf.Simulation(state, coll, SUBSTRATES["rolling_kinetic"], gf.Walls((0.2, 0.1), alpha=0.9, beta=-0.85))
    assert sim.run(until_rest=True, max_events=100_000) == "all_rest"
    assert sum(sim.event_counts.values()) < 10_000
    assert worst_overlap(sim.state, (0.2, 0.1), False) <= 1e-9
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.ledger["initial"]


@pytest.mark.parametrize("alpha_w", [0.0, 0.1, 0.3])
def test_sphere_spinning_against_a_wall_comes_to_rest(alpha_w):
    """A rolling sphere hits a smooth wall head-on. For α_w < 2/5 its spin drives it back after each
    bounce (end-of-slip velocity (2 − 5α_w) v/7 towards the wall): a Zeno sequence of ever smaller
    bounces that must end with the sphere resting against the wall, in finitely many events."""
    state = gf.State([[0.05, 0.05]], [[-0.2, 0.0]])
    state.set_rolling()
    sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), SUBSTRATES["rolling_kinetic"],
                        gf.Walls((0.1, 0.1), alpha=alpha_w, beta=-1.0), stop_ratio=0.0)
    assert sim.run(until_rest=True, max_events=100_000) == "all_rest"
    assert sum(sim.event_counts.values()) < 1000
    assert sim.state.positions[0, 0] == pytest.approx(A, abs=1e-9 * A)
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.ledger["initial"]
