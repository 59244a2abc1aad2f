"""Tests of the viscoelastic restitution plug-in against independent integrations, series and limits."""

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

import granframe as gf
from granframe.core import layout as L
from granframe.physics import registry
from granframe_viscoelastic import (
    C1,
    C2,
    ViscoelasticRestitution,
    restitution_of_gamma,
    scaled_collision,
    viscoelastic_pair,
    viscoelastic_wall,
)

STEEL_MASS = 7850.0 * 4.0 / 3.0 * math.pi * 0.0025**3  # kg, a 5 mm steel sphere


@functools.cache
def reference_eps(gamma):
    """ε(γ) by an independent adaptive integration in the original time (scipy DOP853, force-zero event)."""
    def rhs(s, y):
        x = max(y[0], 0.0)
        return [y[1], -x**1.5 - gamma * math.sqrt(x) * y[1]]

    def force_zero(s, y):
        return y[0] + gamma * y[1] if y[1] < 0 else 1.0

    force_zero.terminal = True
    force_zero.direction = -1
    sol = solve_ivp(rhs, (0.0, 100.0), [0.0, 1.0], method="DOP853", events=force_zero, rtol=1e-12, atol=1e-14)
    return -sol.y_events[0][0][1]


def test_registered_and_described():
    assert registry.lookup("collision", "viscoelastic") is ViscoelasticRestitution
    entry = next(e for e in registry.describe_all() if e["name"] == "viscoelastic")
    assert entry["distribution"] == "granframe-viscoelastic"
    params = {p["name"]: p for p in entry["parameters"]}
    assert params["young_modulus"]["units"] == "Pa" and params["dissipation"]["units"] == "s"
    with pytest.raises(ValueError, match=r"ViscoelasticRestitution.poisson_ratio = 0.7 is out of range"):
        ViscoelasticRestitution(poisson_ratio=0.7)
    with pytest.raises(ValueError, match=r"ViscoelasticRestitution.young_modulus = 0.0 is out of range"):
        ViscoelasticRestitution(young_modulus=0.0)


@pytest.mark.parametrize("gamma", [1e-3, 0.05, 0.3, 1.0, 4.0, 30.0])
def test_master_curve_matches_an_independent_integration(gamma):
    assert scaled_collision(gamma)[0] == pytest.approx(reference_eps(gamma), abs=2e-9)
    assert restitution_of_gamma(gamma) == pytest.approx(reference_eps(gamma), abs=3e-8)


def test_elastic_limit_is_hertz():
    """γ = 0: ε = 1 and the scaled duration is Hertz's 2∫dx/√(1 − (4/5)x^{5/2}) over [0, (5/4)^{2/5}]."""
    xm = 1.25**0.4
    duration = 2 * quad(lambda x: 1 / math.sqrt(1 - 0.8 * x**2.5), 0, xm, limit=200)[0]
    eps, s_end = scaled_collision(0.0)
    assert eps == pytest.approx(1.0, abs=2e-9)
    assert s_end == pytest.approx(duration, rel=1e-6)
    assert restitution_of_gamma(0.0) == 1.0


def test_series_coefficients_of_the_literature():
    """ε = 1 − C₁γ + C₂γ² + O(γ^{5/2}): C₁ = 2∫√x √(1 − (4/5)x^{5/2}) dx (first-order energy loss) = 1.15344."""
    xm = 1.25**0.4
    c1 = 2 * quad(lambda x: math.sqrt(x) * math.sqrt(max(0.0, 1 - 0.8 * x**2.5)), 0, xm)[0]
    assert c1 == pytest.approx(C1, abs=1e-5)
    g = np.array([1e-3, 2e-3, 4e-3, 8e-3, 1.6e-2])
    e = np.array([scaled_collision(x, 2e-4)[0] for x in g])  # finer steps: errors ≪ γ³
    fit = np.linalg.lstsq(np.column_stack((-g, g**2, g**2.5, g**3)), e - 1, rcond=None)[0]
    assert fit[0] == pytest.approx(C1, abs=1e-4)
    assert fit[1] == pytest.approx(C2, rel=2e-3)
    small = 0.02
    assert restitution_of_gamma(small) == pytest.approx(1 - C1 * small + C2 * small**2, abs=5 * small**2.5)


@settings(max_examples=200, deadline=None)
@given(v1=st.floats(1e-9, 50.0), v2=st.floats(1e-9, 50.0), A=st.floats(0.0, 1e-5))
def test_restitution_decreases_with_speed_and_tends_to_one(v1, v2, A):
    rule = ViscoelasticRestitution(dissipation=A)
    lo, hi = sorted((v1, v2))
    e_lo, e_hi = (float(rule.restitution(v, 0.00125, STEEL_MASS / 2)) for v in (lo, hi))
    assert 0.0 <= e_hi <= e_lo <= 1.0
    assert 1 - float(rule.restitution(1e-12, 0.00125, STEEL_MASS / 2)) <= 1e-3 * (1 + A / 1e-7)


