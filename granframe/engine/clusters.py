"""Contact clusters: the spheres a sustained contact takes along, and their common rigid motion.

A sustained pair contact (:func:`granframe.physics.impulse.sustained_contact`) leaves the pair
moving as one. The event loop (:mod:`granframe.engine.loop`) and the reference scheduler then
grow its cluster: every sphere touching a member (gap ≤ ``CLUSTER_TOUCHING`` of the contact
distance) that joins it by :func:`joins_cluster` is added, round after round, and all members get
one velocity and one a ω (:func:`merge_rigid`). A sphere that hits a wall takes along only the
spheres already moving as one with it (``rigid_only``). SI units throughout.
"""

import math

from ..core.kernel import kernel
from ..core.layout import APPROACH_FLOOR, INERTIA, MASS, RADIUS, VX, VY, WX, WY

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
    the cluster moves on as one body. Means are taken relative to the first member, so that members
    already moving as one are left exactly as they are. ``members`` is an int array whose column
    ``column`` lists the spheres (rows of ``P``). SI units.
    """
    first = members[0, column]
    m_sum = 0.0
    k_sum = 0.0
    dvx = 0.0
    dvy = 0.0
    dwx = 0.0
    dwy = 0.0
    a0 = P[first, RADIUS]
    for q in range(count):
        k = members[q, column]
        m = P[k, MASS]
        w = P[k, INERTIA] / P[k, RADIUS] ** 2
        a = P[k, RADIUS]
        m_sum += m
        k_sum += w
        dvx += m * (P[k, VX] - P[first, VX])
        dvy += m * (P[k, VY] - P[first, VY])
        dwx += w * (a * P[k, WX] - a0 * P[first, WX])
        dwy += w * (a * P[k, WY] - a0 * P[first, WY])
    vx = P[first, VX] + dvx / m_sum
    vy = P[first, VY] + dvy / m_sum
    wx = a0 * P[first, WX] + dwx / k_sum
    wy = a0 * P[first, WY] + dwy / k_sum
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
