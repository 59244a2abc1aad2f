"""Collision rules: the Appendix impulse in the paper's projected (in-plane) model.

References used here, none taken from the engine:

* a full 3-D rigid-sphere impulse solver written below (contact velocity, mobility matrix built
  from cross products, impulse from v_c'·n = −α v_c·n and v_c',t = −β v_c,t), whose result is then
  projected onto the kept degrees of freedom (in-plane v, horizontal ω);
* the Appendix's printed equal-mass and wall formulas, transcribed literally with 3-D vectors;
* conservation laws and the 3-D energy-loss formula of the notes,
  ΔE = −(μ/2)(1−α²)(v_c·n)² − (1−β²)|v_c,t|²/(2K).

What is exact in the projected model (derived for these tests): the normal relative velocity
reverses to −α times itself; the in-plane tangential relative velocity of the centres is scaled by
1 − (1+β)/(μK) (= 1 − c₂ for equal spheres), the spin part a(ω_i+ω_j)·t̂ by 1 − (1+β)(K − 1/μ)/K;
spins along n are unchanged; (I_i/a_i) ω_i − (I_j/a_j) ω_j is unchanged; the in-plane momentum is
conserved; the energy after is the 3-D energy after minus what the 3-D rule puts into the dropped
components (vertical velocity, vertical spin). Units: m, m/s, rad/s, kg.
"""

import math

import attrs
import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L
from granframe.physics.collision import constant_pair, constant_wall
from granframe.physics.impulse import (
    pair_impulse,
    sustained_contact,
    sustained_wall,
    sustained_wall_contact,
    wall_impulse,
)

from conftest import Q, energy, table

# ----------------------------------------------------------------------------- strategies

speed = st.floats(-1.0, 1.0)
radii = st.floats(1e-3, 1e-2)
masses = st.floats(1e-4, 1e-2)
alphas = st.floats(0.0, 1.0)
betas = st.floats(-1.0, 1.0)
angles = st.floats(0.0, 2 * math.pi)


@st.composite
def pairs(draw, equal=False):
    """(P, n): a two-sphere table and a unit normal from j to i along which the pair approaches."""
    ai = draw(radii)
    mi = draw(masses)
    aj, mj = (ai, mi) if equal else (draw(radii), draw(masses))
    v = np.array([[draw(speed), draw(speed)], [draw(speed), draw(speed)]])
    # a ω of order 1 m/s
    w = np.array([[draw(speed), draw(speed)], [draw(speed), draw(speed)]]) / np.array([[ai], [aj]])
    P = gf.State(np.array([[0.0, 0.0], [1.0, 0.0]]), v, w, radius=[ai, aj], mass=[mi, mj]).table.copy()
    th = draw(angles)
    n = np.array([math.cos(th), math.sin(th)])
    vn = (v[0] - v[1]) @ n
    assume(abs(vn) > 1e-6)
    return P, (n if vn < 0 else -n)


@st.composite
def walls(draw):
    """(P, n): one sphere and a unit wall normal (contact point → centre) it approaches."""
    a = draw(radii)
    m = draw(masses)
    v = np.array([[draw(speed), draw(speed)]])
    w = np.array([[draw(speed), draw(speed)]]) / a
    P = gf.State(np.array([[0.0, 0.0]]), v, w, radius=a, mass=m).table.copy()
    th = draw(angles)
    n = np.array([math.cos(th), math.sin(th)])
    vn = v[0] @ n
    assume(abs(vn) > 1e-6)
    return P, (n if vn < 0 else -n)


# ----------------------------------------------------------------------------- references


def rows(P, k):
    """(v, ω, a, m, I) of row k as 3-D vectors (vertical velocity 0, vertical spin from WZ)."""
    v = np.array([P[k, L.VX], P[k, L.VY], 0.0])
    w = np.array([P[k, L.WX], P[k, L.WY], P[k, L.WZ]])
    return v, w, P[k, L.RADIUS], P[k, L.MASS], P[k, L.INERTIA]


def impulse_3d(P, n2, alpha, beta, wall=False):
    """Full 3-D impulse solution; returns (v_i', ω_i', v_j', ω_j') as 3-D vectors (j = None for a wall)."""
    n = np.array([n2[0], n2[1], 0.0])
    vi, wi, ai, mi, Ii = rows(P, 0)
    if wall:
        vj, wj, aj, mj, Ij = np.zeros(3), np.zeros(3), 0.0, math.inf, math.inf
    else:
        vj, wj, aj, mj, Ij = rows(P, 1)

    def contact(vi, wi, vj, wj):
        return vi + np.cross(wi, -ai * n) - (vj + np.cross(wj, aj * n))

    def apply(J):
        # impulse J on i at its contact point −a_i n, −J on j at +a_j n
        return (vi + J / mi, wi + np.cross(-ai * n, J) / Ii,
                vj - J / mj, wj + np.cross(aj * n, -J) / Ij)

    vc = contact(vi, wi, vj, wj)
    M = np.column_stack([contact(*apply(e)) - vc for e in np.eye(3)])
    vcn = vc @ n
    target = -alpha * vcn * n - beta * (vc - vcn * n)
    J = np.linalg.solve(M, target - vc)
    out = apply(J)
    return out, J


