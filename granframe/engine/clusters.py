"""Contact clusters: the spheres a sustained contact takes along, and their common rigid motion.

A sustained pair contact (:func:`granframe.physics.impulse.sustained_contact`) leaves the pair
moving as one. The event loop (:mod:`granframe.engine.loop`) and the reference scheduler then
grow its cluster: every sphere touching a member (gap ≤ ``CLUSTER_TOUCHING`` of the contact
distance) that joins it by :func:`joins_cluster` is added, round after round, and all members get
one velocity and one a ω (:func:`merge_rigid`). A sphere that hits a wall takes along only the
spheres already moving as one with it (``rigid_only``).

Bounces the engine cannot resolve are sustained contacts whatever the collision rule: a pair (or a
sphere at a wall) pressed together by its substrate accelerations, whose next bounce would come
within the engine's time resolution ``collapse_dt``, is merged (:func:`unresolved_pair_bounce`,
:func:`unresolved_wall_bounce`). SI units throughout.
"""

import math

from ..core.kernel import kernel
from ..core.layout import APPROACH_FLOOR, AX, AY, INERTIA, MASS, RADIUS, VX, VY, WX, WY
from ..physics.impulse import merge_pair, slide_along_wall

#: gap (fraction of the contact distance) within which two spheres touch, for contact clusters
CLUSTER_TOUCHING = 1e-9


@kernel
def merge_rigid(P, members, column, count):
    """Give the spheres ``members[:count, column]`` one common velocity and one common a ω (a rigid cluster).

    Velocity: the mass-weighted mean, so in-plane linear momentum is conserved. Spin: the mean of
    a ω weighted by I/a², so Σ (I/a) ω is conserved (the angular momentum Σ I ω for equal radii).
    Both are the motions of least kinetic energy with those momenta, so the energy never increases
    (Σ m |v|² = M |V|² + Σ m |v − V|²); what is removed is the energy of the relative motion. With
    one velocity and one a ω the spheres have one slip velocity u = v − a ω × ẑ, so every built-in
    substrate gives them the same acceleration and the same segment ends, whatever their radii:
    the cluster moves on as one body. Means are taken relative to a reference member, so that members
    already moving as one are left exactly as they are: for the velocity the heaviest member, for the
    spin the one of largest I/a² (the first of equals), so that the mean is never the small
    difference of a light member's large motion and the others' pull, and the conserved sums keep
    the precision of their largest terms. ``members`` is an int array whose column ``column`` lists
    the spheres (rows of ``P``). SI units.
    """
    rv = members[0, column]
    rw = rv
    m_ref = P[rv, MASS]
    w_ref = P[rv, INERTIA] / P[rv, RADIUS] ** 2
    for q in range(1, count):
        k = members[q, column]
        m = P[k, MASS]
        if m > m_ref:
            rv, m_ref = k, m
        w = P[k, INERTIA] / P[k, RADIUS] ** 2
        if w > w_ref:
            rw, w_ref = k, w
    vx0 = P[rv, VX]
    vy0 = P[rv, VY]
    a0 = P[rw, RADIUS]
    wx0 = a0 * P[rw, WX]
    wy0 = a0 * P[rw, WY]
    m_sum = 0.0
    k_sum = 0.0
    dvx = 0.0
    dvy = 0.0
    dwx = 0.0
    dwy = 0.0
    for q in range(count):
        k = members[q, column]
        m = P[k, MASS]
        w = P[k, INERTIA] / P[k, RADIUS] ** 2
        a = P[k, RADIUS]
        m_sum += m
        k_sum += w
        dvx += m * (P[k, VX] - vx0)
        dvy += m * (P[k, VY] - vy0)
        dwx += w * (a * P[k, WX] - wx0)
        dwy += w * (a * P[k, WY] - wy0)
    vx = vx0 + dvx / m_sum
    vy = vy0 + dvy / m_sum
    wx = wx0 + dwx / k_sum
    wy = wy0 + dwy / k_sum
    for q in range(count):
        k = members[q, column]
        a = P[k, RADIUS]
        P[k, VX] = vx
        P[k, VY] = vy
        P[k, WX] = wx / a
        P[k, WY] = wy / a


@kernel
def moving_as_one(P, i, j):
    """True if spheres i and j have one velocity and one a ω (up to 1e-12 of a ω): a rigid doublet."""
    if P[i, VX] != P[j, VX] or P[i, VY] != P[j, VY]:
        return False
    wx = P[i, RADIUS] * P[i, WX] - P[j, RADIUS] * P[j, WX]
    wy = P[i, RADIUS] * P[i, WY] - P[j, RADIUS] * P[j, WY]
    scale = abs(P[i, RADIUS] * P[i, WX]) + abs(P[i, RADIUS] * P[i, WY]) + abs(P[i, VX]) + abs(P[i, VY])
    return abs(wx) + abs(wy) <= 1e-12 * scale


@kernel(inline=True)
def _returns_within(an, vn, speed2, dt):
    """True if a rebound at ``vn`` (m/s), pressed back at ``an`` < 0 (m/s²), returns within ``dt`` (s).

    As in the event loop's prediction, a rebound below 1e-12 of the speeds (``speed2`` is the sum of
    their squares) or below ``APPROACH_FLOOR`` is round-off and counts as none."""
    if vn <= max(1e-12 * math.sqrt(speed2), APPROACH_FLOOR):
        vn = 0.0
    return 2.0 * vn <= -an * dt


