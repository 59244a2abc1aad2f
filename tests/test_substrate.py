"""One sphere on the substrate, run by a real Simulation, against the closed forms (SI units).

Kinetic friction (slip velocity u = v − a ω × ẑ ≠ 0): dv/dt = −μ_k g û, dω/dt = μ_k g/(q a) ẑ × û;
the slip ends after t_s = |u0| / ((1 + 1/q) μ_k g) = 2|u0|/(7 μ_k g) with v = (5 v + 2 a ω × ẑ)/7,
having removed ½ m |u0|² q/(1+q) = m|u0|²/7. Rolling: deceleration d = μ_r g ("deceleration" law)
or 5/7 μ_r g ("force" law) until rest after |v|/d, over |v|²/(2d). Between these the motion is
the closed-form quadratic. These tests evaluate it independently of the engine.
"""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L

from conftest import A, G, Q

BOX = gf.Walls(size=(1.0, 1.0))
CENTRE = np.array([0.5, 0.5])
MU_K = 0.232
MU_R = 0.0025


def zcross(x):
    """ẑ × x for an in-plane vector x."""
    return np.array([-x[1], x[0]])


def crossz(x):
    """x × ẑ for an in-plane vector x."""
    return np.array([x[1], -x[0]])


V_REST = 1e-9  #: m/s, the substrates' documented default: slower spheres (|v| and a|ω|) are at rest
#: the substrates' documented tolerance: a slip below this fraction of |v| + a|ω| is rolling (round-off)
ROLL_TOLERANCE = 1e-10


def slip(v0, w0, a=A):
    """The slip velocity u = v − a ω × ẑ, zero where it is round-off by the documented tolerance."""
    v0 = np.asarray(v0, float)
    w0 = np.asarray(w0, float)
    u0 = v0 - a * crossz(w0)
    if math.hypot(*u0) <= ROLL_TOLERANCE * (math.hypot(*v0) + a * math.hypot(*w0)):
        return np.zeros(2)
    return u0


def closed_form(v0, w0, t, mu_k=MU_K, decel=MU_R * G, a=A, q=Q, r0=CENTRE, v_rest=V_REST):
    """(r, v, ω, phase) at time t of a sphere starting at r0 with v0, ω0 (paper's substrate)."""
    v0 = np.asarray(v0, float)
    w0 = np.asarray(w0, float)
    if math.hypot(*v0) <= v_rest and a * math.hypot(*w0) <= v_rest:
        return r0, np.zeros(2), np.zeros(2), L.REST
    u0 = slip(v0, w0, a)
    U = math.hypot(*u0)
    ts = U / ((1 + 1 / q) * mu_k * G) if U > 0 else 0.0
    uh = u0 / U if U > 0 else np.zeros(2)
    if t < ts:
        return (r0 + v0 * t - 0.5 * mu_k * G * uh * t * t, v0 - mu_k * G * uh * t,
                w0 + mu_k * G / (q * a) * zcross(uh) * t, L.SLIP)
    r1 = r0 + v0 * ts - 0.5 * mu_k * G * uh * ts * ts
    v1 = v0 - mu_k * G * uh * ts
    V = math.hypot(*v1)
    if V <= v_rest:
        return r1, np.zeros(2), np.zeros(2), L.REST
    e = v1 / V
    tstop = ts + V / decel
    s = min(t, tstop) - ts
    v = v1 - decel * e * s
    if t >= tstop:
        v = np.zeros(2)
    return r1 + v1 * s - 0.5 * decel * e * s * s, v, zcross(v) / a, (L.REST if t >= tstop else L.ROLL)


def slip_time(v0, w0, mu_k=MU_K, a=A):
    return 2 * math.hypot(*slip(v0, w0, a)) / (7 * mu_k * G)


def sphere(v0, w0, substrate, boundary=BOX, r0=CENTRE, scheduler="compiled"):
    state = gf.State([r0], [v0], [w0])
    return gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), substrate, boundary, scheduler=scheduler)


