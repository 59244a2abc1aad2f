"""A round dish for granframe: a circular wall of radius R around a centre c (SI units, m).

A sphere of radius a moving on a segment of constant acceleration A from its local time,
``r(s) = r0 + v s + A s²/2``, touches the dish wall when ``|r(s) − c| = R − a``. The gap
function ``g(s) = (R − a)² − |r(s) − c|²`` (positive inside, zero at contact) is the quartic

    g(s) = ρ² − d·d − 2 d·v s − (v·v + 2 d·h) s² − 2 v·h s³ − h·h s⁴,    d = r0 − c, h = A/2, ρ = R − a,

and the wall time is its earliest *approach* root, found by :func:`granframe.core.roots.first_contact`
(robust for degree ≤ 4: a sphere that touches or slightly overlaps the wall through round-off
collides at once if it moves outward and never if it moves inward). The wall normal at contact
points from the contact point to the sphere's centre: ``n = −(r − c)/|r − c|``.

The engine's cell grid covers :attr:`CircularDish.size`, the rectangle ``[0, c_x + R] × [0, c_y + R]``
(the bounding square ``[0, 2R]²`` for the default centre ``(R, R)``); the dish must lie in the
positive quadrant.

Grazing contacts. A sphere that rolls along the curved wall meets it again and again at ever
smaller angles: after each bounce, kinetic friction with the substrate removes most of the new
inward speed (a rolling sphere reflected by a smooth wall leaves it rolling inward at 3/7 of the
normal speed), the chord to the next contact shrinks with it, and the bounces pile up in finite
time — the curved-wall form of inelastic collapse. Rolling along a curved wall is continuous
contact, which piecewise-constant-acceleration motion cannot represent exactly. The dish
approximates it by a polygon: a wall contact whose impact angle (between the velocity and the
wall's tangent) is below ``graze_angle`` θ_g turns the sphere's whole in-plane state — velocity
*and* horizontal spin, by the same rotation about ẑ — so that it leaves the wall at the angle
θ_g/2 inward, keeping its speed, its rolling or slipping state and its energy. A rolling sphere
then runs along chords of angle θ_g (it comes back at θ_g/2, below the threshold, and is steered
again), never farther than (R − a)(1 − cos(θ_g/2)) from the wall (1.5e-6 m for R = 0.125 m,
θ_g = 0.01), at (R − a) θ_g/|v| between contacts, while the substrate slows it down as usual.
``graze_angle = 0`` disables this (and such runs end in InelasticCollapseError).
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from granframe.plugin import (
    AX,
    AY,
    RADIUS,
    TLOC,
    VX,
    VY,
    WX,
    WY,
    X,
    Y,
    Boundary,
    CollisionRule,
    KernelSource,
    State,
    first_contact,
    in_range,
    kernel,
    nested,
    parameter,
    positive,
    random_velocities,
    setting,
    to_optional_float,
    wall_contact_velocity,
    wall_rule_from,
)

__all__ = ["CircularDish", "dish_state"]

INF = math.inf
HORIZON = 1e12  #: s; stands in for an endless accelerating segment (as the engine does for pairs)


@kernel
def dish_wall_time(P, i, t_from, t_to, params):
    """Earliest time in [t_from, t_to] at which sphere i, approaching, touches the dish wall."""
    cx = params[DISH.cx]
    cy = params[DISH.cy]
    rho = params[DISH.radius] - P[i, RADIUS]
    t0 = P[i, TLOC]
    lo = t_from - t0
    hi = t_to - t0
    dx = P[i, X] - cx
    dy = P[i, Y] - cy
    vx = P[i, VX]
    vy = P[i, VY]
    hx = 0.5 * P[i, AX]
    hy = 0.5 * P[i, AY]
    if vx == 0.0 and vy == 0.0 and hx == 0.0 and hy == 0.0:
        return INF, -1
    c0 = rho * rho - (dx * dx + dy * dy)
    c1 = -2.0 * (dx * vx + dy * vy)
    c2 = -(vx * vx + vy * vy + 2.0 * (dx * hx + dy * hy))
    c3 = -2.0 * (vx * hx + vy * hy)
    c4 = -(hx * hx + hy * hy)
    if (c3 != 0.0 or c4 != 0.0) and hi == INF:
        hi = HORIZON
    s = first_contact(c0, c1, c2, c3, c4, lo, hi)
    if s == INF:
        return INF, -1
    return t0 + s, 0


@kernel
def dish_wall_normal(P, i, wall, params):
    """Unit normal at the contact, from the contact point towards the centre of sphere i."""
    dx = P[i, X] - params[DISH.cx]
    dy = P[i, Y] - params[DISH.cy]
    r = math.sqrt(dx * dx + dy * dy)
    return -dx / r, -dy / r


@kernel
def dish_image(dx, dy, params):
    return dx, dy


@kernel
def steer_along_wall(P, i, nx, ny, vt, sin_g, cos_g):
    """Rotate v and the horizontal ω of sphere i about ẑ so that v leaves the wall at the angle
    whose sine and cosine are ``sin_g``, ``cos_g`` (inward, onwards in the direction of ``vt``)."""
    vx = P[i, VX]
    vy = P[i, VY]
    speed = math.sqrt(vx * vx + vy * vy)
    tx = -ny
    ty = nx
    if vt < 0.0:
        tx = -tx
        ty = -ty
    wx = speed * (cos_g * tx + sin_g * nx)
    wy = speed * (cos_g * ty + sin_g * ny)
    # rotation taking v onto (wx, wy): cos φ = v·w/|v|², sin φ = (v × w)_z/|v|²
    c = (vx * wx + vy * wy) / (speed * speed)
    s = (vx * wy - vy * wx) / (speed * speed)
    P[i, VX] = wx
    P[i, VY] = wy
    ox = P[i, WX]
    oy = P[i, WY]
    P[i, WX] = c * ox - s * oy
    P[i, WY] = s * ox + c * oy


_WALL = '''
@kernel
def {name}(P, i, nx, ny, t, tlast, params):
    vn, vt, vz = {contact}(P, i, nx, ny)
    if abs(vn) < params[{par}.sin_graze] * math.sqrt(vn * vn + vt * vt):
        {steer}(P, i, nx, ny, vt, params[{par}.sin_leave], params[{par}.cos_leave])
    else:
        {inner}(P, i, nx, ny, t, tlast, params[{par}.rule:])
'''


_PLAIN_WALL = '''
@kernel
def {name}(P, i, nx, ny, t, tlast, params):
    {inner}(P, i, nx, ny, t, tlast, params[{par}.rule:])
'''


@attrs.define(frozen=True)
class _DishWallRule(CollisionRule):
    """The dish's wall rule: grazing contacts are steered along the wall, the others follow ``rule``."""

    rule: CollisionRule = nested(kind=CollisionRule, doc="collision rule of the wall outside grazing contacts")
    graze_angle: float = setting(doc="impact angle below which a contact steers the sphere along the wall",
                                 units="rad")
    #: sines and cosine of the steering: sin θ_g, sin(θ_g/2), cos(θ_g/2)
    derived = {"sin_graze": 1, "sin_leave": 1, "cos_leave": 1}

    def derive(self):
        g = self.graze_angle
        return {"sin_graze": math.sin(g), "sin_leave": math.sin(0.5 * g), "cos_leave": math.cos(0.5 * g)}

    def kernels(self):
        inner = self.rule.kernels()
        if self.graze_angle == 0.0:
            return {"pair": inner["pair"], "wall": KernelSource(_PLAIN_WALL, uses={
                "inner": inner["wall"], "par": _DishWallRule.index()})}
        return {"pair": inner["pair"], "wall": KernelSource(_WALL, uses={
            "contact": wall_contact_velocity, "steer": steer_along_wall, "inner": inner["wall"],
            "par": _DishWallRule.index()})}

    @property
    def conserves_energy(self) -> bool:
        return self.rule.conserves_energy