def project(vec3):
    return vec3[:2]


def appendix_equal_pair(P, n2, alpha, beta, q=Q):
    """The Appendix's printed equal-mass rule (3-D vectors), then the in-plane projection."""
    n = np.array([n2[0], n2[1], 0.0])
    vi, wi, a, _, _ = rows(P, 0)
    vj, wj, _, _, _ = rows(P, 1)
    vn = n * ((vi - vj) @ n)
    vt = vi - vj - vn
    vr = -a * np.cross(wi + wj, n)
    c2 = q * (1 + beta) / (1 + q)
    c = (1 + beta) / (2 * (1 + q))
    vi2 = vi - (1 + alpha) / 2 * vn - c2 / 2 * (vt + vr)
    vj2 = vj + (1 + alpha) / 2 * vn + c2 / 2 * (vt + vr)
    wi2 = (a * wi + c * np.cross(n, vt + vr)) / a
    wj2 = (a * wj + c * np.cross(n, vt + vr)) / a
    return project(vi2), project(wi2), project(vj2), project(wj2)


def appendix_wall(P, n2, alpha, beta, q=Q):
    """The Appendix's printed wall rule (3-D vectors), then the in-plane projection."""
    n = np.array([n2[0], n2[1], 0.0])
    v, w, a, _, _ = rows(P, 0)
    vn = n * (v @ n)
    vt = v - vn
    vr = -a * np.cross(w, n)
    c2 = q * (1 + beta) / (1 + q)
    c3 = (1 + beta) / (1 + q)
    v2 = v - (1 + alpha) * vn - c2 * (vt + vr)
    w2 = (a * w + c3 * np.cross(n, vt + vr)) / a
    return project(v2), project(w2)


def state_of(P, k):
    return P[k, L.VX:L.VY + 1].copy(), P[k, L.WX:L.WY + 1].copy()


def run_pair(P, n, alpha, beta):
    P2 = P.copy()
    rule = gf.ConstantRestitution(alpha, beta, t_contact=0.0)
    rule.kernels()["pair"](P2, 0, 1, n[0], n[1], 0.0, np.full(2, -np.inf), rule.params())
    return P2


def run_wall(P, n, alpha, beta):
    P2 = P.copy()
    rule = gf.ConstantRestitution(alpha, beta)
    rule.kernels()["wall"](P2, 0, n[0], n[1], 0.0, np.full(1, -np.inf), rule.params())
    return P2


def momentum(P):
    return (P[:, L.MASS, None] * P[:, L.VX:L.VY + 1]).sum(axis=0)


def scale_p(P):
    return float(np.sum(P[:, L.MASS] * np.hypot(P[:, L.VX], P[:, L.VY])))


def contact_parts(P, n):
    """(v_n, v_t, v_z) of the pair's contact velocity: normal, in-plane tangential, vertical (spin)."""
    t = np.array([-n[1], n[0]])
    dv = P[0, L.VX:L.VY + 1] - P[1, L.VX:L.VY + 1]
    W = P[0, L.RADIUS] * P[0, L.WX:L.WY + 1] + P[1, L.RADIUS] * P[1, L.WX:L.WY + 1]
    return dv @ n, dv @ t, W @ t


def reduced(P, wall=False):
    """(1/μ, K) for the pair (or for row 0 at a wall)."""
    if wall:
        inv_mu = 1 / P[0, L.MASS]
        return inv_mu, inv_mu + P[0, L.RADIUS] ** 2 / P[0, L.INERTIA]
    inv_mu = 1 / P[0, L.MASS] + 1 / P[1, L.MASS]
    return inv_mu, inv_mu + P[0, L.RADIUS] ** 2 / P[0, L.INERTIA] + P[1, L.RADIUS] ** 2 / P[1, L.INERTIA]


# ----------------------------------------------------------------------------- pair: conservation


@given(pairs(), alphas, betas)
def test_pair_conserves_in_plane_momentum(pn, alpha, beta):
    P, n = pn
    P2 = run_pair(P, n, alpha, beta)
    np.testing.assert_allclose(momentum(P2), momentum(P), rtol=0, atol=1e-13 * scale_p(P))


