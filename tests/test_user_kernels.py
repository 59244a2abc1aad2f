"""User physics inside the compiled loop, with no change to granframe.

This module plays the part of a user's own package: it defines a collision rule and a substrate
model as attrs subclasses of the granframe strategies, each with its own ``@numba.njit`` kernels
written from the formulas (physics notes; SI units), a wrapper rule given as a
:class:`~granframe.physics.base.KernelSource`, and a rule with plain-Python kernels. Each is checked
against the equivalent built-in strategy.
"""

import math

import attrs
import numpy as np
import pytest
from numba import njit

import granframe as gf
from granframe.core import layout as L
from granframe.physics.impulse import pair_impulse
from granframe.physics.base import CollisionRule, SubstrateModel
from granframe.physics.kernel_source import KernelSource

from conftest import A, random_state

# ----------------------------------------------------------------------------- a user collision rule


@njit(cache=True)
def appendix_pair(P, i, j, nx, ny, t, tlast, params):
    """The notes' projected equal-sphere rule: v_i' = v_i − (1+α)/2 v_n − c₂/2 v_t,
    a ω_i' = a ω_i − c [a(ω_i + ω_j)·t̂] t̂, with c₂ = q(1+β)/(1+q), c = (1+β)/(2(1+q))."""
    alpha, beta = params[0], params[1]
    tx, ty = -ny, nx
    dvx = P[i, L.VX] - P[j, L.VX]
    dvy = P[i, L.VY] - P[j, L.VY]
    vn = dvx * nx + dvy * ny
    if vn >= 0.0:
        return
    vt = dvx * tx + dvy * ty
    q = P[i, L.INERTIA] / (P[i, L.MASS] * P[i, L.RADIUS] ** 2)
    c2 = q * (1.0 + beta) / (1.0 + q)
    c = (1.0 + beta) / (2.0 * (1.0 + q))
    a = P[i, L.RADIUS]
    spin = a * ((P[i, L.WX] + P[j, L.WX]) * tx + (P[i, L.WY] + P[j, L.WY]) * ty)
    kn = 0.5 * (1.0 + alpha) * vn
    kt = 0.5 * c2 * vt
    for k, sign in ((i, -1.0), (j, 1.0)):
        P[k, L.VX] += sign * (kn * nx + kt * tx)
        P[k, L.VY] += sign * (kn * ny + kt * ty)
        P[k, L.WX] -= c * spin * tx / a
        P[k, L.WY] -= c * spin * ty / a


@njit(cache=True)
def appendix_wall(P, i, nx, ny, t, tlast, params):
    """The notes' wall rule: v' = v − (1+α) v_n − c₂ v_t, a ω' = a ω − c₃ (a ω·t̂) t̂."""
    alpha, beta = params[0], params[1]
    tx, ty = -ny, nx
    vn = P[i, L.VX] * nx + P[i, L.VY] * ny
    if vn >= 0.0:
        return
    vt = P[i, L.VX] * tx + P[i, L.VY] * ty
    q = P[i, L.INERTIA] / (P[i, L.MASS] * P[i, L.RADIUS] ** 2)
    c2 = q * (1.0 + beta) / (1.0 + q)
    c3 = (1.0 + beta) / (1.0 + q)
    ws = P[i, L.WX] * tx + P[i, L.WY] * ty
    P[i, L.VX] -= (1.0 + alpha) * vn * nx + c2 * vt * tx
    P[i, L.VY] -= (1.0 + alpha) * vn * ny + c2 * vt * ty
    P[i, L.WX] -= c3 * ws * tx
    P[i, L.WY] -= c3 * ws * ty


@attrs.define(frozen=True)
class AppendixRule(CollisionRule):
    """A user's constant-restitution rule for equal spheres (no sustained-contact handling)."""

    alpha: float = 1.0
    beta: float = -1.0

    def kernels(self):
        return {"pair": appendix_pair, "wall": appendix_wall}

    def params(self):
        return np.array([self.alpha, self.beta])


# ----------------------------------------------------------------------------- a user substrate


