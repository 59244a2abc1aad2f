"""Grazing collisions: a contact happens if and only if the gap along the unperturbed path goes negative.

Each case builds two spheres (or a sphere and a wall) whose minimum gap along the trajectory they
would follow without colliding is ``±ε`` times the contact distance (σ = a_i + a_j for a pair, the
radius a for a wall), for ε = 1e-12 … 1e-6, on straight lines (no substrate) and on quadratic
paths (constant rolling deceleration, a slip under kinetic friction, a sphere that stops or turns
round exactly at its closest point). The geometry is built backwards from the point of closest
approach with closed forms; the minimum gap of the floating-point start state the engine receives
is then recomputed in exact rational arithmetic (``fractions``) from the polynomial path, so the
expected answer never comes from granframe's root finder. Both schedulers must agree with it.

Decided range: all ε in [1e-12, 1e-6] for these families. The engine's round-off rules
(docs/engine.md) cannot blur them: at first contact a −ε graze approaches at
≈ sqrt(2ε)·|Δv| (straight, ≥ 1.4e-6 of the speed) or sqrt(2 |A| ε σ) (≥ 1e-8 m/s for the
decelerations used), far above the approach floor (1e-12 m/s, or 1e-12 of the speeds), and the
overlap budget (1e-10 σ) applies only to pairs that touch and do not approach when predicted,
which no case here does (they start ≥ 1σ apart and approach). Position round-off (~1e-17 m at
0.1 m) is ≤ 1 % of the smallest gap tested (5e-15 m). Not covered, because the rules leave it
undecided by design: a pair that *starts* touching with zero normal speed and is pressed in by
less than 1e-10 σ before its segments end (no event by the overlap budget).

Measured below the tested range (a probe, not part of the test): both schedulers agree with the
exact answer for ε = 1e-13 and 1e-14 in every family; at ε ≲ 1e-15 (5e-18 m) the gap is below the
spacing of the coordinates themselves (1.4e-17 m at 0.1 m), the float start state no longer has
the designed gap, and the answer is round-off.

Cost: ~2 s per scheduler after the compiled loops are cached (first compile ~10 s per strategy set).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import granframe as gf

G = 9.80665  #: the engine's default gravity, m/s²
MU_R = 0.0025
MU_K = 0.232
EPSILONS = [1e-12, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6]
SIGNS = [+1, -1]
SCHEDULERS = ["compiled", "reference"]
BOX = (0.2, 0.2)


def exact(x) -> Fraction:
    return Fraction(float(x))


def poly_min(coeffs, t_star, lo, hi):
    """Exact minimum (Fraction) of the polynomial Σ c_k t^k on [lo, hi] near its critical point t_star.

    Newton steps on the derivative in exact arithmetic from ``t_star``; the minimum is the value at
    the refined critical point if it lies in [lo, hi], else at the nearer end.
    """
    c = [Fraction(x) for x in coeffs]
    d1 = [k * c[k] for k in range(1, len(c))]
    d2 = [k * d1[k] for k in range(1, len(d1))]

    def ev(p, t):
        return sum(ck * t**k for k, ck in enumerate(p))

    t = Fraction(t_star)
    for _ in range(3):
        t = t - ev(d1, t) / ev(d2, t)
        t = Fraction(float(t))  # keep the rationals small; the last step is exact enough
    t = min(max(t, Fraction(lo)), Fraction(hi))
    return ev(c, t)


def pair_gap_poly(p_i, v_i, A_i, p_j, v_j, A_j):
    """Exact coefficients of |Δr(t)|² for Δr = Δp + Δv t + ½ ΔA t² (Fractions of the float inputs)."""
    dp = [exact(p_i[k]) - exact(p_j[k]) for k in range(2)]
    dv = [exact(v_i[k]) - exact(v_j[k]) for k in range(2)]
    da = [(exact(A_i[k]) - exact(A_j[k])) / 2 for k in range(2)]
    dot = lambda x, y: x[0] * y[0] + x[1] * y[1]  # noqa: E731
    return [dot(dp, dp), 2 * dot(dp, dv), dot(dv, dv) + 2 * dot(dp, da), 2 * dot(dv, da), dot(da, da)]


def rolling_acceleration(v, decel):
    """Constant acceleration of a rolling sphere: −decel v̂ (m/s²), as floats from the float velocity."""
    s = math.sqrt(v[0] ** 2 + v[1] ** 2)
    return (-decel * v[0] / s, -decel * v[1] / s)


def rolling_spins(v, a):
    """Horizontal spin of a sphere rolling with velocity v: a ω = ẑ × v."""
    return (-v[1] / a, v[0] / a)


def unit(angle):
    return np.array([math.cos(angle), math.sin(angle)])


# ----------------------------------------------------------------------------- the cases
# Each builder returns (state, substrate, kind, until, relative exact minimum gap).


def straight_pair(eps, sign, rng):
    """Both spheres on straight lines (no substrate); closest approach at t* = 0.05 s."""
    a_i, a_j = 0.0025, 0.002
    sigma = a_i + a_j
    t_star = 0.05
    v_i = 0.3 * unit(rng.uniform(0, 2 * math.pi))
    v_j = 0.2 * unit(rng.uniform(0, 2 * math.pi))
    w = v_i - v_j
    perp = np.array([-w[1], w[0]]) / np.hypot(*w)
    centre = np.array([0.1, 0.1])
    p_i = centre + 0.5 * sigma * (1 + sign * eps) * perp - v_i * t_star
    p_j = centre - 0.5 * sigma * (1 + sign * eps) * perp - v_j * t_star
    state = gf.State([p_i, p_j], [v_i, v_j], radius=[a_i, a_j])
    until = 1.5 * t_star
    g = poly_min(pair_gap_poly(p_i, v_i, (0, 0), p_j, v_j, (0, 0)), t_star, 0, until)
    return state, gf.NoSubstrate(), "pair", until, (g - Fraction(sigma) ** 2) / (2 * Fraction(sigma) ** 2)


def rolling_pair(eps, sign, rng):
    """Two rolling spheres decelerating at μ_r g along different directions (curved relative path)."""
    a = 0.0025
    sigma = 2 * a
    d = MU_R * G
    t_star = 0.05
    e_i, e_j = unit(rng.uniform(0, 2 * math.pi)), unit(rng.uniform(0, 2 * math.pi))
    s_i, s_j = 0.3, 0.15  # speeds at t*, m/s
    w = s_i * e_i - s_j * e_j
    perp = np.array([-w[1], w[0]]) / np.hypot(*w)
    centre = np.array([0.1, 0.1])
    # speed at t* is s, at 0 it is s + d t*; displacement 0 → t* is ê (s t* + ½ d t*²)
    p_i = centre + 0.5 * sigma * (1 + sign * eps) * perp - e_i * (s_i * t_star + 0.5 * d * t_star**2)
    p_j = centre - 0.5 * sigma * (1 + sign * eps) * perp - e_j * (s_j * t_star + 0.5 * d * t_star**2)
    v_i, v_j = (s_i + d * t_star) * e_i, (s_j + d * t_star) * e_j
    state = gf.State([p_i, p_j], [v_i, v_j], [rolling_spins(v_i, a), rolling_spins(v_j, a)], radius=a)
    until = 1.5 * t_star
    coeffs = pair_gap_poly(p_i, v_i, rolling_acceleration(v_i, d), p_j, v_j, rolling_acceleration(v_j, d))
    g = poly_min(coeffs, t_star, 0, until)
    return state, gf.RollingFriction(mu_r=MU_R), "pair", until, (g - Fraction(sigma) ** 2) / (2 * Fraction(sigma) ** 2)


def rolling_stop_pair(eps, sign, rng):
    """A rolling sphere that stops, head-on, exactly at gap ±ε σ from a resting sphere of another size."""
    a_i, a_j = 0.0025, 0.003
    sigma = a_i + a_j
    d = MU_R * G
    e = unit(rng.uniform(0, 2 * math.pi))
    s0 = 0.05  # m/s; stops after s0/d ≈ 2 s, 51 mm further
    p_j = np.array([0.1, 0.1])
    p_i = p_j - e * (sigma * (1 + sign * eps) + s0**2 / (2 * d))
    v_i = s0 * e
    state = gf.State([p_i, p_j], [v_i, (0, 0)], [rolling_spins(v_i, a_i), (0, 0)], radius=[a_i, a_j])
    speed = math.sqrt(v_i[0] ** 2 + v_i[1] ** 2)
    t_end = speed / d  # the engine's stop time for this float state
    coeffs = pair_gap_poly(p_i, v_i, rolling_acceleration(v_i, d), p_j, (0, 0), (0, 0))
    g = poly_min(coeffs, t_end, 0, t_end)
    return (state, gf.RollingFriction(mu_r=MU_R), "pair", t_end + 1.0,
            (g - Fraction(sigma) ** 2) / (2 * Fraction(sigma) ** 2))


def slip_parabola_pair(eps, sign, rng):
    """A sphere slipping under kinetic friction (parabolic path, û ∦ v) grazing a resting sphere."""
    a = 0.0025
    sigma = 2 * a
    fk = MU_K * G
    k = 1 + 1 / 0.4  # |u| falls at k μ_k g for a solid sphere
    t_star = 0.05
    v_star = 0.3 * unit(rng.uniform(0, 2 * math.pi))
    u_hat = unit(rng.uniform(0, 2 * math.pi))
    u_star = 0.5 * u_hat  # still slipping at t*: 0.5/(k fk) ≈ 0.063 s of slip left
    A = -fk * u_hat
    n_hat = np.array([-v_star[1], v_star[0]]) / np.hypot(*v_star)
    p_j = np.array([0.1, 0.1])
    p_i_star = p_j + sigma * (1 + sign * eps) * n_hat
    v0 = v_star - A * t_star
    p_i = p_i_star - v0 * t_star - 0.5 * A * t_star**2
    u0 = u_star + k * fk * t_star * u_hat
    # u = v − a ω × ẑ = (v_x − a ω_y, v_y + a ω_x)  ⇒  ω = ((u_y − v_y)/a, (v_x − u_x)/a)
    w0 = ((u0[1] - v0[1]) / a, (v0[0] - u0[0]) / a)
    state = gf.State([p_i, p_j], [v0, (0, 0)], [w0, (0, 0)], radius=a)
    # the acceleration the substrate gives the float start state: −μ_k g û0 with û0 from the table
    ux, uy = state.slip_velocities()[0]
    un = math.sqrt(ux * ux + uy * uy)
    A_f = (-fk * ux / un, -fk * uy / un)
    until = 1.2 * t_star
    g = poly_min(pair_gap_poly(p_i, v0, A_f, p_j, (0, 0), (0, 0)), t_star, 0, until)
    return (state, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K), "pair", until,
            (g - Fraction(sigma) ** 2) / (2 * Fraction(sigma) ** 2))


def rolling_stop_wall(eps, sign, rng):
    """A sphere rolling obliquely towards the wall x = 0 that stops at gap ±ε a from it."""
    a = 0.0025
    d = MU_R * G
    e = unit(math.pi + rng.uniform(-1.0, 1.0))  # heading towards x = 0
    s0 = 0.05
    stop_point = np.array([a * (1 + sign * eps), 0.1])
    p0 = stop_point - e * s0**2 / (2 * d)
    v0 = s0 * e
    state = gf.State([p0], [v0], [rolling_spins(v0, a)], radius=a)
    speed = math.sqrt(v0[0] ** 2 + v0[1] ** 2)
    ax = -d * v0[0] / speed
    t_end = speed / d
    g = poly_min([exact(p0[0]) - exact(a), exact(v0[0]), exact(ax) / 2], t_end, 0, t_end)
    return state, gf.RollingFriction(mu_r=MU_R), "wall", t_end + 1.0, g / exact(a)


def slip_turnaround_wall(eps, sign, rng):
    """A sphere slipping towards x = 0 while rolling along it, turned round by kinetic friction at gap ±ε a."""
    a = 0.0025
    fk = MU_K * G
    vx = -0.2  # towards the wall; friction −μ_k g û with û = −x̂ turns it round after 0.2/fk ≈ 0.088 s
    vy = rng.uniform(-0.3, 0.3)
    t_turn = -vx / fk
    x0 = a * (1 + sign * eps) + vx**2 / (2 * fk)
    u0 = (-0.8, 0.0)  # slip towards the wall: lasts 0.8/(3.5 fk) ≈ 0.1 s > t_turn
    w0 = ((u0[1] - vy) / a, (vx - u0[0]) / a)
    state = gf.State([(x0, 0.1)], [(vx, vy)], [w0], radius=a)
    ux, uy = state.slip_velocities()[0]
    ax = -fk * ux / math.sqrt(ux * ux + uy * uy)
    until = 1.1 * t_turn
    g = poly_min([exact(x0) - exact(a), exact(vx), exact(ax) / 2], t_turn, 0, until)
    return state, gf.RollingKineticFriction(mu_r=MU_R, mu_k=MU_K), "wall", until, g / exact(a)


CASES = {
    "straight_pair": straight_pair,
    "rolling_pair": rolling_pair,
    "rolling_stop_pair": rolling_stop_pair,
    "slip_parabola_pair": slip_parabola_pair,
    "rolling_stop_wall": rolling_stop_wall,
    "slip_turnaround_wall": slip_turnaround_wall,
}


def first_collision(sim, until):
    """Step event by event until the first pair or wall event (returns the state then) or ``until`` (None)."""
    while sim.time < until:
        before = sim.event_counts
        sim.run(until=until, max_events=1)
        after = sim.event_counts
        if after["pair"] > before["pair"] or after["wall"] > before["wall"]:
            return sim.last_event, sim.state
    return None, None


@pytest.mark.parametrize("scheduler", SCHEDULERS)
@pytest.mark.parametrize("case", list(CASES))
def test_grazing_hit_iff_gap_negative(case, scheduler):
    rng = np.random.default_rng(sorted(CASES).index(case))
    failures = []
    for eps in EPSILONS:
        for sign in SIGNS:
            state, substrate, kind, until, rel_gap = CASES[case](eps, sign, rng)
            # the float start state really has the designed minimum gap (exact arithmetic, not the engine)
            assert float(rel_gap) == pytest.approx(sign * eps, rel=0.05), (case, eps, sign, float(rel_gap))
            boundary = gf.Walls(BOX, alpha=0.9, beta=-0.85) if kind == "wall" else gf.Periodic(BOX)
            sim = gf.Simulation(state, gf.ConstantRestitution(0.9, -0.85), substrate, boundary, scheduler=scheduler)
            event, at = first_collision(sim, until)
            hit = event is not None
            if hit != (rel_gap < 0):
                failures.append(f"eps={eps:g} sign={sign:+d}: {'hit' if hit else 'miss'} at t={sim.time!r}")
                continue
            if hit:
                assert event[0] == kind
                # the event is at contact: the separation equals the contact distance to round-off
                if kind == "pair":
                    sep = float(np.hypot(*(at.positions[0] - at.positions[1])))
                    contact = float(at.radius.sum())
                else:
                    sep, contact = float(at.positions[0, 0]), float(at.radius[0])
                assert abs(sep - contact) <= 1e-12 * contact + 1e-16, (case, eps, sep - contact)
            else:
                assert sim.event_counts["pair"] == 0 and sim.event_counts["wall"] == 0
    assert not failures, f"{case} ({scheduler}): " + "; ".join(failures)
