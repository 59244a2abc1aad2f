"""The event loop: pop the earliest event, validate it, apply it, re-predict.

This file is a template; it names no physics. :mod:`granframe.engine.codegen` writes a copy of it
with the kernels of a simulation's strategies bound between the ``<kernels>`` markers
(``collision_pair``, ``wallrule_wall``, ``substrate_begin``, ``substrate_end``,
``boundary_wall_time``, ``boundary_wall_normal``, ``boundary_image``), so that numba compiles the
loop with them inlined and caches it on disk.

Arrays (SI units): ``P`` the particle table and ``tags``, ``pred_t``, ``pred_i``
(:mod:`granframe.engine.tables`); ``tlast`` each sphere's last collision time; ``cell_head``,
``cell_links`` (:mod:`granframe.engine.cells`); ``key``, ``block_min``, ``block_arg``,
``tree_key``, ``tree_block`` (:mod:`granframe.engine.queue`); ``ledger`` energy removed per
channel; ``counts`` events per kind; ``nphase`` spheres per phase; ``settings``/``settings_int``
and ``result``/``result_int`` as in :mod:`granframe.engine.tables` (the contact cluster of an event
in ``tags[:, CLUSTER]`` and ``tags[:, IN_CLUSTER]``).

Each sphere holds one prediction, its earliest interaction, plus its next cell crossing. A pair
prediction records the partner's trajectory counter and is discarded on popping if the partner
has moved on since: a pair's earliest contact is always held by whichever sphere was predicted last,
unless it comes after the partner's own next event (a collision, a wall, a segment end, never a
cell crossing). That event predicts the partner anew, which finds the contact again if it still
happens, so the sphere leaves the pair to the partner and holds no prediction bound to go stale.
A partner not yet predicted anew in the same step (a later member of the event's cluster, a later
row of the set-up) may still show an older event time; its own prediction, next, then checks this
sphere's new one, so one of the two holds the pair or is predicted anew before it.

Contact clusters. A pair that the collision rule leaves moving as one (one velocity and one a ω:
a sustained contact) takes with it the spheres touching it that approach it, are pressed against
it, or already move as one with it, and theirs in turn (:func:`grow_cluster`); the whole cluster
gets one velocity and one a ω (:func:`granframe.engine.clusters.merge_rigid`, its energy booked
as pair collisions). A sphere that hits a wall takes along the spheres already moving as one with
it (a rigid cluster of earlier sustained contacts), and the wall rule then acts on every member
alike: the cluster meets the wall as one body.
"""

import math

import numpy as np  # noqa: F401  (for KernelSource code pasted into generated loops)
from numba import njit  # noqa: F401  (KernelSource code written with @njit: compiled, with a warning)

from granframe.core.kernel import kernel
from granframe.core.layout import (
    APPROACH_FLOOR,
    AX,
    AY,
    BX,
    BY,
    EV_CELL,
    EV_PAIR,
    EV_SLIP_END,
    EV_STALE,
    EV_STOP,
    EV_WALL,
    LEDGER_PAIR,
    LEDGER_WALL,
    NLEDGER,
    RADIUS,
    REST,
    TLOC,
    VX,
    VY,
    WX,
    WY,
    X,
    Y,
)
from granframe.core.prefetch import prefetch, prefetch_entry
from granframe.core.roots import first_contact
from granframe.engine import cells, queue
from granframe.engine.clusters import (
    CLUSTER_TOUCHING,
    joins_cluster,
    merge_rigid,
    moving_as_one,
    unresolved_pair_bounce,
    unresolved_wall_bounce,
)
from granframe.engine.motion import advance, kinetic_energy
from granframe.engine.scheduler import ALL_REST, COLLAPSE, ENERGY, MAX_EVENTS, UNTIL
from granframe.engine.tables import (
    CELL,
    CELL_WX,
    CELL_WY,
    CHAN,
    CLUSTER,
    COLLAPSE_COUNT,
    COLLAPSE_DT,
    COLLAPSE_I,
    COLLAPSE_J,
    COUNT,
    CROSSING_TIME,
    END_TIME,
    EVENT_BUDGET,
    EVENT_TIME,
    EVENTS,
    IMAGES_X,
    IMAGES_Y,
    IN_CLUSTER,
    KIND,
    LAST_I,
    LAST_J,
    LAST_KIND,
    LX,
    LY,
    NCX,
    NCY,
    NOTHING,
    PAIR,
    PARTNER,
    PARTNER_COUNT,
    PERIODIC,
    PHASE,
    PREDICT_ALL,
    PREFETCH,
    RAPID,
    SEGMENT_END,
    SIDE,
    STATUS,
    STOP_AT_REST,
    STOP_ENERGY,
    STOP_TIME,
    TIME,
    TOTAL_ENERGY,
    WALL,
)

