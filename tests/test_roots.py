"""Robust earliest-contact times (granframe.core.roots.first_contact) against independent roots, and
the closed form of a gap of degree ≤ 2 (walls, cell faces) against the general bracketed search.

References: quartics built from chosen roots (the answer is known exactly), numpy.roots with a
sign check, dense sampling of the gap, and the closed-form roots of quadratics. The criterion is
Bannerman et al.'s: a touching or overlapping pair that approaches collides now (s = lo); one that
recedes does not. Units: the polynomial variable s is a time (s) and the gap is in m or m².
"""

import math

import numpy as np
import pytest
from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st

from granframe.core import roots
from granframe.core.roots import first_contact, quadratic_contact

INF = math.inf


def poly(c, s):
    return sum(ck * s**k for k, ck in enumerate(c))


def reference_contact(c, lo, hi, g_roots=None):
    """First s in [lo, hi] of the set {g(s) ≤ 0 and g decreasing}, from its candidate points.

    The candidates are lo, the real roots of g (``g_roots`` if known exactly, else numpy.roots)
    and the critical points of g (numpy.roots of g′). Returns (s, kind) with kind "lo", "root"
    or "max" (an overlapping stretch that turns to approach), or (inf, None). Calls
    ``hypothesis.assume`` to skip the ill-conditioned cases (a candidate with g or g′ ≈ 0 by chance).
    """
    g = np.polynomial.Polynomial(c)
    dg = g.deriv()
    scale = sum(abs(ck) * max(1.0, abs(lo), abs(hi)) ** k for k, ck in enumerate(c))

    def real_roots(pol):
        coef = np.trim_zeros(pol.coef, "b")
        if len(coef) < 2:
            return []
        return [r.real for r in np.roots(coef[::-1]) if abs(r.imag) <= 1e-9 * (1 + abs(r))]

    roots = real_roots(g) if g_roots is None else list(g_roots)
    crit = real_roots(dg)
    assume(all(abs(r - e) > 1e-6 * (1 + abs(r)) for r in crit for e in (lo, hi)))
    cands = [(lo, "lo")] + [(r, "root") for r in roots if lo < r <= hi] + [(r, "max") for r in crit if lo < r < hi]
    for p, kind in sorted(cands):
        assume(abs(dg(p)) > 1e-6 * scale or kind == "max")
        assume(abs(g(p)) > 1e-6 * scale or kind == "root")
        d = 1e-7 * (1 + abs(p))
        after = dg(min(p + d, hi)) if p < hi else dg(p)
        if (kind == "root" or g(p) < 0) and after < 0:
            return p, kind
    return INF, None


finite = st.floats(-10.0, 10.0, allow_subnormal=False)


@st.composite
def quartics_from_roots(draw):
    """Quartic c4 Π(s − r_k) (or with one complex pair) with well separated roots; c4 may be tiny."""
    n_real = draw(st.sampled_from([0, 2, 4]))
    roots = sorted(draw(st.lists(st.floats(-5.0, 5.0), min_size=n_real, max_size=n_real)))
    assume(all(b - a > 1e-3 for a, b in zip(roots, roots[1:])))
    coeffs = np.array([1.0])
    for r in roots:
        coeffs = np.convolve(coeffs, [-r, 1.0])
    for _ in range((4 - n_real) // 2):
        re, im = draw(st.floats(-5, 5)), draw(st.floats(0.1, 5))
        coeffs = np.convolve(coeffs, [re * re + im * im, -2 * re, 1.0])
    scale = draw(st.sampled_from([1.0, 1e-3, 1e3, 1.0, -1.0]))
    c = coeffs * scale
    return tuple(float(x) for x in c), roots


@given(quartics_from_roots(), st.floats(-5.0, 0.0), st.floats(0.5, 8.0))
def test_quartic_from_known_roots(cr, lo, width):
    c, roots = cr
    lo = min(lo, roots[0] - 0.5) if roots and lo > -2.5 else lo  # often a root inside the window
    hi = lo + width
    assume(all(abs(r - lo) > 1e-6 and abs(r - hi) > 1e-6 for r in roots))
    want, kind = reference_contact(c, lo, hi, g_roots=roots)
    event(f"contact: {kind}")
    got = first_contact(*c, lo, hi)
    if kind == "lo":
        assert got == lo
    elif want == INF:
        assert got == INF
    else:
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9)


