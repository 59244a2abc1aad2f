"""Vertical spin ω_z for granframe: a collision rule that keeps it and a substrate that damps it.

The paper's model keeps the in-plane velocity v and the horizontal spin ω of each sphere and drops
the vertical spin ω_z (table column ``WZ``). This plug-in keeps it.

Collision (:class:`SpinCollision`). With ω_z the contact-point velocity of spheres i, j touching
along n (from j to i; t̂ = ẑ × n) has the components

    v_n = (v_i − v_j)·n,
    v_t = (v_i − v_j)·t̂ − (a_i ω_zi + a_j ω_zj),         (in-plane tangential)
    v_z = (a_i ω_i + a_j ω_j)·t̂,                          (vertical, from the horizontal spins)

and the rule v_c' = (−α v_n, −β v_t, −β v_z) is imposed with an impulse J = J_n n + J_t t̂ + J_z ẑ
on i (−J on j). The torque of the in-plane part about ẑ changes the vertical spins by
Δω_zi = −a_i J_t / I_i, Δω_zj = −a_j J_t / I_j; the vertical part changes the horizontal spins by
Δω_i = (a_i J_z / I_i) t̂, Δω_j = (a_j J_z / I_j) t̂.

*The vertical impulse.* J_z would also give the spheres a vertical velocity, which the planar model
does not have (the paper's projection drops it, and with it energy: that is why its α = 1, β = +1
is not elastic). Here the substrate is treated as a frictionless bilateral constraint on vertical
translation: the vertical velocity of a sphere's centre stays zero, enforced by an impulsive normal
reaction of the substrate at the sphere's lowest point. That reaction passes through the centre
(no torque) and does no work, so it only changes the effective mass of the vertical component:

    J_n = −(1 + α) v_n / K_n,   J_t = −(1 + β) v_t / K_t,   J_z = −(1 + β) v_z / K_z,
    K_n = 1/m_i + 1/m_j,   K_t = K_n + a_i²/I_i + a_j²/I_j,   K_z = a_i²/I_i + a_j²/I_j.

The three components are independent, and the energy change is
ΔE = −Σ_k (1 − e_k²) v_k² / (2 K_k) with e = (α, β, β): never positive for α ∈ [0, 1], β ∈ [−1, 1],
and zero for α = 1, β = ±1 — perfectly rough elastic spheres conserve energy, as they must.
In-plane momentum and the vertical angular momentum Σ [m (r × v)_z + I ω_z] are conserved exactly.
(The constraint is exact for the sphere pushed down; for the one pushed up it neglects a hop.)
A wall is the limit m_j → ∞ with no spin. With ω_z = 0 and β = −1 the rule is the built-in one.

Substrate (:class:`SpinningFriction`). ω_z does not enter the slip velocity u = v − a ω × ẑ, and
sliding or rolling friction exert no torque about ẑ, so ω_z evolves on its own: a spinning-friction
torque of magnitude μ_spin m g a opposes it (the pivoting resistance of the finite contact patch),
a constant angular deceleration

    dω_z/dt = −sign(ω_z) μ_spin m g a / I   (= −(5/2) μ_spin g / a for a solid sphere)

until ω_z = 0, on top of any in-plane substrate model (``inner``, default the paper's rolling and
kinetic friction). For a Hertzian patch of radius c the torque is (3π/16) μ_k m g c, i.e.
μ_spin = (3π/16) μ_k c / a; for 5 mm steel balls on aluminium c ≈ 5.5 µm, giving the default
μ_spin = 3e-4 (an estimate; measure it for real materials). The energy lost to the spin-down is
booked to the ledger channel of the segment it happens in (a translating sphere's kinetic or
rolling channel; ``other`` for a sphere that only spins in place). A sphere whose translation has
stopped counts as resting even while it still spins down in place (it can no longer touch anything).
"""

from __future__ import annotations


import attrs

from granframe.plugin import (
    G_STANDARD,
    INERTIA,
    MASS,
    RADIUS,
    VX,
    VY,
    WX,
    WY,
    WZ,
    CollisionRule,
    KernelSource,
    RollingKineticFriction,
    SubstrateModel,
    in_range,
    kernel,
    nested,
    non_negative,
    parameter,
    positive,
    sustained_contact,
    sustained_wall_contact,
)