def _centre(value):
    try:
        cx, cy = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"CircularDish.centre must be a pair (x, y) in m, got {value!r}") from None
    return (cx, cy)


def _check_centre(inst, attribute, value):
    for name, c in zip("xy", value):
        if not (math.isfinite(c) and c >= inst.radius):
            raise ValueError(f"CircularDish.centre: {name} = {c!r} is out of range: allowed radius ≤ {name} < inf (m), "
                             "so that the dish lies in the engine's grid [0, Lx] × [0, Ly]")


@attrs.define(frozen=True)
class CircularDish(Boundary):
    """A round dish of radius ``radius`` (m) around ``centre`` (m), closed by an immovable circular wall.

    ``radius`` — the dish's inner radius R, m. ``centre`` — (x, y) of its centre, m; default
    ``(R, R)``, each coordinate ≥ R. ``alpha``, ``beta`` — normal and tangential restitution of
    the wall (as for :class:`granframe.Walls`); ``rule`` — any collision rule whose ``wall``
    kernel is used at the wall (default ``ConstantRestitution(alpha, beta)``). ``graze_angle`` —
    impact angle (rad) below which a wall contact steers the sphere along the wall instead,
    leaving it at half this angle (default 0.01 rad; see the module docstring; 0 disables it).
    """

    radius: float = parameter(units="m", doc="inner radius R of the dish", validator=positive)
    centre: tuple = setting(attrs.Factory(lambda self: (self.radius, self.radius), takes_self=True),
                            converter=_centre, validator=_check_centre, units="m",
                            doc="centre (x, y) of the dish; default (R, R)")
    alpha: float = setting(None, converter=to_optional_float, validator=attrs.validators.optional(in_range(0.0, 1.0)),
                           units="1", doc="normal restitution of the wall rule ConstantRestitution(alpha, beta)")
    beta: float = setting(None, converter=to_optional_float, validator=attrs.validators.optional(in_range(-1.0, 1.0)),
                          units="1", doc="tangential restitution of the wall rule (−1 smooth)")
    rule: CollisionRule = setting(None,
                                  validator=attrs.validators.optional(attrs.validators.instance_of(CollisionRule)),
                                  doc="collision rule at the wall; default ConstantRestitution(alpha, beta)")
    graze_angle: float = setting(0.01, converter=float, validator=in_range(0.0, 0.5), units="rad",
                                 doc="wall contacts at impact angles below this steer the sphere along the wall, "
                                     "leaving at half this angle (a polygon of chords); 0 disables")
    periodic = False
    derived = {"cx": 1, "cy": 1}

    def __attrs_post_init__(self):
        object.__setattr__(self, "rule", wall_rule_from(self, self.alpha, self.beta, self.rule))

    def derive(self):
        return {"cx": self.centre[0], "cy": self.centre[1]}

    @property
    def size(self) -> tuple[float, float]:
        """(Lx, Ly) in m of the rectangle [0, Lx] × [0, Ly] that the engine's cell grid covers."""
        return (self.centre[0] + self.radius, self.centre[1] + self.radius)

    @property
    def wall_rule(self):
        return _DishWallRule(self.rule, self.graze_angle)

    def kernels(self):
        return {"wall_time": dish_wall_time, "wall_normal": dish_wall_normal, "image": dish_image}

    @property
    def conserves_energy(self) -> bool:
        return self.wall_rule.conserves_energy

    def check_inside(self, positions, radius):
        d = np.hypot(positions[:, 0] - self.centre[0], positions[:, 1] - self.centre[1])
        bad = d > self.radius - radius + 1e-12 * self.radius
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(f"positions[{k}] = {positions[k].tolist()} is not inside the dish: its centre is "
                             f"{d[k]:.6g} m from the dish centre {list(self.centre)}, more than R − a = "
                             f"{self.radius - radius[k]:.6g} m")


