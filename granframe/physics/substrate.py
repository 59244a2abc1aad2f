"""Substrate models: the motion of a sphere between collisions.

Slip velocity of the contact point: ``u = v − a ω × ẑ`` (in-plane). Every model below moves a
sphere along segments of constant linear acceleration ``A`` and angular acceleration ``B``, so
trajectories are piecewise quadratic in time and the event loop finds contacts exactly.

* :class:`NoSubstrate` — free flight: no force, no torque; spheres never stop.
* :class:`RollingFriction` — rolling resistance only. Every moving sphere decelerates at the
  rolling rate opposite to its velocity until it stops. A rolling sphere keeps rolling
  (``a ω = ẑ × v`` throughout); a slipping sphere keeps its spin (there is no kinetic friction
  to change it) and is left spinning in place when it stops.
* :class:`RollingKineticFriction` — the paper's model. A slipping sphere feels only kinetic
  friction ``F = −μ_k m g û``: ``dv/dt = −μ_k g û``, ``dω/dt = (a μ_k m g / I) ẑ × û``; û stays
  fixed and |u| falls at ``μ_k g (1 + m a²/I)`` (7/2 μ_k g for a solid sphere), so the slip lasts
  ``|u0| / (μ_k g (1 + m a²/I))`` and ends in rolling. A rolling sphere decelerates at the rolling
  rate until rest. Rolling friction is not applied during a slip (the paper's description).

Rolling rate: ``rolling_law = "deceleration"`` (default) gives a deceleration ``μ_r g`` (μ_r
defined from the measured deceleration); ``"force"`` gives ``μ_r g / (1 + I/(m a²))`` (= 5/7 μ_r g
for a solid sphere), the convention where μ_r is a resisting force at the centre (or the
equivalent torque coefficient).

A sphere slower than ``v_rest`` (default 1e-9 m/s, both |v| and a|ω|) is at rest.
A sphere counts as rolling when ``|u| ≤ 1e-10 (|v| + a|ω|)``; it is then snapped exactly onto
``a ω = ẑ × v`` (the energy change, at round-off level, is booked to the friction channel).
"""

import math

import attrs
import numpy as np
from ..core.kernel import kernel

from ..core.layout import (
    AX,
    AY,
    BX,
    BY,
    BZ,
    INERTIA,
    LEDGER_KINETIC,
    LEDGER_ROLLING,
    MASS,
    RADIUS,
    REST,
    ROLL,
    SLIP,
    VX,
    VY,
    WX,
    WY,
)
from .base import SubstrateModel
from ..core.validation import to_float, non_negative, one_of, positive
from .collision import G_STANDARD

INF = math.inf
ROLL_TOLERANCE = 1e-10


@kernel
def _set_acc(P, i, ax, ay, bx, by):
    P[i, AX] = ax
    P[i, AY] = ay
    P[i, BX] = bx
    P[i, BY] = by
    P[i, BZ] = 0.0


@kernel
def slip_velocity(P, i):
    """(u_x, u_y, |u|, |v|, a|ω|) of row i; u = v − a ω × ẑ = (v_x − a ω_y, v_y + a ω_x)."""
    a = P[i, RADIUS]
    ux = P[i, VX] - a * P[i, WY]
    uy = P[i, VY] + a * P[i, WX]
    u = math.sqrt(ux * ux + uy * uy)
    v = math.sqrt(P[i, VX] ** 2 + P[i, VY] ** 2)
    w = a * math.sqrt(P[i, WX] ** 2 + P[i, WY] ** 2)
    return ux, uy, u, v, w


@kernel
def snap_to_rolling(P, i):
    """Set the spin so that the sphere rolls exactly: a ω = ẑ × v, i.e. ω = (−v_y, v_x)/a."""
    a = P[i, RADIUS]
    P[i, WX] = -P[i, VY] / a
    P[i, WY] = P[i, VX] / a


@kernel
def stop(P, i, keep_spin):
    P[i, VX] = 0.0
    P[i, VY] = 0.0
    if not keep_spin:
        P[i, WX] = 0.0
        P[i, WY] = 0.0


@kernel
def rolling_segment(P, i, v, decel):
    """Start a rolling segment (a ω = ẑ × v held) decelerating at ``decel`` m/s²; returns its duration."""
    snap_to_rolling(P, i)
    ex = P[i, VX] / v
    ey = P[i, VY] / v
    a = P[i, RADIUS]
    # a dω/dt = ẑ × dv/dt, dv/dt = −decel ê
    _set_acc(P, i, -decel * ex, -decel * ey, decel * ey / a, -decel * ex / a)
    return v / decel


# ----------------------------------------------------------------------------- no substrate


@kernel
def free_begin(P, i, params):
    _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
    ux, uy, u, v, w = slip_velocity(P, i)
    if v == 0.0:
        return REST, LEDGER_ROLLING, INF
    if u <= ROLL_TOLERANCE * (v + w):
        return ROLL, LEDGER_ROLLING, INF
    return SLIP, LEDGER_KINETIC, INF


@kernel
def free_end(P, i, phase, params):
    pass


@attrs.define(frozen=True)
class NoSubstrate(SubstrateModel):
    """No substrate forces: spheres fly freely between collisions (phases are only labels)."""

    def kernels(self):
        return {"begin": free_begin, "end": free_end}

    def params(self):
        return np.zeros(1)


