"""The compiled event loop: pop the earliest event, validate it, apply it, re-predict.

This file is a template. The kernel imports between the ``<kernels>`` markers name the default
physics; :mod:`granframe.engine.codegen` writes a copy of this file with the imports of the
strategies a simulation was composed from, so that numba compiles the loop with those kernels
inlined and caches it on disk (a closure over kernels could not be cached).

Data (all arrays, SI units; see :mod:`granframe.core.layout` and :mod:`granframe.engine.status`):

* ``P`` — particle table, each row valid at its own local time ``P[i, TLOC]``;
* ``pint`` — phase, ledger channel, trajectory counter, rapid-collision count, cell of each sphere;
* ``tlast`` — time of each sphere's last collision;
* ``head``/``links`` — doubly linked cell lists (``links[i] = (next, prev)``);
* ``evf``/``evi`` — each sphere's earliest predicted interaction (pair, wall or segment end) and
  its next cell crossing. A pair prediction stores the partner's trajectory counter; it is stale
  (and discarded on popping) if the partner has changed trajectory since. One prediction per sphere
  suffices: a pair's earliest contact is held by whichever of the two was predicted last.
* ``key``/``bmin``/``barg``/``tree_key``/``tree_idx`` — the event queue: each sphere's earliest
  event time, the minimum of each block of spheres, and a tournament tree over the blocks.
"""

import math

import numpy as np  # noqa: F401  (available to KernelSource code pasted into generated loops)
from granframe.core.kernel import kernel

from granframe.core.roots import first_contact
from granframe.engine.status import (
    ALL_REST,
    CELL,
    CHAN,
    COLLAPSE,
    COUNT,
    CROSS_DIR,
    CROSS_TIME,
    ENERGY,
    EV_KIND,
    EV_PARTNER,
    EV_PCOUNT,
    EV_TIME,
    F_COLLAPSE_DT,
    F_CWX,
    F_CWY,
    F_E_TOTAL,
    F_LX,
    F_LY,
    F_STOP_ENERGY,
    F_UNTIL,
    I_COLLAPSE_COUNT,
    I_MAX_EVENTS,
    I_NCX,
    I_NCY,
    I_PERIODIC,
    I_STOP_AT_REST,
    K_END,
    K_NONE,
    K_PAIR,
    K_WALL,
    MAX_EVENTS,
    PHASE,
    RAPID,
    UNTIL,
)
from granframe.core.layout import (
    APPROACH_FLOOR,
    AX,
    AY,
    BX,
    BY,
    BZ,
    EV_CELL,
    EV_PAIR,
    EV_SLIP_END,
    EV_STALE,
    EV_STOP,
    EV_WALL,
    INERTIA,
    LEDGER_OTHER,
    LEDGER_PAIR,
    LEDGER_WALL,
    MASS,
    NLEDGER,
    RADIUS,
    REST,
    TEND,
    TLOC,
    VX,
    VY,
    WX,
    WY,
    WZ,
    X,
    Y,
)

# <kernels>
from granframe.physics.collision import constant_pair as collision_pair
from granframe.physics.collision import constant_wall as wallrule_wall
from granframe.physics.substrate import rolling_kinetic_begin as substrate_begin
from granframe.physics.substrate import rolling_kinetic_end as substrate_end
from granframe.physics.boundary import box_wall_time as boundary_wall_time
from granframe.physics.boundary import box_wall_normal as boundary_wall_normal
from granframe.physics.boundary import identity_image as boundary_image
# </kernels>

INF = math.inf
#: largest overlap (fraction of the contact distance) a touching, non-approaching pair may acquire
#: through its relative acceleration before one of its segments ends, without an event
OVERLAP_BUDGET = 1e-10


# ----------------------------------------------------------------------------- motion


@kernel(inline="always")
def kinetic_energy(P, i):
    """Translational + rotational kinetic energy of sphere i, J."""
    v2 = P[i, VX] * P[i, VX] + P[i, VY] * P[i, VY]
    w2 = P[i, WX] * P[i, WX] + P[i, WY] * P[i, WY] + P[i, WZ] * P[i, WZ]
    return 0.5 * (P[i, MASS] * v2 + P[i, INERTIA] * w2)