@kernel
def unresolved_pair_bounce(P, i, j, nx, ny, dt):
    """Merge spheres i and j into a rigid doublet if their next bounce would come within ``dt`` (s).

    Called after the collision rule, with n = (r_i − r_j)/|r_i − r_j|. A pair whose substrate
    accelerations press it together (relative normal acceleration A_n < 0) and which separates at
    v_n' comes back after 2 v_n'/|A_n|. Below ``dt`` (the engine's ``collapse_dt``, 1e-9 s by
    default; the bounce is then lower than |A_n| dt²/8 ≈ 1e-21 m) the bounces form a cascade with
    no end the engine could resolve; with restitution e(v) → 1 as v → 0 (Bizon et al.) too, since
    v_k ~ k^(−4/3) and the bounce times sum to a finite time. Its limit is a sustained contact, so
    the pair is given the rigid motion of a rule's sustained contact
    (:func:`~granframe.physics.impulse.merge_pair`; energy never increased) and the event loop
    takes its contact cluster along. A pair the rule has already merged, or one not pressed
    together, is left alone. As in the event loop's prediction, a rebound below 1e-12 of the speeds
    (or below ``APPROACH_FLOOR``) is round-off and counts as none (the pair would collide again at
    once), and a relative acceleration below 1e-12 of the accelerations as none (it would not).
    True if it merged.
    """
    if moving_as_one(P, i, j):
        return False
    dax = P[i, AX] - P[j, AX]
    day = P[i, AY] - P[j, AY]
    if dax * dax + day * day <= 1e-24 * (P[i, AX] ** 2 + P[i, AY] ** 2 + P[j, AX] ** 2 + P[j, AY] ** 2):
        return False
    an = dax * nx + day * ny
    if not an < 0.0:
        return False
    vn = (P[i, VX] - P[j, VX]) * nx + (P[i, VY] - P[j, VY]) * ny
    if not _returns_within(an, vn, P[i, VX] ** 2 + P[i, VY] ** 2 + P[j, VX] ** 2 + P[j, VY] ** 2, dt):
        return False
    merge_pair(P, i, j)
    return True


@kernel
def unresolved_wall_bounce(P, i, nx, ny, dt):
    """End the normal motion of sphere i at a wall if its next bounce would come within ``dt`` (s).

    The wall analogue of :func:`unresolved_pair_bounce`, called after the wall rule (n points from
    the wall into the box). A sphere pressed into the wall (A·n < 0) that rebounds at v·n comes back
    after 2 v·n/|A·n|; below ``dt`` the wall takes its normal velocity and the spin that rolls it
    into the wall, and the sphere slides and rolls on along it under the substrate law
    (:func:`~granframe.physics.impulse.slide_along_wall`): the part of the motion the cascade
    certainly removes, whatever the rule's tangential law. Round-off floors as in the wall's
    prediction. True if it did.
    """
    ax = P[i, AX]
    ay = P[i, AY]
    an = ax * nx + ay * ny
    if not an < 0.0 or an * an <= 1e-24 * (ax * ax + ay * ay):
        return False
    vn = P[i, VX] * nx + P[i, VY] * ny
    if not _returns_within(an, vn, P[i, VX] ** 2 + P[i, VY] ** 2, dt):
        return False
    slide_along_wall(P, i, nx, ny)
    return True


@kernel
def joins_cluster(dx, dy, dvx, dvy, dax, day, dwx, dwy, speed, accel, rigid_only):
    """True if a sphere touching a member of a contact cluster belongs to the cluster.

    ``(dx, dy)`` runs from the member to the sphere (m); ``dv``, ``da`` and ``dw`` are the
    sphere's velocity, acceleration and a ω minus the member's (m/s, m/s², m/s); ``speed`` and
    ``accel`` the scale of the speeds and accelerations involved. The sphere joins if it
    approaches the member, if it is pressed against it at zero approach speed, or if it moves as
    one with it (same velocity, a ω and acceleration: a sphere of an earlier cluster); with
    ``rigid_only`` only the last (the rigid body a sphere already belongs to). A receding
    sphere, or one that is pulled away or merely touches, stays out: contacts only push. Speeds
    below 1e-12 of ``speed`` (or below ``APPROACH_FLOOR``) and accelerations below 1e-12 of
    ``accel`` are round-off, as in the event loop's approach criterion.
    """
    r = math.sqrt(dx * dx + dy * dy)
    wn = (dvx * dx + dvy * dy) / r
    floor_v = 1e-12 * speed
    if floor_v < APPROACH_FLOOR:
        floor_v = APPROACH_FLOOR
    floor_a = 1e-12 * accel
    if rigid_only:
        return abs(dvx) + abs(dvy) + abs(dwx) + abs(dwy) <= floor_v and abs(dax) + abs(day) <= floor_a
    if wn < -floor_v:
        return True
    if wn > floor_v:
        return False
    bn = (dax * dx + day * dy) / r
    if bn < -floor_a:
        return True
    if bn > floor_a:
        return False
    return (abs(dvx) + abs(dvy) + abs(dwx) + abs(dwy) <= floor_v and abs(dax) + abs(day) <= floor_a)
