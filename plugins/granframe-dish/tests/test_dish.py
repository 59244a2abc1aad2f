"""Tests of the circular-dish boundary: exact quartic wall times, normals, conservation, containment."""

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L
from granframe.physics import registry
from granframe_dish import CircularDish, dish_state, dish_wall_normal, dish_wall_time

R = 0.05
DISH = CircularDish(R, centre=(0.06, 0.07))


def test_registered_and_described():
    assert registry.lookup("boundary", "dish") is CircularDish
    entry = next(e for e in registry.describe_all() if e["name"] == "dish")
    assert entry["distribution"] == "granframe-dish"
    params = {p["name"]: p for p in entry["parameters"]}
    assert params["radius"]["required"] and params["radius"]["units"] == "m"
    assert params["graze_angle"]["units"] == "rad"


def test_geometry_and_validation():
    assert CircularDish(0.1).size == (0.2, 0.2)
    assert CircularDish(0.1).centre == (0.1, 0.1)
    assert DISH.size == pytest.approx((0.11, 0.12))
    with pytest.raises(ValueError, match=r"CircularDish.radius = 0.0 is out of range"):
        CircularDish(0.0)
    with pytest.raises(ValueError, match=r"CircularDish.centre: y = 0.05 is out of range: allowed radius ≤ y"):
        CircularDish(0.1, centre=(0.1, 0.05))
    with pytest.raises(ValueError, match="graze_angle"):
        CircularDish(0.1, graze_angle=-0.1)
    with pytest.raises(ValueError, match=r"positions\[1\] .* is not inside the dish"):
        DISH.check_inside(np.array([[0.06, 0.07], [0.06 + R - 0.002, 0.07]]), np.array([0.0025, 0.0025]))
    DISH.check_inside(np.array([[0.06, 0.07 - R + 0.0025]]), np.array([0.0025]))


# ----------------------------------------------------------------------------- wall times


def row(x, y, v, a, radius=0.0025):
    P = gf.State([[x, y]], [v], radius=radius).table.copy()
    P[0, L.AX:L.AY + 1] = a
    return P


def moved(P, s):
    """Row 0 moved along its segment by s (s), as the engine does before a wall collision."""
    out = P.copy()
    out[0, L.X:L.Y + 1] += P[0, L.VX:L.VY + 1] * s + 0.5 * P[0, L.AX:L.AY + 1] * s * s
    out[0, L.VX:L.VY + 1] += P[0, L.AX:L.AY + 1] * s
    return out


def distance(P, s):
    """|r(s) − c| for sphere 0 moving on its segment (independent of the kernel's polynomial)."""
    s = np.asarray(s, dtype=float)[..., None]
    p = P[0, L.X:L.Y + 1] + P[0, L.VX:L.VY + 1] * s + 0.5 * P[0, L.AX:L.AY + 1] * s * s
    return np.hypot(*(p - DISH.centre).T)


@settings(max_examples=300, deadline=None)
@given(r0=st.floats(0.0, 0.99), phi=st.floats(0, 2 * math.pi), speed=st.floats(1e-3, 2.0),
       psi=st.floats(0, 2 * math.pi), acc=st.floats(0.0, 5.0), chi=st.floats(0, 2 * math.pi),
       hi=st.floats(1e-3, 2.0))
def test_wall_time_is_the_first_contact(r0, phi, speed, psi, acc, chi, hi):
    rho = R - 0.0025
    x = DISH.centre[0] + r0 * rho * math.cos(phi)
    y = DISH.centre[1] + r0 * rho * math.sin(phi)
    P = row(x, y, (speed * math.cos(psi), speed * math.sin(psi)), (acc * math.cos(chi), acc * math.sin(chi)))
    t, wall = dish_wall_time(P, 0, 0.0, hi, DISH.params())
    samples = np.linspace(0.0, min(t, hi), 2001)
    assert distance(P, samples[:-1]).max() <= rho * (1 + 1e-9)  # never outside before the contact
    if t < math.inf:
        assert wall == 0 and 0.0 <= t <= hi
        assert distance(P, t) == pytest.approx(rho, rel=1e-9)
        at = moved(P, t)
        nx, ny = dish_wall_normal(at, 0, wall, DISH.params())
        dx, dy = at[0, L.X:L.Y + 1] - DISH.centre
        assert (nx, ny) == pytest.approx((-dx / rho, -dy / rho), rel=1e-8, abs=1e-8)
        assert at[0, L.VX:L.VY + 1] @ (nx, ny) <= 1e-9 * speed  # moving outward at contact
    else:
        assert distance(P, samples).max() <= rho * (1 + 1e-9)


@settings(max_examples=200, deadline=None)
@given(r0=st.floats(0.0, 0.99), phi=st.floats(0, 2 * math.pi), speed=st.floats(1e-3, 2.0),
       psi=st.floats(0, 2 * math.pi))
