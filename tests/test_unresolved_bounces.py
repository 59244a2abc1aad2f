"""Bounce cascades the engine cannot resolve end as sustained contacts, whatever the rule (SI units).

A pair pressed together by its substrate accelerations (relative normal acceleration −A) that
separates at s comes back after 2 s/A. With constant restitution α the rebounds are α^k s_0 and
the bounces come ever faster, summing to a finite time (the cascade of a bouncing ball); with
velocity-dependent restitution too. Without sustained contacts (t_contact = 0) these runs used to
end in an InelasticCollapseError (soak 1:53, 1:161, 1:268 and 1:378, velocity-dependent
restitution). The engine now ends a cascade at the first rebound whose next bounce would come
within ``collapse_dt``: the pair moves on as a rigid doublet, a sphere at a wall loses its normal
motion there.

References, computed here and not by the engine: the closed-form kinematics of two spheres under
constant kinetic-friction accelerations and the geometric series of the rebounds (number of
collisions, time of the last one), and momentum conservation for the doublet's velocity.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

import granframe as gf
from granframe.core import layout as L

from conftest import A, G

MU_K = 0.2
FRICTION = gf.RollingKineticFriction(mu_r=0.0025, mu_k=MU_K)
#: the time resolution of these runs (collapse_dt, s): coarse enough that the last bounces of a cascade
#: are far above the round-off of collision times at these speeds (a gap known to ~1e-17 m)
DT = 1e-6


def cascade(restitution, s0, pressing, dt=DT):
    """Number of collisions of a cascade, and the time from the first to the last.

    The k-th collision (approach speed s, restitution ``restitution(s)``) sends the spheres apart
    at s' = e s, which ``pressing`` (m/s²) brings back after 2 s'/pressing at speed s'; the cascade
    ends at the first rebound whose next bounce would come within ``dt`` (s)."""
    k, elapsed, s = 1, 0.0, s0
    rebound = restitution(s) * s
    while not 2.0 * rebound < pressing * dt:
        elapsed += 2.0 * rebound / pressing
        s = rebound
        rebound = restitution(s) * s
        k += 1
    return k, elapsed


def pressed_pair(v, gap=1e-4, spin=30.0):
    """Sphere 0 slides at v (m/s) towards sphere 1 (at rest); both spin (a ω_y = ±spin v) so that
    their slips point away from each other and kinetic friction pushes them together at μ_k g each
    (relative acceleration A = 2 μ_k g), for far longer than the cascade (the slips shrink at
    3.5 μ_k g, q = 2/5, and smooth collisions leave the spins alone). Returns the state, the time of
    the first contact and the approach speed there."""
    x0, y = 0.05, 0.05
    state = gf.State([[x0, y], [x0 + 2 * A + gap, y]], [[v, 0.0], [0.0, 0.0]],
                     [[0.0, spin * v / A], [0.0, -spin * v / A]])
    pressing = 2 * MU_K * G
    t1 = (-v + math.sqrt(v * v + 2 * pressing * gap)) / pressing  # v t + A t²/2 = gap
    return state, t1, v + pressing * t1


def check_cascade(sim, state, t_last, k, v):
    """The pair collides k times, the k-th at t_last (to round-off), then moves on as one body with
    half the momentum it started with each (the frictional forces on it cancel until the merge)."""
    sim.run(until=t_last - DT / 4)
    assert sim.event_counts["pair"] == k - 1
    u = sim.state.velocities
    assert u[0, 0] != u[1, 0]
    sim.run(until=t_last + DT / 4)
    assert sim.event_counts["pair"] == k
    u = sim.state.velocities
    assert u[0, 0] == u[1, 0] and u[0, 1] == u[1, 1] == 0.0
    # the doublet's mean spin is 0, so its slip points forwards: it loses μ_k g from the merge on
    assert abs(u[0, 0] - v / 2) <= MU_K * G * DT / 2
    sim.run(until=t_last + 0.01)
    assert sim.event_counts["pair"] == k  # one body now: no more collisions
    gap = np.hypot(*(sim.state.positions[1] - sim.state.positions[0])) - 2 * A
    assert abs(gap) <= 1e-9 * 2 * A
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.ledger["initial"]


@pytest.mark.parametrize("scheduler", ["compiled", "reference"])
@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.3])
def test_pressed_pair_cascade_ends_as_a_doublet(alpha, scheduler):
    v = 0.5
    state, t1, s0 = pressed_pair(v)
    k, elapsed = cascade(lambda s: alpha, s0, 2 * MU_K * G)
    assert t1 + elapsed < 0.5 * 29 * v / (3.5 * MU_K * G)  # well before either slip ends
    sim = gf.Simulation(state, gf.ConstantRestitution(alpha, -1.0, t_contact=0.0), FRICTION,
                        gf.Walls((0.2, 0.1), alpha=1.0, beta=-1.0), scheduler=scheduler, collapse_dt=DT)
    check_cascade(sim, state, t1 + elapsed, k, v)


def test_velocity_dependent_pressed_pair_ends_as_a_doublet():
    """e(v) → 1 as v → 0 does not end the cascade: v_k ~ k^(−4/3), the bounce times sum to a finite
    time. Without sustained contacts this used to collapse; it now ends as a doublet after the
    collisions the map v → e(v) v (Bizon et al.; smooth, μ = 0) predicts."""
    v = 0.05
    state, t1, s0 = pressed_pair(v)
    rule = gf.VelocityDependentRestitution(e0=0.5, v0=0.01, beta0=-1.0, mu=0.0, t_contact=0.0)

    def bizon(s):
        return 0.5 if s >= 0.01 else 1.0 - 0.5 * (s / 0.01) ** 0.75

    k, elapsed = cascade(bizon, s0, 2 * MU_K * G)
    assert k > 100 and t1 + elapsed < 0.5 * 29 * v / (3.5 * MU_K * G)
    sim = gf.Simulation(state, rule, FRICTION, gf.Walls((0.2, 0.1), alpha=1.0, beta=-1.0), collapse_dt=DT)
    check_cascade(sim, state, t1 + elapsed, k, v)


@pytest.mark.parametrize("alpha", [0.0, 0.2, 0.4])
def test_sphere_pressed_against_a_wall_ends_at_rest_there(alpha):
    """A sphere slides into the left wall with a backspin whose slip pushes it into the wall
    (−μ_k g); its bounces form a cascade; at its end the wall takes the normal velocity and the
    spin that rolls the sphere into it: the sphere rests at the wall."""
    v, gap = 0.4, 1e-4
    state = gf.State([[A + gap, 0.05]], [[-v, 0.0]], [[0.0, -10 * v / A]])  # slip u_x = 11 v
    a = MU_K * G
    t1 = (-v + math.sqrt(v * v + 2 * a * gap)) / a
    s0 = v + a * t1
    k, elapsed = cascade(lambda s: alpha, s0, a)
    assert t1 + elapsed < 0.8 * 11 * v / (3.5 * a)  # the slip (shrinking at 3.5 μ_k g) keeps its direction
    sim = gf.Simulation(state, gf.ConstantRestitution(alpha, -1.0, t_contact=0.0), FRICTION,
                        gf.Walls((0.1, 0.1), rule=gf.ConstantRestitution(alpha, -1.0, t_contact=0.0)),
                        collapse_dt=DT)
    sim.run(until=t1 + elapsed - DT / 4)
    assert sim.event_counts["wall"] == k - 1
    sim.run(until=t1 + elapsed + DT / 4)
    assert sim.event_counts["wall"] == k
    assert np.all(sim.state.velocities == 0.0) and np.all(sim.state.table[:, [L.WX, L.WY]] == 0.0)
    assert sim.run(until_rest=True) == "all_rest"
    assert sim.event_counts["wall"] == k
    assert sim.state.positions[0, 0] == pytest.approx(A, abs=1e-9 * A)
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.ledger["initial"]


def test_soak_runs_that_collapsed_now_run_on():
    """Soak 1:378: velocity-dependent restitution, t_contact = 0, kinetic friction, a periodic box;
    it collapsed at t = 0.6446 s after 1e5 collisions of one pair at intervals below 1e-9 s."""
    spec = importlib.util.spec_from_file_location(
        "granframe_soak", Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py")
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    p = soak.draw(1, 378)
    assert p["collision"]["type"] == "velocity_dependent" and p["collision"]["t_contact"] == 0.0
    r = soak.run_checked(p, 1.0)
    r["params"] = p
    assert r["error"] == "" and soak.verdicts(r) == []


def test_free_flight_collapse_still_raises():
    """Three spheres in a row, no substrate, α = 0.05: the middle one is hit ever faster from both
    sides (no pressing force, so no sustained contact at the resolution limit). With
    collapse_dt = 1e-3 s and collapse_count = 5 that is reported, naming the spheres and the time."""
    v, gap = 0.1, 0.002
    state = gf.State([[0.03, 0.05], [0.03 + 2 * A + gap, 0.05], [0.03 + 4 * A + 2.5 * gap, 0.05]],
                     [[v, 0.0], [0.0, 0.0], [-v, 0.0]])
    sim = gf.Simulation(state, gf.ConstantRestitution(0.05, -1.0, t_contact=0.0), gf.NoSubstrate(),
                        gf.Walls((0.1, 0.1)), collapse_dt=1e-3, collapse_count=5)
    with pytest.raises(gf.InelasticCollapseError) as info:
        sim.run(until=1.0)
    err = info.value
    t_hit = gap / v * (1 - 1e-12)
    assert 1 in err.particles and len(err.particles) == 2
    assert t_hit <= err.time <= t_hit + 0.01
    assert f"t = {err.time:.17g} s" in str(err)
