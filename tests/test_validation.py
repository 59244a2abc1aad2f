"""Bad input gives a clear error that names the field and the allowed range; nothing is clamped."""

import math

import numpy as np
import pytest

import granframe as gf
from granframe.physics import registry

ONE = gf.State([[0.5, 0.5]])


def sim(state=ONE, boundary=None, **kw):
    return gf.Simulation(state, gf.ConstantRestitution(), gf.NoSubstrate(), boundary or gf.Walls((1.0, 1.0)), **kw)


CASES = [
    # strategies: field name and allowed range
    (lambda: gf.ConstantRestitution(alpha=1.5), r"ConstantRestitution\.alpha = 1\.5 .*0 ≤ alpha ≤ 1"),
    (lambda: gf.ConstantRestitution(alpha=-0.1), r"ConstantRestitution\.alpha .*0 ≤ alpha ≤ 1"),
    (lambda: gf.ConstantRestitution(beta=-2), r"ConstantRestitution\.beta .*-1 ≤ beta ≤ 1"),
    (lambda: gf.ConstantRestitution(beta=1.01), r"ConstantRestitution\.beta .*-1 ≤ beta ≤ 1"),
    (lambda: gf.ConstantRestitution(alpha=math.nan), r"ConstantRestitution\.alpha = nan"),
    (lambda: gf.ConstantRestitution(t_contact=-1e-6), r"ConstantRestitution\.t_contact .*0 ≤ t_contact"),
    (lambda: gf.VelocityDependentRestitution(e0=1.2), r"VelocityDependentRestitution\.e0 .*0 ≤ e0 ≤ 1"),
    (lambda: gf.VelocityDependentRestitution(v0=0.0), r"VelocityDependentRestitution\.v0 .*0 < v0"),
    (lambda: gf.VelocityDependentRestitution(beta0=3.0), r"VelocityDependentRestitution\.beta0 .*-1 ≤ beta0 ≤ 1"),
    (lambda: gf.VelocityDependentRestitution(mu=-0.5), r"VelocityDependentRestitution\.mu .*0 ≤ mu"),
    (lambda: gf.RollingKineticFriction(mu_k=-0.1), r"RollingKineticFriction\.mu_k .*0 ≤ mu_k"),
    (lambda: gf.RollingKineticFriction(mu_r=-1e-3), r"RollingKineticFriction\.mu_r .*0 ≤ mu_r"),
    (lambda: gf.RollingKineticFriction(g=0.0), r"RollingKineticFriction\.g .*0 < g"),
    (lambda: gf.RollingKineticFriction(rolling_law="torque"), r"rolling_law = 'torque' .*'deceleration', 'force'"),
    (lambda: gf.RollingFriction(mu_r=math.inf), r"RollingFriction\.mu_r"),
    (lambda: gf.Walls(size=(0, 1)), r"Walls\.size: Lx = 0\.0 .*0 < Lx < inf \(m\)"),
    (lambda: gf.Walls(size=(1, -2)), r"Walls\.size: Ly = -2\.0 .*0 < Ly"),
    (lambda: gf.Walls(size=(1, math.inf)), r"Walls\.size: Ly = inf"),
    (lambda: gf.Walls(size=(1,)), r"size must be a pair \(Lx, Ly\) in m"),
    (lambda: gf.Walls(size=(1, 1), alpha=2.0), r"alpha = 2\.0 .*0 ≤ alpha ≤ 1"),
    (lambda: gf.Periodic(size=(-1, 1)), r"Periodic\.size: Lx = -1\.0"),
    # states: field name and shape or range
    (lambda: gf.State(np.zeros((3, 3))), r"positions must have shape \(N, 2\)"),
    (lambda: gf.State(np.zeros((0, 2))), r"positions .*N ≥ 1"),
    (lambda: gf.State(np.zeros((3, 2)), velocities=np.zeros((2, 2))), r"velocities must have shape \(3, 2\)"),
    (lambda: gf.State(np.zeros((3, 2)), spins=np.zeros((3, 3))), r"spins must have shape \(3, 2\)"),
    (lambda: gf.State(np.zeros((3, 2)), velocities=[[0, 0], [math.nan, 0], [0, 0]]), r"velocities\[1\] .*not finite"),
    (lambda: gf.State([[0.0, math.inf]]), r"positions\[0\] .*not finite"),
    (lambda: gf.State(np.zeros((3, 2)), radius=-1), r"radius must be > 0"),
    (lambda: gf.State(np.zeros((3, 2)), radius=[1e-3, 2e-3]), r"radius must be a scalar or an array of shape \(3,\)"),
    (lambda: gf.State(np.zeros((3, 2)), mass=0.0), r"mass must be > 0"),
    (lambda: gf.State(np.zeros((3, 2)), inertia_factor=1.5), r"inertia_factor must satisfy 0 < q ≤ 1"),
    # simulations
    (lambda: sim(stop_ratio=2), r"stop_ratio = 2 is out of range: allowed 0 ≤ stop_ratio < 1"),
    (lambda: sim(stop_ratio=-0.1), r"stop_ratio .*0 ≤ stop_ratio < 1"),
    (lambda: sim(collapse_dt=-1.0), r"collapse_dt = -1\.0 .*collapse_dt ≥ 0"),
    (lambda: sim(collapse_count=0), r"collapse_count = 0 .*integer ≥ 1"),
    (lambda: sim(scheduler="fast"), r"scheduler = 'fast' .*'compiled' or 'reference'"),
    (lambda: sim(gf.State([[0.001, 0.5]])), r"positions\[0\] = \[0\.001, 0\.5\] is not inside the walls"),
    (lambda: sim(gf.State([[0.5, 0.5], [0.5, 0.9999]])), r"positions\[1\] .*not inside the walls"),
    (lambda: sim(gf.State([[1.0, 0.5]]), gf.Periodic((1.0, 1.0))), r"positions\[0\] .*outside the periodic box"),
    (lambda: sim(gf.State([[-1e-9, 0.5]]), gf.Periodic((1.0, 1.0))), r"positions\[0\] .*outside the periodic box"),
    (lambda: sim(gf.State([[0.005, 0.5]]), gf.Periodic((0.012, 1.0))),
     r"Periodic\.size: Lx = 0\.012 m is out of range: .*at least 3 contact distances wide \(0\.015 m"),
    # initial states
    (lambda: gf.lattice_state(0), r"n = 0 .*integer n ≥ 1"),
    (lambda: gf.lattice_state(10, rms_speed=-1), r"rms_speed = -1 .*rms_speed ≥ 0"),
    (lambda: gf.lattice_state(100_000), r"do not fit"),
    (lambda: gf.thermalize(gf.lattice_state(4), gf.Walls((0.25, 0.25)), -1), r"collisions_per_particle = -1"),
    # registry
    (lambda: registry.lookup("collision", "nope"), r"collision = 'nope' is not a registered .*constant"),
    (lambda: registry.lookup("foo", "constant"), r"unknown strategy kind 'foo'"),
]