@given(pairs(), alphas, betas)
def test_pair_never_adds_energy(pn, alpha, beta):
    P, n = pn
    e0 = energy(P)
    assert energy(run_pair(P, n, alpha, beta)) <= e0 * (1 + 1e-13)


@given(pairs(), st.booleans())
def test_elastic_smooth_pair_conserves_energy_exactly(pn, via_rule):
    P, n = pn
    if via_rule:
        P2 = run_pair(P, n, 1.0, -1.0)
    else:
        P2 = P.copy()
        pair_impulse(P2, 0, 1, n[0], n[1], 1.0, -1.0)
    assert energy(P2) == pytest.approx(energy(P), rel=1e-14)
    # and it is a genuine collision: the normal relative velocity reverses
    assert contact_parts(P2, n)[0] == pytest.approx(-contact_parts(P, n)[0], rel=1e-12)


@given(pairs(), alphas)
def test_rough_pair_loses_energy_in_the_projected_model(pn, alpha):
    """β = +1 conserves energy in 3-D, but the projection drops the vertical parts: a strict loss."""
    P, n = pn
    _, vt, vz = contact_parts(P, n)
    assume(math.hypot(vt, vz) > 1e-3)
    inv_mu, K = reduced(P)
    # the projected loss at β = +1: 2 v_t²/K (1 − 1/(μK)) + 2 v_z²/K · 1/(μK) (derived in the module doc)
    loss = 2 * vt**2 / K * (1 - inv_mu / K) + 2 * vz**2 / K * (inv_mu / K)
    loss_normal = 0.5 / inv_mu * (1 - alpha**2) * contact_parts(P, n)[0] ** 2
    e0 = energy(P)
    e1 = energy(run_pair(P, n, alpha, 1.0))
    assert e1 < e0
    assert e0 - e1 == pytest.approx(loss + loss_normal, rel=1e-9, abs=1e-14 * e0)


# ----------------------------------------------------------------------------- pair: exact relations


@given(pairs(), alphas, betas)
def test_pair_matches_projected_3d_impulse(pn, alpha, beta):
    """Unequal masses and radii: the engine equals the independent 3-D solution, projected."""
    P, n = pn
    P2 = run_pair(P, n, alpha, beta)
    (vi, wi, vj, wj), _ = impulse_3d(P, n, alpha, beta)
    got = np.concatenate([*state_of(P2, 0), *state_of(P2, 1)])
    want = np.concatenate([project(vi), project(wi), project(vj), project(wj)])
    scale = 1.0 + np.abs(want)
    np.testing.assert_allclose(got / scale, want / scale, rtol=0, atol=1e-12)
    assert P2[0, L.WZ] == 0.0 and P2[1, L.WZ] == 0.0  # the vertical spin stays dropped


@given(pairs(), alphas, betas)
def test_pair_energy_is_3d_energy_minus_dropped_components(pn, alpha, beta):
    """3-D loss formula for the 3-D collision; the projection removes exactly the vertical parts."""
    P, n = pn
    e0 = energy(P)
    (vi, wi, vj, wj), _ = impulse_3d(P, n, alpha, beta)
    mi, mj, Ii, Ij = P[0, L.MASS], P[1, L.MASS], P[0, L.INERTIA], P[1, L.INERTIA]
    e3 = 0.5 * (mi * vi @ vi + mj * vj @ vj + Ii * wi @ wi + Ij * wj @ wj)
    vn, vt, vz = contact_parts(P, n)
    inv_mu, K = reduced(P)
    loss_3d = 0.5 / inv_mu * (1 - alpha**2) * vn**2 + (1 - beta**2) * (vt**2 + vz**2) / (2 * K)
    assert e0 - e3 == pytest.approx(loss_3d, rel=1e-9, abs=1e-13 * e0)
    dropped = 0.5 * (mi * vi[2] ** 2 + mj * vj[2] ** 2 + Ii * wi[2] ** 2 + Ij * wj[2] ** 2)
    assert energy(run_pair(P, n, alpha, beta)) == pytest.approx(e3 - dropped, rel=1e-10, abs=1e-13 * e0)