def check_state(sim, v0, w0, at_rest=False, **kw):
    """The simulation's state against the closed form at its time (``at_rest``: the final state)."""
    r, v, w, phase = closed_form(v0, w0, math.inf if at_rest else sim.time, **kw)
    s = sim.state
    np.testing.assert_allclose(s.positions[0], r, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.velocities[0], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(A * s.spins[0], A * w, rtol=0, atol=1e-12)
    assert s.phase[0] == phase


small_speed = st.floats(-0.07, 0.07, allow_subnormal=False).filter(lambda x: x == 0 or abs(x) > 1e-6)


@settings(max_examples=25)
@given(small_speed, small_speed, small_speed, small_speed)
def test_slip_roll_rest_trajectory(vx, vy, awx, awy):
    """Positions, velocities, spins and phases at exact intermediate times, then the rest time."""
    assume(vx or vy or awx or awy)  # a resting sphere: see test_resting_sphere_reports_rest
    v0, w0 = (vx, vy), (awx / A, awy / A)
    ts = slip_time(v0, w0)
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    v1 = closed_form(v0, w0, ts)[1]
    t_stop = ts + math.hypot(*v1) / (MU_R * G)
    for t in (0.3 * ts, 0.9 * ts, ts + 0.1 * (t_stop - ts), ts + 0.7 * (t_stop - ts)):
        if t > sim.time:
            sim.run(until=t)
            assert sim.time == t
            check_state(sim, v0, w0)
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.time == pytest.approx(t_stop, rel=1e-12)
    check_state(sim, v0, w0, at_rest=True)
    counts = sim.event_counts
    assert counts["pair"] == counts["wall"] == 0
    assert counts["stop"] == 1
    assert counts["slip_end"] == (1 if ts > 0 and math.hypot(*v1) > V_REST else 0)


@pytest.mark.parametrize("law, factor", [("deceleration", 1.0), ("force", 5 / 7)])
@pytest.mark.parametrize("v", [0.02, 0.1])
def test_rolling_stop_time_and_distance(law, factor, v):
    decel = factor * MU_R * G
    direction = np.array([0.6, -0.8])
    v0 = v * direction
    sub = gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K, rolling_law=law)
    assert sub.rolling_deceleration == pytest.approx(decel, rel=1e-15)
    sim = sphere(v0, zcross(v0) / A, sub)  # rolling from the start
    assert sim.state.phase[0] == L.ROLL
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.time == pytest.approx(v / decel, rel=1e-12)
    travelled = sim.state.positions[0] - CENTRE
    np.testing.assert_allclose(travelled, v**2 / (2 * decel) * direction, rtol=1e-12, atol=1e-15)
    assert sim.event_counts["slip_end"] == 0 and sim.event_counts["stop"] == 1
    led = sim.ledger
    assert led["rolling_friction"] == pytest.approx(0.5 * sim.state.mass[0] * v**2 * (1 + Q), rel=1e-12)
    assert led["kinetic_friction"] == 0.0
    # the rolling-only substrate gives the same stop for a rolling sphere
    sim2 = sphere(v0, zcross(v0) / A, gf.RollingFriction(mu_r=MU_R, rolling_law=law))
    sim2.run(until_rest=True)
    assert sim2.time == pytest.approx(v / decel, rel=1e-12)
    np.testing.assert_allclose(sim2.state.positions[0], sim.state.positions[0], rtol=0, atol=1e-14)


