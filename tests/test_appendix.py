"""The Appendix slip-loss averages (Tables I and II) against exact fractions, pointwise closed forms,
and full Simulations of one and two spheres (SI units)."""

import math

import numpy as np
import pytest

import granframe as gf
from granframe.paper import appendix as A
from granframe.core.layout import ROLL

# exact values of the model (physics notes): Table II and the α = 1, β = −1 pair averages
EXACT = [
    ("wall", "normal", 0.0, 0.0, 5 / 7),
    ("wall", "normal", 1.0, -1.0, 40 / 49),
    ("wall", "normal", 1.0, 1.0, 7840 / 90209),
    ("wall", "general", 1.0, -1.0, 20 / 49),
    ("wall", "equal_spin", 1.0, -1.0, 20 / 49),  # (40/49) sin²θ at θ = π/4
    ("pair", "normal", 1.0, -1.0, 20 / 49),  # (40/49) ⟨cos²γ⟩, γ uniform on (π/2, π]
    ("pair", "general", 1.0, -1.0, 40 / 147),  # ⟨cos²γ⟩ = 1/3 over cos²γ + (b/2a)² ≤ 1
]


@pytest.mark.parametrize("kind, case, alpha, beta, exact", EXACT)
@pytest.mark.parametrize("method", A.METHODS)
def test_exact_values(kind, case, alpha, beta, exact, method):
    assert A.slip_loss_average(kind, case, alpha, beta, method=method) == pytest.approx(exact, abs=1e-10)


def test_table_two_matches_print():
    """Table II as printed (3 decimals) follows from (A10)–(A12) with θ uniform on (0, π/2]."""
    for (case, alpha, beta), printed in A.PAPER_TABLE_II.items():
        assert round(A.slip_loss_average("wall", case, alpha, beta), 3) == pytest.approx(printed, abs=1e-9)


def test_wall_general_closed_integral():
    """For α = β = 0, ⟨P/Q⟩ = (2/7)(4/49) ⟨1/(A sin² + B cos²)⟩ = (8/343)/√(AB) (A = 1.6/49, B = 44.6/49)."""
    a, b = 1.6 / 49, 44.6 / 49
    assert A.slip_loss_average("wall", "general", 0, 0) == pytest.approx(8 / 343 / math.sqrt(a * b), rel=1e-12)


@pytest.mark.parametrize("alpha, beta", [(0.0, 0.0), (1.0, 1.0), (0.9, -0.85), (0.3, 0.4), (0.0, 1.0)])
def test_pair_closed_form_equals_engine_kernels_pointwise(alpha, beta):
    """(A7)–(A9) with c = (1+β)/(1+q) is the slip loss the engine's pair_impulse + substrate kernels give."""
    rng = np.random.default_rng(7)
    for _ in range(40):
        b = rng.uniform(0, 1)
        gamma = rng.uniform(math.pi / 2, math.pi - math.asin(b))
        for spin in (False, True):
            state, normal = A.pair_state(b, gamma, equal_spin=spin, speed=rng.uniform(0.01, 2.0))
            sim, _ = A.simulated_ratio(state, normal, alpha, beta, mu_k=rng.uniform(0.05, 0.5))
            assert sim == pytest.approx(A.pair_ratio(b, gamma, alpha, beta, equal_spin=spin), abs=1e-12)


def test_printed_c_is_not_the_model():
    """With the printed c = (1+β)/(2(1+q)) the closed form misses the simulated loss (unless β = −1)."""
    state, normal = A.pair_state(0.3, 2.6)
    sim, _ = A.simulated_ratio(state, normal, 0.0, 0.0)
    assert abs(A.pair_ratio(0.3, 2.6, 0.0, 0.0, printed_c=True) - sim) > 0.01
    sim, _ = A.simulated_ratio(state, normal, 1.0, -1.0)
    assert A.pair_ratio(0.3, 2.6, 1.0, -1.0, printed_c=True) == pytest.approx(sim, abs=1e-12)


