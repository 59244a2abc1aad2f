"""Coefficient of normal restitution of viscoelastic spheres as a function of impact speed.

Model (Brilliantov, Spahn, Hertzsch, Pöschel, PRE 53, 5382 (1996)). Two spheres of Young's modulus
Y, Poisson ratio ν, effective radius R_eff = a_i a_j/(a_i + a_j) and effective mass
m_eff = m_i m_j/(m_i + m_j), compressed by ξ, feel the Hertz force plus its viscoelastic
counterpart,

    m_eff ξ̈ = −ρ ξ^{3/2} − (3/2) A ρ ξ^{1/2} ξ̇,       ρ = 2 Y √R_eff / (3 (1 − ν²)),

where A (s) is the dissipative material constant (a function of the bulk viscosities). Scaling ξ by
(v²/κ)^{2/5} and time by that over the impact speed v (κ = ρ/m_eff) leaves one parameter,

    γ = (3/2) A κ^{2/5} v^{1/5},      x″ + x^{3/2} + γ x^{1/2} x′ = 0,   x(0) = 0, x′(0) = 1,

so ε depends on the material, the sizes and the speed only through γ. The collision ends when the
contact force vanishes, x + γ x′ = 0 — before the spheres' surfaces separate, as Schwager & Pöschel
showed (PRE 78, 051304 (2008): "delayed recovery") — and ε = −x′ there. Expanded for small γ,
ε = 1 − C₁ γ + C₂ γ² + O(γ^{5/2}), C₁ = 1.15344, C₂ = 0.79826 (Schwager & Pöschel, PRE 57, 650
(1998)), an asymptotic series in √γ whose coefficients Schwager & Pöschel (2008) give in closed
form. ε → 1 as v → 0 (∝ v^{1/5}) and decreases monotonically with v.

Evaluation. The series converges poorly for γ ≳ 0.5, so ε(γ) is computed here by integrating the
scaled equation exactly to the force-zero end (classical Runge–Kutta in τ = √s, which makes the
√x start smooth; the end is bracketed and refined), on 401 nodes in √γ ∈ [0, 10], and
interpolated by a cubic spline whose coefficients are handed to the compiled kernel (error below
3e-8, measured against the integration). Beyond γ = 100 (ε < 1e-3) ε is continued by the power
law of its last two nodes. The master curve is computed once per process (≈ 0.4 s).

Walls are made of the same material and flat: R_eff = a, m_eff = m. The tangential restitution is
Walton's Coulomb-capped rule, as in :class:`granframe.VelocityDependentRestitution`.
"""

from __future__ import annotations

import functools
import math

import attrs
import numpy as np

from granframe.plugin import (
    INERTIA,
    MASS,
    RADIUS,
    CollisionRule,
    coulomb_capped_beta,
    in_range,
    kernel,
    non_negative,
    pair_contact_velocity,
    pair_impulse,
    parameter,
    positive,
    sustained_contact,
    sustained_wall_contact,
    wall_contact_velocity,
    wall_impulse,
)

__all__ = ["ViscoelasticRestitution", "master_curve", "restitution_of_gamma", "scaled_collision"]

C1 = 1.15344  #: first series coefficient, ε = 1 − C₁ γ + ...
C2 = 0.79826  #: second series coefficient, ... + C₂ γ² + ...
U_MAX = 10.0  #: the table covers √γ ∈ [0, U_MAX]
NODES = 401


@kernel
def _rhs(tau, x, p, gamma):
    """d/dτ of (x, x′) with s = τ²: (2τ x′, 2τ x″)."""
    r = math.sqrt(x) if x > 0.0 else 0.0
    return 2.0 * tau * p, 2.0 * tau * (-(x * r) - gamma * r * p)


@kernel
def _rk4(tau, x, p, gamma, h):
    k1x, k1p = _rhs(tau, x, p, gamma)
    k2x, k2p = _rhs(tau + 0.5 * h, x + 0.5 * h * k1x, p + 0.5 * h * k1p, gamma)
    k3x, k3p = _rhs(tau + 0.5 * h, x + 0.5 * h * k2x, p + 0.5 * h * k2p, gamma)
    k4x, k4p = _rhs(tau + h, x + h * k3x, p + h * k3p, gamma)
    return x + h * (k1x + 2.0 * k2x + 2.0 * k3x + k4x) / 6.0, p + h * (k1p + 2.0 * k2p + 2.0 * k3p + k4p) / 6.0