# <kernels>
# </kernels>

INF = math.inf
#: largest overlap (fraction of the contact distance) a touching, non-approaching pair may reach
#: through its relative acceleration before one of its segments ends, without an event
OVERLAP_BUDGET = 1e-10


@kernel
def begin_segment(P, tags, pred_t, ledger, nphase, sub_params, i, t):
    """Ask the substrate for the new motion segment of sphere i starting at time t (s)."""
    e0 = kinetic_energy(P, i)
    phase, chan, duration = substrate_begin(P, i, sub_params)
    nphase[tags[i, PHASE]] -= 1
    nphase[phase] += 1
    tags[i, PHASE] = phase
    tags[i, CHAN] = chan
    pred_t[i, END_TIME] = t + duration
    ledger[chan] += e0 - kinetic_energy(P, i)


# ----------------------------------------------------------------------------- prediction


@kernel(inline=True)
def motion_at(P, pred_t, i, t):
    """Sphere i at time t (s): (x, y, vx, vy, ax, ay, radius, segment end), read once per prediction."""
    s = t - P[i, TLOC]
    ax = P[i, AX]
    ay = P[i, AY]
    return (P[i, X] + s * (P[i, VX] + 0.5 * s * ax), P[i, Y] + s * (P[i, VY] + 0.5 * s * ay), P[i, VX] + s * ax,
            P[i, VY] + s * ay, ax, ay, P[i, RADIUS], pred_t[i, END_TIME])


