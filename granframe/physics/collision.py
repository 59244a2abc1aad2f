"""Collision rules: constant and velocity-dependent restitution (the paper's Appendix rule).

Both map pre- to post-collision velocities and horizontal spins with the projected impulse of
:mod:`granframe.physics.impulse`; they differ only in how α (normal) and β (tangential
restitution) are chosen for each collision. Both resolve sustained contacts (``t_contact``) alike:
a pressed or multi-body pair contact becomes a rigid doublet, which the event loop extends to its
contact cluster (:func:`~granframe.physics.impulse.sustained_contact`), and a sphere pressed against
a wall stops there or, with ``sustained_wall = "slide"``, keeps its motion along it
(:func:`~granframe.physics.impulse.sustained_wall`).
"""

import math

import attrs

from ..core.constants import G_STANDARD
from ..core.kernel import kernel

from ..core.layout import INERTIA, MASS, RADIUS
from ..core.validation import in_range, one_of, positive
from .base import CollisionRule, parameter, setting
from .impulse import (
    coulomb_capped_beta,
    pair_contact_velocity,
    pair_impulse,
    sustained_contact,
    sustained_wall,
    wall_contact_velocity,
    wall_impulse,
)

#: the doc string of every rule's ``t_contact``
T_CONTACT_DOC = ("sustained contacts: a pair pressed so that its next bounce would come sooner than this, or "
                 "colliding again within it, moves on as one with its contact cluster; a pressed sphere stops at "
                 "(or slides along) a wall (0 disables)")
#: the doc string of every rule's ``sustained_wall``
SUSTAINED_WALL_DOC = ("a sphere in sustained contact with a wall: 'stop' joins the wall (v = ω = 0); 'slide' keeps "
                      "its motion along it (the wall takes v·n and the spin ω·(ẑ × n) that rolls it into the wall)")


def _sustained_wall_field():
    return setting("stop", doc=SUSTAINED_WALL_DOC, units="—", validator=one_of("stop", "slide"))


@kernel
def constant_pair(P, i, j, nx, ny, t, tlast, params):
    vn, vt, vz = pair_contact_velocity(P, i, j, nx, ny)
    alpha = params[CONSTANT.alpha]
    if not sustained_contact(P, i, j, nx, ny, -alpha * vn, params[CONSTANT.t_contact], t, tlast):
        pair_impulse(P, i, j, nx, ny, alpha, params[CONSTANT.beta])


@kernel
def constant_wall(P, i, nx, ny, t, tlast, params):
    vn, vt, vz = wall_contact_velocity(P, i, nx, ny)
    alpha = params[CONSTANT.alpha]
    if not sustained_wall(P, i, nx, ny, -alpha * vn, params[CONSTANT.t_contact], params[CONSTANT.wall_slide] != 0.0):
        wall_impulse(P, i, nx, ny, alpha, params[CONSTANT.beta])


@attrs.define(frozen=True)
class ConstantRestitution(CollisionRule):
    """Constant normal restitution ``alpha`` ∈ [0, 1] and tangential restitution ``beta`` ∈ [−1, 1].

    ``beta = −1`` is a smooth collision (no tangential impulse), ``beta = +1`` perfectly rough.
    ``ConstantRestitution(1, -1)`` is elastic and conserves energy exactly.
    ``t_contact`` (s) — sustained contacts: a pair pressed together by the substrate so that its
    next bounce would come sooner than this, or whose spheres both collided less than this ago
    (pressed, or in a dissipative collision: a multi-body contact), moves on as one body together
    with the touching spheres that approach it, are pressed against it or already move as one with
    it (its contact cluster; see :func:`granframe.physics.impulse.sustained_contact` and
    :mod:`granframe.engine.loop`); a sphere pressed so against a wall stops there. 0 disables it;
    the engine then ends a pressed cascade only where its next bounce would come within the
    simulation's ``collapse_dt`` (its time resolution; the pair moves on as one, a sphere at a wall
    loses its normal motion), and a multi-body cascade in free flight ends in an
    :class:`~granframe.core.errors.InelasticCollapseError`.
    ``sustained_wall`` — what a sustained wall contact does where this rule acts at walls:
    ``"stop"`` (default) joins the wall (v = ω = 0), ``"slide"`` keeps the motion along it (the wall
    takes v·n and the spin about ẑ × n; :func:`granframe.physics.impulse.sustained_wall`).
    """

    alpha: float = parameter(1.0, units="1", doc="normal restitution α (1 elastic)", validator=in_range(0.0, 1.0))
    beta: float = parameter(-1.0, units="1", doc="tangential restitution β (−1 smooth, +1 perfectly rough)",
                            validator=in_range(-1.0, 1.0))
    t_contact: float = parameter(1e-5, units="s", doc=T_CONTACT_DOC, validator=in_range(0.0, 1.0))
    sustained_wall: str = _sustained_wall_field()
    derived = {"wall_slide": 1}

    def derive(self):
        return {"wall_slide": float(self.sustained_wall == "slide")}

    def kernels(self):
        return {"pair": constant_pair, "wall": constant_wall}

    @property
    def conserves_energy(self) -> bool:
        return self.alpha == 1.0 and self.beta == -1.0