@given(pairs(), alphas, betas)
def test_pair_contact_velocity_relations(pn, alpha, beta):
    P, n = pn
    P2 = run_pair(P, n, alpha, beta)
    vn, vt, vz = contact_parts(P, n)
    vn2, vt2, vz2 = contact_parts(P2, n)
    inv_mu, K = reduced(P)
    tol = 1e-12 * (1 + abs(vn) + abs(vt) + abs(vz))
    assert vn2 == pytest.approx(-alpha * vn, abs=tol)
    assert vt2 == pytest.approx(vt * (1 - (1 + beta) * inv_mu / K), abs=tol)
    assert vz2 == pytest.approx(vz * (1 - (1 + beta) * (K - inv_mu) / K), abs=tol)
    # spin components along n are untouched; (I/a) ω changes by the same vector for both spheres
    for k in (0, 1):
        w0 = P[k, L.WX:L.WY + 1] @ n
        assert P2[k, L.WX:L.WY + 1] @ n == pytest.approx(w0, abs=1e-12 * (1 + abs(w0)))
    def lw(T):
        return (T[0, L.INERTIA] / T[0, L.RADIUS] * T[0, L.WX:L.WY + 1]
                - T[1, L.INERTIA] / T[1, L.RADIUS] * T[1, L.WX:L.WY + 1])
    scale = np.abs(P[:, L.INERTIA, None] / P[:, L.RADIUS, None] * P[:, L.WX:L.WY + 1]).sum()
    np.testing.assert_allclose(lw(P2), lw(P), rtol=0, atol=1e-12 * scale + 1e-20)


@given(pairs(equal=True), alphas, betas)
def test_equal_spheres_follow_the_printed_appendix_formulas(pn, alpha, beta):
    P, n = pn
    P2 = run_pair(P, n, alpha, beta)
    want = np.concatenate(appendix_equal_pair(P, n, alpha, beta))
    got = np.concatenate([*state_of(P2, 0), *state_of(P2, 1)])
    scale = 1.0 + np.abs(want)
    np.testing.assert_allclose(got / scale, want / scale, rtol=0, atol=1e-12)
    # and the notes' c₂, c in the projected form
    vn, vt, vz = contact_parts(P, n)
    c2 = Q * (1 + beta) / (1 + Q)
    t = np.array([-n[1], n[0]])
    dvi = P2[0, L.VX:L.VY + 1] - P[0, L.VX:L.VY + 1]
    np.testing.assert_allclose(dvi, -(1 + alpha) / 2 * vn * n - c2 / 2 * vt * t, rtol=0, atol=1e-12)


@given(pairs(), st.floats(0.0, 1.0), betas)
def test_receding_or_grazing_pair_is_untouched(pn, alpha, beta):
    P, n = pn
    P2 = run_pair(P, -n, alpha, beta)  # the same pair seen along −n recedes
    np.testing.assert_array_equal(P2, P)


# ----------------------------------------------------------------------------- walls


@given(walls(), alphas, betas)
def test_wall_never_adds_energy_and_matches_appendix(pw, alpha, beta):
    P, n = pw
    P2 = run_wall(P, n, alpha, beta)
    assert energy(P2) <= energy(P) * (1 + 1e-13)
    v, w = appendix_wall(P, n, alpha, beta)
    a = P[0, L.RADIUS]
    np.testing.assert_allclose(P2[0, L.VX:L.VY + 1], v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a * P2[0, L.WX:L.WY + 1], a * w, rtol=0, atol=1e-12)


@given(walls(), alphas, betas)
def test_wall_projected_formula_of_the_notes(pw, alpha, beta):
    """v' = v − (1+α) v_n − c₂ v_t,  a ω' = a ω − c₃ (a ω·t̂) t̂ (equal-q spheres)."""
    P, n = pw
    P2 = run_wall(P, n, alpha, beta)
    t = np.array([-n[1], n[0]])
    v = P[0, L.VX:L.VY + 1]
    aw = P[0, L.RADIUS] * P[0, L.WX:L.WY + 1]
    c2 = Q * (1 + beta) / (1 + Q)
    c3 = (1 + beta) / (1 + Q)
    np.testing.assert_allclose(P2[0, L.VX:L.VY + 1], v - (1 + alpha) * (v @ n) * n - c2 * (v @ t) * t, atol=1e-12)
    np.testing.assert_allclose(P[0, L.RADIUS] * P2[0, L.WX:L.WY + 1], aw - c3 * (aw @ t) * t, atol=1e-12)


@given(walls(), alphas, betas)
def test_wall_matches_projected_3d_impulse_any_mass(pw, alpha, beta):
    P, n = pw
    P2 = run_wall(P, n, alpha, beta)
    (v, w, _, _), _ = impulse_3d(P, n, alpha, beta, wall=True)
    np.testing.assert_allclose(P2[0, L.VX:L.VY + 1], project(v), atol=1e-12)
    a = P[0, L.RADIUS]
    np.testing.assert_allclose(a * P2[0, L.WX:L.WY + 1], a * project(w), atol=1e-12)