@kernel(inline=True)
def pair_time(P, pred_t, bnd_params, mi, j, t, shift_x, shift_y, before):
    """Earliest approach-contact time ≥ t of spheres i and j on their current segments, or inf.

    The displacement is the boundary's minimum image plus ``(shift_x, shift_y)`` (m): a whole
    number of periods when other images of j have to be looked at too. ``before`` (s after t) is
    the earliest event the caller already has: an accelerated pair that cannot touch by then is
    rejected before its roots are searched (it could not be chosen), which leaves every other
    answer exactly as it was.

    Gap g(s) = |Δr + Δv s + ½ΔA s²|² − σ², a quartic (a quadratic when ΔA = 0, the hard-disk fast
    path). Approach speeds |Δv·n| below 1e-12 of the speeds (or below ``APPROACH_FLOOR``), and
    relative accelerations below 1e-12 of the accelerations, are round-off and count as zero:
    spheres that move together (sustained contacts) must not collide endlessly over the last bits
    of their velocities.
    """
    xi, yi, vxi, vyi, axi, ayi, ai, endi = mi
    sj = t - P[j, TLOC]
    axj = P[j, AX]
    ayj = P[j, AY]
    vxj = P[j, VX] + sj * axj
    vyj = P[j, VY] + sj * ayj
    dx = xi - P[j, X] - sj * (P[j, VX] + 0.5 * sj * axj)
    dy = yi - P[j, Y] - sj * (P[j, VY] + 0.5 * sj * ayj)
    dx, dy = boundary_image(dx, dy, bnd_params)
    if shift_x != 0.0 or shift_y != 0.0:
        dx += shift_x
        dy += shift_y
    dvx = vxi - vxj
    dvy = vyi - vyj
    dax = axi - axj
    day = ayi - ayj
    b = dx * dvx + dy * dvy
    if b >= 0.0 and dax == 0.0 and day == 0.0:
        return INF  # receding at constant relative velocity (the common case; the floors below cannot change it)
    sig = ai + P[j, RADIUS]
    floor2 = 1e-24 * (vxi * vxi + vyi * vyi + vxj * vxj + vyj * vyj)
    if floor2 < APPROACH_FLOOR * APPROACH_FLOOR:
        floor2 = APPROACH_FLOOR * APPROACH_FLOOR
    if b * b <= floor2 * (dx * dx + dy * dy):
        b = 0.0
    da2 = dax * dax + day * day
    if da2 != 0.0 and da2 <= 1e-24 * (axi * axi + ayi * ayi + axj * axj + ayj * ayj):
        dax = 0.0
        day = 0.0
        da2 = 0.0
    c0 = dx * dx + dy * dy - sig * sig
    if da2 == 0.0 and b >= 0.0:
        return INF  # constant relative velocity and receding: never (the ends of the segments need no look)
    # the segment ends are read only now: most pairs are rejected from the first cache line of their rows
    hi = min(endi, pred_t[j, END_TIME]) - t
    if not (hi > 0.0):
        return INF  # a segment ends now: its end event comes first and re-predicts the sphere
    if da2 == 0.0:
        # constant relative velocity, approaching: the classic hard-sphere quadratic
        if c0 <= 0.0:
            return t  # touching (or overlapping by round-off) and approaching: collide now
        a = dvx * dvx + dvy * dvy
        disc = b * b - a * c0
        if disc <= 0.0:
            return INF
        s = c0 / (-b + math.sqrt(disc))
        return t + s if s <= hi else INF
    if b == 0.0 and c0 <= 0.0 and hi < INF and (
            0.5 * math.sqrt(da2) * hi * hi - c0 / (sig + math.sqrt(dx * dx + dy * dy)) <= OVERLAP_BUDGET * sig):
        # touching, no approach speed, and the relative acceleration could press the spheres into
        # each other, overlap included, by less than OVERLAP_BUDGET of σ before a segment ends: no
        # event is needed
        return INF
    # quick rejection: the gap cannot close within the window, nor before the caller's earliest event
    # (the bound widened by 1e-9 against its round-off)
    w = min(hi, before)
    if w < INF:
        reach = (math.sqrt(dvx * dvx + dvy * dvy) * w + 0.5 * math.sqrt(da2) * w * w) * (1.0 + 1e-9)
        if dx * dx + dy * dy > (sig + reach) * (sig + reach):
            return INF
    if hi == INF:
        hi = 1e12
    c2 = dvx * dvx + dvy * dvy + dx * dax + dy * day
    c3 = dvx * dax + dvy * day
    c4 = 0.25 * da2
    return t + first_contact(c0, 2.0 * b, c2, c3, c4, 0.0, hi)


@kernel
def image_pair_time(P, pred_t, settings, settings_int, bnd_params, mi, j, t, before):
    """:func:`pair_time` over the images one period beyond the nearest too (a periodic axis of 3 cells)."""
    kx = settings_int[IMAGES_X]
    ky = settings_int[IMAGES_Y]
    tij = INF
    for ox in range(-kx, kx + 1):
        for oy in range(-ky, ky + 1):
            tk = pair_time(P, pred_t, bnd_params, mi, j, t, ox * settings[LX], oy * settings[LY],
                           min(before, tij - t))
            if tk < tij:
                tij = tk
    return tij


@kernel(inline=True)
def more_images(settings_int):
    """True if the images one period beyond the nearest must be looked at (a periodic axis of 3 cells)."""
    return settings_int[IMAGES_X] != 0 or settings_int[IMAGES_Y] != 0


