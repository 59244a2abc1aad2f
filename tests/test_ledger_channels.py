"""Every energy-ledger channel is ≥ 0 and never decreases, over every combination of built-in strategies.

A channel books energy *removed* by one mechanism (pair and wall collisions, kinetic and rolling
friction, other substrate channels), so a decrease would be energy a mechanism put back: physically
impossible for any built-in strategy (none feeds energy in). The runs are dense (touching spheres,
doublets, sustained contacts at walls) and sampled at 40 times; the kinetic energy may not rise
either. Also: without kinetic friction (μ_k = 0) a slipping sphere keeps slipping exactly as under
rolling friction alone and never gains energy (it used to be snapped onto rolling, gaining up to
40 %). Cost: ~1 min (12 event loops, most compiled by other tests too; each run a few ms).
"""

import math

import numpy as np
import pytest

import granframe as gf

from conftest import A, G, random_state

COLLISIONS = {
    "constant_sustained": gf.ConstantRestitution(0.9, -0.85),
    "constant_rough_no_tc": gf.ConstantRestitution(0.6, 0.4, t_contact=0.0),
    "velocity_dependent": gf.VelocityDependentRestitution(),
    "velocity_dependent_no_tc": gf.VelocityDependentRestitution(e0=0.7, beta0=0.3, mu=0.5, t_contact=0.0),
}
SUBSTRATES = {
    "none": gf.NoSubstrate(),
    "rolling": gf.RollingFriction(mu_r=0.01),
    "rolling_force_law": gf.RollingFriction(mu_r=0.01, rolling_law="force"),
    "paper": gf.RollingKineticFriction(mu_r=0.0025, mu_k=0.232),
    "no_kinetic_friction": gf.RollingKineticFriction(mu_r=0.0025, mu_k=0.0),
}
SIZE = (0.04, 0.04)
BOUNDARIES = {
    "walls_stop": gf.Walls(SIZE, rule=gf.ConstantRestitution(0.8, -0.5)),
    "walls_slide": gf.Walls(SIZE, rule=gf.ConstantRestitution(0.8, -0.5, sustained_wall="slide")),
    "walls_velocity_dependent": gf.Walls(SIZE, rule=gf.VelocityDependentRestitution()),
    "periodic": gf.Periodic(SIZE),
}


def channels_over_time(sim, until, samples=40):
    """(kinetic energies, channel values (samples × channels)) at evenly spaced times up to ``until`` (s)."""
    kinetic, channels = [], []

    def sample(s):
        led = s.ledger
        kinetic.append(led["kinetic"])
        channels.append([led[name] for name in gf.core.layout.LEDGER_NAMES])

    sim.add_observer(sample, times=np.linspace(0.0, until, samples))
    try:
        sim.run(until=until)
    except gf.InelasticCollapseError:
        pass  # an expected end for some of these rules; the ledger up to it is checked
    sample(sim)
    return np.array(kinetic), np.array(channels)


@pytest.mark.parametrize("boundary", list(BOUNDARIES))
@pytest.mark.parametrize("substrate", list(SUBSTRATES))
@pytest.mark.parametrize("collision", list(COLLISIONS))
def test_every_channel_is_monotone(collision, substrate, boundary):
    rng = np.random.default_rng([len(collision), len(substrate), len(boundary)])
    bnd = BOUNDARIES[boundary]
    state = random_state(30, SIZE, rng, radius=rng.uniform(0.7 * A, 1.3 * A, 30), speed=0.3,
                         periodic=bnd.periodic, rolling=False, gap=1e-9)
    sim = gf.Simulation(state, COLLISIONS[collision], SUBSTRATES[substrate], bnd)
    kinetic, channels = channels_over_time(sim, until=0.3)
    assert sum(sim.event_counts.values()) > 50
    assert np.all(channels >= 0.0), channels.min(axis=0)
    drops = -np.diff(channels, axis=0)
    assert np.all(drops <= 0.0), (np.max(drops), gf.core.layout.LEDGER_NAMES[int(np.argmax(drops.max(axis=0)))])
    assert np.all(np.diff(kinetic) <= 0.0), np.max(np.diff(kinetic))
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.initial_energy


@pytest.mark.parametrize("scheduler", ["compiled", "reference"])
def test_no_kinetic_friction_keeps_the_slip_and_never_gains_energy(scheduler):
    """μ_k = 0: a sliding sphere without spin decelerates at μ_r g along −v̂ and keeps its (zero) spin,
    the closed form of rolling friction alone; its energy only falls, all of it to rolling friction."""
    v0, mu_r = 0.15, 0.0025
    state = gf.State([[0.05, 0.05]], [[v0, 0.0]], [[0.0, 0.0]], radius=A)
    sim = gf.Simulation(state, gf.ConstantRestitution(), gf.RollingKineticFriction(mu_r=mu_r, mu_k=0.0),
                        gf.Walls((1.0, 1.0)), scheduler=scheduler)
    e0 = sim.initial_energy
    kinetic, channels = channels_over_time(sim, until=5.0, samples=20)
    assert np.all(np.diff(kinetic) <= 0.0) and kinetic[0] == pytest.approx(e0, rel=1e-15)
    st = sim.state
    t_stop = v0 / (mu_r * G)
    assert st.velocities[0] == pytest.approx([v0 - mu_r * G * 5.0, 0.0], rel=1e-12, abs=1e-15)
    assert np.all(st.spins[0] == 0.0)
    assert sim.ledger["kinetic_friction"] == 0.0
    assert sim.ledger["rolling_friction"] == pytest.approx(e0 - st.kinetic_energy(), rel=1e-12)
    assert sim.run(until_rest=True, stop_ratio=0.0) == "all_rest"
    assert sim.time == pytest.approx(t_stop, rel=1e-12)
    assert sim.state.positions[0, 0] == pytest.approx(0.05 + v0**2 / (2 * mu_r * G), rel=1e-12)
    assert math.isclose(sim.ledger["rolling_friction"], e0, rel_tol=1e-12)