def test_free_flight_wall_time_matches_the_closed_form(r0, phi, speed, psi):
    rho = R - 0.0025
    d = r0 * rho * np.array([math.cos(phi), math.sin(phi)])
    v = speed * np.array([math.cos(psi), math.sin(psi)])
    P = row(*(d + DISH.centre), v, (0.0, 0.0))
    t, _ = dish_wall_time(P, 0, 0.0, math.inf, DISH.params())
    # |d + v s| = ρ, the positive root
    dv, vv = d @ v, v @ v
    expected = (-dv + math.sqrt(dv * dv + vv * (rho * rho - d @ d))) / vv
    assert t == pytest.approx(expected, rel=1e-10, abs=1e-15)


def test_touching_sphere_collides_now_outward_and_never_inward():
    rho = R - 0.0025
    x, y = DISH.centre[0] + rho * (1 + 1e-15), DISH.centre[1]  # on the wall (slightly beyond, round-off)
    t, wall = dish_wall_time(row(x, y, (0.1, 0.02), (0, 0)), 0, 0.0, 1.0, DISH.params())
    assert (t, wall) == (0.0, 0)
    t, wall = dish_wall_time(row(x, y, (-0.1, 0.02), (0, 0)), 0, 0.0, 1.0, DISH.params())
    assert t > 0.05  # crosses the dish first
    assert dish_wall_time(row(0.06, 0.07, (0, 0), (0, 0)), 0, 0.0, 1.0, DISH.params()) == (math.inf, -1)


# ----------------------------------------------------------------------------- wall rule


@functools.cache
def wall_kernel(graze):
    return CircularDish(R, graze_angle=graze).wall_rule.kernels()["wall"].build()


@settings(max_examples=200, deadline=None)
@given(phi=st.floats(0, 2 * math.pi), speed=st.floats(1e-3, 2.0), angle=st.floats(0.0, math.pi / 2),
       side=st.sampled_from([-1.0, 1.0]), w=st.tuples(st.floats(-500, 500), st.floats(-500, 500)),
       alpha=st.floats(0, 1), beta=st.floats(-1, 1))
def test_wall_collision_never_creates_energy(phi, speed, angle, side, w, alpha, beta):
    """Any impact angle: energy never increases; a grazing contact is steered to θ_g keeping E and |v|."""
    n = -np.array([math.cos(phi), math.sin(phi)])  # inward normal at the contact
    t = np.array([-n[1], n[0]])
    v = speed * (-math.sin(angle) * n + side * math.cos(angle) * t)
    P = gf.State([[0.0, 0.0]], [v], [w]).table.copy()
    dish = CircularDish(R, alpha=alpha, beta=beta)
    rule = dish.wall_rule
    before = P.copy()
    wall_kernel(dish.graze_angle)(P, 0, n[0], n[1], 1.0, np.array([-np.inf]), rule.params())
    e0 = gf.State.from_table(before).kinetic_energy()
    e1 = gf.State.from_table(P).kinetic_energy()
    assert e1 <= e0 * (1 + 1e-12)
    v1 = P[0, L.VX:L.VY + 1]
    if angle < dish.graze_angle:
        assert e1 == pytest.approx(e0, rel=1e-12)
        assert v1 @ n == pytest.approx(speed * math.sin(dish.graze_angle / 2), rel=1e-9)
        assert side * (v1 @ t) > 0  # keeps going the same way along the wall
        u0 = gf.State.from_table(before).slip_velocities()
        u1 = gf.State.from_table(P).slip_velocities()
        assert np.hypot(*u1[0]) == pytest.approx(np.hypot(*u0[0]), rel=1e-9, abs=1e-12)  # rolling stays rolling
    else:
        assert v1 @ n >= -1e-12 * speed  # leaves the wall (or slides along it)


# ----------------------------------------------------------------------------- simulations


@settings(max_examples=8, deadline=None)
@given(n=st.integers(1, 25), seed=st.integers(0, 2**16))
def test_elastic_smooth_dish_conserves_energy_and_angular_momentum(n, seed):
    """Smooth elastic pairs and wall, free flight: E and L_z about the dish centre are invariants."""
    dish = CircularDish(R, centre=(0.06, 0.07), graze_angle=0.0)
    sim = gf.Simulation(dish_state(n, dish, seed=seed), gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), dish)

    def invariants(state):
        d = state.positions - np.array(dish.centre)
        lz = np.sum(state.mass * (d[:, 0] * state.velocities[:, 1] - d[:, 1] * state.velocities[:, 0]))
        return state.kinetic_energy(), lz

    e0, l0 = invariants(sim.state)
    radii = []
    sim.add_observer(lambda s: radii.append(np.hypot(*(s.state.positions - dish.centre).T).max()), every=0.01)
    sim.run(until=0.5)
    e1, l1 = invariants(sim.state)
    assert sim.event_counts["wall"] > 0
    assert e1 == pytest.approx(e0, rel=1e-10)
    assert l1 == pytest.approx(l0, rel=1e-8, abs=1e-12 * math.sqrt(e0) * R)
    assert max(radii) <= (R - 0.0025) * (1 + 1e-12)