@kernel(inline=True)
def scan_cell(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, i, mi, c, t, best,
              images):
    """Look for the earliest pair event of i with the spheres of cell c; returns the best time (s).

    On a periodic axis of only 3 cells, two images of a sphere lie in neighbouring cells, so the
    images one period beyond the nearest are looked at too (:func:`image_pair_time`; ``images``
    True, as :func:`more_images` says, read once per prediction).
    """
    j = np.int64(cell_head[c])  # row indices are int64 wherever they reach a kernel
    while j >= 0:
        if j != i:
            if images:
                tij = image_pair_time(P, pred_t, settings, settings_int, bnd_params, mi, j, t, best - t)
            else:
                tij = pair_time(P, pred_t, bnd_params, mi, j, t, 0.0, 0.0, best - t)
            # a pair whose contact comes after the partner's own next event is left to the partner:
            # that event predicts the partner anew (whatever it is), which finds this pair again
            if tij < best and not (tij > pred_t[j, EVENT_TIME]):
                best = tij
                pred_i[i, KIND] = PAIR
                pred_i[i, PARTNER] = j
                pred_i[i, PARTNER_COUNT] = tags[j, COUNT]
        j = np.int64(cell_links[j, 0])
    return best


@kernel(inline=True)
def predict(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, i, t):
    """Full prediction for sphere i at time t: segment end, walls, pairs in the 3×3 cells, crossing."""
    best = pred_t[i, END_TIME]
    pred_i[i, KIND] = SEGMENT_END
    if tags[i, PHASE] == REST and best == INF:
        pred_i[i, KIND] = NOTHING
    tw, wall = boundary_wall_time(P, i, t, best, bnd_params)
    if tw < best:
        best = tw
        pred_i[i, KIND] = WALL
        pred_i[i, PARTNER] = wall
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    periodic = settings_int[PERIODIC] != 0
    c = tags[i, CELL]
    cx = c % ncx
    cy = c // ncx
    mi = motion_at(P, pred_t, i, t)
    images = more_images(settings_int)
    # the three rows and columns, wrapped once (−1 outside a walled box)
    rows = (cells.neighbour(0, cy - 1, 1, ncy, periodic), cy, cells.neighbour(0, cy + 1, 1, ncy, periodic))
    for ox in range(-1, 2):
        col = cells.neighbour(cx + ox, 0, ncx, 1, periodic)
        if col < 0:
            continue
        for oy in range(3):
            if rows[oy] >= 0:
                best = scan_cell(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, i,
                                 mi, rows[oy] * ncx + col, t, best, images)
    pred_t[i, EVENT_TIME] = best
    cells.predict_crossing(P, tags, pred_t, pred_i, settings, settings_int, i, t)


@kernel(inline=True)
def cross_cell(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, i, t):
    """Move sphere i into the next cell and look for pair events with the three newly adjacent cells.

    Returns True if i must be predicted anew instead (:func:`predict`, by the caller): on a
    periodic axis of 3 cells every cell stays adjacent and the images change.
    """
    cx, cy, dx, dy = cells.move_across(P, tags, cell_head, cell_links, pred_i, settings, settings_int, i)
    if (dx != 0 and settings_int[IMAGES_X] != 0) or (dy != 0 and settings_int[IMAGES_Y] != 0):
        return True
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    periodic = settings_int[PERIODIC] != 0
    best = pred_t[i, EVENT_TIME]
    mi = motion_at(P, pred_t, i, t)
    images = more_images(settings_int)
    for k in range(-1, 2):
        if dx != 0:
            cn = cells.neighbour(cx + dx, cy + k, ncx, ncy, periodic)
        else:
            cn = cells.neighbour(cx + k, cy + dy, ncx, ncy, periodic)
        if cn >= 0:
            best = scan_cell(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, i,
                             mi, cn, t, best, images)
    pred_t[i, EVENT_TIME] = best
    cells.predict_crossing(P, tags, pred_t, pred_i, settings, settings_int, i, t)
    return False


# ----------------------------------------------------------------------------- the next event's cells


@kernel(inline=True)
def next_scan(tags, pred_t, pred_i, settings_int, k):
    """The cells that sphere k's next event scans, as a rectangle (cx, cy, width, height) of cells, not wrapped:
    the three cells newly adjacent beyond its cell crossing if that comes first, else its 3 × 3 cells."""
    ncx = settings_int[NCX]
    c = tags[k, CELL]
    cx = c % ncx
    cy = c // ncx
    if pred_t[k, CROSSING_TIME] < pred_t[k, EVENT_TIME]:
        dx, dy = cells.crossing_step(pred_i[k, SIDE])
        if dx != 0:
            return cx + 2 * dx, cy - 1, 1, 3
        return cx - 1, cy + 2 * dy, 3, 1
    return cx - 1, cy - 1, 3, 3


