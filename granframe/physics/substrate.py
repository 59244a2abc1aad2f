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
from ..core.constants import G_STANDARD
from ..core.validation import non_negative, one_of, positive
from .base import SubstrateModel, parameter, setting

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

    @property
    def conserves_energy(self) -> bool:
        return True


# ----------------------------------------------------------------------------- rolling only


@kernel
def rolling_only_begin(P, i, decel, v_rest):
    """Segment under rolling resistance alone (deceleration ``decel``, m/s²): roll, slip or rest."""
    ux, uy, u, v, w = slip_velocity(P, i)
    if v <= v_rest:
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
def rolling_begin(P, i, params):
    return rolling_only_begin(P, i, params[ROLLING.rolling_deceleration], params[ROLLING.v_rest])


@kernel
def rolling_end(P, i, phase, params):
    stop(P, i, phase == SLIP)


# ----------------------------------------------------------------------------- rolling + kinetic


@kernel
def rolling_kinetic_begin(P, i, params):
    decel = params[ROLLING_KINETIC.rolling_deceleration]
    fk = params[ROLLING_KINETIC.kinetic_deceleration]  # μ_k g, m/s²
    v_rest = params[ROLLING_KINETIC.v_rest]
    if fk == 0.0:
        # no kinetic friction: a slip persists, exactly as under rolling friction alone
        return rolling_only_begin(P, i, decel, v_rest)
    ux, uy, u, v, w = slip_velocity(P, i)
    if v <= v_rest and w <= v_rest:
        stop(P, i, False)
        _set_acc(P, i, 0.0, 0.0, 0.0, 0.0)
        return REST, LEDGER_ROLLING, INF
    if u <= ROLL_TOLERANCE * (v + w):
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
    if params[ROLLING_KINETIC.kinetic_deceleration] == 0.0:
        stop(P, i, phase == SLIP)  # the end of a slip under rolling friction alone (rolling_end)
    elif phase == SLIP:
        snap_to_rolling(P, i)
    else:
        stop(P, i, False)


def _rolling_deceleration(mu_r, g, law):
    return mu_r * g if law == "deceleration" else mu_r * g / (1.0 + 0.4)


MU_R_DOC = "rolling friction coefficient: a rolling sphere decelerates at μ_r g (rolling_law 'deceleration')"
ROLLING_LAW_DOC = ("'deceleration': a rolling sphere decelerates at μ_r g; 'force': at μ_r g /(1 + I/(m a²)) "
                   "(5/7 μ_r g for solid spheres)")
V_REST_DOC = "a sphere slower than this (|v| and a|ω|) is at rest"


@attrs.define(frozen=True)
class RollingFriction(SubstrateModel):
    """Rolling resistance only (no kinetic friction); see the module docstring.

    ``mu_r`` — rolling friction coefficient (dimensionless); ``g`` — gravity, m/s²;
    ``rolling_law`` — ``"deceleration"`` (rate μ_r g) or ``"force"`` (rate μ_r g /(1 + I/(m a²)),
    evaluated for solid spheres, q = 2/5); ``v_rest`` — a sphere slower than this (m/s) is at rest.
    """

    mu_r: float = parameter(0.0025, units="1", doc=MU_R_DOC, validator=non_negative)
    g: float = parameter(G_STANDARD, units="m/s²", doc="gravitational acceleration", validator=positive)
    rolling_law: str = setting("deceleration", doc=ROLLING_LAW_DOC, units="—",
                               validator=one_of("deceleration", "force"))
    v_rest: float = parameter(1e-9, units="m/s", doc=V_REST_DOC, validator=non_negative)
    derived = {"rolling_deceleration": 1}

    @property
    def rolling_deceleration(self) -> float:
        """Deceleration of a rolling sphere, m/s²."""
        return _rolling_deceleration(self.mu_r, self.g, self.rolling_law)

    def derive(self):
        return {"rolling_deceleration": self.rolling_deceleration}

    def kernels(self):
        return {"begin": rolling_begin, "end": rolling_end}

    @property
    def conserves_energy(self) -> bool:
        return self.mu_r == 0.0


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

    mu_r: float = parameter(0.0025, units="1", doc=MU_R_DOC, validator=non_negative)
    mu_k: float = parameter(0.232, units="1", doc="kinetic (sliding) friction coefficient of the substrate",
                            validator=non_negative)
    g: float = parameter(G_STANDARD, units="m/s²", doc="gravitational acceleration", validator=positive)
    rolling_law: str = setting("deceleration", doc=ROLLING_LAW_DOC, units="—",
                               validator=one_of("deceleration", "force"))
    v_rest: float = parameter(1e-9, units="m/s", doc=V_REST_DOC, validator=non_negative)
    derived = {"rolling_deceleration": 1, "kinetic_deceleration": 1}

    @property
    def rolling_deceleration(self) -> float:
        """Deceleration of a rolling sphere, m/s²."""
        return _rolling_deceleration(self.mu_r, self.g, self.rolling_law)

    def derive(self):
        return {"rolling_deceleration": self.rolling_deceleration, "kinetic_deceleration": self.mu_k * self.g}

    def kernels(self):
        return {"begin": rolling_kinetic_begin, "end": rolling_kinetic_end}

    @property
    def conserves_energy(self) -> bool:
        return self.mu_r == 0.0 and self.mu_k == 0.0


ROLLING = RollingFriction.index()
ROLLING_KINETIC = RollingKineticFriction.index()