def coefficients(smallest):
    """A polynomial coefficient: 0, or of magnitude ``smallest`` to 10, of either sign."""
    return st.one_of(st.just(0.0), st.floats(smallest, 10.0), st.floats(-10.0, -smallest))


# coefficients are 0 or of order one (tiny ones have their own test below)
coef = coefficients(1e-3)


@given(st.tuples(st.floats(1e-3, 10.0), coef, coef, coef, coef), st.floats(0.0, 10.0))
def test_random_quartic_against_numpy_roots_and_sampling(c, hi):
    """c0 > 0: apart at s = 0."""
    scale = sum(abs(ck) * max(1.0, hi) ** k for k, ck in enumerate(c))
    assume(abs(poly(c, hi)) > 1e-6 * scale)  # no root at the end of the window
    want, kind = reference_contact(c, 0.0, hi)
    event(f"contact: {kind}")
    got = first_contact(*c, 0.0, hi)
    if want == INF:
        assert got == INF
    else:
        assert got == pytest.approx(want, rel=1e-7, abs=1e-9)
        # the gap is positive on a dense grid before the contact
        grid = np.linspace(0.0, got, 4001)[:-1]
        assert np.all(poly(c, grid) > -1e-9 * scale)
        assert abs(poly(c, got)) <= 1e-9 * scale


@given(st.floats(1e-3, 10.0), st.floats(-10.0, 10.0), st.floats(-10.0, 10.0), st.floats(0.0, 100.0))
def test_quadratic_closed_form(c0, c1, c2, hi):
    got = first_contact(c0, c1, c2, 0.0, 0.0, 0.0, hi)
    # closed form, in the cancellation-free arrangement
    want = INF
    if c2 == 0:
        if c1 < 0:
            want = -c0 / c1
    else:
        disc = c1 * c1 - 4 * c2 * c0
        if disc >= 0:
            qq = -0.5 * (c1 + math.copysign(math.sqrt(disc), c1))
            cands = sorted(x for x in (qq / c2, c0 / qq if qq != 0 else INF) if x > 0)
            for x in cands:
                if c1 + 2 * c2 * x < 0:
                    want = x
                    break
    if want > hi:
        want = INF
    if want == INF:
        assert got == INF
    else:
        assert got == pytest.approx(want, rel=1e-12)


@settings(max_examples=400)  # about one in ten has its root inside the window
@given(st.one_of(st.floats(1e-3, 10.0), st.floats(-1e-3, 0.0)), st.floats(-10.0, 10.0), st.floats(-10.0, 10.0),
       st.floats(0.0, 1.0), st.floats(0.0, 100.0))
@example(0.0, 1.2280036235446456e-175, -1.3598759966874192e-176, 0.0, 10.0)  # g1² underflows: the root at 9.03
@example(0.5, 3e200, -2e200, 0.0, 10.0)  # g1² overflows
def test_quadratic_closed_form_agrees_with_the_bracketed_search(g0, g1, g2, lo, width):
    """A gap of degree ≤ 2 (a wall or a cell face; closed-form roots, as first_contact takes them) against
    the general search's roots (bracketed and refined by Newton steps) on the same pieces, split at the
    vertex: the same decisions (never, now, or within the window), the same root."""
    hi = lo + width
    got = quadratic_contact(g0, g1, g2, lo, hi)
    assert first_contact(g0, g1, g2, 0.0, 0.0, lo, hi) == got
    sc = -g1 / (2.0 * g2) if g2 != 0.0 else INF
    n, k = (1, sc) if lo < sc < hi else (0, INF)
    want = roots._scan4(g0, g1, g2, 0.0, 0.0, (lo, k, hi, hi, hi), n, hi)
    if want == INF or want == lo:
        assert got == want
    else:
        event("root inside the window")
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


#: a coefficient of a gap: 0 or of magnitude 1e-20 to 10, so that times 2ᵏ (|k| ≤ 700) it stays a normal float
_coefficients = coefficients(1e-20)


@settings(max_examples=300)
@given(_coefficients, _coefficients, _coefficients, st.floats(0.0, 1.0), st.floats(0.0, 100.0),
       st.integers(-700, 700))