@kernel(inline="always")
def advance(P, pint, ledger, i, t):
    """Move sphere i along its segment to time t, booking the energy lost to its channel.

    Energy of the vertical spin ω_z (spinning friction of a plug-in) is booked to LEDGER_OTHER.
    """
    s = t - P[i, TLOC]
    if s == 0.0:
        return
    ax = P[i, AX]
    ay = P[i, AY]
    P[i, X] += s * (P[i, VX] + 0.5 * s * ax)
    P[i, Y] += s * (P[i, VY] + 0.5 * s * ay)
    P[i, TLOC] = t
    if ax == 0.0 and ay == 0.0 and P[i, BX] == 0.0 and P[i, BY] == 0.0 and P[i, BZ] == 0.0:
        return
    e0 = kinetic_energy(P, i)
    ez0 = 0.5 * P[i, INERTIA] * P[i, WZ] * P[i, WZ]
    P[i, VX] += s * ax
    P[i, VY] += s * ay
    P[i, WX] += s * P[i, BX]
    P[i, WY] += s * P[i, BY]
    P[i, WZ] += s * P[i, BZ]
    # energy of the vertical spin (spinning friction) goes to its own channel
    dez = ez0 - 0.5 * P[i, INERTIA] * P[i, WZ] * P[i, WZ]
    ledger[LEDGER_OTHER] += dez
    ledger[pint[i, CHAN]] += e0 - kinetic_energy(P, i) - dez


@kernel
def begin_segment(P, pint, ledger, nphase, sub_params, i, t):
    """Ask the substrate for the new motion segment of sphere i starting at time t."""
    e0 = kinetic_energy(P, i)
    phase, chan, duration = substrate_begin(P, i, sub_params)
    nphase[pint[i, PHASE]] -= 1
    nphase[phase] += 1
    pint[i, PHASE] = phase
    pint[i, CHAN] = chan
    P[i, TEND] = t + duration
    ledger[chan] += e0 - kinetic_energy(P, i)


# ----------------------------------------------------------------------------- cells


@kernel
def cell_insert(head, links, pint, i, c):
    pint[i, CELL] = c
    first = head[c]
    links[i, 0] = first
    links[i, 1] = -1
    if first >= 0:
        links[first, 1] = i
    head[c] = i


@kernel
def cell_remove(head, links, pint, i):
    nxt = links[i, 0]
    prv = links[i, 1]
    if prv >= 0:
        links[prv, 0] = nxt
    else:
        head[pint[i, CELL]] = nxt
    if nxt >= 0:
        links[nxt, 1] = prv


# ----------------------------------------------------------------------------- event queue
#
# Two levels: spheres are grouped in blocks of BLOCK consecutive rows, each block remembers its
# earliest key, and a tournament tree over the blocks finds the earliest block. Most updates change
# neither a block minimum nor the tree; the tree stays small enough to live in cache for 10^6 spheres.

BLOCK = 32


@kernel(inline="always")
def _tree_fix(tree_key, tree_idx, bmin, b):
    m = tree_key.shape[0] // 2
    node = m + b
    tree_key[node] = bmin[b]
    node >>= 1
    while node >= 1:
        left = 2 * node
        right = left + 1
        if tree_key[left] <= tree_key[right]:
            tree_key[node] = tree_key[left]
            tree_idx[node] = tree_idx[left]
        else:
            tree_key[node] = tree_key[right]
            tree_idx[node] = tree_idx[right]
        node >>= 1


@kernel
def _block_scan(key, bmin, barg, b):
    lo = b * BLOCK
    hi = min(lo + BLOCK, key.shape[0])
    best = INF
    arg = lo
    for m in range(lo, hi):
        if key[m] < best:
            best = key[m]
            arg = m
    bmin[b] = best
    barg[b] = arg


@kernel(inline="always")
def queue_update(key, bmin, barg, tree_key, tree_idx, evf, i):
    """Sphere i has new predictions: update its key, its block and (if needed) the tree."""
    k = evf[i, EV_TIME]
    c = evf[i, CROSS_TIME]
    if c < k:
        k = c
    old = key[i]
    key[i] = k
    b = i // BLOCK
    if k < bmin[b]:
        bmin[b] = k
        barg[b] = i
    elif barg[b] == i and k > old:
        _block_scan(key, bmin, barg, b)
    else:
        return
    _tree_fix(tree_key, tree_idx, bmin, b)