@kernel(inline=True)
def prefetch_scan(P, cell_head, cell_links, pred_t, settings_int, x0, y0, w, h, members):
    """Ask the processor for the list heads of the cells (x0 … x0 + w − 1, y0 … y0 + h − 1), wrapped; with
    ``members``, for the rows a candidate check reads of each cell's first sphere instead (its particle row's
    first line, cell links and prediction times: the heads are then read, so they should be in cache)."""
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    periodic = settings_int[PERIODIC] != 0
    for a in range(w):
        for b in range(h):
            c = cells.neighbour(x0 + a, y0 + b, ncx, ncy, periodic)
            if c < 0:
                continue
            if not members:
                prefetch_entry(cell_head, c)
                continue
            j = np.int64(cell_head[c])
            if j >= 0:
                prefetch(P, j, 0)
                prefetch(cell_links, j, 0)
                prefetch(pred_t, j, 0)


# ----------------------------------------------------------------------------- contact clusters


@kernel
def scan_touching(P, tags, cell_head, cell_links, settings_int, bnd_params, ledger, count, t, rigid_only):
    """Append to the cluster every sphere touching one of its first ``count`` members that joins it.

    The members move as one at time t (s); a sphere joins as judged by
    :func:`granframe.engine.clusters.joins_cluster` (``rigid_only`` 0 or 1) and is moved to time t.
    Returns the new size.
    """
    n = P.shape[0]
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    periodic = settings_int[PERIODIC] != 0
    total = count
    for q in range(count):
        m = tags[q, CLUSTER]
        c = tags[m, CELL]
        cx = c % ncx
        cy = c // ncx
        vm = abs(P[m, VX]) + abs(P[m, VY])
        am = abs(P[m, AX]) + abs(P[m, AY])
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                cn = cells.neighbour(cx + ox, cy + oy, ncx, ncy, periodic)
                if cn < 0:
                    continue
                k = np.int64(cell_head[cn])
                while k >= 0:
                    if tags[k, IN_CLUSTER] == 0:
                        s = t - P[k, TLOC]
                        dx, dy = boundary_image(P[k, X] + s * (P[k, VX] + 0.5 * s * P[k, AX]) - P[m, X],
                                                P[k, Y] + s * (P[k, VY] + 0.5 * s * P[k, AY]) - P[m, Y], bnd_params)
                        sig = (P[k, RADIUS] + P[m, RADIUS]) * (1.0 + CLUSTER_TOUCHING)
                        if dx * dx + dy * dy <= sig * sig:
                            vkx = P[k, VX] + s * P[k, AX]
                            vky = P[k, VY] + s * P[k, AY]
                            wkx = P[k, RADIUS] * (P[k, WX] + s * P[k, BX])
                            wky = P[k, RADIUS] * (P[k, WY] + s * P[k, BY])
                            if joins_cluster(dx, dy, vkx - P[m, VX], vky - P[m, VY], P[k, AX] - P[m, AX],
                                             P[k, AY] - P[m, AY], wkx - P[m, RADIUS] * P[m, WX],
                                             wky - P[m, RADIUS] * P[m, WY], vm + abs(vkx) + abs(vky),
                                             am + abs(P[k, AX]) + abs(P[k, AY]), rigid_only):
                                advance(P, tags, ledger, k, t)
                                tags[k, IN_CLUSTER] = 1
                                tags[total, CLUSTER] = k
                                total += 1
                    k = np.int64(cell_links[k, 0])
    return total