@kernel
def scaled_collision(gamma, h=1e-3):
    """(ε, s_end): restitution and scaled duration of the collision x″ + x^{3/2} + γ x^{1/2} x′ = 0."""
    tau = 0.0
    x = 0.0
    p = 1.0
    for _ in range(10_000_000):
        xn, pn = _rk4(tau, x, p, gamma, h)
        if pn < 0.0 and xn + gamma * pn <= 0.0:
            # the force vanishes within this step: bisect on the sub-step length
            lo = 0.0
            hi = h
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                xm, pm = _rk4(tau, x, p, gamma, mid)
                if pm < 0.0 and xm + gamma * pm <= 0.0:
                    hi = mid
                else:
                    lo = mid
            xe, pe = _rk4(tau, x, p, gamma, hi)
            return -pe, (tau + hi) ** 2
        tau += h
        x = xn
        p = pn
    return math.nan, math.nan


@functools.cache
def master_curve():
    """(u, ε, spline coefficients): ε on NODES nodes of u = √γ ∈ [0, U_MAX], and the cubic spline
    ``ε(u) = c0 + c1 (u − u_k) + c2 (u − u_k)² + c3 (u − u_k)³`` on [u_k, u_k+1] as an (NODES−1, 4) array."""
    from scipy.interpolate import CubicSpline

    u = np.linspace(0.0, U_MAX, NODES)
    eps = np.array([scaled_collision(x * x)[0] for x in u])
    eps[0] = 1.0  # exact: an elastic Hertz collision (the integration gives 1 + 1.5e-9)
    # ε is even in u to the order shown (1 − C₁u² + C₂u⁴ + ...): clamp the spline's slope at u = 0 to 0
    spline = CubicSpline(u, eps, bc_type=((1, 0.0), "not-a-knot"))
    coef = spline.c[::-1].T.copy()  # rows (c0, c1, c2, c3)
    return u, eps, np.ascontiguousarray(coef)


@kernel
def _eps_of_u(u, table, offset, n, du, tail):
    """Spline ε(u) from ``table[offset:]`` (n intervals of width du), power-law tail beyond."""
    if u >= n * du:
        return tail[0] * (n * du / u) ** tail[1]
    k = int(u / du)
    if k >= n:
        k = n - 1
    d = u - k * du
    b = offset + 4 * k
    return table[b] + d * (table[b + 1] + d * (table[b + 2] + d * table[b + 3]))


@kernel
def _restitution(vn_abs, inv_mass, inv_radius, params):
    """ε for normal impact speed |v_n| (m/s), 1/m_eff (1/kg), 1/R_eff (1/m)."""
    if vn_abs == 0.0:
        return 1.0
    kappa = params[PAR.stiffness] * inv_mass / math.sqrt(inv_radius)  # ρ/m_eff = (2Y/(3(1−ν²))) √R_eff / m_eff
    gamma = 1.5 * params[PAR.dissipation] * kappa**0.4 * vn_abs**0.2
    return _eps_of_u(math.sqrt(gamma), params, PAR.spline, NODES - 1, params[PAR.node_spacing],
                     params[PAR.tail:PAR.tail + 2])


@kernel
def viscoelastic_pair(P, i, j, nx, ny, t, tlast, params):
    vn, vt, vz = pair_contact_velocity(P, i, j, nx, ny)
    if vn >= 0.0:
        return
    inv_mu = 1.0 / P[i, MASS] + 1.0 / P[j, MASS]
    e = _restitution(-vn, inv_mu, 1.0 / P[i, RADIUS] + 1.0 / P[j, RADIUS], params)
    if sustained_contact(P, i, j, nx, ny, -e * vn, params[PAR.t_contact], t, tlast):
        return
    k = inv_mu + P[i, RADIUS] ** 2 / P[i, INERTIA] + P[j, RADIUS] ** 2 / P[j, INERTIA]
    b = coulomb_capped_beta(params[PAR.beta0], params[PAR.mu], e, vn, vt, vz, k / inv_mu)
    pair_impulse(P, i, j, nx, ny, e, b)


@kernel
def viscoelastic_wall(P, i, nx, ny, t, tlast, params):
    vn, vt, vz = wall_contact_velocity(P, i, nx, ny)
    if vn >= 0.0:
        return
    e = _restitution(-vn, 1.0 / P[i, MASS], 1.0 / P[i, RADIUS], params)
    if sustained_wall_contact(P, i, nx, ny, -e * vn, params[PAR.t_contact]):
        return
    k = 1.0 + P[i, MASS] * P[i, RADIUS] ** 2 / P[i, INERTIA]
    b = coulomb_capped_beta(params[PAR.beta0], params[PAR.mu], e, vn, vt, vz, k)
    wall_impulse(P, i, nx, ny, e, b)