# ----------------------------------------------------------------------------- rolling only


@kernel
def rolling_begin(P, i, params):
    decel = params[0]
    ux, uy, u, v, w = slip_velocity(P, i)
    if v <= params[1]:
        stop(P, i, True)
        _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
        return REST, LEDGER_ROLLING, INF
    if decel == 0.0:
        _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
        return (ROLL if u <= ROLL_TOLERANCE * (v + w) else SLIP), LEDGER_ROLLING, INF
    if u <= ROLL_TOLERANCE * (v + w):
        return ROLL, LEDGER_ROLLING, rolling_segment(P, i, v, decel)
    # slipping without kinetic friction: decelerate along −v̂, spin untouched
    _set_acc(P, i, -decel * P[i, VX] / v, -decel * P[i, VY] / v, 0.0, 0.0)
    return SLIP, LEDGER_ROLLING, v / decel


@kernel
def rolling_end(P, i, phase, params):
    stop(P, i, phase == SLIP)


# ----------------------------------------------------------------------------- rolling + kinetic


@kernel
def rolling_kinetic_begin(P, i, params):
    decel = params[0]
    fk = params[1]  # μ_k g, m/s²
    ux, uy, u, v, w = slip_velocity(P, i)
    if v <= params[2] and w <= params[2]:
        stop(P, i, False)
        _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
        return REST, LEDGER_ROLLING, INF
    if u <= ROLL_TOLERANCE * (v + w) or fk == 0.0:
        if v == 0.0:
            stop(P, i, False)
            _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
            return REST, LEDGER_ROLLING, INF
        if decel == 0.0:
            snap_to_rolling(P, i)
            _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
            return ROLL, LEDGER_ROLLING, INF
        return ROLL, LEDGER_ROLLING, rolling_segment(P, i, v, decel)
    ex = ux / u
    ey = uy / u
    a = P[i, RADIUS]
    k = a * P[i, MASS] / P[i, INERTIA]  # dω/dt = k μ_k g ẑ × û
    _set_acc(P, i, -fk * ex, -fk * ey, -k * fk * ey, k * fk * ex)
    return SLIP, LEDGER_KINETIC, u / (fk * (1.0 + a * k))


@kernel
def rolling_kinetic_end(P, i, phase, params):
    if phase == SLIP:
        snap_to_rolling(P, i)
    else:
        stop(P, i, False)


def _rolling_deceleration(mu_r, g, law):
    return mu_r * g if law == "deceleration" else mu_r * g / (1.0 + 0.4)


@attrs.define(frozen=True)
class RollingFriction(SubstrateModel):
    """Rolling resistance only (no kinetic friction); see the module docstring.

    ``mu_r`` — rolling friction coefficient (dimensionless); ``g`` — gravity, m/s²;
    ``rolling_law`` — ``"deceleration"`` (rate μ_r g) or ``"force"`` (rate μ_r g /(1 + I/(m a²)),
    evaluated for solid spheres, q = 2/5); ``v_rest`` — a sphere slower than this (m/s) is at rest.
    """

    mu_r: float = attrs.field(default=0.0025, converter=to_float, validator=non_negative)
    g: float = attrs.field(default=G_STANDARD, converter=to_float, validator=positive)
    rolling_law: str = attrs.field(default="deceleration", validator=one_of("deceleration", "force"))
    v_rest: float = attrs.field(default=1e-9, converter=to_float, validator=non_negative)

    @property
    def rolling_deceleration(self) -> float:
        """Deceleration of a rolling sphere, m/s²."""
        return _rolling_deceleration(self.mu_r, self.g, self.rolling_law)

    def kernels(self):
        return {"begin": rolling_begin, "end": rolling_end}

    def params(self):
        return np.array([self.rolling_deceleration, self.v_rest])


@attrs.define(frozen=True)
class RollingKineticFriction(SubstrateModel):
    """The paper's substrate: kinetic friction while slipping, rolling friction while rolling.

    ``mu_r`` — rolling friction coefficient; ``mu_k`` — kinetic (sliding) friction coefficient;
    ``g`` — gravity, m/s²; ``rolling_law`` as in :class:`RollingFriction`; ``v_rest`` (m/s) — a
    sphere whose speed and a|ω| are both below it is at rest (default 1e-9 m/s: it would need
    5·10⁶ s to move one diameter; this ends the otherwise endless halving of a sustained-contact
    doublet pressed against a wall). Paper values:
    μ_r = 0.0025, μ_k = 0.232 (steel on aluminium, Painter & Behringer).
    """

    mu_r: float = attrs.field(default=0.0025, converter=to_float, validator=non_negative)
    mu_k: float = attrs.field(default=0.232, converter=to_float, validator=non_negative)
    g: float = attrs.field(default=G_STANDARD, converter=to_float, validator=positive)
    rolling_law: str = attrs.field(default="deceleration", validator=one_of("deceleration", "force"))
    v_rest: float = attrs.field(default=1e-9, converter=to_float, validator=non_negative)

    @property
    def rolling_deceleration(self) -> float:
        """Deceleration of a rolling sphere, m/s²."""
        return _rolling_deceleration(self.mu_r, self.g, self.rolling_law)

    def kernels(self):
        return {"begin": rolling_kinetic_begin, "end": rolling_kinetic_end}

    def params(self):
        return np.array([self.rolling_deceleration, self.mu_k * self.g, self.v_rest])
