"""A sphere pressed against a wall by kinetic friction, followed to rest against closed forms.

One sphere of the paper (a = 2.5 mm, steel) on the paper's substrate (kinetic friction μ_k g while
slipping, rolling deceleration μ_r g while rolling) creeps into the wall x = 0 (normal n = +x̂,
tangent t̂ = ẑ × n = +ŷ) while its spin makes it slip away from the wall, so that kinetic friction
presses it into the wall: the wall contact is sustained. The references are the substrate's closed
forms (notes: dv/dt = −μ_k g û, dω/dt = (μ_k g/(q a)) ẑ × û, slip time |u|/((1 + 1/q) μ_k g), then
rolling to rest over v²/(2 μ_r g)) and the documented wall rule, evaluated here in numpy:

* ``sustained_wall = "slide"``: at the wall the sphere loses v·n and ω·t̂ (energy
  ½ m (v·n)² + ½ I (ω·t̂)² to the wall channel) and keeps v·t̂ and ω·n; it then slips and rolls
  along the wall, touching it, with one wall event only, and stops where the closed forms put it;
* ``"stop"`` (default): it stops at the wall at the contact point, its whole energy to the wall.

Both schedulers (compiled and reference) must follow. Cost: about 2 s after compilation.
"""

import math

import numpy as np
import pytest

import granframe as gf

from conftest import A, G, Q

MU_K, MU_R = 0.232, 0.0025
SIZE = (0.05, 0.05)
GAP = 1e-12  #: starting gap to the wall, m
V0 = np.array([-1e-7, 0.03])  #: creeping into the wall, moving along it, m/s
AW0 = np.array([0.01, -0.2])  #: a ω: a ω_y < 0 makes the sphere slip away from the wall (u_x = v_x − a ω_y > 0), m/s
Y0 = 0.015


def closed_form(mode):
    """(t_wall, v and ω just before the wall event, wall energy, ω after, (t, y, v_y) milestones after, y at rest)."""
    m = 7850.0 * 4.0 / 3.0 * math.pi * A**3
    inertia = Q * m * A * A
    w0 = AW0 / A
    u0 = V0 - A * np.array([w0[1], -w0[0]])
    uhat = u0 / np.hypot(*u0)
    c = MU_K * G * uhat[0]  # deceleration of v_x (> 0: towards the wall)
    t_w = (V0[0] + math.sqrt(V0[0] ** 2 + 2.0 * c * GAP)) / c  # GAP + v_x t − ½ c t² = 0
    v = V0 - MU_K * G * uhat * t_w
    w = w0 + MU_K * G / (Q * A) * np.array([-uhat[1], uhat[0]]) * t_w
    y_w = Y0 + V0[1] * t_w - 0.5 * MU_K * G * uhat[1] * t_w**2
    if mode == "stop":
        return t_w, v, w, 0.5 * m * v @ v + 0.5 * inertia * w @ w, y_w
    wall_energy = 0.5 * m * v[0] ** 2 + 0.5 * inertia * w[1] ** 2
    vy, uy = v[1], v[1] + A * w[0]  # kept: v·t̂ and ω·n; the slip is along the wall now
    s = math.copysign(1.0, uy)
    t_slip = abs(uy) / ((1.0 + 1.0 / Q) * MU_K * G)
    v_roll = vy - s * MU_K * G * t_slip
    y_roll = y_w + vy * t_slip - 0.5 * s * MU_K * G * t_slip**2
    y_rest = y_roll + math.copysign(v_roll**2 / (2.0 * MU_R * G), v_roll)
    return t_w, v, w, wall_energy, (vy, s, t_slip, v_roll, y_w, y_roll), y_rest


def make(mode, scheduler):
    state = gf.State([[A + GAP, Y0]], [V0], [AW0 / A], radius=A)
    walls = gf.Walls(SIZE, rule=gf.ConstantRestitution(0.9, -0.85, sustained_wall=mode))
    return gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K),
                         walls, scheduler=scheduler)


@pytest.mark.parametrize("scheduler", ["compiled", "reference"])
def test_sphere_pressed_against_wall_slides_along_it(scheduler):
    t_w, v, w, wall_energy, (vy, s, t_slip, v_roll, y_w, y_roll), y_rest = closed_form("slide")
    assert 1e-7 < t_w < 1e-5 and v[0] < 0 and 2 * 0.9 * abs(v[0]) / (MU_K * G) < 1e-5  # a pressed, slow impact
    sim = make("slide", scheduler)
    sim.run(max_events=1)
    assert sim.last_event[:2] == ("wall", 0)
    assert sim.time == pytest.approx(t_w, rel=1e-6)
    st = sim.state
    # at the instant: the motion along the wall and ω·n kept, v·n and ω·t̂ taken by the wall
    assert st.velocities[0, 0] == 0.0 and st.spins[0, 1] == 0.0
    assert st.velocities[0, 1] == pytest.approx(v[1], rel=1e-12)
    assert st.spins[0, 0] == pytest.approx(w[0], rel=1e-12)
    assert sim.ledger["wall_collisions"] == pytest.approx(wall_energy, rel=1e-9)
    # halfway through the slip along the wall: v·t̂ minus what kinetic friction removed, still at the wall
    t_half = t_w + 0.5 * t_slip
    sim.run(until=t_half)
    st = sim.state
    assert st.positions[0, 0] == pytest.approx(A, rel=1e-12)
    assert st.velocities[0] == pytest.approx([0.0, vy - s * MU_K * G * 0.5 * t_slip], rel=1e-9, abs=1e-15)
    assert st.positions[0, 1] == pytest.approx(y_w + vy * 0.5 * t_slip - 0.5 * s * MU_K * G * (0.5 * t_slip) ** 2,
                                               rel=1e-9)
    # rolling along the wall (5/7 of the along-wall slip speed, as on a free substrate) ...
    sim.run(until=t_w + t_slip + 1e-3)
    assert sim.state.velocities[0, 1] == pytest.approx(v_roll - math.copysign(MU_R * G * 1e-3, v_roll), rel=1e-9)
    # ... to rest where the closed forms put it, touching the wall, after this one wall event
    assert sim.run(until_rest=True, stop_ratio=0.0) == "all_rest"
    st = sim.state
    assert st.positions[0, 0] == pytest.approx(A, rel=1e-12) and st.positions[0, 0] >= A * (1 - 1e-12)
    assert st.positions[0, 1] == pytest.approx(y_rest, rel=1e-9)
    assert sim.time == pytest.approx(t_w + t_slip + abs(v_roll) / (MU_R * G), rel=1e-9)
    assert sim.event_counts["wall"] == 1 and sim.event_counts["pair"] == 0
    assert sim.ledger["wall_collisions"] == pytest.approx(wall_energy, rel=1e-9)
    led = sim.ledger
    assert led["kinetic"] == 0.0 and abs(led["balance"]) <= 1e-12 * led["initial"]


@pytest.mark.parametrize("scheduler", ["compiled", "reference"])
def test_sphere_pressed_against_wall_stops_by_default(scheduler):
    t_w, v, w, energy_at_wall, y_w = closed_form("stop")
    sim = make("stop", scheduler)
    assert sim.run(until_rest=True, stop_ratio=0.0) == "all_rest"
    assert sim.time == pytest.approx(t_w, rel=1e-6)
    st = sim.state
    assert st.positions[0] == pytest.approx([A, y_w], rel=1e-12)
    assert sim.event_counts["wall"] == 1
    assert sim.ledger["wall_collisions"] == pytest.approx(energy_at_wall, rel=1e-9)