@given(walls(), st.booleans())
def test_elastic_smooth_wall_conserves_energy(pw, direct):
    P, n = pw
    if direct:
        P2 = P.copy()
        wall_impulse(P2, 0, n[0], n[1], 1.0, -1.0)
    else:
        P2 = run_wall(P, n, 1.0, -1.0)
    assert energy(P2) == pytest.approx(energy(P), rel=1e-14)


@given(walls(), alphas)
def test_rough_wall_loses_energy(pw, alpha):
    P, n = pw
    t = np.array([-n[1], n[0]])
    v = P[0, L.VX:L.VY + 1]
    aw = P[0, L.RADIUS] * P[0, L.WX:L.WY + 1]
    assume(abs(v @ t) + abs(aw @ t) > 1e-3)
    assert energy(run_wall(P, n, alpha, 1.0)) < energy(P)


def test_wall_constants_of_the_notes():
    """Spot values: head-on rolling sphere, α = 0, β = 0 (Table II 'normal impact' set-up)."""
    v = 0.3
    P = gf.State([[0.0, 0.0]], [[-v, 0.0]]).table.copy()
    gf.State.from_table(P).set_rolling()
    n = (1.0, 0.0)
    P2 = P.copy()
    constant_wall(P2, 0, n[0], n[1], 0.0, np.full(1, -np.inf), np.array([0.0, 0.0, 0.0]))
    # v' = 0; a ω' = (1 − c₃) a ω with c₃ = 1/(1+q) = 5/7
    assert np.allclose(P2[0, L.VX:L.VY + 1], 0.0, atol=1e-16)
    np.testing.assert_allclose(P2[0, L.WX:L.WY + 1], (2 / 7) * P[0, L.WX:L.WY + 1], rtol=1e-14)


# ----------------------------------------------------------------------------- velocity dependence


def bizon(vn, e0, v0):
    return e0 if vn >= v0 else 1 - (1 - e0) * (vn / v0) ** 0.75


@pytest.mark.parametrize("e0", [0.0, 0.5, 0.9])
def test_velocity_dependent_normal_restitution(e0):
    rule = gf.VelocityDependentRestitution(e0=e0, v0=0.2, beta0=-1.0, mu=0.5, t_contact=0.0)
    pair = rule.kernels()["pair"]
    wall = rule.kernels()["wall"]
    ratios = []
    for vn in np.logspace(-10, 1, 45):
        P = gf.State([[0.0, 0.0], [-0.005, 0.0]], [[-vn, 0.0], [0.0, 0.0]]).table.copy()
        pair(P, 0, 1, 1.0, 0.0, 0.0, np.full(2, -np.inf), rule.params())
        r = -(P[0, L.VX] - P[1, L.VX]) / (-vn)
        assert r == pytest.approx(bizon(vn, e0, 0.2), rel=1e-12, abs=1e-15)
        Pw = gf.State([[0.0, 0.0]], [[-vn, 0.0]]).table.copy()
        wall(Pw, 0, 1.0, 0.0, 0.0, np.full(1, -np.inf), rule.params())
        assert Pw[0, L.VX] / vn == pytest.approx(bizon(vn, e0, 0.2), rel=1e-12, abs=1e-15)
        ratios.append(r)
    ratios = np.array(ratios)
    assert np.all(np.diff(ratios) <= 1e-15)  # restitution falls with impact speed
    assert abs(ratios[0] - 1) < 1e-6  # → 1 as v_n → 0
    np.testing.assert_allclose(ratios[np.logspace(-10, 1, 45) >= 0.2], e0, rtol=1e-14, atol=1e-15)


def impulses(P, P2, n, wall=False):
    """(J_n, |J_t|) on sphere 0 recovered from its changes: in-plane from Δv, vertical from Δω."""
    m, a, inertia = P[0, L.MASS], P[0, L.RADIUS], P[0, L.INERTIA]
    t = np.array([-n[1], n[0]])
    dv = P2[0, L.VX:L.VY + 1] - P[0, L.VX:L.VY + 1]
    dw = P2[0, L.WX:L.WY + 1] - P[0, L.WX:L.WY + 1]
    jz = inertia * (dw @ t) / a
    return m * (dv @ n), math.hypot(m * (dv @ t), jz)