@kernel
def grow_cluster(P, tags, cell_head, cell_links, pred_t, ledger, nphase, settings_int, sub_params, bnd_params,
                 count, t, rigid_only):
    """Grow the contact cluster ``tags[:count, CLUSTER]`` (moving as one at time t) until nothing joins.

    Each round appends the spheres that join (:func:`scan_touching`), gives all members one
    velocity and one a ω (:func:`granframe.engine.clusters.merge_rigid`; the energy removed is
    booked as pair collisions) and starts their new segments, so that the next round judges the
    neighbours against the cluster's new common motion. Marks the members; returns the size.
    Callers pass ``count`` and ``rigid_only`` as int64 values, never literals, so that numba
    compiles one version of it and of :func:`scan_touching`, not one per literal.
    """
    for q in range(count):
        tags[tags[q, CLUSTER], IN_CLUSTER] = 1
    while True:
        total = scan_touching(P, tags, cell_head, cell_links, settings_int, bnd_params, ledger, count, t, rigid_only)
        if total == count:
            return count
        count = total
        e0 = 0.0
        for q in range(count):
            e0 += kinetic_energy(P, np.int64(tags[q, CLUSTER]))
        merge_rigid(P, tags, CLUSTER, count)
        for q in range(count):
            k = np.int64(tags[q, CLUSTER])
            e0 -= kinetic_energy(P, k)
            begin_segment(P, tags, pred_t, ledger, nphase, sub_params, k, t)
        ledger[LEDGER_PAIR] += e0


@kernel
def release_cluster(tags, count):
    """Clear the members' marks (all 0 between events)."""
    for q in range(count):
        tags[tags[q, CLUSTER], IN_CLUSTER] = 0


# ----------------------------------------------------------------------------- set-up


@kernel
def prepare(P, tags, cell_head, cell_links, pred_t, ledger, nphase, settings, settings_int, sub_params, t):
    """Build the cells and start every sphere's segment at time t (s).

    Every sphere's events are predicted next by :func:`run` with ``settings_int[PREDICT_ALL]`` set,
    at its one prediction site (compiled once per loop, not again here), and the queue is built from
    them (:func:`granframe.engine.queue.build`).
    """
    n = P.shape[0]
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    for c in range(cell_head.shape[0]):
        cell_head[c] = -1
    for k in range(nphase.shape[0]):
        nphase[k] = 0
    nphase[REST] = n  # every sphere enters begin_segment counted as resting
    for i in range(n):
        tags[i, PHASE] = REST
        cx = min(max(int(P[i, X] / settings[CELL_WX]), 0), ncx - 1)
        cy = min(max(int(P[i, Y] / settings[CELL_WY]), 0), ncy - 1)
        cells.insert(cell_head, cell_links, tags, i, cy * ncx + cx)
        begin_segment(P, tags, pred_t, ledger, nphase, sub_params, i, t)


# ----------------------------------------------------------------------------- the loop


@kernel
def collided(tags, tlast, settings, settings_int, i, t):
    """Record a collision of sphere i at time t (s); True if it is part of an inelastic collapse."""
    if t - tlast[i] < settings[COLLAPSE_DT]:
        tags[i, RAPID] += 1
    else:
        tags[i, RAPID] = 0
    tlast[i] = t
    tags[i, COUNT] += 1
    return tags[i, RAPID] > settings_int[COLLAPSE_COUNT]


