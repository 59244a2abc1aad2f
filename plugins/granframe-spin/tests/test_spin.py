"""Tests of the vertical-spin plug-in: the collision rule's invariants and the spinning-friction substrate."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L
from granframe.physics import registry
from granframe.physics.impulse import pair_impulse
from granframe_spin import SpinCollision, SpinningFriction, spin_pair_impulse, spin_wall_impulse


def test_registered_and_described():
    assert registry.lookup("collision", "vertical_spin") is SpinCollision
    assert registry.lookup("substrate", "spinning_friction") is SpinningFriction
    entries = {e["name"]: e for e in registry.describe_all()}
    assert entries["vertical_spin"]["distribution"] == "granframe-spin"
    params = {p["name"]: p for p in entries["spinning_friction"]["parameters"]}
    assert params["mu_spin"]["default"] == 3e-4 and params["g"]["units"] == "m/s²"
    assert params["inner"]["default"]["type"] == "RollingKineticFriction"
    with pytest.raises(ValueError, match=r"SpinCollision.beta = 2.0 is out of range"):
        SpinCollision(1.0, 2.0)
    with pytest.raises(ValueError, match=r"SpinningFriction.mu_spin = -1.0 is out of range"):
        SpinningFriction(mu_spin=-1.0)


# ----------------------------------------------------------------------------- collision invariants


def pair_table(r, m, angle, v, w, wz):
    n = np.array([math.cos(angle), math.sin(angle)])
    pos = np.array([[0.2, 0.3], [0.2, 0.3]]) + np.array([n * (r[0] + r[1]), [0.0, 0.0]])
    state = gf.State(pos, np.reshape(v, (2, 2)), np.reshape(w, (2, 2)), radius=list(r), mass=list(m),
                     spin_z=list(wz))
    return state.table.copy(), n


def invariants(P):
    s = gf.State.from_table(P)
    lz = np.sum(s.mass * (s.positions[:, 0] * s.velocities[:, 1] - s.positions[:, 1] * s.velocities[:, 0])
                + s.inertia * s.spin_z)
    return s.kinetic_energy(), s.momentum(), lz


def contact_velocity(P, n):
    """(v_n, v_t, v_z) of the contact point, from the full 3-D formula v_i − v_j − (a_i ω_i + a_j ω_j) × n."""
    t = np.array([-n[1], n[0], 0.0])
    n3 = np.array([n[0], n[1], 0.0])
    v = [np.array([P[k, L.VX], P[k, L.VY], 0.0]) for k in (0, 1)]
    w = [P[k, L.RADIUS] * np.array([P[k, L.WX], P[k, L.WY], P[k, L.WZ]]) for k in (0, 1)]
    vc = v[0] - v[1] - np.cross(w[0] + w[1], n3)
    return vc @ n3, vc @ t, vc[2]


radii = st.tuples(st.floats(1e-3, 5e-3), st.floats(1e-3, 5e-3))
masses = st.tuples(st.floats(1e-4, 1e-2), st.floats(1e-4, 1e-2))
vel = st.lists(st.floats(-2, 2), min_size=4, max_size=4)
spin = st.lists(st.floats(-800, 800), min_size=4, max_size=4)
spin_z = st.tuples(st.floats(-800, 800), st.floats(-800, 800))


@settings(max_examples=300, deadline=None)
@given(r=radii, m=masses, angle=st.floats(0, 2 * math.pi), v=vel, w=spin, wz=spin_z,
       alpha=st.floats(0, 1), beta=st.floats(-1, 1))
def test_pair_rule_restitutes_contact_velocity_and_never_creates_energy(r, m, angle, v, w, wz, alpha, beta):
    P, n = pair_table(r, m, angle, v, w, wz)
    e0, p0, l0 = invariants(P)
    c0 = contact_velocity(P, n)
    before = P.copy()
    spin_pair_impulse(P, 0, 1, n[0], n[1], alpha, beta)
    e1, p1, l1 = invariants(P)
    scale = 1e-12 * sum(np.sum(np.array(m) * np.hypot(*T[:, L.VX:L.VY + 1].T)) for T in (before, P))
    np.testing.assert_allclose(p1, p0, rtol=0, atol=scale)
    lscale = 1e-12 * (abs(l0) + 0.4 * scale * 1e12 + np.sum(np.array(m) * np.array(r) ** 2 * 800))
    assert l1 == pytest.approx(l0, abs=lscale)
    assert e1 <= e0 * (1 + 1e-12)
    if c0[0] < -1e-9:
        c1 = contact_velocity(P, n)
        speed = 1e-9 * (1 + np.abs(c0).max())
        assert c1 == pytest.approx((-alpha * c0[0], -beta * c0[1], -beta * c0[2]), abs=speed)
        # closed-form loss: Σ (1 − e²) v² / (2 K) with the three effective masses
        kn = 1 / m[0] + 1 / m[1]
        kz = sum(a * a / (0.4 * mm * a * a) for a, mm in zip(r, m))
        loss = ((1 - alpha**2) * c0[0] ** 2 / kn + (1 - beta**2) * (c0[1] ** 2 / (kn + kz) + c0[2] ** 2 / kz)) / 2
        assert e0 - e1 == pytest.approx(loss, rel=1e-8, abs=1e-13 * e0)


@settings(max_examples=200, deadline=None)
@given(r=radii, m=masses, angle=st.floats(0, 2 * math.pi), v=vel, w=spin, wz=spin_z,
       beta=st.sampled_from([-1.0, 1.0]))
def test_elastic_rough_and_smooth_collisions_conserve_energy(r, m, angle, v, w, wz, beta):
    P, n = pair_table(r, m, angle, v, w, wz)
    e0 = invariants(P)[0]
    spin_pair_impulse(P, 0, 1, n[0], n[1], 1.0, beta)
    assert invariants(P)[0] == pytest.approx(e0, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(v=st.tuples(st.floats(-2, 2), st.floats(-2, 2)), w=st.tuples(st.floats(-800, 800), st.floats(-800, 800)),
       wz=st.floats(-800, 800), side=st.integers(0, 3), alpha=st.floats(0, 1), beta=st.floats(-1, 1))
def test_wall_rule_never_creates_energy_and_is_elastic_for_unit_restitutions(v, w, wz, side, alpha, beta):
    nx, ny = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][side]
    P = gf.State([[0.1, 0.1]], [v], [w], spin_z=[wz]).table.copy()
    Q = P.copy()
    e0 = invariants(P)[0]
    spin_wall_impulse(P, 0, nx, ny, alpha, beta)
    assert invariants(P)[0] <= e0 * (1 + 1e-12)
    spin_wall_impulse(Q, 0, nx, ny, 1.0, 1.0 if beta > 0 else -1.0)
    assert invariants(Q)[0] == pytest.approx(e0, rel=1e-12)


@settings(max_examples=100, deadline=None)
@given(r=radii, m=masses, angle=st.floats(0, 2 * math.pi), v=vel, w=spin, alpha=st.floats(0, 1),
       beta=st.floats(-1, 1))
def test_without_vertical_spin_the_velocities_match_the_builtin_rule(r, m, angle, v, w, alpha, beta):
    """Starting from ω_z = 0 the in-plane impulse is the paper's; only the spins differ."""
    P, n = pair_table(r, m, angle, v, w, (0.0, 0.0))
    Q = P.copy()
    spin_pair_impulse(P, 0, 1, n[0], n[1], alpha, beta)
    pair_impulse(Q, 0, 1, n[0], n[1], alpha, beta)
    np.testing.assert_allclose(P[:, L.VX:L.VY + 1], Q[:, L.VX:L.VY + 1], rtol=1e-12, atol=1e-15)
    if beta == -1.0:
        np.testing.assert_allclose(P, Q, rtol=1e-12, atol=1e-15)