@given(pairs(), st.floats(0.0, 1.0), st.floats(0.05, 0.5), betas, st.floats(0.0, 2.0))
def test_walton_cap_pair(pn, e0, v0, beta0, mu):
    P, n = pn
    rule = gf.VelocityDependentRestitution(e0=e0, v0=v0, beta0=beta0, mu=mu, t_contact=0.0)
    P2 = P.copy()
    rule.kernels()["pair"](P2, 0, 1, n[0], n[1], 0.0, np.full(2, -np.inf), rule.params())
    vn, vt, vz = contact_parts(P, n)
    inv_mu, K = reduced(P)
    e = bizon(abs(vn), e0, v0)
    jn, jt = impulses(P, P2, n)
    assert jn == pytest.approx(-(1 + e) * vn / inv_mu, rel=1e-10)
    tol = 1e-13 * float(np.sum(P[:, L.MASS] * (1 + np.abs(P[:, L.VX:L.VY + 1]).sum(axis=1))))  # round-off, kg m/s
    assert jt <= mu * abs(jn) * (1 + 1e-10) + tol
    # Walton: the tangential impulse of β0, capped by the Coulomb cone
    assert jt == pytest.approx(min((1 + beta0) * math.hypot(vt, vz) / K, mu * abs(jn)), rel=1e-9, abs=tol)
    assert energy(P2) <= energy(P) * (1 + 1e-13)
    np.testing.assert_allclose(momentum(P2), momentum(P), rtol=0, atol=1e-13 * scale_p(P))


@given(walls(), st.floats(0.0, 1.0), st.floats(0.05, 0.5), betas, st.floats(0.0, 2.0))
def test_walton_cap_wall(pw, e0, v0, beta0, mu):
    P, n = pw
    rule = gf.VelocityDependentRestitution(e0=e0, v0=v0, beta0=beta0, mu=mu, t_contact=0.0)
    P2 = P.copy()
    rule.kernels()["wall"](P2, 0, n[0], n[1], 0.0, np.full(1, -np.inf), rule.params())
    t = np.array([-n[1], n[0]])
    vn = P[0, L.VX:L.VY + 1] @ n
    vct = math.hypot(P[0, L.VX:L.VY + 1] @ t, P[0, L.RADIUS] * (P[0, L.WX:L.WY + 1] @ t))
    inv_mu, K = reduced(P, wall=True)
    e = bizon(abs(vn), e0, v0)
    jn, jt = impulses(P, P2, n)
    assert jn == pytest.approx(-(1 + e) * vn / inv_mu, rel=1e-10)
    tol = 1e-13 * float(np.sum(P[:, L.MASS] * (1 + np.abs(P[:, L.VX:L.VY + 1]).sum(axis=1))))  # round-off, kg m/s
    assert jt <= mu * abs(jn) * (1 + 1e-10) + tol
    assert jt == pytest.approx(min((1 + beta0) * vct / K, mu * abs(jn)), rel=1e-9, abs=tol)
    assert energy(P2) <= energy(P) * (1 + 1e-13)


# ----------------------------------------------------------------------------- sustained contact


@st.composite
def pressed_pairs(draw, equal_radii=False):
    P, n = draw(pairs())
    if equal_radii:
        a, m = P[0, L.RADIUS], P[0, L.MASS]
        P[1, L.RADIUS] = a
        P[1, L.INERTIA] = Q * P[1, L.MASS] * a * a
        del m
    acc = np.array([[draw(st.floats(-3, 3)), draw(st.floats(-3, 3))], [draw(st.floats(-3, 3)), draw(st.floats(-3, 3))]])
    P[:, L.AX:L.AY + 1] = acc
    return P, n


NEVER = np.full(2, -np.inf)  # tlast: no earlier collision


@given(pressed_pairs(), st.floats(0.0, 1e-2), st.floats(0.0, 1e-3), st.floats(0.0, 2e-3), st.floats(0.0, 2e-3))
def test_sustained_contact_trigger_condition(pn, vn_after, t_contact, ago_i, ago_j):
    """Merges iff t_contact > 0 and either the accelerations press the pair (A_n < 0) with
    2 v_n'/|A_n| < t_contact or both spheres collided less than t_contact ago, or both collided less
    than t_contact ago and the collision is dissipative (v_n' < |v_n|: a multi-body contact)."""
    P, n = pn
    t = 1.0
    an = (P[0, L.AX:L.AY + 1] - P[1, L.AX:L.AY + 1]) @ n
    vn = (P[0, L.VX:L.VY + 1] - P[1, L.VX:L.VY + 1]) @ n
    for tlast in (NEVER, np.array([t - ago_i, t - ago_j])):
        pressed = an < 0 and 2 * vn_after < -an * t_contact
        recent = t - tlast[0] < t_contact and t - tlast[1] < t_contact
        multi_body = recent and vn_after < -vn
        expected = t_contact > 0 and ((an < 0 and (pressed or recent)) or multi_body)
        P2 = P.copy()
        merged = sustained_contact(P2, 0, 1, n[0], n[1], vn_after, t_contact, t, tlast)
        assert merged == expected
        if not merged:
            np.testing.assert_array_equal(P2, P)


