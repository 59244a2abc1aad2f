"""Tests of the TC-model plug-in: registration, exact wrapping, collapse prevention, conservation."""

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L
from granframe.physics import registry
from granframe_tc import TCModel


def row_of_spheres(n=6, length=0.05, radius=0.0025, seed=0):
    """``n`` spheres on a line y = const with velocities along the line: a one-dimensional gas."""
    rng = np.random.default_rng(seed)
    x = np.linspace(1.5 * radius, length - 1.5 * radius, n)
    pos = np.column_stack((x, np.full(n, 0.01)))
    vel = np.column_stack((rng.uniform(-1.0, 1.0, n), np.zeros(n)))
    return gf.State(pos, vel, radius=radius)


def squeezed_row(rule):
    """Six spheres with α = 0.5 between two walls that use the same rule (no substrate)."""
    return gf.Simulation(row_of_spheres(), rule, gf.NoSubstrate(), gf.Walls((0.05, 0.02), rule=rule))


INNER = gf.ConstantRestitution(0.5, -1.0, t_contact=0.0)  # built-in sustained-contact handling off


def test_registered_and_described():
    assert registry.lookup("collision", "tc") is TCModel
    entry = next(e for e in registry.describe_all() if e["name"] == "tc")
    assert entry["distribution"] == "granframe-tc"
    params = {p["name"]: p for p in entry["parameters"]}
    assert params["t_c"]["units"] == "s" and params["t_c"]["default"] == 1e-5
    assert params["inner"]["default"]["type"] == "ConstantRestitution"


def test_parameters_are_validated():
    with pytest.raises(ValueError, match=r"TCModel.t_c = -1.0 is out of range"):
        TCModel(t_c=-1.0)
    with pytest.raises(TypeError, match="inner"):
        TCModel(inner=gf.NoSubstrate())
    rule = TCModel(2e-5, gf.VelocityDependentRestitution())
    assert rule.describe()["inner"]["type"] == "VelocityDependentRestitution"
    np.testing.assert_array_equal(rule.params(), np.r_[2e-5, rule.inner.params()])


def collision_times(sim, until=1.0, limit=3000):
    """Times (s) of the first ``limit`` collisions (pair and wall) up to ``until``, stepping event by event."""
    times = []
    while sim.time < until and len(times) < limit:
        before = sim.event_counts["pair"] + sim.event_counts["wall"]
        sim.run(until=until, max_events=1)
        if sim.event_counts["pair"] + sim.event_counts["wall"] > before:
            times.append(sim.time)
    return np.array(times)


def shortest_window(times, k=200):
    """Shortest time (s) in which k collisions happen: → 0 for an inelastic collapse."""
    return (times[k:] - times[:-k]).min() if len(times) > k else np.inf


def test_collapses_without_tc_and_finishes_with_it():
    """Without TC the row collapses: collisions pile up at a finite time (granframe either raises
    InelasticCollapseError or, below its approach-speed floor, lets the cluster stop); with TC the
    run reaches t = 1 s with a few well-separated collisions, still dissipating strongly."""
    sim = squeezed_row(INNER)
    try:
        times = collision_times(sim)
        assert shortest_window(times) < 1e-9  # 200 collisions within a nanosecond
        assert sim.ledger["kinetic"] < 1e-15 * sim.ledger["initial"]
    except gf.InelasticCollapseError as err:
        assert err.time < 1.0
    sim = squeezed_row(TCModel(1e-5, INNER))
    times = collision_times(sim)
    assert sim.time == 1.0 and len(times) < 1000
    assert shortest_window(times, k=20) > 2e-5  # no cascade: 20 collisions take longer than 2 t_c
    led = sim.ledger
    assert 1e-8 * led["initial"] < led["kinetic"] < 1e-3 * led["initial"]
    assert led["pair_collisions"] > 0.5 * led["initial"]
    assert abs(led["balance"]) < 1e-12 * led["initial"]


def test_zero_tc_reproduces_the_inner_rule_bit_for_bit():
    runs = []
    for rule in (INNER, TCModel(0.0, INNER)):
        sim = squeezed_row(rule)
        runs.append((collision_times(sim, limit=500), sim.state.table))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    # a 2-D gas with the paper's interparticle restitutions
    start = gf.lattice_state(40, size=(0.05, 0.05), seed=3)
    inner = gf.ConstantRestitution(0.9, -0.85)
    tables = []
    for rule in (inner, TCModel(0.0, inner)):
        sim = gf.Simulation(start, rule, gf.NoSubstrate(), gf.Walls((0.05, 0.05), rule=rule))
        sim.run(max_events=3000)
        tables.append((sim.time, sim.state.table))
    assert tables[0][0] == tables[1][0]
    np.testing.assert_array_equal(tables[0][1], tables[1][1])


