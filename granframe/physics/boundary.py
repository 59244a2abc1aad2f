"""Boundaries: a rectangular box with walls, or a periodic box.

The box is ``[0, Lx] × [0, Ly]`` (m). Wall normals point from the contact point into the box,
towards the sphere's centre, as the collision rules expect.
"""

import math

import attrs
import numpy as np
from ..core.kernel import kernel

from ..core.roots import first_contact
from ..core.layout import APPROACH_FLOOR, AX, AY, RADIUS, TLOC, VX, VY, X, Y
from ..core.validation import in_range, to_optional_float
from .base import Boundary, CollisionRule, setting
from .collision import ConstantRestitution

INF = math.inf


def _size(value):
    try:
        lx, ly = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"size must be a pair (Lx, Ly) in m, got {value!r}") from None
    return (lx, ly)


def _check_size(inst, attribute, value):
    for name, v in zip(("Lx", "Ly"), value):
        if not (v > 0.0 and math.isfinite(v)):
            raise ValueError(f"{type(inst).__name__}.size: {name} = {v!r} is out of range: "
                             f"allowed 0 < {name} < inf (m)")


#: largest box side, in contact distances of the largest spheres: float64 positions then resolve
#: ~1e-11 of a contact distance, below the event loop's overlap budget (1e-10)
MAX_CONTACT_DISTANCES = 1e5


def _check_resolvable(owner, size, radius):
    """Refuse a box so large that float64 positions in it cannot resolve a contact (``size`` in m)."""
    sigma = 2.0 * float(np.max(radius))
    limit = MAX_CONTACT_DISTANCES * sigma
    for name, side in zip(("Lx", "Ly"), size):
        if side > limit:
            raise ValueError(f"{type(owner).__name__}.size: {name} = {side!r} m is out of range: at most {limit:.6g} m "
                             f"({MAX_CONTACT_DISTANCES:g} contact distances of spheres of diameter {sigma:g} m), so "
                             "that float64 positions resolve a contact")


def _check_inside_rectangle(positions, radius, size, periodic):
    lx, ly = size
    x = positions[:, 0]
    y = positions[:, 1]
    if periodic:
        bad = (x < 0) | (x >= lx) | (y < 0) | (y >= ly)
        what = "outside the periodic box [0, Lx) × [0, Ly)"
    else:
        tol = 1e-12 * max(lx, ly)
        bad = (x < radius - tol) | (x > lx - radius + tol) | (y < radius - tol) | (y > ly - radius + tol)
        what = "not inside the walls (centre closer than one radius to a wall)"
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"positions[{k}] = {positions[k].tolist()} is {what}; box size = {size} m")


# ----------------------------------------------------------------------------- walls


