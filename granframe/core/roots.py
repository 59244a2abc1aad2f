"""Robust earliest-contact times for polynomial gap functions (degree ≤ 4).

A *gap function* g(s) is positive while two objects are apart and zero at contact (for a pair of
spheres ``g = |Δr(s)|² − σ²``; for a wall, the distance of the centre from the wall minus the
radius). The contact time is the earliest ``s`` in ``[lo, hi]`` at which the objects *approach*
while touching: either g crosses zero on a decreasing stretch, or g ≤ 0 (touching or slightly
overlapping through round-off) at the start of a decreasing stretch. Receding overlapping objects
never produce an event; approaching ones collide at once. This is the robust criterion of
Bannerman et al., Comput. Part. Mech. 1, 191 (2014), applied to the piecewise-quadratic
trajectories of spheres on a substrate.

The interval is split at the critical points of g (roots of g′, found the same way one degree
lower) into monotone pieces; within a piece a root is bracketed and refined by safeguarded
Newton iteration. No step of this depends on the leading coefficient being large, so nearly equal
accelerations (tiny quartic terms) are handled as well as exact ones. A gap of degree ≤ 2 (a wall or
a cell face) has its vertex and its roots in closed form (:func:`quadratic_contact`).
"""

import math

from .kernel import kernel

INF = math.inf


@kernel
def poly4(c0, c1, c2, c3, c4, s):
    """c0 + c1 s + c2 s² + c3 s³ + c4 s⁴ (Horner)."""
    return c0 + s * (c1 + s * (c2 + s * (c3 + s * c4)))


@kernel
def dpoly4(c0, c1, c2, c3, c4, s):
    """Derivative of :func:`poly4` with respect to s."""
    return c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * 4.0 * c4))


@kernel
def bracketed_root(c0, c1, c2, c3, c4, a, b):
    """Root of the quartic in [a, b] given opposite signs (or a zero) at a and b.

    Safeguarded Newton: a Newton step that leaves the bracket is replaced by bisection.
    """
    fa = poly4(c0, c1, c2, c3, c4, a)
    if fa == 0.0:
        return a
    fb = poly4(c0, c1, c2, c3, c4, b)
    if fb == 0.0:
        return b
    x = 0.5 * (a + b)
    for _ in range(100):
        fx = poly4(c0, c1, c2, c3, c4, x)
        if fx == 0.0:
            return x
        if (fx > 0.0) == (fa > 0.0):
            a, fa = x, fx
        else:
            b = x
        d = dpoly4(c0, c1, c2, c3, c4, x)
        xn = x - fx / d if d != 0.0 else 0.5 * (a + b)
        if not (a < xn < b):
            xn = 0.5 * (a + b)
        if abs(xn - x) <= 4e-16 * abs(x) or b - a <= 4e-16 * abs(b):
            return xn
        x = xn
    return x


@kernel(inline=True)
def _in_range(q0, q1, q2):
    """(q0, q1, q2) as given, or, where the largest magnitude is below 1e-100 or above 1e100 (q1² or q2 q0
    could underflow or overflow), all three scaled by a power of two near it: exact, and the roots of
    q0 + q1 s + q2 s² are the same numbers."""
    m = max(abs(q0), abs(q1), abs(q2))
    if 1e-100 < m < 1e100:
        return q0, q1, q2
    e = math.frexp(m)[1]
    return math.ldexp(q0, -e), math.ldexp(q1, -e), math.ldexp(q2, -e)


@kernel
def _quadratic_roots_in(q0, q1, q2, lo, hi):
    """Real roots of q0 + q1 s + q2 s² strictly inside (lo, hi), sorted; returns (n, r1, r2)."""
    r1 = INF
    r2 = INF
    if q2 == 0.0:
        if q1 != 0.0:
            r1 = -q0 / q1
    else:
        q0, q1, q2 = _in_range(q0, q1, q2)
        disc = q1 * q1 - 4.0 * q2 * q0
        if disc < 0.0:
            return 0, INF, INF
        sq = math.sqrt(disc)
        q = -0.5 * (q1 + sq) if q1 >= 0.0 else -0.5 * (q1 - sq)
        if q != 0.0:
            r1 = q / q2
            r2 = q0 / q
        else:
            r1 = 0.0
            r2 = 0.0
        if r2 < r1:
            r1, r2 = r2, r1
    n = 0
    o1 = INF
    o2 = INF
    if lo < r1 < hi:
        o1 = r1
        n = 1
    if lo < r2 < hi and r2 != r1:
        if n == 0:
            o1 = r2
        else:
            o2 = r2
        n += 1
    return n, o1, o2


@kernel
def _cubic_roots_in(d0, d1, d2, d3, lo, hi):
    """Real roots of d0 + d1 s + d2 s² + d3 s³ strictly inside (lo, hi), sorted; (n, r1, r2, r3)."""
    # monotone pieces of the cubic, bounded by the roots of its derivative
    nk, k1, k2 = _quadratic_roots_in(d1, 2.0 * d2, 3.0 * d3, lo, hi)
    pts = (lo, k1 if nk >= 1 else hi, k2 if nk >= 2 else hi, hi)
    n = 0
    out0 = INF
    out1 = INF
    out2 = INF
    for p in range(nk + 1):
        a = pts[p]
        b = pts[p + 1] if p < nk else hi
        fa = poly4(d0, d1, d2, d3, 0.0, a)
        fb = poly4(d0, d1, d2, d3, 0.0, b)
        if (fa < 0.0 < fb) or (fb < 0.0 < fa) or (fb == 0.0 and b < hi):
            r = bracketed_root(d0, d1, d2, d3, 0.0, a, b)
            if lo < r < hi:
                if n == 0:
                    out0 = r
                elif n == 1:
                    out1 = r
                else:
                    out2 = r
                n += 1
    return n, out0, out1, out2