def restitution_of_gamma(gamma):
    """ε(γ) from the tabulated master curve (array or scalar γ ≥ 0)."""
    params = ViscoelasticRestitution().params()
    out = [_eps_of_u(math.sqrt(g), params, PAR.spline, NODES - 1, params[PAR.node_spacing],
                     params[PAR.tail:PAR.tail + 2]) for g in np.ravel(gamma)]
    return np.reshape(out, np.shape(gamma))


@attrs.define(frozen=True)
class ViscoelasticRestitution(CollisionRule):
    """Normal restitution of viscoelastic spheres, ε(v_n) from material constants (module docstring).

    ``young_modulus`` (Pa) and ``poisson_ratio`` — elastic constants of the spheres (and walls);
    ``dissipation`` (s) — the dissipative constant A; ``beta0``, ``mu`` — Walton's tangential rule,
    β = min(β0, −1 + μ (1 + ε)(1 + 1/q)|v_n|/|v_c,t|); ``t_contact`` (s) — sustained contacts as
    in :class:`granframe.ConstantRestitution`. Masses and radii come from the particle table (the
    density enters through the State's masses: steel, 7850 kg/m³, by default).

    Defaults: steel, Y = 200 GPa, ν = 0.3; A = 3.54e-7 s is not a published value but chosen so
    that ε = 0.900 at 0.4 m/s for 5 mm steel spheres (the paper's α_p = 0.9 at its rms speed); it
    gives ε = 0.943 at 0.02 m/s and 0.882 at 1 m/s. β0 = −0.85, μ = 0.1 as in
    :class:`granframe.VelocityDependentRestitution`.
    """

    young_modulus: float = parameter(2.0e11, units="Pa", doc="Young's modulus Y", validator=positive)
    poisson_ratio: float = parameter(0.3, units="1", doc="Poisson ratio ν", validator=in_range(-1.0, 0.5, lo_open=True))
    dissipation: float = parameter(3.54e-7, units="s", doc="dissipative constant A", validator=non_negative)
    beta0: float = parameter(-0.85, units="1", doc="tangential restitution below the Coulomb cap",
                             validator=in_range(-1.0, 1.0))
    mu: float = parameter(0.1, units="1", doc="sphere–sphere friction coefficient of Walton's cap",
                          validator=in_range(0.0, math.inf, hi_open=True))
    t_contact: float = parameter(1e-5, units="s", doc="contact duration for sustained contacts; 0 disables",
                                 validator=in_range(0.0, 1.0))
    #: the master curve ε(√γ): its tail ε ∝ u^−p beyond U_MAX as (ε(U_MAX), p), node spacing, spline rows
    derived = {"stiffness": 1, "tail": 2, "node_spacing": 1, "spline": 4 * (NODES - 1)}

    @property
    def stiffness(self) -> float:
        """2Y/(3(1 − ν²)) in Pa: ρ = this × √R_eff."""
        return 2.0 * self.young_modulus / (3.0 * (1.0 - self.poisson_ratio**2))

    def gamma(self, speed, radius_eff, mass_eff):
        """γ = (3/2) A (ρ/m_eff)^{2/5} v^{1/5} for impact speed (m/s), R_eff (m), m_eff (kg)."""
        kappa = self.stiffness * np.sqrt(radius_eff) / mass_eff
        return 1.5 * self.dissipation * kappa**0.4 * np.asarray(speed, dtype=float) ** 0.2

    def restitution(self, speed, radius_eff, mass_eff):
        """ε at the given normal impact speed(s) (m/s) for R_eff (m) and m_eff (kg)."""
        return restitution_of_gamma(self.gamma(speed, radius_eff, mass_eff))

    def kernels(self):
        return {"pair": viscoelastic_pair, "wall": viscoelastic_wall}

    def derive(self):
        u, eps, coef = master_curve()
        # tail ε ∝ u^−p beyond U_MAX, p from the last interval
        p = -math.log(eps[-1] / eps[-2]) / math.log(u[-1] / u[-2])
        return {"stiffness": self.stiffness, "tail": [eps[-1], p], "node_spacing": u[1] - u[0], "spline": coef.ravel()}


PAR = ViscoelasticRestitution.index()