@kernel
def queue_build(key, bmin, barg, tree_key, tree_idx, evf):
    """Build the queue from the predictions of every sphere."""
    n = key.shape[0]
    for i in range(n):
        k = evf[i, EV_TIME]
        c = evf[i, CROSS_TIME]
        key[i] = k if k <= c else c
    m = tree_key.shape[0] // 2
    for b in range(m):
        tree_idx[m + b] = b
        if b < bmin.shape[0]:
            _block_scan(key, bmin, barg, b)
            tree_key[m + b] = bmin[b]
        else:
            tree_key[m + b] = INF
    for node in range(m - 1, 0, -1):
        left = 2 * node
        right = left + 1
        if tree_key[left] <= tree_key[right]:
            tree_key[node] = tree_key[left]
            tree_idx[node] = tree_idx[left]
        else:
            tree_key[node] = tree_key[right]
            tree_idx[node] = tree_idx[right]


# ----------------------------------------------------------------------------- prediction


@kernel(inline="always")
def pair_time(P, bnd_params, i, j, t):
    """Earliest approach-contact time ≥ t of spheres i and j on their current segments, or inf.

    Gap g(s) = |Δr + Δv s + ½ΔA s²|² − σ², a quartic (a quadratic when ΔA = 0, the hard-disk fast
    path). Approach speeds |Δv·n| below 1e-12 of the speeds (or below ``APPROACH_FLOOR``), and
    relative accelerations below 1e-12 of the accelerations, are round-off and count as zero: spheres that move together (sustained
    contacts) must not collide endlessly over the last bits of their velocities.
    """
    hi = min(P[i, TEND], P[j, TEND]) - t
    if not (hi > 0.0):
        return INF  # a segment ends now: its end event comes first and re-predicts the sphere
    si = t - P[i, TLOC]
    sj = t - P[j, TLOC]
    axi = P[i, AX]
    ayi = P[i, AY]
    axj = P[j, AX]
    ayj = P[j, AY]
    vxi = P[i, VX] + si * axi
    vyi = P[i, VY] + si * ayi
    vxj = P[j, VX] + sj * axj
    vyj = P[j, VY] + sj * ayj
    dx = P[i, X] + si * (P[i, VX] + 0.5 * si * axi) - P[j, X] - sj * (P[j, VX] + 0.5 * sj * axj)
    dy = P[i, Y] + si * (P[i, VY] + 0.5 * si * ayi) - P[j, Y] - sj * (P[j, VY] + 0.5 * sj * ayj)
    dx, dy = boundary_image(dx, dy, bnd_params)
    dvx = vxi - vxj
    dvy = vyi - vyj
    dax = axi - axj
    day = ayi - ayj
    sig = P[i, RADIUS] + P[j, RADIUS]
    b = dx * dvx + dy * dvy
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
    if da2 == 0.0:
        # constant relative velocity: the classic hard-sphere quadratic
        if b >= 0.0:
            return INF
        if c0 <= 0.0:
            return t  # touching (or overlapping by round-off) and approaching: collide now
        a = dvx * dvx + dvy * dvy
        disc = b * b - a * c0
        if disc <= 0.0:
            return INF
        s = c0 / (-b + math.sqrt(disc))
        return t + s if s <= hi else INF
    if b == 0.0 and c0 <= 0.0 and hi < INF and 0.5 * math.sqrt(da2) * hi * hi <= OVERLAP_BUDGET * sig:
        # touching, no approach speed, and the relative acceleration could press the spheres into
        # each other by less than OVERLAP_BUDGET of σ before a segment ends: no event is needed
        return INF
    # quick rejection: the gap cannot close within the window
    if hi < INF:
        reach = math.sqrt(dvx * dvx + dvy * dvy) * hi + 0.5 * math.sqrt(da2) * hi * hi
        if dx * dx + dy * dy > (sig + reach) * (sig + reach):
            return INF
    else:
        hi = 1e12
    c2 = dvx * dvx + dvy * dvy + dx * dax + dy * day
    c3 = dvx * dax + dvy * day
    c4 = 0.25 * da2
    return t + first_contact(c0, 2.0 * b, c2, c3, c4, 0.0, hi)


@kernel(inline="always")
def neighbour_cell(cx, cy, ncx, ncy, periodic):
    """Index of cell (cx, cy), wrapped in a periodic box; −1 outside a walled box."""
    if periodic:
        if cx < 0:
            cx += ncx
        elif cx >= ncx:
            cx -= ncx
        if cy < 0:
            cy += ncy
        elif cy >= ncy:
            cy -= ncy
    elif cx < 0 or cx >= ncx or cy < 0 or cy >= ncy:
        return -1
    return cy * ncx + cx