def dish_state(n: int, dish: CircularDish, radius: float = 0.0025, rms_speed: float = 0.4, seed=None,
               mass=None):
    """``n`` spheres on random sites of a square lattice inside ``dish``, random velocities.

    Velocities: random directions, uniform random speeds scaled to the root-mean-square speed
    ``rms_speed`` (m/s), zero total momentum; spins zero. Lattice spacing ≥ one diameter.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"n = {n!r} is out of range: allowed integer n ≥ 1")
    rng = np.random.default_rng(seed)
    rho = dish.radius - radius
    k = int(math.floor(rho / radius))  # k sites across: spacing 2ρ/k ≥ one diameter
    g = (np.arange(max(k, 1)) - (k - 1) / 2.0) * (2.0 * rho / max(k, 1))
    gx, gy = np.meshgrid(g, g)
    inside = np.hypot(gx, gy) <= rho * (1.0 - 1e-9)
    sites = np.column_stack((gx[inside], gy[inside]))
    if k < 1 or len(sites) < n:
        raise ValueError(f"n = {n} spheres of radius {radius} m do not fit on a square lattice in a dish of "
                         f"radius {dish.radius} m ({len(sites)} sites)")
    pos = sites[np.sort(rng.choice(len(sites), size=n, replace=False))] + np.array(dish.centre)
    return State(pos, random_velocities(n, rms_speed, rng), radius=radius, mass=mass)


DISH = CircularDish.index()