def test_resting_sphere_reports_rest():
    sim = sphere((0.0, 0.0), (0.0, 0.0), gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.time == 0.0


def test_non_spinning_slider_ends_at_five_sevenths():
    v = 0.08
    v0, w0 = (v, 0.0), (0.0, 0.0)
    ts = 2 * v / (7 * MU_K * G)
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    assert sim.state.phase[0] == L.SLIP
    sim.run(until=ts * (1 - 1e-9))
    assert sim.state.phase[0] == L.SLIP
    sim.run(until=ts * (1 + 1e-9))
    s = sim.state
    assert s.phase[0] == L.ROLL
    assert sim.event_counts["slip_end"] == 1
    np.testing.assert_allclose(s.velocities[0], [5 / 7 * v, 0.0], rtol=1e-8)
    np.testing.assert_allclose(A * s.spins[0], zcross(s.velocities[0]), rtol=0, atol=1e-15)  # rolling
    m = s.mass[0]
    assert sim.ledger["kinetic_friction"] == pytest.approx(m * v**2 / 7, rel=1e-8)
    assert sim.ledger["rolling_friction"] == pytest.approx(0.0, abs=1e-8 * m * v**2)


@settings(max_examples=25)
@given(small_speed, small_speed, small_speed, small_speed)
@example(0.0546875, 1e-05, 0.0, 0.0546875)  # nearly rolling: a loss of 1e-8 e0, booked to round-off of e0
def test_slip_energy_loss_booked_to_kinetic_friction(vx, vy, awx, awy):
    v0, w0 = np.array([vx, vy]), np.array([awx, awy]) / A
    ts = slip_time(v0, w0)
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    m = sim.state.mass[0]
    u0 = v0 - A * crossz(w0)
    sim.run(until=ts)  # the slip ends exactly now (its event is at t_s; the state is continuous)
    led = sim.ledger
    e0 = 0.5 * m * (v0 @ v0) + 0.5 * Q * m * A * A * (w0 @ w0)
    # the ledger books differences of kinetic energies, each known to a few ulps of e0: a slip of 1e-5 m/s
    # under a sphere moving at 0.05 m/s loses 1e-8 of e0, and its booking is exact only to ~1e-16 e0
    roundoff = 1e-15 * e0
    assert led["kinetic_friction"] == pytest.approx(m * (u0 @ u0) / 7, rel=1e-9, abs=roundoff)
    assert led["rolling_friction"] == pytest.approx(0.0, abs=1e-9 * m * (u0 @ u0) + roundoff)
    assert abs(led["balance"]) <= 1e-12 * e0 + 1e-25
    sim.run(until_rest=True)
    v1 = (5 * v0 + 2 * A * crossz(w0)) / 7
    led = sim.ledger
    assert led["rolling_friction"] == pytest.approx(0.5 * m * (v1 @ v1) * (1 + Q), rel=1e-9, abs=1e-22)
    assert led["kinetic"] == 0.0
    assert abs(led["balance"]) <= 1e-12 * e0 + 1e-25


def test_spin_only_sphere_starts_moving():
    aw = 0.09
    w0 = (0.0, aw / A)  # a ω × ẑ = (aw, 0): the contact point slips backwards, friction drives +x
    sim = sphere((0.0, 0.0), w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    assert sim.state.phase[0] == L.SLIP
    ts = 2 * aw / (7 * MU_K * G)
    sim.run(until=0.5 * ts)
    assert sim.state.velocities[0, 0] == pytest.approx(MU_K * G * 0.5 * ts, rel=1e-12)
    sim.run(until=2 * ts)
    np.testing.assert_allclose(sim.state.velocities[0], closed_form((0, 0), w0, 2 * ts)[1], rtol=1e-10)
    assert sim.state.velocities[0, 0] == pytest.approx(2 / 7 * aw - MU_R * G * ts, rel=1e-10)
    assert sim.event_counts["slip_end"] == 1
    check_state(sim, (0.0, 0.0), w0)


def test_backspin_reverses_the_velocity():
    v, s = 0.05, 0.2  # forward speed and backspin a ω opposite to rolling
    v0 = (v, 0.0)
    w0 = (0.0, -s / A)  # rolling would be a ω_y = +v
    v_end = (5 * v - 2 * s) / 7
    assert v_end < 0
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K))
    ts = slip_time(v0, w0)
    sim.run(until=ts + 1e-3)
    assert sim.state.velocities[0, 0] == pytest.approx(v_end + MU_R * G * 1e-3, rel=1e-10)
    assert sim.state.velocities[0, 1] == 0.0
    sim.run(until_rest=True)
    check_state(sim, v0, w0, at_rest=True)
    # it came back behind its start
    assert sim.state.positions[0, 0] < CENTRE[0]


