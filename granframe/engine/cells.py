"""Cell lists: which spheres can touch which, and when a sphere moves to the next cell.

The box is cut into ``ncx × ncy`` cells at least one diameter wide, so a sphere can only touch
spheres of its own and the 8 surrounding cells. Each cell holds a doubly linked list of its spheres
(``cell_head[c]`` the first; ``cell_links[i] = (next, previous)``). A sphere's cell is
``tags[i, CELL] = cy * ncx + cx``. In a periodic box a sphere leaving through one side re-enters
through the other: its reference position is shifted by exactly one period, so positions stay in
the box and trajectories stay exact.
"""

import math

from granframe.core.kernel import kernel
from granframe.core.layout import AX, AY, TLOC, VX, VY, X, Y
from granframe.core.roots import quadratic_contact
from granframe.engine.tables import (
    CELL,
    CELL_WX,
    CELL_WY,
    CROSSING_TIME,
    END_TIME,
    EVENT_TIME,
    LX,
    LY,
    NCX,
    NCY,
    PERIODIC,
    SIDE,
)

INF = math.inf


#: most cells of a grid (its cell heads take 8 bytes each): larger boxes get cells wider than needed
MAX_CELLS = 2**22


def grid(size, max_radius, periodic, cell_factor=1.0):
    """(ncx, ncy, width_x, width_y): the finest grid whose cells are ≥ ``cell_factor`` diameters wide (m)
    and that has at most ``MAX_CELLS`` cells (wider cells in a box of more)."""
    out = []
    for axis, length in zip("xy", size):
        nc = max(1.0, math.floor(length / (2.0 * max_radius * cell_factor)))
        if periodic and nc < 3:
            raise ValueError(
                f"periodic box: L{axis} = {length} m must be at least 3 diameters ({6 * max_radius} m) "
                "for minimum images"
            )
        out.append(nc)
    ncx, ncy = out
    if ncx * ncy > MAX_CELLS:
        if not math.isfinite(ncx * ncy):
            raise ValueError(f"boundary size: {tuple(size)} m is out of range for spheres of radius {max_radius} m")
        shrink = math.sqrt(ncx * ncy / MAX_CELLS)
        low = 3.0 if periodic else 1.0
        ncx = max(low, math.floor(ncx / shrink))
        ncy = max(low, min(math.floor(ncy / shrink), math.floor(MAX_CELLS / ncx)))
    ncx, ncy = int(ncx), int(ncy)
    return ncx, ncy, size[0] / ncx, size[1] / ncy


@kernel
def insert(cell_head, cell_links, tags, i, c):
    """Put sphere i at the head of cell c's list."""
    tags[i, CELL] = c
    first = cell_head[c]
    cell_links[i, 0] = first
    cell_links[i, 1] = -1
    if first >= 0:
        cell_links[first, 1] = i
    cell_head[c] = i


@kernel
def remove(cell_head, cell_links, tags, i):
    """Take sphere i out of its cell's list."""
    nxt = cell_links[i, 0]
    prv = cell_links[i, 1]
    if prv >= 0:
        cell_links[prv, 0] = nxt
    else:
        cell_head[tags[i, CELL]] = nxt
    if nxt >= 0:
        cell_links[nxt, 1] = prv


@kernel
def rebuild(cell_head, cell_links, tags, n):
    """Rebuild every cell list from ``tags[:, CELL]`` (after the rows were permuted)."""
    for c in range(cell_head.shape[0]):
        cell_head[c] = -1
    for i in range(n - 1, -1, -1):
        insert(cell_head, cell_links, tags, i, tags[i, CELL])


@kernel(inline=True)
def neighbour(cx, cy, ncx, ncy, periodic):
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


@kernel(inline=True)
def _apart_until(g0, g1, g2, lo, upto):
    """True if g0 + g1 s + g2 s² > 0 on all of [lo, upto]: at both ends and at its vertex if inside."""
    if not (g0 + lo * (g1 + lo * g2) > 0.0 and g0 + upto * (g1 + upto * g2) > 0.0):
        return False
    if g2 != 0.0:
        sv = -g1 / (2.0 * g2)
        if lo < sv < upto and not g0 + sv * (g1 + sv * g2) > 0.0:
            return False
    return True