@pytest.mark.parametrize("make, message", CASES, ids=[f"case{k}" for k in range(len(CASES))])
def test_bad_input_is_rejected_with_a_clear_message(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_wrong_strategy_types():
    with pytest.raises(TypeError, match="collision must be a CollisionRule, got NoSubstrate"):
        gf.Simulation(ONE, gf.NoSubstrate(), gf.NoSubstrate(), gf.Walls((1.0, 1.0)))
    with pytest.raises(TypeError, match="substrate must be a SubstrateModel"):
        gf.Simulation(ONE, gf.ConstantRestitution(), gf.ConstantRestitution(), gf.Walls((1.0, 1.0)))
    with pytest.raises(TypeError, match="boundary must be a Boundary"):
        gf.Simulation(ONE, gf.ConstantRestitution(), gf.NoSubstrate(), (1.0, 1.0))
    with pytest.raises(TypeError, match="rule"):
        gf.Walls((1.0, 1.0), rule="elastic")


def test_run_arguments():
    s = sim()
    with pytest.raises(ValueError, match=r"run\(\) needs until=, until_rest=True or max_events="):
        s.run()
    s.run(until=1.0)
    with pytest.raises(ValueError, match=r"until = 0\.5 is out of range: allowed until ≥ current time 1\.0 s"):
        s.run(until=0.5)
    with pytest.raises(ValueError, match=r"Observer\.every = 0 .*every > 0"):
        s.add_observer(lambda _: None, every=0)
    with pytest.raises(ValueError, match="exactly one of every="):
        s.add_observer(lambda _: None)
    assert s.time == 1.0  # nothing was changed by the rejected calls


def test_valid_edge_values_are_accepted():
    """The ends of every allowed range are allowed (no off-by-one rejections)."""
    gf.ConstantRestitution(alpha=0.0, beta=-1.0, t_contact=0.0)
    gf.ConstantRestitution(alpha=1.0, beta=1.0)
    gf.VelocityDependentRestitution(e0=0.0, beta0=1.0, mu=0.0)
    gf.RollingKineticFriction(mu_r=0.0, mu_k=0.0)
    sim(stop_ratio=0.0, collapse_dt=0.0, collapse_count=1)
    sim(gf.State([[0.0025, 0.9975]]))  # touching two walls
    sim(gf.State([[0.0, 0.0]]), gf.Periodic((1.0, 1.0)))


def test_overlapping_initial_spheres_are_rejected():
    with pytest.raises(ValueError, match=r"positions\[0\] and positions\[1\] overlap by 4\.000e-03 m"):
        sim(gf.State([[0.5, 0.5], [0.501, 0.5]]))
    # across the periodic boundary (minimum image)
    with pytest.raises(ValueError, match=r"positions\[0\] and positions\[1\] overlap"):
        sim(gf.State([[0.001, 0.5], [0.999, 0.5]]), gf.Periodic((1.0, 1.0)))
    sim(gf.State([[0.5, 0.5], [0.505, 0.5]]))  # touching is allowed


def test_non_numeric_parameter_names_the_field():
    with pytest.raises(TypeError, match=r"ConstantRestitution\.alpha must be a real number, got 'high'"):
        gf.ConstantRestitution(alpha="high")


def test_bad_run_counts_and_times():
    with pytest.raises(ValueError, match=r"max_events = -1 is out of range: allowed integer max_events ≥ 1"):
        sim().run(max_events=-1)
    with pytest.raises(ValueError, match=r"time = nan is out of range"):
        sim(time=math.nan)


def test_more_spheres_than_the_compiled_tables_index_is_refused(monkeypatch):
    """Rows and partners are int32 in the compiled scheduler: a larger system is refused by name, not wrapped."""
    from granframe.engine import compiled

    monkeypatch.setattr(compiled, "MAX_SPHERES", 10)
    with pytest.raises(ValueError, match=r"particles: n = 16 is out of range .* allowed n ≤ 10"):
        sim = gf.Simulation(gf.lattice_state(16, seed=1), gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(),
                            gf.Walls((0.25, 0.25)))
        sim.run(max_events=1)