@example(0.0, 1.0, -0.11, 0.0, 10.0, -580)  # 2⁻⁵⁸⁰: the squares of the scaled coefficients underflow
@example(0.5, 3.0, -2.0, 0.0, 10.0, 660)  # 2⁶⁶⁰: they overflow
def test_roots_of_quadratics_do_not_change_when_the_coefficients_are_scaled(g0, g1, g2, lo, width, k):
    """q0 + q1 s + q2 s² and the same times 2ᵏ have the same roots: both closed forms (a wall or cell face,
    quadratic_contact; the derivative's roots that split the general search, _quadratic_roots_in) must
    give the same numbers for both, however far 2ᵏ takes g1² and g2 g0 out of float64's range."""
    hi = lo + width
    f = math.ldexp(1.0, k)
    assert quadratic_contact(g0 * f, g1 * f, g2 * f, lo, hi) == quadratic_contact(g0, g1, g2, lo, hi)
    assert roots._quadratic_roots_in(g0 * f, g1 * f, g2 * f, lo, hi) == roots._quadratic_roots_in(g0, g1, g2, lo, hi)


@pytest.mark.parametrize("c0", [0.0, -1e-18, -1e-12])
@pytest.mark.parametrize("shape", ["linear", "quadratic", "quartic"])
def test_touching_and_approaching_collides_now(c0, shape):
    c = {"linear": (c0, -1.0, 0.0, 0.0, 0.0), "quadratic": (c0, -1e-3, 1.0, 0.0, 0.0),
         "quartic": (c0, -2.0, 1.0, 0.3, 0.25)}[shape]
    assert first_contact(*c, 0.0, 10.0) == 0.0
    assert first_contact(*c, 0.0, INF if shape != "quartic" else 1e12) == 0.0


@pytest.mark.parametrize("c0", [0.0, -1e-18, -1e-12])
def test_touching_and_receding_never_collides(c0):
    # receding at constant relative velocity: |Δr|² − σ² = c0 + c1 s + c2 s², c1 > 0, c2 > 0
    assert first_contact(c0, 1e-3, 1.0, 0.0, 0.0, 0.0, INF) == INF
    # receding wall gap (linear) and receding, then decelerating back: the return is a later contact
    assert first_contact(c0, 1.0, 0.0, 0.0, 0.0, 0.0, INF) == INF
    s = first_contact(c0, 1.0, -1.0, 0.0, 0.0, 0.0, INF)
    assert s == pytest.approx(1.0, rel=1e-9)  # g = s − s² returns to zero at s = 1, approaching
    # quartic: receding, comes back later (accelerations pull the pair together)
    c = (c0, 2.0, -1.0, -0.5, 0.0)
    s = first_contact(*c, 0.0, 10.0)
    assert s > 0.1
    assert abs(poly(c, s)) < 1e-12


def test_pressed_pair_at_rest_relative_velocity():
    """Touching with zero relative velocity: collides now only if the accelerations press it."""
    assert first_contact(0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0) == 0.0  # pressed
    assert first_contact(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0) == INF  # pulled apart
    assert first_contact(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0) == INF  # nothing happens


@pytest.mark.parametrize("c4", [1e-30, -1e-30, 1e-22])
@pytest.mark.parametrize("c3", [0.0, 1e-25, -1e-20])
def test_tiny_leading_coefficients(c4, c3):
    """Nearly equal accelerations: a quartic that is a quadratic in all but round-off."""
    # quadratic part: gap 1e-6 m², closing at 1e-3, relative 'acceleration' term 1e-4: root near 1e-3 s
    c0, c1, c2 = 1e-6, -1e-3, 1e-4
    large = (-c1 + math.sqrt(c1 * c1 - 4 * c2 * c0)) / (2 * c2)
    want = c0 / (c2 * large)  # the small root, cancellation-free
    got = first_contact(c0, c1, c2, c3, c4, 0.0, 1e3)
    assert got == pytest.approx(want, rel=1e-9)


def test_root_beyond_window_and_near_miss():
    assert first_contact(1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.5) == INF  # root at 1 > hi
    assert first_contact(1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx(1.0)
    # |Δr|² − σ² with a minimum above zero: a near miss
    assert first_contact(1.0, -2.0, 1.0 + 1e-9, 0.0, 0.0, 0.0, INF) == INF
    # earliest of two crossings inside the window
    c = tuple(np.convolve(np.convolve([-1.0, 1.0], [-2.0, 1.0]), np.convolve([-3.0, 1.0], [-4.0, 1.0])))
    assert first_contact(*c, 0.0, 10.0) == pytest.approx(1.0, rel=1e-12)
    assert first_contact(*c, 1.5, 10.0) == pytest.approx(3.0, rel=1e-12)  # g(1.5) < 0 but receding
    assert first_contact(*c, 3.2, 10.0) == 3.2  # overlapping and approaching at lo