@kernel(inline=True)
def _axis_exit(x, v, ha, c, nc, w, periodic, lo, hi, upto):
    """Earliest s in [lo, hi] at which x + v s + ha s² leaves the cell [c w, (c+1) w) of ``nc`` cells.

    Returns (s, direction): +1 through the upper face, −1 through the lower, 0 never. In a walled
    box the outer faces are not crossed. An accelerated sphere that stays inside a face until
    ``upto`` (its next event, after which it is predicted anew) is not searched for that face's
    root: the costly search is left to the faces it can reach, and its result is the same.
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
    if (periodic or c < nc - 1) and not _apart_until((c + 1) * w - x, -v, -ha, lo, upto):
        s = quadratic_contact((c + 1) * w - x, -v, -ha, lo, hi)
        if s < best:
            best = s
            d = 1
    if (periodic or c > 0) and not _apart_until(x - c * w, v, ha, lo, upto):
        s = quadratic_contact(x - c * w, v, ha, lo, hi)
        if s < best:
            best = s
            d = -1
    return best, d


@kernel(inline=True)
def predict_crossing(P, tags, pred_t, pred_i, settings, settings_int, i, t):
    """Next time ≥ t (s) at which sphere i leaves its cell, and through which side (0 +x, 1 −x, 2 +y, 3 −y)."""
    ncx = settings_int[NCX]
    periodic = settings_int[PERIODIC] != 0
    c = tags[i, CELL]
    t0 = P[i, TLOC]
    lo = t - t0
    hi = pred_t[i, END_TIME] - t0
    upto = pred_t[i, EVENT_TIME] - t0  # a crossing after the next event is never used: it is predicted anew
    sx, dx = _axis_exit(P[i, X], P[i, VX], 0.5 * P[i, AX], c % ncx, ncx, settings[CELL_WX], periodic, lo, hi, upto)
    sy, dy = _axis_exit(P[i, Y], P[i, VY], 0.5 * P[i, AY], c // ncx, settings_int[NCY], settings[CELL_WY], periodic,
                        lo, hi, upto)
    if dx == 0 and dy == 0:
        pred_t[i, CROSSING_TIME] = INF
        pred_i[i, SIDE] = -1
    elif dy == 0 or (dx != 0 and sx <= sy):
        pred_t[i, CROSSING_TIME] = t0 + sx
        pred_i[i, SIDE] = 0 if dx > 0 else 1
    else:
        pred_t[i, CROSSING_TIME] = t0 + sy
        pred_i[i, SIDE] = 2 if dy > 0 else 3


@kernel(inline=True)
def crossing_step(side):
    """(dx, dy): the step from a cell to the next one through crossing side ``side`` (0 +x, 1 −x, 2 +y, 3 −y)."""
    if side == 0:
        return 1, 0
    if side == 1:
        return -1, 0
    if side == 2:
        return 0, 1
    return 0, -1


@kernel(inline=True)
def move_across(P, tags, cell_head, cell_links, pred_i, settings, settings_int, i):
    """Move sphere i into the cell beyond its crossing side; returns (cx, cy, dx, dy) of the new cell and step.

    In a periodic box, a sphere that leaves through one side re-enters through the other: its
    reference position is shifted by exactly one period.
    """
    ncx = settings_int[NCX]
    ncy = settings_int[NCY]
    c = tags[i, CELL]
    cx = c % ncx
    cy = c // ncx
    dx, dy = crossing_step(pred_i[i, SIDE])
    cx += dx
    cy += dy
    if settings_int[PERIODIC] != 0:
        if cx == ncx:
            cx = 0
            P[i, X] -= settings[LX]
        elif cx < 0:
            cx = ncx - 1
            P[i, X] += settings[LX]
        if cy == ncy:
            cy = 0
            P[i, Y] -= settings[LY]
        elif cy < 0:
            cy = ncy - 1
            P[i, Y] += settings[LY]
    remove(cell_head, cell_links, tags, i)
    insert(cell_head, cell_links, tags, i, cy * ncx + cx)
    return cx, cy, dx, dy