def test_default_steel_values():
    rule = ViscoelasticRestitution()
    e = rule.restitution(np.array([0.02, 0.4, 1.0]), 0.00125, STEEL_MASS / 2)
    np.testing.assert_allclose(e, [0.943, 0.900, 0.882], atol=6e-4)
    # γ ∝ v^{1/5}: the scaling law of Brilliantov et al.
    assert rule.gamma(32.0, 0.00125, 1.0) / rule.gamma(1.0, 0.00125, 1.0) == pytest.approx(2.0)


# ----------------------------------------------------------------------------- kernels


@settings(max_examples=200, deadline=None)
@given(r=st.tuples(st.floats(1e-3, 5e-3), st.floats(1e-3, 5e-3)), m=st.tuples(st.floats(1e-4, 1e-2),
       st.floats(1e-4, 1e-2)), angle=st.floats(0, 2 * math.pi), v=st.lists(st.floats(-3, 3), min_size=4, max_size=4),
       w=st.lists(st.floats(-500, 500), min_size=4, max_size=4), A=st.floats(0, 1e-5))
def test_pair_kernel_never_creates_energy_and_rebounds_at_epsilon(r, m, angle, v, w, A):
    n = np.array([math.cos(angle), math.sin(angle)])
    pos = np.array([[0.1, 0.1], [0.1, 0.1]]) + np.array([n * (r[0] + r[1]), [0.0, 0.0]])
    P = gf.State(pos, np.reshape(v, (2, 2)), np.reshape(w, (2, 2)), radius=list(r), mass=list(m)).table.copy()
    rule = ViscoelasticRestitution(dissipation=A, t_contact=0.0)
    before = gf.State.from_table(P.copy())
    viscoelastic_pair(P, 0, 1, n[0], n[1], 1.0, np.full(2, -np.inf), rule.params())
    after = gf.State.from_table(P)
    assert after.kinetic_energy() <= before.kinetic_energy() * (1 + 1e-12)
    p_scale = 1e-12 * (np.sum(np.array(m) * np.hypot(*before.velocities.T)) + 1e-30)
    np.testing.assert_allclose(after.momentum(), before.momentum(), atol=p_scale)
    vn0 = (before.velocities[0] - before.velocities[1]) @ n
    if vn0 < 0:
        vn1 = (after.velocities[0] - after.velocities[1]) @ n
        mu = m[0] * m[1] / (m[0] + m[1])
        eps = float(rule.restitution(-vn0, r[0] * r[1] / (r[0] + r[1]), mu))
        assert vn1 == pytest.approx(-eps * vn0, rel=1e-9, abs=1e-15)


def test_sphere_between_walls_loses_speed_by_epsilon_and_never_collapses():
    """One sphere bouncing between two walls (no substrate): v_{k+1} = ε(v_k) v_k at every wall."""
    rule = ViscoelasticRestitution(dissipation=2e-6, beta0=-1.0)
    start = gf.State([[0.05, 0.05]], [[1.0, 0.0]])
    sim = gf.Simulation(start, rule, gf.NoSubstrate(), gf.Walls((0.1, 0.1), rule=rule))
    speeds = [1.0]
    while len(speeds) <= 40:
        sim.run(max_events=1)
        if sim.event_counts["wall"] > len(speeds) - 1:
            speeds.append(abs(sim.state.velocities[0, 0]))
    for v0, v1 in zip(speeds, speeds[1:]):
        assert v1 == pytest.approx(v0 * float(rule.restitution(v0, 0.0025, STEEL_MASS)), rel=1e-12)
    assert speeds[-1] < speeds[0]
    P = start.table.copy()
    viscoelastic_wall(P, 0, -1.0, 0.0, 0.0, np.full(1, -np.inf), rule.params())
    assert P[0, L.VX] == pytest.approx(-float(rule.restitution(1.0, 0.0025, STEEL_MASS)))


def test_named_in_a_config():
    from granframe.config import ConfigError, load_config

    cfg = load_config({"collision": {"type": "viscoelastic", "young_modulus": 7e10, "dissipation": 1e-6}})
    assert cfg.collision == ViscoelasticRestitution(young_modulus=7e10, dissipation=1e-6)
    with pytest.raises(ConfigError, match="collision.poisson_ratio = 0.9 is out of range"):
        load_config({"collision": {"type": "viscoelastic", "poisson_ratio": 0.9}})