__all__ = ["SpinCollision", "SpinningFriction", "spin_pair_impulse", "spin_wall_impulse"]


@kernel
def spin_pair_impulse(P, i, j, nx, ny, alpha, beta):
    """Apply the rule with ω_z (module docstring) to approaching spheres i and j."""
    tx = -ny
    ty = nx
    ai = P[i, RADIUS]
    aj = P[j, RADIUS]
    dvx = P[i, VX] - P[j, VX]
    dvy = P[i, VY] - P[j, VY]
    vn = dvx * nx + dvy * ny
    if vn >= 0.0:
        return
    vt = dvx * tx + dvy * ty - (ai * P[i, WZ] + aj * P[j, WZ])
    vz = (ai * P[i, WX] + aj * P[j, WX]) * tx + (ai * P[i, WY] + aj * P[j, WY]) * ty
    mi = P[i, MASS]
    mj = P[j, MASS]
    kn = 1.0 / mi + 1.0 / mj
    kz = ai * ai / P[i, INERTIA] + aj * aj / P[j, INERTIA]
    jn = -(1.0 + alpha) * vn / kn
    jt = -(1.0 + beta) * vt / (kn + kz)
    jz = -(1.0 + beta) * vz / kz
    jx = jn * nx + jt * tx
    jy = jn * ny + jt * ty
    P[i, VX] += jx / mi
    P[i, VY] += jy / mi
    P[j, VX] -= jx / mj
    P[j, VY] -= jy / mj
    P[i, WZ] -= ai * jt / P[i, INERTIA]
    P[j, WZ] -= aj * jt / P[j, INERTIA]
    si = ai * jz / P[i, INERTIA]
    sj = aj * jz / P[j, INERTIA]
    P[i, WX] += si * tx
    P[i, WY] += si * ty
    P[j, WX] += sj * tx
    P[j, WY] += sj * ty


@kernel
def spin_wall_impulse(P, i, nx, ny, alpha, beta):
    """The same rule for sphere i against an immovable, non-rotating wall (normal into the box)."""
    tx = -ny
    ty = nx
    a = P[i, RADIUS]
    m = P[i, MASS]
    inertia = P[i, INERTIA]
    vn = P[i, VX] * nx + P[i, VY] * ny
    if vn >= 0.0:
        return
    vt = P[i, VX] * tx + P[i, VY] * ty - a * P[i, WZ]
    vz = a * (P[i, WX] * tx + P[i, WY] * ty)
    kz = a * a / inertia
    jn = -(1.0 + alpha) * vn * m
    jt = -(1.0 + beta) * vt / (1.0 / m + kz)
    jz = -(1.0 + beta) * vz / kz
    P[i, VX] += (jn * nx + jt * tx) / m
    P[i, VY] += (jn * ny + jt * ty) / m
    P[i, WZ] -= a * jt / inertia
    s = a * jz / inertia
    P[i, WX] += s * tx
    P[i, WY] += s * ty


@kernel
def spin_pair(P, i, j, nx, ny, t, tlast, params):
    vn = (P[i, VX] - P[j, VX]) * nx + (P[i, VY] - P[j, VY]) * ny
    alpha = params[SPIN.alpha]
    if not sustained_contact(P, i, j, nx, ny, -alpha * vn, params[SPIN.t_contact], t, tlast):
        spin_pair_impulse(P, i, j, nx, ny, alpha, params[SPIN.beta])


@kernel
def spin_wall(P, i, nx, ny, t, tlast, params):
    vn = P[i, VX] * nx + P[i, VY] * ny
    alpha = params[SPIN.alpha]
    if not sustained_wall_contact(P, i, nx, ny, -alpha * vn, params[SPIN.t_contact]):
        spin_wall_impulse(P, i, nx, ny, alpha, params[SPIN.beta])