# ----------------------------------------------------------------------------- simulations


def spinning_gas(n=40, seed=5):
    rng = np.random.default_rng(seed)
    start = gf.lattice_state(n, size=(0.06, 0.06), seed=seed)
    start.spins[:] = rng.normal(0.0, 100.0, (n, 2))
    start.spin_z[:] = rng.normal(0.0, 100.0, n)
    return start


def test_rough_elastic_gas_conserves_energy_unlike_the_projected_model():
    """α = 1, β = +1 without substrate: energy is conserved with ω_z and the vertical constraint."""
    start = spinning_gas()
    rule = SpinCollision(1.0, 1.0, t_contact=0.0)  # no doublets: every collision is binary
    sim = gf.Simulation(start, rule, gf.NoSubstrate(), gf.Walls((0.06, 0.06), rule=rule))
    e0 = sim.ledger["kinetic"]
    sim.run(until=0.5)
    assert sim.event_counts["pair"] > 500
    assert sim.ledger["kinetic"] == pytest.approx(e0, rel=1e-10)
    paper = gf.ConstantRestitution(1.0, 1.0, t_contact=0.0)
    ref = gf.Simulation(start, paper, gf.NoSubstrate(), gf.Walls((0.06, 0.06), rule=paper))
    ref.run(until=0.5)
    assert ref.ledger["kinetic"] < 0.5 * e0  # the paper's projection loses most of it