@kernel
def first_contact(c0, c1, c2, c3, c4, lo, hi):
    """Earliest approach-contact of the gap g(s) = Σ c_k s^k in [lo, hi], or inf.

    See the module docstring for the criterion. ``lo`` may be 0 and ``hi`` may be inf (only for
    polynomials of degree ≤ 2 that open upward or are linear). A gap of degree ≤ 2 takes
    :func:`quadratic_contact`, any other :func:`general_contact`.
    """
    if c4 == 0.0 and c3 == 0.0:
        return quadratic_contact(c0, c1, c2, lo, hi)
    return general_contact(c0, c1, c2, c3, c4, lo, hi)


@kernel(inline=True)
def quadratic_contact(g0, g1, g2, lo, hi):
    """Earliest s in [lo, hi] at which g0 + g1 s + g2 s² reaches 0 while decreasing, or inf (a wall, a cell face).

    The criterion of :func:`first_contact` for a gap of degree ≤ 2, piece by piece between the
    ends and the vertex: a decreasing piece with g ≤ 0 at its start is a contact at that start;
    one with g > 0 there and g ≤ 0 at its end (or unbounded) holds one root, taken in closed form
    (the quadratic formula without cancellation) and kept inside the piece against round-off.
    """
    if not (hi >= lo):
        return INF
    sc = INF
    if g2 != 0.0:
        sc = -g1 / (2.0 * g2)
    a = lo
    for piece in range(2):
        b = sc if (piece == 0 and lo < sc < hi) else hi
        m = 0.5 * (a + b) if b < INF else a + 1.0 + abs(a)
        # decreasing piece: g' = g1 + 2 g2 m < 0 at its middle; with g1 = 0 from the signs of g2 and m, since
        # their product can underflow (a middle of a denormal time) and a scaled gap must decide the same
        if (g1 + 2.0 * g2 * m < 0.0) if g1 != 0.0 else ((g2 < 0.0 < m) or (m < 0.0 < g2)):
            if g0 + a * (g1 + a * g2) <= 0.0:
                return a
            if b == INF or g0 + b * (g1 + b * g2) <= 0.0:
                if g2 == 0.0:
                    r = -g0 / g1
                else:
                    f0, f1, f2 = _in_range(g0, g1, g2)
                    sq = math.sqrt(max(f1 * f1 - 4.0 * f2 * f0, 0.0))
                    q = -0.5 * (f1 + sq) if f1 >= 0.0 else -0.5 * (f1 - sq)
                    r1 = q / f2
                    r2 = f0 / q if q != 0.0 else r1
                    # the piece holds one root: the nearer to it of the two (both can be off by round-off)
                    r = r1 if max(a - r1, r1 - b, 0.0) <= max(a - r2, r2 - b, 0.0) else r2
                return min(max(r, a), b)
        if b >= hi:
            break
        a = b
    return INF


@kernel
def general_contact(c0, c1, c2, c3, c4, lo, hi):
    """:func:`first_contact` for any gap of degree ≤ 4 and finite ``hi``: the interval split at the roots of g′
    (:func:`_cubic_roots_in`), each decreasing piece's root bracketed and refined (:func:`bracketed_root`)."""
    if not (hi >= lo):
        return INF
    n, k1, k2, k3 = _cubic_roots_in(c1, 2.0 * c2, 3.0 * c3, 4.0 * c4, lo, hi)
    return _scan4(c0, c1, c2, c3, c4, (lo, k1, k2, k3, hi), n, hi)


@kernel
def _descending(c0, c1, c2, c3, c4, a, b):
    if b == INF:
        # unbounded piece: its direction is the sign of the derivative far out
        m = a + 1.0 + abs(a)
        return dpoly4(c0, c1, c2, c3, c4, m) < 0.0
    return dpoly4(c0, c1, c2, c3, c4, 0.5 * (a + b)) < 0.0


@kernel
def _piece_contact(c0, c1, c2, c3, c4, a, b):
    if not _descending(c0, c1, c2, c3, c4, a, b):
        return INF
    fa = poly4(c0, c1, c2, c3, c4, a)
    if fa <= 0.0:
        return a
    if b == INF:
        # decreasing without bound (linear or concave quadratic): grow the bracket
        w = 1.0 + abs(a)
        for _ in range(2000):
            if poly4(c0, c1, c2, c3, c4, a + w) <= 0.0:
                break
            w *= 2.0
        b = a + w
    if poly4(c0, c1, c2, c3, c4, b) > 0.0:
        return INF
    return bracketed_root(c0, c1, c2, c3, c4, a, b)


@kernel
def _scan4(c0, c1, c2, c3, c4, pts, n, hi):
    for p in range(n + 1):
        a = pts[p]
        b = pts[p + 1] if p < n else hi
        r = _piece_contact(c0, c1, c2, c3, c4, a, b)
        if r < INF:
            return r
    return INF