@attrs.define(frozen=True)
class SpinCollision(CollisionRule):
    """Constant restitution with vertical spin: ``alpha`` ∈ [0, 1], ``beta`` ∈ [−1, 1] (module docstring).

    ``alpha`` — normal restitution; ``beta`` — tangential restitution of the full contact velocity
    (in-plane and vertical; −1 smooth, +1 perfectly rough); ``t_contact`` (s) — sustained contacts,
    as for :class:`granframe.ConstantRestitution` (a doublet keeps each sphere's ω_z; 0 disables).
    ``SpinCollision(1, 1)`` and ``SpinCollision(1, -1)`` conserve energy exactly.
    """

    alpha: float = parameter(1.0, units="1", doc="normal restitution", validator=in_range(0.0, 1.0))
    beta: float = parameter(-1.0, units="1", doc="tangential restitution (−1 smooth, +1 rough)",
                            validator=in_range(-1.0, 1.0))
    t_contact: float = parameter(1e-5, units="s", doc="contact duration for sustained contacts (pressed or "
                                 "multi-body); 0 disables", validator=in_range(0.0, 1.0))

    def kernels(self):
        return {"pair": spin_pair, "wall": spin_wall}

    @property
    def conserves_energy(self) -> bool:
        return self.alpha == 1.0 and abs(self.beta) == 1.0


SPIN = SpinCollision.index()


_BEGIN = '''
@kernel
def {name}(P, i, params):
    phase, chan, duration = {inner}(P, i, params[{par}.inner:])
    wz = P[i, WZ]
    b = params[{par}.spin_deceleration] * P[i, MASS] * P[i, RADIUS] / P[i, INERTIA]
    if wz == 0.0 or b == 0.0:
        P[i, BZ] = 0.0
        return phase, chan, duration
    P[i, BZ] = -b if wz > 0.0 else b
    spin_down = abs(wz) / b
    if phase == REST:
        chan = LEDGER_OTHER
    if spin_down < duration:
        duration = spin_down
    return phase, chan, duration
'''

_END = '''
@kernel
def {name}(P, i, phase, params):
    wz = P[i, WZ]
    bz = P[i, BZ]
    # the segment ended because the spin ran down (ω_z at, or a round-off past, zero), or the inner one did
    if bz != 0.0 and (wz * bz >= 0.0 or abs(wz) <= abs(bz) * 1e-12 * (1.0 + abs(P[i, TLOC]))):
        P[i, WZ] = 0.0
    else:
        {inner}(P, i, phase, params[{par}.inner:])
'''


@attrs.define(frozen=True)
class SpinningFriction(SubstrateModel):
    """Spinning friction on ω_z on top of an in-plane substrate model (module docstring).

    ``mu_spin`` — spinning friction coefficient: torque μ_spin m g a against ω_z, i.e. angular
    deceleration μ_spin m g a / I (default 3e-4, a Hertz-contact estimate for steel on aluminium);
    ``g`` — gravity, m/s²; ``inner`` — the in-plane substrate (default the paper's
    ``RollingKineticFriction()``); in a config file it is the ``[substrate.inner]`` sub-table.
    """

    mu_spin: float = parameter(3e-4, units="1", validator=non_negative,
                               doc="spinning friction coefficient: torque mu_spin m g a opposing omega_z")
    g: float = parameter(G_STANDARD, units="m/s²", doc="gravitational acceleration", validator=positive)
    inner: SubstrateModel = nested(attrs.Factory(RollingKineticFriction), kind=SubstrateModel,
                                   doc="in-plane substrate model")
    #: μ_spin g, m/s² (times m a / I: the angular deceleration of ω_z)
    derived = {"spin_deceleration": 1}

    def spin_deceleration(self, radius: float, mass: float, inertia: float) -> float:
        """|dω_z/dt| in rad/s² for a sphere of the given radius (m), mass (kg) and inertia (kg m²)."""
        return self.mu_spin * self.g * mass * radius / inertia

    def derive(self):
        return {"spin_deceleration": self.mu_spin * self.g}

    def kernels(self):
        inner = self.inner.kernels()
        par = SpinningFriction.index()
        return {
            "begin": KernelSource(_BEGIN, uses={"inner": inner["begin"], "par": par}),
            "end": KernelSource(_END, uses={"inner": inner["end"], "par": par}),
        }