def test_compiled_and_reference_schedulers_agree():
    rule = TCModel(1e-3, INNER)  # a long t_c makes many collisions elastic
    states = []
    for scheduler in ("compiled", "reference"):
        sim = gf.Simulation(row_of_spheres(4), rule, gf.NoSubstrate(), gf.Walls((0.05, 0.02), rule=rule),
                            scheduler=scheduler)
        sim.run(until=0.2)
        states.append(sim.state.table)
    np.testing.assert_allclose(states[0], states[1], rtol=1e-9, atol=1e-12)


# ----------------------------------------------------------------------------- kernel properties


def touching_pair(r1, r2, m1, m2, angle, v, w):
    n = np.array([math.cos(angle), math.sin(angle)])
    pos = np.array([[0.1, 0.1], [0.1, 0.1]]) + np.array([n * (r1 + r2), [0.0, 0.0]])
    return gf.State(pos, np.array(v).reshape(2, 2), np.array(w).reshape(2, 2), radius=[r1, r2],
                    mass=[m1, m2]).table.copy(), n


def energy(P):
    return gf.State.from_table(P).kinetic_energy()


def momentum(P):
    return gf.State.from_table(P).momentum()


@functools.cache
def built(role):
    """The TC kernel around ConstantRestitution, compiled once (its code does not depend on parameters)."""
    return TCModel(1e-5, gf.ConstantRestitution()).kernels()[role].build()


speeds = st.floats(-2.0, 2.0)
spins = st.floats(-500.0, 500.0)


@settings(max_examples=150, deadline=None)
@given(r=st.tuples(st.floats(1e-3, 5e-3), st.floats(1e-3, 5e-3)), m=st.tuples(st.floats(1e-4, 1e-2),
       st.floats(1e-4, 1e-2)), angle=st.floats(0, 2 * math.pi), v=st.lists(speeds, min_size=4, max_size=4),
       w=st.lists(spins, min_size=4, max_size=4), alpha=st.floats(0, 1), beta=st.floats(-1, 1),
       since=st.tuples(st.floats(0, 2e-5), st.floats(0, 2e-5)))
def test_tc_never_creates_energy_and_is_elastic_within_tc(r, m, angle, v, w, alpha, beta, since):
    P, n = touching_pair(*r, *m, angle, v, w)
    t = 1.0
    tlast = np.array([t - since[0], t - since[1]])
    rule = TCModel(1e-5, gf.ConstantRestitution(alpha, beta, t_contact=0.0))
    kernel = built("pair")
    before = P.copy()
    kernel(P, 0, 1, n[0], n[1], t, tlast, rule.params())
    e0, e1 = energy(before), energy(P)
    assert e1 <= e0 * (1 + 1e-12) + 1e-300
    np.testing.assert_allclose(momentum(P), momentum(before), rtol=0, atol=1e-12 * (1 + np.abs(momentum(before)).max()))
    vn0 = (before[0, L.VX:L.VY + 1] - before[1, L.VX:L.VY + 1]) @ n
    vn1 = (P[0, L.VX:L.VY + 1] - P[1, L.VX:L.VY + 1]) @ n
    if min(t - tlast) < 1e-5:  # the kernel's own test (t − tlast rounds differently from `since`)
        if vn0 < 0:
            assert vn1 == pytest.approx(-vn0, rel=1e-9, abs=1e-15)
            assert e1 == pytest.approx(e0, rel=1e-12)
        np.testing.assert_array_equal(P[:, L.WX:L.WZ + 1], before[:, L.WX:L.WZ + 1])  # smooth: spins untouched
    else:
        inner = before.copy()
        rule.inner.kernels()["pair"](inner, 0, 1, n[0], n[1], t, tlast, rule.inner.params())
        np.testing.assert_array_equal(P, inner)


@settings(max_examples=100, deadline=None)
@given(v=st.tuples(speeds, speeds), w=st.tuples(spins, spins), alpha=st.floats(0, 1), beta=st.floats(-1, 1),
       since=st.floats(0, 2e-5), wall=st.integers(0, 3))
def test_tc_wall_never_creates_energy(v, w, alpha, beta, since, wall):
    P = gf.State([[0.1, 0.1]], [v], [w]).table.copy()
    nx, ny = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][wall]
    rule = TCModel(1e-5, gf.ConstantRestitution(alpha, beta))
    before = P.copy()
    built("wall")(P, 0, nx, ny, 1.0, np.array([1.0 - since]), rule.params())
    assert energy(P) <= energy(before) * (1 + 1e-12) + 1e-300
    vn0 = before[0, L.VX] * nx + before[0, L.VY] * ny
    if since < 1e-5 and vn0 < 0:
        assert energy(P) == pytest.approx(energy(before), rel=1e-12)
        assert P[0, L.VX] * nx + P[0, L.VY] * ny == pytest.approx(-vn0, rel=1e-12)


def test_named_in_a_config():
    from granframe.config import load_config, to_toml

    cfg = load_config({"collision": {"type": "tc", "t_c": 2e-5, "inner": {"type": "constant", "alpha": 0.5}}})
    assert cfg.collision == TCModel(2e-5, gf.ConstantRestitution(alpha=0.5))
    assert 'type = "tc"' in to_toml(cfg) and "[collision.inner]" in to_toml(cfg)