@given(walls(), st.floats(-3, 3), st.floats(-3, 3), st.floats(0.0, 1e-2), st.floats(0.0, 1e-3))
def test_sustained_wall_contact(pw, ax, ay, vn_after, t_contact):
    """A sphere pressed into the wall (A·n < 0, 2 v_n'/|A·n| < t_contact) stops there."""
    P, n = pw
    P[0, L.AX:L.AY + 1] = ax, ay
    an = ax * n[0] + ay * n[1]
    expected = t_contact > 0 and an < 0 and 2 * vn_after < -an * t_contact
    P2 = P.copy()
    assert sustained_wall_contact(P2, 0, n[0], n[1], vn_after, t_contact) == expected
    if expected:
        np.testing.assert_array_equal(P2[0, [L.VX, L.VY, L.WX, L.WY]], 0.0)
        assert energy(P2) <= energy(P)
    else:
        np.testing.assert_array_equal(P2, P)


@given(walls(), st.floats(-3, 3), st.floats(-3, 3), st.floats(0.0, 1e-2), st.floats(0.0, 1e-3))
def test_sustained_wall_slide(pw, ax, ay, vn_after, t_contact):
    """``slide``: same trigger as stopping; the wall takes v·n and ω·t̂ (t̂ = ẑ × n) and nothing else.

    Closed forms: v' = v − (v·n) n (momentum along the wall kept), ω' = ω − (ω·t̂) t̂ (ω·n and ω_z
    kept), so the slip velocity u = v − a ω × ẑ has no normal part; energy removed
    ½ m (v·n)² + ½ I (ω·t̂)² ≥ 0."""
    P, n = pw
    P[0, L.AX:L.AY + 1] = ax, ay
    P[0, L.WZ] = 3.0
    an = ax * n[0] + ay * n[1]
    expected = t_contact > 0 and an < 0 and 2 * vn_after < -an * t_contact
    P2 = P.copy()
    assert sustained_wall(P2, 0, n[0], n[1], vn_after, t_contact, True) == expected
    if not expected:
        np.testing.assert_array_equal(P2, P)
        return
    t = np.array([-n[1], n[0]])
    v, w = P[0, L.VX:L.VY + 1], P[0, L.WX:L.WY + 1]
    v2, w2 = P2[0, L.VX:L.VY + 1], P2[0, L.WX:L.WY + 1]
    a, m, inertia = P[0, L.RADIUS], P[0, L.MASS], P[0, L.INERTIA]
    scale_v = np.abs(v).sum() + a * np.abs(w).sum()
    np.testing.assert_allclose(v2, (v @ t) * t, rtol=0, atol=1e-15 * scale_v)
    np.testing.assert_allclose(a * w2, a * (w @ n) * n, rtol=0, atol=1e-15 * scale_v)
    assert abs(v2 @ n) <= 1e-15 * scale_v
    u = v2 - a * np.array([w2[1], -w2[0]])
    assert abs(u @ n) <= 1e-15 * scale_v
    assert P2[0, L.WZ] == 3.0
    others = [c for c in range(L.NCOL) if c not in (L.VX, L.VY, L.WX, L.WY)]
    np.testing.assert_array_equal(P2[0, others], P[0, others])
    removed = energy(P) - energy(P2)
    closed = 0.5 * m * (v @ n) ** 2 + 0.5 * inertia * (w @ t) ** 2
    assert removed >= 0.0
    assert removed == pytest.approx(closed, rel=1e-9, abs=1e-15 * energy(P))


@pytest.mark.parametrize("rule", [gf.ConstantRestitution(0.5, 0.3), gf.VelocityDependentRestitution()])
@pytest.mark.parametrize("mode", ["stop", "slide"])
def test_rules_wall_kernel_follow_sustained_wall(rule, mode):
    """Both rules' wall kernels honour ``sustained_wall``: a slow, pressed impact on the wall x = 0
    (n = +x̂) stops the sphere or leaves it (v_y, ω_x) and removes v_x, ω_y; a fast one bounces."""
    rule = attrs.evolve(rule, sustained_wall=mode)
    assert rule.sustained_wall == mode
    def collide(vx):
        P = table([[0.0, 0.0]], [[vx, 0.2]], [[30.0, -50.0]])
        P[0, L.AX] = -2.0  # pressed into the wall by the substrate
        rule.kernels()["wall"](P, 0, 1.0, 0.0, 0.0, np.full(1, -np.inf), rule.params())
        return P[0, [L.VX, L.VY, L.WX, L.WY]]
    slow = collide(-1e-7)
    np.testing.assert_array_equal(slow, [0.0, 0.0, 0.0, 0.0] if mode == "stop" else [0.0, 0.2, 30.0, 0.0])
    fast = collide(-0.1)
    assert fast[0] > 0.0  # an ordinary bounce either way