CONSTANT = ConstantRestitution.index()


@kernel
def bizon_restitution(vn_abs, e0, v0):
    """e(v_n) = 1 − (1 − e0)(v_n/v0)^(3/4) below v0, e0 above (Bizon et al., PRL 80, 57 (1998))."""
    if vn_abs >= v0:
        return e0
    return 1.0 - (1.0 - e0) * (vn_abs / v0) ** 0.75


@kernel
def velocity_dependent_pair(P, i, j, nx, ny, t, tlast, params):
    vn, vt, vz = pair_contact_velocity(P, i, j, nx, ny)
    e = bizon_restitution(abs(vn), params[VELOCITY_DEPENDENT.e0], params[VELOCITY_DEPENDENT.v0])
    if sustained_contact(P, i, j, nx, ny, -e * vn, params[VELOCITY_DEPENDENT.t_contact], t, tlast):
        return
    inv_mu = 1.0 / P[i, MASS] + 1.0 / P[j, MASS]
    k = inv_mu + P[i, RADIUS] ** 2 / P[i, INERTIA] + P[j, RADIUS] ** 2 / P[j, INERTIA]
    b = coulomb_capped_beta(params[VELOCITY_DEPENDENT.beta0], params[VELOCITY_DEPENDENT.mu], e, vn, vt, vz,
                            k / inv_mu)
    pair_impulse(P, i, j, nx, ny, e, b)


@kernel
def velocity_dependent_wall(P, i, nx, ny, t, tlast, params):
    vn, vt, vz = wall_contact_velocity(P, i, nx, ny)
    e = bizon_restitution(abs(vn), params[VELOCITY_DEPENDENT.e0], params[VELOCITY_DEPENDENT.v0])
    if sustained_wall(P, i, nx, ny, -e * vn, params[VELOCITY_DEPENDENT.t_contact],
                      params[VELOCITY_DEPENDENT.wall_slide] != 0.0):
        return
    k = 1.0 + P[i, MASS] * P[i, RADIUS] ** 2 / P[i, INERTIA]
    b = coulomb_capped_beta(params[VELOCITY_DEPENDENT.beta0], params[VELOCITY_DEPENDENT.mu], e, vn, vt, vz, k)
    wall_impulse(P, i, nx, ny, e, b)


@attrs.define(frozen=True)
class VelocityDependentRestitution(CollisionRule):
    """Restitution that becomes elastic as the normal impact speed goes to zero.

    Normal: ``α(v_n) = 1 − (1 − e0)(|v_n|/v0)^(3/4)`` for ``|v_n| < v0`` and ``e0`` above
    (Bizon, Shattuck, Swift, McCormick, Swinney, PRL 80, 57 (1998)), with ``v0 = sqrt(g d)``
    by default. Tangential: Walton's Coulomb-capped rule ``β = min(β0, −1 + μ(1+α)(1+1/q)|v_n|/|v_c,t|)``
    (for equal solid spheres; the general-mass form is used), so that the tangential impulse never
    exceeds μ times the normal one.

    Defaults (the paper gives no numbers): ``e0 = 0.9`` and ``beta0 = −0.85``, the paper's constant
    interparticle values α_p = 0.9, β_p = −0.85, which this rule reaches at impact speeds ≥ v0;
    ``v0 = sqrt(g d) = 0.2215 m/s`` for d = 5 mm, as in Bizon et al.; ``mu = 0.1``, a typical
    steel–steel sliding friction coefficient at impact (Bizon et al. used 0.5 with e0 = 0.7,
    β0 = 0.35 for lead/brass spheres, listed here for comparison only). ``t_contact`` (s) as in
    :class:`ConstantRestitution` (default 1e-5 s, the contact time of steel spheres the paper cites),
    and so is ``sustained_wall``.
    """

    e0: float = parameter(0.9, units="1", doc="normal restitution at impact speeds ≥ v0", validator=in_range(0.0, 1.0))
    v0: float = parameter(math.sqrt(G_STANDARD * 0.005), units="m/s",
                          doc="normal impact speed above which the restitution is e0", validator=positive)
    beta0: float = parameter(-0.85, units="1", doc="tangential restitution below Walton's Coulomb cap",
                             validator=in_range(-1.0, 1.0))
    mu: float = parameter(0.1, units="1", doc="sphere–sphere friction coefficient of Walton's cap",
                          validator=in_range(0.0, math.inf, hi_open=True))
    t_contact: float = parameter(1e-5, units="s", doc=T_CONTACT_DOC, validator=in_range(0.0, 1.0))
    sustained_wall: str = _sustained_wall_field()
    derived = {"wall_slide": 1}

    def derive(self):
        return {"wall_slide": float(self.sustained_wall == "slide")}

    def kernels(self):
        return {"pair": velocity_dependent_pair, "wall": velocity_dependent_wall}

    @property
    def conserves_energy(self) -> bool:
        return self.e0 == 1.0 and self.beta0 == -1.0


VELOCITY_DEPENDENT = VelocityDependentRestitution.index()