@njit(cache=True)
def decel_begin(P, i, params):
    """Rolling resistance only: decelerate at params[0] (m/s²) along −v̂ until rest; a rolling sphere
    keeps rolling, a slipping one keeps its spin. Below params[1] (m/s) a sphere rests."""
    d = params[0]
    v = math.hypot(P[i, L.VX], P[i, L.VY])
    a = P[i, L.RADIUS]
    ux = P[i, L.VX] - a * P[i, L.WY]
    uy = P[i, L.VY] + a * P[i, L.WX]
    w = a * math.hypot(P[i, L.WX], P[i, L.WY])
    for c in (L.AX, L.AY, L.BX, L.BY, L.BZ):  # columns by name: the table's order is not part of the contract
        P[i, c] = 0.0
    if v <= params[1]:
        P[i, L.VX] = 0.0
        P[i, L.VY] = 0.0
        return L.REST, L.LEDGER_ROLLING, math.inf
    ex, ey = P[i, L.VX] / v, P[i, L.VY] / v
    P[i, L.AX] = -d * ex
    P[i, L.AY] = -d * ey
    if math.hypot(ux, uy) <= 1e-10 * (v + w):
        P[i, L.WX] = -P[i, L.VY] / a
        P[i, L.WY] = P[i, L.VX] / a
        P[i, L.BX] = d * ey / a
        P[i, L.BY] = -d * ex / a
        return L.ROLL, L.LEDGER_ROLLING, v / d
    return L.SLIP, L.LEDGER_ROLLING, v / d


@njit(cache=True)
def decel_end(P, i, phase, params):
    P[i, L.VX] = 0.0
    P[i, L.VY] = 0.0
    if phase == L.ROLL:
        P[i, L.WX] = 0.0
        P[i, L.WY] = 0.0


@attrs.define(frozen=True)
class ConstantDeceleration(SubstrateModel):
    """A user's rolling-resistance substrate: deceleration ``decel`` (m/s²)."""

    decel: float = 0.0025 * 9.80665
    v_rest: float = 1e-9

    def kernels(self):
        return {"begin": decel_begin, "end": decel_end}

    def params(self):
        return np.array([self.decel, self.v_rest])


# ----------------------------------------------------------------------------- a wrapper rule


@attrs.define(frozen=True)
class ElasticBelow(CollisionRule):
    """Elastic, smooth pair collisions below the normal speed ``threshold`` (m/s), else ``inner``."""

    threshold: float
    inner: CollisionRule

    def kernels(self):
        code = """
        @njit(cache=True)
        def {name}(P, i, j, nx, ny, t, tlast, params):
            vn = (P[i, 2] - P[j, 2]) * nx + (P[i, 3] - P[j, 3]) * ny
            if -vn < params[0]:
                {elastic}(P, i, j, nx, ny, 1.0, -1.0)
            else:
                {inner}(P, i, j, nx, ny, t, tlast, params[1:])
        """
        inner = self.inner.kernels()
        return {"pair": KernelSource(code, uses={"elastic": pair_impulse, "inner": inner["pair"]}),
                "wall": inner["wall"]}

    def params(self):
        return np.concatenate([[self.threshold], self.inner.params()])


# ----------------------------------------------------------------------------- plain Python


def python_pair(P, i, j, nx, ny, t, tlast, params):
    appendix_pair.py_func(P, i, j, nx, ny, t, tlast, params)


def python_wall(P, i, nx, ny, t, tlast, params):
    appendix_wall.py_func(P, i, nx, ny, t, tlast, params)


@attrs.define(frozen=True)
class PythonRule(AppendixRule):
    def kernels(self):
        return {"pair": python_pair, "wall": python_wall}


# ----------------------------------------------------------------------------- tests

SIZE = (0.05, 0.05)
KINDS = ("pair", "wall", "slip_end", "stop")


def start(n=16, seed=5, rolling=False):
    return random_state(n, SIZE, np.random.default_rng(seed), rolling=rolling)


def agree(a, b, times, atol=1e-10):
    for t in times:
        a.run(until=t)
        b.run(until=t)
        assert {k: a.event_counts[k] for k in KINDS} == {k: b.event_counts[k] for k in KINDS}, t
        np.testing.assert_allclose(a.state.positions, b.state.positions, rtol=0, atol=atol)
        np.testing.assert_allclose(a.state.velocities, b.state.velocities, rtol=0, atol=100 * atol)
        np.testing.assert_allclose(A * a.state.spins, A * b.state.spins, rtol=0, atol=100 * atol)
    return a.event_counts