def test_spin_down_in_place_follows_the_friction_law():
    wz0 = 40.0
    start = gf.State([[0.05, 0.05]], spin_z=[wz0])
    sub = SpinningFriction(mu_spin=1e-3)
    sim = gf.Simulation(start, SpinCollision(), sub, gf.Walls((0.1, 0.1), rule=SpinCollision()))
    b = sub.spin_deceleration(0.0025, start.mass[0], start.inertia[0])
    assert b == pytest.approx(2.5 * 1e-3 * sub.g / 0.0025)
    seen = []
    sim.add_observer(lambda s: seen.append((s.time, s.state.spin_z[0])), times=[0.1, 0.5, 1.0])
    sim.run(until=2.0 * wz0 / b)
    for t, wz in seen:
        assert wz == pytest.approx(max(wz0 - b * t, 0.0), rel=1e-12, abs=1e-12)
    assert sim.state.spin_z[0] == 0.0
    led = sim.ledger
    assert led["other"] == pytest.approx(0.5 * start.inertia[0] * wz0**2, rel=1e-12)
    assert sim.event_counts["stop"] == 1


@pytest.mark.parametrize("wz0", [5.0, 500.0])  # spin stops before / after the translation
def test_translation_is_the_inner_model_while_the_spin_runs_down(wz0):
    start = gf.State([[0.02, 0.05]], [[0.3, 0.1]], [[20.0, -50.0]], spin_z=[wz0])
    inner = gf.RollingKineticFriction()
    sub = SpinningFriction(mu_spin=1e-3, inner=inner)
    b = sub.spin_deceleration(0.0025, start.mass[0], start.inertia[0])
    with_spin = gf.Simulation(start, SpinCollision(), sub, gf.Walls((0.5, 0.5), rule=SpinCollision()))
    plain = gf.Simulation(start, gf.ConstantRestitution(), inner, gf.Walls((0.5, 0.5)))
    times = [0.01, 0.1, 0.5, 1.0, 2.0]
    for sim in (with_spin, plain):
        sim.states = []
        sim.add_observer(lambda s: s.states.append(s.state), times=times)
        assert sim.run(until=60.0) == "until"
    for t, a, b_ in zip(times, with_spin.states, plain.states):
        np.testing.assert_allclose(a.table[:, :L.WZ], b_.table[:, :L.WZ], rtol=1e-12, atol=1e-14)
        assert a.spin_z[0] == pytest.approx(max(wz0 - b * t, 0.0), rel=1e-12, abs=1e-12)
    assert with_spin.state.spin_z[0] == 0.0 and np.all(with_spin.state.velocities == 0.0)


def test_compiled_and_reference_schedulers_agree():
    start = spinning_gas(8, seed=2)
    start.set_rolling()
    rule = SpinCollision(0.9, 0.3)
    tables = []
    for scheduler in ("compiled", "reference"):
        sim = gf.Simulation(start, rule, SpinningFriction(mu_spin=1e-2), gf.Walls((0.06, 0.06), rule=rule),
                            scheduler=scheduler)
        sim.run(until=0.05)
        tables.append(sim.state.table)
    np.testing.assert_allclose(tables[0], tables[1], rtol=1e-8, atol=1e-11)


def test_named_in_a_config():
    from granframe.config import load_config

    cfg = load_config({"collision": {"type": "vertical_spin", "alpha": 0.9, "beta": 0.3},
                       "substrate": {"type": "spinning_friction", "mu_spin": 1e-3,
                                     "inner": {"type": "rolling_kinetic", "mu_k": 0.2}}})
    assert cfg.collision == SpinCollision(0.9, 0.3)
    assert cfg.substrate.mu_spin == 1e-3 and cfg.substrate.inner.mu_k == 0.2