@kernel(inline="always")
def scan_cell(P, pint, head, links, evf, evi, bnd_params, i, c, t, best):
    """Look for the earliest pair event of i with the spheres in cell c; returns the best time."""
    j = head[c]
    while j >= 0:
        if j != i:
            tij = pair_time(P, bnd_params, i, j, t)
            if tij < best:
                best = tij
                evi[i, EV_KIND] = K_PAIR
                evi[i, EV_PARTNER] = j
                evi[i, EV_PCOUNT] = pint[j, COUNT]
        j = links[j, 0]
    return best


@kernel(inline="always")
def _axis_exit(x, v, ha, c, nc, w, periodic, lo, hi):
    """Earliest s in [lo, hi] at which x + v s + ha s² leaves the cell [c w, (c+1) w) of ``nc`` cells.

    Returns (s, direction): +1 through the upper face, −1 through the lower, 0 never. In a walled
    box the outer faces are not crossed.
    """
    best = INF
    d = 0
    if ha == 0.0:
        # constant velocity along this axis: the exit time is linear
        if v > 0.0 and (periodic or c < nc - 1):
            best = ((c + 1) * w - x) / v
            d = 1
        elif v < 0.0 and (periodic or c > 0):
            best = (c * w - x) / v
            d = -1
        if d != 0 and best < lo:
            best = lo  # already past the face by round-off: cross now
        if best > hi:
            best = INF
            d = 0
        return best, d
    if periodic or c < nc - 1:
        s = first_contact((c + 1) * w - x, -v, -ha, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            d = 1
    if periodic or c > 0:
        s = first_contact(x - c * w, v, ha, 0.0, 0.0, lo, hi)
        if s < best:
            best = s
            d = -1
    return best, d


@kernel(inline="always")
def predict_crossing(P, pint, evf, evi, ctl_f, ctl_i, i, t):
    """Next time ≥ t at which sphere i leaves its cell, and through which side (0 +x, 1 −x, 2 +y, 3 −y)."""
    ncx = ctl_i[I_NCX]
    periodic = ctl_i[I_PERIODIC] != 0
    c = pint[i, CELL]
    t0 = P[i, TLOC]
    lo = t - t0
    hi = P[i, TEND] - t0
    sx, dx = _axis_exit(P[i, X], P[i, VX], 0.5 * P[i, AX], c % ncx, ncx, ctl_f[F_CWX], periodic, lo, hi)
    sy, dy = _axis_exit(P[i, Y], P[i, VY], 0.5 * P[i, AY], c // ncx, ctl_i[I_NCY], ctl_f[F_CWY], periodic, lo, hi)
    if dx == 0 and dy == 0:
        evf[i, CROSS_TIME] = INF
        evi[i, CROSS_DIR] = -1
    elif dy == 0 or (dx != 0 and sx <= sy):
        evf[i, CROSS_TIME] = t0 + sx
        evi[i, CROSS_DIR] = 0 if dx > 0 else 1
    else:
        evf[i, CROSS_TIME] = t0 + sy
        evi[i, CROSS_DIR] = 2 if dy > 0 else 3


@kernel
def predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t):
    """Full prediction for sphere i at time t: segment end, walls, pairs in the 3×3 cells, crossing."""
    best = P[i, TEND]
    evi[i, EV_KIND] = K_END
    if pint[i, PHASE] == REST and best == INF:
        evi[i, EV_KIND] = K_NONE
    tw, wall = boundary_wall_time(P, i, t, best, bnd_params)
    if tw < best:
        best = tw
        evi[i, EV_KIND] = K_WALL
        evi[i, EV_PARTNER] = wall
    ncx = ctl_i[I_NCX]
    ncy = ctl_i[I_NCY]
    periodic = ctl_i[I_PERIODIC] != 0
    c = pint[i, CELL]
    cx = c % ncx
    cy = c // ncx
    for ox in range(-1, 2):
        for oy in range(-1, 2):
            cn = neighbour_cell(cx + ox, cy + oy, ncx, ncy, periodic)
            if cn >= 0:
                best = scan_cell(P, pint, head, links, evf, evi, bnd_params, i, cn, t, best)
    evf[i, EV_TIME] = best
    predict_crossing(P, pint, evf, evi, ctl_f, ctl_i, i, t)


@kernel
def cross_cell(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t):
    """Move sphere i into the next cell and look for pair events with the newly adjacent cells."""
    ncx = ctl_i[I_NCX]
    ncy = ctl_i[I_NCY]
    periodic = ctl_i[I_PERIODIC] != 0
    c = pint[i, CELL]
    cx = c % ncx
    cy = c // ncx
    side = evi[i, CROSS_DIR]
    dx = 0
    dy = 0
    if side == 0:
        dx = 1
    elif side == 1:
        dx = -1
    elif side == 2:
        dy = 1
    else:
        dy = -1
    cx += dx
    cy += dy
    if periodic:
        # re-enter through the opposite side: shift the reference position by one period
        if cx == ncx:
            cx = 0
            P[i, X] -= ctl_f[F_LX]
        elif cx < 0:
            cx = ncx - 1
            P[i, X] += ctl_f[F_LX]
        if cy == ncy:
            cy = 0
            P[i, Y] -= ctl_f[F_LY]
        elif cy < 0:
            cy = ncy - 1
            P[i, Y] += ctl_f[F_LY]
    cell_remove(head, links, pint, i)
    cell_insert(head, links, pint, i, cy * ncx + cx)
    best = evf[i, EV_TIME]
    for k in range(-1, 2):
        if dx != 0:
            cn = neighbour_cell(cx + dx, cy + k, ncx, ncy, periodic)
        else:
            cn = neighbour_cell(cx + k, cy + dy, ncx, ncy, periodic)
        if cn >= 0:
            best = scan_cell(P, pint, head, links, evf, evi, bnd_params, i, cn, t, best)
    evf[i, EV_TIME] = best
    predict_crossing(P, pint, evf, evi, ctl_f, ctl_i, i, t)


# ----------------------------------------------------------------------------- set-up


@kernel
def prepare(P, pint, head, links, evf, evi, key, bmin, barg, tree_key, tree_idx, ledger, nphase, ctl_f, ctl_i,
            sub_params, bnd_params, t):
    """Build cells, start every sphere's segment at time t and predict all events."""
    n = P.shape[0]
    ncx = ctl_i[I_NCX]
    ncy = ctl_i[I_NCY]
    for c in range(head.shape[0]):
        head[c] = -1
    for k in range(nphase.shape[0]):
        nphase[k] = 0
    nphase[REST] = n  # every sphere enters begin_segment counted as resting
    for i in range(n):
        pint[i, PHASE] = REST
        cx = min(max(int(P[i, X] / ctl_f[F_CWX]), 0), ncx - 1)
        cy = min(max(int(P[i, Y] / ctl_f[F_CWY]), 0), ncy - 1)
        cell_insert(head, links, pint, i, cy * ncx + cx)
        begin_segment(P, pint, ledger, nphase, sub_params, i, t)
    for i in range(n):
        predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
    queue_build(key, bmin, barg, tree_key, tree_idx, evf)


@kernel
def rebuild_links(head, links, pint, n):
    """Rebuild the cell lists from ``pint[:, CELL]`` (after the rows were permuted)."""
    for c in range(head.shape[0]):
        head[c] = -1
    for i in range(n - 1, -1, -1):
        cell_insert(head, links, pint, i, pint[i, CELL])


# ----------------------------------------------------------------------------- the loop


@kernel
def collided(pint, tlast, ctl_f, ctl_i, i, t):
    """Record a collision of sphere i at time t; True if it is part of an inelastic collapse."""
    if t - tlast[i] < ctl_f[F_COLLAPSE_DT]:
        pint[i, RAPID] += 1
    else:
        pint[i, RAPID] = 0
    tlast[i] = t
    pint[i, COUNT] += 1
    return pint[i, RAPID] > ctl_i[I_COLLAPSE_COUNT]


@kernel
def run(P, pint, tlast, head, links, evf, evi, key, bmin, barg, tree_key, tree_idx, ledger, counts, nphase,
        ctl_f, ctl_i, coll_params, wall_params, sub_params, bnd_params, out_f, out_i):
    """Process events in time order until ``ctl_f[F_UNTIL]`` or a stop condition; see status codes."""
    until = ctl_f[F_UNTIL]
    max_events = ctl_i[I_MAX_EVENTS]
    stop_at_rest = ctl_i[I_STOP_AT_REST] != 0
    stop_energy = ctl_f[F_STOP_ENERGY]
    e_total = ctl_f[F_E_TOTAL]
    n_events = 0
    status = UNTIL
    t = out_f[0]
    out_i[1] = -1
    out_i[2] = -1
    while True:
        if n_events >= max_events:
            status = MAX_EVENTS
            break
        i = barg[tree_idx[1]]
        tnext = tree_key[1]
        if tnext > until or tnext == INF:
            # nothing happens before `until` (or ever): the state stays valid up to `until`
            if until < INF:
                t = until
            status = UNTIL
            break
        t = tnext
        n_events += 1
        if evf[i, CROSS_TIME] < evf[i, EV_TIME]:
            counts[EV_CELL] += 1
            cross_cell(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
            continue
        kind = evi[i, EV_KIND]
        if kind == K_PAIR:
            j = evi[i, EV_PARTNER]
            if pint[j, COUNT] != evi[i, EV_PCOUNT]:
                counts[EV_STALE] += 1
                predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
                queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
                continue
            counts[EV_PAIR] += 1
            out_i[4] = EV_PAIR
            out_i[5] = i
            out_i[6] = j
            advance(P, pint, ledger, i, t)
            advance(P, pint, ledger, j, t)
            dx, dy = boundary_image(P[i, X] - P[j, X], P[i, Y] - P[j, Y], bnd_params)
            r = math.sqrt(dx * dx + dy * dy)
            e0 = kinetic_energy(P, i) + kinetic_energy(P, j)
            collision_pair(P, i, j, dx / r, dy / r, t, tlast, coll_params)
            ledger[LEDGER_PAIR] += e0 - kinetic_energy(P, i) - kinetic_energy(P, j)
            ci = collided(pint, tlast, ctl_f, ctl_i, i, t)
            cj = collided(pint, tlast, ctl_f, ctl_i, j, t)
            begin_segment(P, pint, ledger, nphase, sub_params, i, t)
            begin_segment(P, pint, ledger, nphase, sub_params, j, t)
            predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
            predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, j, t)
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, j)
            if ci or cj:
                status = COLLAPSE
                out_i[1] = i
                out_i[2] = j
                break
        elif kind == K_WALL:
            counts[EV_WALL] += 1
            out_i[4] = EV_WALL
            out_i[5] = i
            out_i[6] = evi[i, EV_PARTNER]
            advance(P, pint, ledger, i, t)
            nx, ny = boundary_wall_normal(P, i, evi[i, EV_PARTNER], bnd_params)
            e0 = kinetic_energy(P, i)
            wallrule_wall(P, i, nx, ny, t, tlast, wall_params)
            ledger[LEDGER_WALL] += e0 - kinetic_energy(P, i)
            ci = collided(pint, tlast, ctl_f, ctl_i, i, t)
            begin_segment(P, pint, ledger, nphase, sub_params, i, t)
            predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
            if ci:
                status = COLLAPSE
                out_i[1] = i
                out_i[2] = -1
                break
        elif kind == K_END:
            advance(P, pint, ledger, i, t)
            chan = pint[i, CHAN]
            e0 = kinetic_energy(P, i)
            substrate_end(P, i, pint[i, PHASE], sub_params)
            ledger[chan] += e0 - kinetic_energy(P, i)
            pint[i, COUNT] += 1
            begin_segment(P, pint, ledger, nphase, sub_params, i, t)
            out_i[4] = EV_STOP if pint[i, PHASE] == REST else EV_SLIP_END
            out_i[5] = i
            out_i[6] = -1
            counts[out_i[4]] += 1
            predict(P, pint, head, links, evf, evi, ctl_f, ctl_i, bnd_params, i, t)
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
        else:
            # nothing predicted for this sphere (resting): park it
            evf[i, EV_TIME] = INF
            queue_update(key, bmin, barg, tree_key, tree_idx, evf, i)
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
    out_f[0] = t
    out_i[0] = status
    out_i[3] = n_events


@kernel
def snapshot(P, pint, ledger, t, out_P, out_ledger):
    """Copy of the table with every sphere moved to time t (the engine state is not touched)."""
    n = P.shape[0]
    for k in range(ledger.shape[0]):
        out_ledger[k] = ledger[k]
    for i in range(n):
        for c in range(P.shape[1]):
            out_P[i, c] = P[i, c]
    for i in range(n):
        advance(out_P, pint, out_ledger, i, t)