def test_sustained_wall_setting_is_validated():
    for rule in (gf.ConstantRestitution, gf.VelocityDependentRestitution):
        assert rule().sustained_wall == "stop"
        with pytest.raises(ValueError, match=r"sustained_wall = 'glide' is not allowed: choose one of 'stop', 'slide'"):
            rule(sustained_wall="glide")


@given(pressed_pairs(equal_radii=True), st.booleans())
def test_sustained_contact_conserves_momenta_equal_radii(pn, _):
    P, n = pn
    an = (P[0, L.AX:L.AY + 1] - P[1, L.AX:L.AY + 1]) @ n
    assume(an < -1e-3)
    P2 = P.copy()
    assert sustained_contact(P2, 0, 1, n[0], n[1], 0.0, 1.0, 0.0, NEVER)
    np.testing.assert_allclose(momentum(P2), momentum(P), rtol=0, atol=1e-13 * scale_p(P))
    spin_l = (P[:, L.INERTIA, None] * P[:, L.WX:L.WY + 1]).sum(axis=0)
    spin_l2 = (P2[:, L.INERTIA, None] * P2[:, L.WX:L.WY + 1]).sum(axis=0)
    scale = np.abs(P[:, L.INERTIA, None] * P[:, L.WX:L.WY + 1]).sum()
    np.testing.assert_allclose(spin_l2, spin_l, rtol=0, atol=1e-13 * scale)
    assert energy(P2) <= energy(P) * (1 + 1e-13)
    # a rigid doublet: one velocity and one spin
    np.testing.assert_array_equal(P2[0, L.VX:L.VY + 1], P2[1, L.VX:L.VY + 1])
    np.testing.assert_allclose(P2[0, L.WX:L.WY + 1], P2[1, L.WX:L.WY + 1], rtol=1e-14, atol=0)


@given(pressed_pairs(), st.booleans())
def test_sustained_contact_unequal_spheres(pn, _):
    """Unequal radii: common v and a ω, the documented weighted means (Σ m v, Σ (I/a) ω kept)."""
    P, n = pn
    an = (P[0, L.AX:L.AY + 1] - P[1, L.AX:L.AY + 1]) @ n
    assume(an < -1e-3)
    P2 = P.copy()
    assert sustained_contact(P2, 0, 1, n[0], n[1], 0.0, 1.0, 0.0, NEVER)
    np.testing.assert_allclose(momentum(P2), momentum(P), rtol=0, atol=1e-13 * scale_p(P))
    k = P[:, L.INERTIA] / P[:, L.RADIUS]
    lw = (k[:, None] * P[:, L.WX:L.WY + 1]).sum(axis=0)
    lw2 = (k[:, None] * P2[:, L.WX:L.WY + 1]).sum(axis=0)
    np.testing.assert_allclose(lw2, lw, rtol=0, atol=1e-13 * np.abs(k[:, None] * P[:, L.WX:L.WY + 1]).sum())
    assert energy(P2) <= energy(P) * (1 + 1e-13)
    aw = P2[:, L.RADIUS, None] * P2[:, L.WX:L.WY + 1]
    np.testing.assert_allclose(aw[0], aw[1], rtol=1e-13, atol=1e-16)


def test_constant_rule_merges_pressed_slow_pair_only():
    """The built-in rule uses sustained contact for a pressed, slow impact and the impulse otherwise."""
    rule = gf.ConstantRestitution(0.5, -1.0, t_contact=1e-5)
    def collide(vn, press):
        P = gf.State([[0.0, 0.0], [-0.005, 0.0]], [[-vn, 0.0], [0.0, 0.0]]).table.copy()
        P[0, L.AX] = -press  # sphere 0 pushed towards 1: relative normal acceleration −press
        constant_pair(P, 0, 1, 1.0, 0.0, 0.0, NEVER, rule.params())
        return P
    # 2 α v_n / press < t_contact → doublet (common velocity)
    P = collide(1e-6, 1.0)
    assert P[0, L.VX] == P[1, L.VX] == pytest.approx(-0.5e-6, rel=1e-12)
    # faster impact: ordinary impulse, relative velocity reverses to −α v_n
    P = collide(1e-3, 1.0)
    assert P[0, L.VX] - P[1, L.VX] == pytest.approx(0.5e-3, rel=1e-12)
    # not pressed: ordinary impulse even when slow
    P = collide(1e-6, -1.0)
    assert P[0, L.VX] - P[1, L.VX] == pytest.approx(0.5e-6, rel=1e-12)