@pytest.mark.parametrize("theta", [0.1, 0.7, math.pi / 4, 1.3, math.pi / 2])
@pytest.mark.parametrize("alpha, beta", [(0.0, 0.0), (1.0, 1.0), (0.9, -0.85)])
def test_wall_closed_form_equals_engine_kernels(theta, alpha, beta):
    state, normal = A.wall_state(theta, speed=0.37)
    assert A.simulated_ratio(state, normal, alpha, beta)[0] == pytest.approx(A.wall_ratio(theta, alpha, beta),
                                                                             abs=1e-12)


def test_pair_state_geometry():
    """pair_state builds the requested impact parameter and contact-velocity angle, rolling spheres."""
    for b, gamma in [(0.0, 2.0), (0.4, 2.5), (0.8, 2.0), (0.2, 2.9), (0.0, math.pi)]:
        for spin in (False, True):
            state, _ = A.pair_state(b, gamma, equal_spin=spin)
            got_b, got_g = A.contact_geometry(state)
            assert got_b == pytest.approx(b, abs=1e-12)
            assert got_g == pytest.approx(gamma, abs=1e-9)
            np.testing.assert_allclose(state.slip_velocities(), 0.0, atol=1e-15)
            w = state.radius[0] * (state.spins[0] + state.spins[1])
            r = state.positions[0] - state.positions[1]
            n = r / np.linalg.norm(r)
            t = np.array([-n[1], n[0]])
            if spin:  # equal normal and tangential components of a(ω_i + ω_j)
                assert abs(w @ n) == pytest.approx(abs(w @ t), abs=1e-12)
            else:
                assert w @ n == pytest.approx(0.0, abs=1e-12)


def test_unphysical_pair_geometry_is_refused():
    with pytest.raises(ValueError, match="cos²γ"):
        A.pair_ratio(0.9, 2.9, 1.0, -1.0)
    with pytest.raises(ValueError):
        A.pair_state(0.9, 2.9)


@pytest.mark.parametrize("bad, field", [(dict(kind="floor"), "kind"), (dict(case="oblique"), "case"),
                                        (dict(alpha=1.5), "alpha"), (dict(beta=-2.0), "beta"),
                                        (dict(method="guess"), "method"), (dict(nodes=1), "nodes"),
                                        (dict(printed_c=True, kind="wall"), "printed_c")])
def test_bad_input_names_the_field(bad, field):
    args = dict(kind="pair", case="normal", alpha=0.5, beta=0.0)
    args.update(bad)
    with pytest.raises(ValueError, match=field):
        A.slip_loss_average(args.pop("kind"), args.pop("case"), args.pop("alpha"), args.pop("beta"), **args)


def test_wall_slip_in_a_real_simulation():
    """A rolling sphere hits an elastic smooth wall head-on (α = 1, β = −1): the engine's kinetic-friction
    ledger over the ensuing slip is 40/49 of the kinetic energy after the impact."""
    v = 0.3
    state = gf.State([[0.01, 0.1]], [[-v, 0.0]])
    state.set_rolling()
    sim = gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), gf.RollingKineticFriction(mu_r=0.0, mu_k=0.232),
                        gf.Walls((0.25, 0.25), alpha=1.0, beta=-1.0))
    t_hit = (0.01 - state.radius[0]) / v
    t_slip = 2 * (2 * v) / (7 * 0.232 * 9.80665)  # |u'| = 2v, t_s = 2|u|/(7 μ_k g)
    sim.run(until=t_hit + 1.5 * t_slip)
    e_after = sim.initial_energy  # elastic, smooth: the impact itself loses nothing
    assert sim.ledger["wall_collisions"] == pytest.approx(0.0, abs=1e-18)
    assert sim.ledger["kinetic_friction"] / e_after == pytest.approx(40 / 49, rel=1e-9)
    assert sim.state.phase[0] == ROLL


def test_pair_slip_in_a_real_simulation():
    """A rolling sphere hits a resting one head-on (α = 1, β = −1): b = 0, γ = 3π/4, so the slip loss is
    (40/49) cos²γ = 20/49 of the energy after the collision, as the full two-sphere Simulation books it."""
    a = 0.0025
    v = 0.4
    state = gf.State([[0.05, 0.1], [0.05 + 2 * a + 1e-3, 0.1]], [[v, 0.0], [0.0, 0.0]])
    state.set_rolling()
    sim = gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0, t_contact=0.0),
                        gf.RollingKineticFriction(mu_r=0.0, mu_k=0.232), gf.Walls((0.25, 0.25)))
    sim.run(until=1e-3 / v + 2 * (2 * v) / (7 * 0.232 * 9.80665))
    assert sim.event_counts["pair"] == 1
    assert sim.ledger["kinetic_friction"] / sim.initial_energy == pytest.approx(20 / 49, rel=1e-9)
    assert A.pair_ratio(0.0, 3 * math.pi / 4, 1.0, -1.0) == pytest.approx(20 / 49, rel=1e-12)