def test_rolling_only_substrate_slipping_sphere_keeps_its_spin():
    """Without kinetic friction a slipping sphere decelerates at the rolling rate; spin untouched."""
    v = 0.05
    w0 = (3.0, -7.0)
    sim = sphere((0.0, v), w0, gf.RollingFriction(mu_r=MU_R))
    assert sim.state.phase[0] == L.SLIP
    d = MU_R * G
    sim.run(until=0.5 * v / d)
    np.testing.assert_allclose(sim.state.velocities[0], [0.0, 0.5 * v], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(sim.state.spins[0], w0)
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.time == pytest.approx(v / d, rel=1e-12)
    np.testing.assert_allclose(sim.state.positions[0], CENTRE + [0.0, v**2 / (2 * d)], rtol=0, atol=1e-14)
    np.testing.assert_array_equal(sim.state.spins[0], w0)  # left spinning in place
    led = sim.ledger
    m = sim.state.mass[0]
    assert led["rolling_friction"] == pytest.approx(0.5 * m * v**2, rel=1e-12)
    assert led["kinetic"] == pytest.approx(0.5 * Q * m * A * A * (9.0 + 49.0), rel=1e-12)
    assert abs(led["balance"]) < 1e-12 * led["initial"]


def test_rolling_only_spin_in_place_stays():
    sim = sphere((0.0, 0.0), (40.0, 0.0), gf.RollingFriction(mu_r=MU_R))
    assert sim.state.phase[0] == L.REST
    assert sim.run(until=2.0) == "until"
    np.testing.assert_array_equal(sim.state.positions[0], CENTRE)
    assert sum(sim.event_counts.values()) == 0


def test_no_substrate_free_flight_in_periodic_box():
    box = gf.Periodic(size=(0.1, 0.1))
    v0 = np.array([0.37, -0.21])
    sim = sphere(v0, (5.0, 1.0), gf.NoSubstrate(), boundary=box, r0=(0.05, 0.05))
    for t in (0.01, 0.5, 1.7):
        sim.run(until=t)
        pos = sim.state.positions[0]
        assert np.all((pos >= 0) & (pos < 0.1))
        d = pos - (np.array([0.05, 0.05]) + v0 * t)
        d -= 0.1 * np.rint(d / 0.1)
        np.testing.assert_allclose(d, 0.0, atol=1e-13)
        np.testing.assert_array_equal(sim.state.velocities[0], v0)
        np.testing.assert_array_equal(sim.state.spins[0], (5.0, 1.0))
    assert sim.ledger["kinetic"] == pytest.approx(sim.ledger["initial"], rel=1e-15)
    assert sim.event_counts["pair"] == sim.event_counts["wall"] == 0


def test_rolling_across_a_periodic_box():
    """Trajectory longer than the period: closed form modulo the box (minimum image)."""
    L_box = 0.05
    box = gf.Periodic(size=(L_box, L_box))
    v0 = np.array([0.1, 0.04])
    w0 = np.array([0.0, 0.0])
    r0 = np.array([0.01, 0.02])
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K), boundary=box, r0=r0)
    times = [0.003, 0.5, 1.0, 2.0]
    seen = []
    sim.add_observer(lambda s: seen.append((s.time, s.state.positions[0].copy())), times=times)
    sim.run(until_rest=True)
    assert [t for t, _ in seen] == times
    for t, pos in seen + [(sim.time, sim.state.positions[0])]:
        d = pos - closed_form(v0, w0, t, r0=r0)[0]
        d -= L_box * np.rint(d / L_box)
        np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_reference_scheduler_single_sphere():
    v0, w0 = (0.03, -0.05), (4.0, 9.0)
    sim = sphere(v0, w0, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K), scheduler="reference")
    sim.run(until=0.5 * slip_time(v0, w0))
    check_state(sim, v0, w0)
    sim.run(until_rest=True)
    check_state(sim, v0, w0, at_rest=True)