def test_user_rule_and_substrate_run_in_the_compiled_loop():
    state = start()
    user = gf.Simulation(state, AppendixRule(0.9, -0.5), ConstantDeceleration(),
                         gf.Walls(SIZE, rule=AppendixRule(0.8, 0.2)))
    mod = user.scheduler.mod
    assert mod.collision_pair is appendix_pair and mod.wallrule_wall is appendix_wall
    assert mod.substrate_begin is decel_begin and mod.substrate_end is decel_end
    builtin = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.5, t_contact=0.0), gf.RollingFriction(mu_r=0.0025),
                            gf.Walls(SIZE, rule=gf.ConstantRestitution(0.8, 0.2, t_contact=0.0)))
    counts = agree(user, builtin, np.linspace(0.02, 0.3, 6))
    assert counts["pair"] > 10 and counts["wall"] > 0
    assert abs(user.ledger["balance"]) <= 1e-12 * user.ledger["initial"]


def test_kernel_source_wrapper_in_both_schedulers():
    state = start(seed=6)
    inner = gf.ConstantRestitution(0.5, 0.3, t_contact=0.0)
    box = gf.Periodic(SIZE)
    none = gf.NoSubstrate()
    # threshold 0: the wrapper always defers to the inner rule, bit for bit
    wrapped = gf.Simulation(state, ElasticBelow(0.0, inner), none, box)
    plain = gf.Simulation(state, inner, none, box)
    wrapped.run(until=0.2)
    plain.run(until=0.2)
    np.testing.assert_array_equal(wrapped.state.table, plain.state.table)
    assert wrapped.event_counts["pair"] > 10
    # threshold inf: every collision is elastic, whatever the inner rule
    for scheduler in ("compiled", "reference"):
        sim = gf.Simulation(state, ElasticBelow(math.inf, inner), none, box, scheduler=scheduler)
        sim.run(until=0.2)
        assert sim.event_counts["pair"] > 10
        assert sim.state.kinetic_energy() == pytest.approx(state.kinetic_energy(), rel=1e-12)
    # a threshold in between: compiled and reference agree
    pair = [gf.Simulation(state, ElasticBelow(0.15, inner), none, box, scheduler=s) for s in ("compiled", "reference")]
    agree(*pair, np.linspace(0.02, 0.2, 4))
    assert pair[0].ledger["pair_collisions"] > 0


def test_plain_python_kernels_run_in_the_reference_scheduler_only():
    state = start(n=10, seed=7)
    box = gf.Walls(SIZE, rule=PythonRule(1.0, -1.0))
    with pytest.raises(TypeError, match=r"not a numba\.njit function.*scheduler='reference'"):
        gf.Simulation(state, PythonRule(0.9, -0.5), gf.NoSubstrate(), box)
    py = gf.Simulation(state, PythonRule(0.9, -0.5), gf.NoSubstrate(), box, scheduler="reference")
    ref = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.5, t_contact=0.0), gf.NoSubstrate(),
                        gf.Walls(SIZE, rule=gf.ConstantRestitution(1.0, -1.0, t_contact=0.0)), scheduler="reference")
    counts = agree(py, ref, np.linspace(0.02, 0.15, 3))
    assert counts["pair"] > 3 and counts["wall"] > 0


def test_kernel_defined_in_a_closure_runs_compiled():
    """Kernels that cannot be imported again (a notebook, a closure) still run in the compiled loop."""
    alpha, beta = 0.7, 0.1

    @njit
    def closure_pair(P, i, j, nx, ny, t, tlast, params):
        pair_impulse(P, i, j, nx, ny, alpha, beta)

    @attrs.define(frozen=True)
    class ClosureRule(CollisionRule):
        def kernels(self):
            return {"pair": closure_pair, "wall": gf.ConstantRestitution().kernels()["wall"]}

        def params(self):
            return np.zeros(1)

    state = start(seed=8)
    sim = gf.Simulation(state, ClosureRule(), gf.NoSubstrate(), gf.Periodic(SIZE))
    builtin = gf.Simulation(state, gf.ConstantRestitution(alpha, beta, t_contact=0.0), gf.NoSubstrate(),
                            gf.Periodic(SIZE))
    sim.run(until=0.2)
    builtin.run(until=0.2)
    np.testing.assert_array_equal(sim.state.table, builtin.state.table)
    assert sim.event_counts == builtin.event_counts and sim.event_counts["pair"] > 10