def test_measure_collision_losses_books_the_ledger():
    """The per-collision record adds up to the engine's ledger and event counts, and for a smooth elastic
    wall each recorded slip loss is exactly what the slip kernels remove from that state."""
    state = gf.paper_initial_state(n=40, seed=3, collisions_per_particle=20)
    sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), gf.RollingKineticFriction(),
                        gf.Walls((0.25, 0.25), alpha=0.9, beta=-0.85))
    rec = A.measure_collision_losses(sim, until=0.5, until_rest=True)
    counts = sim.event_counts
    assert np.count_nonzero(rec["kind"] == 0) == counts["pair"]
    assert np.count_nonzero(rec["kind"] == 1) == counts["wall"]
    for k, channel in ((0, "pair_collisions"), (1, "wall_collisions")):
        sel = rec["kind"] == k
        assert np.sum(rec["e_before"][sel] - rec["e_after"][sel]) == pytest.approx(sim.ledger[channel], rel=1e-9,
                                                                                   abs=1e-18)
    assert np.all(rec["slip_loss"] <= rec["e_after"] * (1 + 1e-12))
    assert not np.any(rec["binary"] & rec["sustained"])
    assert np.count_nonzero(rec["binary"]) > 0.8 * rec["kind"].size  # a dilute gas: nearly all binary impacts
    assert np.all(np.diff(rec["time"]) >= 0)
    # the same run without stepping reaches the same state
    again = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), gf.RollingKineticFriction(),
                          gf.Walls((0.25, 0.25), alpha=0.9, beta=-0.85))
    again.run(until=0.5, until_rest=True)
    np.testing.assert_array_equal(again.state.positions, sim.state.positions)


@pytest.mark.parametrize("mode", ["stop", "slide"])
def test_measure_collision_losses_flags_a_sustained_wall_contact(mode):
    """One sphere creeping into the wall x = 0 while kinetic friction presses it there (its slip points away
    from the wall): its one wall event is a sustained contact under either wall rule, and the energy booked
    for it is the rule's: the whole kinetic energy (stop) or ½ m (v·n)² + ½ I (ω·t̂)² (slide), from the state
    just before the contact computed here independently of the engine's wall kernels."""
    a, mu_k = 0.0025, 0.232
    v0, spin0 = np.array([-1e-7, 0.03]), np.array([0.01, -0.2]) / a  # a ω_y < 0: slips away from the wall
    state = gf.State([[a + 1e-12, 0.015]], [v0], [spin0], radius=a)
    walls = gf.Walls((0.05, 0.05), rule=gf.ConstantRestitution(0.9, -0.85, sustained_wall=mode))
    sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), gf.RollingKineticFriction(mu_k=mu_k), walls)
    rec = A.measure_collision_losses(sim, until_rest=True)
    assert rec["kind"].tolist() == [1] and rec["sustained"].tolist() == [True] and not rec["binary"][0]
    # the slip decelerates v and ω at constant rates up to the contact (substrate closed forms)
    m, inertia, g = state.mass[0], state.inertia[0], 9.80665
    u = v0 - a * np.array([spin0[1], -spin0[0]])
    uhat = u / np.hypot(*u)
    t = rec["time"][0]
    v = v0 - mu_k * g * uhat * t
    w = spin0 + mu_k * g / (inertia / (m * a)) * np.array([-uhat[1], uhat[0]]) * t
    if mode == "stop":
        expected = 0.5 * m * v @ v + 0.5 * inertia * w @ w
    else:  # n = +x̂, t̂ = ẑ × n = +ŷ
        expected = 0.5 * m * v[0] ** 2 + 0.5 * inertia * w[1] ** 2
    assert rec["e_before"][0] - rec["e_after"][0] == pytest.approx(expected, rel=1e-6)