def test_sphere_rolls_along_the_wall_instead_of_collapsing():
    """A sphere rolling into the wall at a grazing angle: collapse without the grazing rule; with it,
    it rolls along the wall, losing energy only to rolling friction, and stops after v0/(μ_r g)."""
    R, a, v0 = 0.1, 0.0025, 0.4
    rho = R - a
    start = gf.State([[R + rho * math.cos(0.005), R + rho * math.sin(0.005)]], [[0.0, v0]], radius=a)
    start.set_rolling()
    wall = gf.ConstantRestitution(0.9, -0.85, t_contact=0.0)  # no sustained-wall-contact stop
    substrate = gf.RollingKineticFriction()
    with pytest.raises(gf.InelasticCollapseError):
        gf.Simulation(start, gf.ConstantRestitution(), substrate, CircularDish(R, rule=wall, graze_angle=0.0)
                      ).run(until_rest=True)
    dish = CircularDish(R, rule=wall, graze_angle=0.01)
    sim = gf.Simulation(start, gf.ConstantRestitution(), substrate, dish)
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.time == pytest.approx(v0 / substrate.rolling_deceleration, rel=1e-9)
    led = sim.ledger
    assert led["rolling_friction"] == pytest.approx(led["initial"], rel=1e-12)
    assert abs(led["wall_collisions"]) < 1e-12 * led["initial"]
    # rolling distance v0²/(2 μ_r g) along chords of length 2 ρ sin(θ_g/2), one wall contact each
    path = v0**2 / (2 * substrate.rolling_deceleration)
    assert sim.event_counts["wall"] == pytest.approx(path / (2 * rho * math.sin(0.005)), abs=2)
    gap = rho - math.hypot(*(sim.state.positions[0] - R))
    assert 0.0 <= gap <= rho * (1 - math.cos(0.005)) * (1 + 1e-6)


def test_many_spheres_with_friction_come_to_rest_inside():
    dish = CircularDish(0.125, alpha=0.9, beta=-0.85)
    start = dish_state(300, dish, seed=1)
    start.set_rolling()
    # (the rule of the sphere-along-the-wall test: one compiled loop serves both)
    sim = gf.Simulation(start, gf.ConstantRestitution(0.9, -0.85), gf.RollingKineticFriction(), dish)
    assert sim.run(until_rest=True) == "all_rest"
    led = sim.ledger
    assert abs(led["balance"]) < 1e-12 * led["initial"]
    assert led["wall_collisions"] > 0 and led["kinetic"] == 0.0
    dish.check_inside(sim.state.positions, sim.state.radius)


def test_compiled_and_reference_schedulers_agree():
    dish = CircularDish(0.03, alpha=0.8, beta=0.2)
    start = dish_state(6, dish, seed=4, rms_speed=0.3)
    tables = []
    for scheduler in ("compiled", "reference"):
        sim = gf.Simulation(start, gf.ConstantRestitution(0.9, -0.5), gf.RollingKineticFriction(), dish,
                            scheduler=scheduler)
        sim.run(until=0.05)
        assert sim.event_counts["wall"] > 0  # the rim is hit: the comparison covers its rule
        tables.append(sim.state.table)
    np.testing.assert_allclose(tables[0], tables[1], rtol=1e-8, atol=1e-11)


def test_dish_state_fits_and_validates():
    dish = CircularDish(0.02)
    state = dish_state(20, dish, seed=1)
    dish.check_inside(state.positions, state.radius)
    d = np.hypot(*(state.positions[:, None, :] - state.positions[None, :, :]).transpose(2, 0, 1))
    assert d[~np.eye(20, dtype=bool)].min() >= 2 * 0.0025 * (1 - 1e-12)
    assert np.allclose(state.momentum(), 0.0, atol=1e-15)
    with pytest.raises(ValueError, match="do not fit"):
        dish_state(500, dish)


def test_named_in_a_config():
    from granframe.config import load_config

    cfg = load_config({"boundary": {"type": "dish", "radius": 0.1, "centre": [0.1, 0.12], "alpha": 0.8}})
    assert cfg.boundary == CircularDish(0.1, centre=(0.1, 0.12), alpha=0.8)
    assert cfg.boundary.wall_rule.rule == gf.ConstantRestitution(0.8, -1.0)