@kernel
def run(P, tags, tlast, cell_head, cell_links, pred_t, pred_i, key, block_min, block_arg, tree_key, tree_block,
        ledger, counts, nphase, settings, settings_int, coll_params, wall_params, sub_params, bnd_params, result,
        result_int):
    """Process events in time order until ``settings[STOP_TIME]`` or a stop condition (scheduler status codes).

    Every event ends in one place: the spheres it changed (``tags[:size, CLUSTER]``) are predicted
    anew and their queue keys updated, in order. That single site is where :func:`predict` and the
    queue update are inlined. With ``settings_int[PREDICT_ALL]`` set, the loop instead predicts every
    sphere there, in row order at time ``result[TIME]``, and returns (the set-up after :func:`prepare`;
    the caller then builds the queue). With ``settings_int[PREFETCH]`` set, each event first asks the
    processor to load the rows of the sphere whose event is (nearly always) next, and of its partner
    (:func:`granframe.engine.queue.runner_up`); at 2, also the list heads of the cells that next event
    scans (:func:`next_scan`) before this event's predictions, and after them the rows of each of those
    cells' first sphere: no value changes.
    """
    until = settings[STOP_TIME]
    max_events = settings_int[EVENT_BUDGET]
    stop_at_rest = settings_int[STOP_AT_REST] != 0
    stop_energy = settings[STOP_ENERGY]
    e_total = settings[TOTAL_ENERGY]
    n_events = 0
    status = UNTIL
    t = result[TIME]
    result_int[COLLAPSE_I] = -1
    result_int[COLLAPSE_J] = -1
    predict_all = settings_int[PREDICT_ALL] != 0
    prefetch_next = settings_int[PREFETCH] != 0
    prefetch_cells = settings_int[PREFETCH] > 1
    nxt = -1  # the sphere whose rows are prefetched (queue.runner_up)
    scan_x = scan_y = scan_w = scan_h = 0  # the cells its event scans (next_scan), their rows prefetched
    while True:
        repredict = True  # predict the changed spheres anew (else only their keys changed)
        physical = True  # an event that can meet a stop condition (not bookkeeping)
        rapid = False
        if predict_all:
            size = P.shape[0]
            for q in range(size):
                tags[q, CLUSTER] = q
        elif n_events >= max_events:
            status = MAX_EVENTS
            break
        else:
            i, tnext = queue.earliest(block_arg, tree_key, tree_block)
            if tnext > until or tnext == INF:
                # nothing happens before `until` (or ever): the state stays valid up to `until`
                if until < INF:
                    t = until
                status = UNTIL
                break
            t = tnext
            n_events += 1
            if prefetch_next:  # the rows the next event reads first, loaded while this one is handled
                nxt = queue.runner_up(block_arg, tree_key, tree_block)
                if nxt >= 0:
                    prefetch(pred_t, nxt, 0)
                    prefetch(pred_i, nxt, 0)
                    prefetch(P, nxt, 0)
                    prefetch(P, nxt, 8)
                    prefetch(tags, nxt, 0)
                    prefetch(cell_links, nxt, 0)
            tags[0, CLUSTER] = i
            size = 1
            if pred_t[i, CROSSING_TIME] < pred_t[i, EVENT_TIME]:
                counts[EV_CELL] += 1
                repredict = cross_cell(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int,
                                       bnd_params, i, t)
                physical = False
            elif pred_i[i, KIND] == PAIR:
                j = np.int64(pred_i[i, PARTNER])
                if tags[j, COUNT] != pred_i[i, PARTNER_COUNT]:
                    counts[EV_STALE] += 1
                    physical = False
                else:
                    counts[EV_PAIR] += 1
                    result_int[LAST_KIND] = EV_PAIR
                    result_int[LAST_I] = i
                    result_int[LAST_J] = j
                    advance(P, tags, ledger, i, t)
                    advance(P, tags, ledger, j, t)
                    dx, dy = boundary_image(P[i, X] - P[j, X], P[i, Y] - P[j, Y], bnd_params)
                    r = math.sqrt(dx * dx + dy * dy)
                    e0 = kinetic_energy(P, i) + kinetic_energy(P, j)
                    collision_pair(P, i, j, dx / r, dy / r, t, tlast, coll_params)
                    unresolved_pair_bounce(P, i, j, dx / r, dy / r, settings[COLLAPSE_DT])
                    ledger[LEDGER_PAIR] += e0 - kinetic_energy(P, i) - kinetic_energy(P, j)
                    begin_segment(P, tags, pred_t, ledger, nphase, sub_params, i, t)
                    begin_segment(P, tags, pred_t, ledger, nphase, sub_params, j, t)
                    tags[1, CLUSTER] = j
                    size = 2
                    if moving_as_one(P, i, j):  # a sustained contact: the pair takes its contact cluster along
                        size = grow_cluster(P, tags, cell_head, cell_links, pred_t, ledger, nphase, settings_int,
                                            sub_params, bnd_params, np.int64(2), t, np.int64(0))
                        release_cluster(tags, size)
                    for q in range(size):
                        rapid |= collided(tags, tlast, settings, settings_int, np.int64(tags[q, CLUSTER]), t)
                    if rapid:
                        result_int[COLLAPSE_I] = i
                        result_int[COLLAPSE_J] = j
            elif pred_i[i, KIND] == WALL:
                counts[EV_WALL] += 1
                result_int[LAST_KIND] = EV_WALL
                result_int[LAST_I] = i
                result_int[LAST_J] = pred_i[i, PARTNER]
                advance(P, tags, ledger, i, t)
                nx, ny = boundary_wall_normal(P, i, np.int64(pred_i[i, PARTNER]), bnd_params)
                # the sphere meets the wall with its contact cluster, as one body
                size = grow_cluster(P, tags, cell_head, cell_links, pred_t, ledger, nphase, settings_int, sub_params,
                                    bnd_params, np.int64(1), t, np.int64(1))
                release_cluster(tags, size)
                e0 = 0.0
                for q in range(size):
                    k = np.int64(tags[q, CLUSTER])
                    e0 += kinetic_energy(P, k)
                    wallrule_wall(P, k, nx, ny, t, tlast, wall_params)
                    unresolved_wall_bounce(P, k, nx, ny, settings[COLLAPSE_DT])
                    e0 -= kinetic_energy(P, k)
                ledger[LEDGER_WALL] += e0
                for q in range(size):
                    rapid |= collided(tags, tlast, settings, settings_int, np.int64(tags[q, CLUSTER]), t)
                for q in range(size):  # every member's new segment begins before any is predicted
                    begin_segment(P, tags, pred_t, ledger, nphase, sub_params, np.int64(tags[q, CLUSTER]), t)
                if rapid:
                    result_int[COLLAPSE_I] = i
                    result_int[COLLAPSE_J] = -1
            elif pred_i[i, KIND] == SEGMENT_END:
                advance(P, tags, ledger, i, t)
                chan = tags[i, CHAN]
                e0 = kinetic_energy(P, i)
                substrate_end(P, i, np.int64(tags[i, PHASE]), sub_params)
                ledger[chan] += e0 - kinetic_energy(P, i)
                tags[i, COUNT] += 1
                begin_segment(P, tags, pred_t, ledger, nphase, sub_params, i, t)
                result_int[LAST_KIND] = EV_STOP if tags[i, PHASE] == REST else EV_SLIP_END
                result_int[LAST_I] = i
                result_int[LAST_J] = -1
                counts[result_int[LAST_KIND]] += 1
            else:
                # nothing predicted for this sphere (resting): park it
                pred_t[i, EVENT_TIME] = INF
                repredict = False
                physical = False
        if prefetch_next and nxt >= 0:  # its rows prefetched above, by now in cache
            if pred_i[nxt, KIND] == PAIR:
                partner_next = np.int64(pred_i[nxt, PARTNER])
                prefetch(tags, partner_next, 0)
                prefetch(P, partner_next, 0)
                prefetch(P, partner_next, 8)
            if prefetch_cells:
                scan_x, scan_y, scan_w, scan_h = next_scan(tags, pred_t, pred_i, settings_int, nxt)
                prefetch_scan(P, cell_head, cell_links, pred_t, settings_int, scan_x, scan_y, scan_w, scan_h, False)
        for q in range(size):
            k = np.int64(tags[q, CLUSTER])
            if repredict:
                predict(P, tags, cell_head, cell_links, pred_t, pred_i, settings, settings_int, bnd_params, k, t)
            if not predict_all:
                queue.update(key, block_min, block_arg, tree_key, tree_block, pred_t, k)
        if prefetch_cells and nxt >= 0:  # the heads prefetched before this event's predictions, by now in cache
            prefetch_scan(P, cell_head, cell_links, pred_t, settings_int, scan_x, scan_y, scan_w, scan_h, True)
        if predict_all:
            status = UNTIL
            break
        if rapid:
            status = COLLAPSE
            break
        if not physical:
            continue
        if stop_at_rest and nphase[REST] == P.shape[0]:
            status = ALL_REST
            break
        if stop_energy >= 0.0:
            lost = 0.0
            for k in range(NLEDGER):
                lost += ledger[k]
            if e_total - lost <= stop_energy:
                status = ENERGY
                break
    result[TIME] = t
    result_int[STATUS] = status
    result_int[EVENTS] = n_events