@kernel
def box_wall_time(P, i, t_from, t_to, params):
    lx = params[BOX.lx]
    ly = params[BOX.ly]
    t0 = P[i, TLOC]
    lo = t_from - t0
    hi = t_to - t0
    a = P[i, RADIUS]
    x = P[i, X]
    y = P[i, Y]
    vx = P[i, VX]
    vy = P[i, VY]
    hax = 0.5 * P[i, AX]
    hay = 0.5 * P[i, AY]
    # components at round-off level of the speed (acceleration) are none: a sphere moving along a
    # wall must not hit it endlessly over the last bits of its normal velocity
    floor2 = 1e-24 * (vx * vx + vy * vy)
    if floor2 < APPROACH_FLOOR * APPROACH_FLOOR:
        floor2 = APPROACH_FLOOR * APPROACH_FLOOR
    if vx * vx <= floor2:
        vx = 0.0
    if vy * vy <= floor2:
        vy = 0.0
    a2 = hax * hax + hay * hay
    if hax * hax <= 1e-24 * a2:
        hax = 0.0
    if hay * hay <= 1e-24 * a2:
        hay = 0.0
    best = INF
    wall = -1
    if vx != 0.0 or hax != 0.0:
        s = first_contact(x - a, vx, hax, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            wall = 0
        s = first_contact(lx - a - x, -vx, -hax, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            wall = 1
    if vy != 0.0 or hay != 0.0:
        s = first_contact(y - a, vy, hay, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            wall = 2
        s = first_contact(ly - a - y, -vy, -hay, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            wall = 3
    return t0 + best, wall


@kernel
def box_wall_normal(P, i, wall, params):
    if wall == 0:
        return 1.0, 0.0
    if wall == 1:
        return -1.0, 0.0
    if wall == 2:
        return 0.0, 1.0
    return 0.0, -1.0


@kernel(inline=True)
def identity_image(dx, dy, params):
    return dx, dy


def wall_rule_from(owner, alpha, beta, rule):
    """The wall rule of a boundary given ``alpha``/``beta`` (None: not given) and/or ``rule``.

    Without a rule it is ``ConstantRestitution(alpha, beta)`` (defaults 1, −1). With one, a given
    ``alpha`` or ``beta`` must be the rule's own: two different wall rules are refused, not ignored.
    """
    if rule is None:
        return ConstantRestitution(1.0 if alpha is None else alpha, -1.0 if beta is None else beta)
    for name, value in (("alpha", alpha), ("beta", beta)):
        if value is not None and getattr(rule, name, None) != value:
            raise ValueError(f"{type(owner).__name__}: {name} = {value!r} disagrees with rule = {rule!r}; alpha and "
                             "beta set the default wall rule ConstantRestitution(alpha, beta): give one or the other")
    return rule


class Rectangle(Boundary):
    """A box ``[0, Lx] × [0, Ly]`` (m); its kernels read the side lengths ``lx``, ``ly``."""

    derived = {"lx": 1, "ly": 1}

    def derive(self):
        return {"lx": self.size[0], "ly": self.size[1]}


@attrs.define(frozen=True)
class Walls(Rectangle):
    """Rectangular box ``[0, Lx] × [0, Ly]`` (m) closed by immovable walls.

    Wall collisions use ``rule`` (any :class:`~granframe.physics.base.CollisionRule`; its ``wall``
    kernel); without one, ``ConstantRestitution(alpha, beta)``. ``Walls(size, alpha=1, beta=-1)``
    are elastic, smooth walls. Given together, ``alpha``/``beta`` must be the rule's own (two
    different wall rules are refused). The paper uses α_w = α_p, β_w = β_p (constant).
    """

    size: tuple = setting(converter=_size, validator=_check_size, units="m", doc="box side lengths (Lx, Ly)")
    alpha: float = setting(None, converter=to_optional_float, validator=attrs.validators.optional(in_range(0.0, 1.0)),
                           units="1", doc="normal restitution α_w of the wall rule ConstantRestitution(alpha, beta)")
    beta: float = setting(None, converter=to_optional_float, validator=attrs.validators.optional(in_range(-1.0, 1.0)),
                          units="1", doc="tangential restitution β_w of the wall rule ConstantRestitution(alpha, beta)")
    rule: CollisionRule = setting(None,
                                  validator=attrs.validators.optional(attrs.validators.instance_of(CollisionRule)),
                                  doc="collision rule at the walls (default ConstantRestitution(alpha, beta))")
    periodic = False

    def __attrs_post_init__(self):
        object.__setattr__(self, "rule", wall_rule_from(self, self.alpha, self.beta, self.rule))
        for name in ("alpha", "beta"):
            if getattr(self, name) is None and hasattr(self.rule, name):
                object.__setattr__(self, name, getattr(self.rule, name))

    @property
    def wall_rule(self):
        return self.rule

    def kernels(self):
        return {"wall_time": box_wall_time, "wall_normal": box_wall_normal, "image": identity_image}

    @property
    def conserves_energy(self) -> bool:
        return self.wall_rule.conserves_energy

    def check_inside(self, positions, radius):
        _check_resolvable(self, self.size, radius)
        _check_inside_rectangle(positions, radius, self.size, False)


# ----------------------------------------------------------------------------- periodic


@kernel(inline=True)
def no_wall_time(P, i, t_from, t_to, params):
    return INF, -1


@kernel(inline=True)
def minimum_image(dx, dy, params):
    """The nearest image of a displacement between two spheres of the box (|dx| < 1.5 Lx, |dy| < 1.5 Ly)."""
    lx = params[BOX.lx]
    ly = params[BOX.ly]
    if dx > 0.5 * lx:
        dx -= lx
    elif dx < -0.5 * lx:
        dx += lx
    if dy > 0.5 * ly:
        dy -= ly
    elif dy < -0.5 * ly:
        dy += ly
    return dx, dy


@attrs.define(frozen=True)
class Periodic(Rectangle):
    """Periodic box ``[0, Lx) × [0, Ly)`` (m): no walls, minimum-image pair distances."""

    size: tuple = setting(converter=_size, validator=_check_size, units="m", doc="box side lengths (Lx, Ly)")
    periodic = True

    def kernels(self):
        return {"wall_time": no_wall_time, "wall_normal": box_wall_normal, "image": minimum_image}

    @property
    def conserves_energy(self) -> bool:
        return True

    def check_inside(self, positions, radius):
        _check_resolvable(self, self.size, radius)
        _check_inside_rectangle(positions, radius, self.size, True)
        sigma = 2.0 * float(np.max(radius))
        for name, side in zip(("Lx", "Ly"), self.size):
            if side < 3.0 * sigma:
                raise ValueError(f"Periodic.size: {name} = {side!r} m is out of range: a periodic box must be "
                                 f"at least 3 contact distances wide ({3.0 * sigma!r} m for spheres of diameter "
                                 f"{sigma!r} m)")


BOX = Rectangle.index()
