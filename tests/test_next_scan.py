"""The cells whose spheres' rows the loop prefetches before an event (granframe.engine.loop.next_scan).

A prefetch changes no value (tests/test_trajectory_digest.py checks the stored trajectories with it),
so a wrong cell would only cost speed, unnoticed. The reference here is geometric: a cell crossing
scans the cells adjacent to the new cell that were not adjacent to the old one, any other event the
3 × 3 cells of the sphere's cell; walled boxes have no cells beyond their sides, periodic ones wrap.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from granframe.engine import cells
from granframe.engine.compiled import INDEX
from granframe.engine.loop import next_scan
from granframe.engine.tables import (
    CELL,
    CROSSING_TIME,
    EVENT_TIME,
    NCX,
    NCY,
    NPRED_T,
    NSETTINGS_INT,
    NTAGS,
    PERIODIC,
    SIDE,
)

STEPS = {0: (1, 0), 1: (-1, 0), 2: (0, 1), 3: (0, -1)}  # crossing side → step of the cell


def around(cx, cy, ncx, ncy, periodic):
    """The 3 × 3 cells around (cx, cy) that exist, as indices."""
    out = set()
    for ox, oy in itertools.product((-1, 0, 1), repeat=2):
        x, y = cx + ox, cy + oy
        if periodic:
            out.add((y % ncy) * ncx + x % ncx)
        elif 0 <= x < ncx and 0 <= y < ncy:
            out.add(y * ncx + x)
    return out


def scanned(cx, cy, side, ncx, ncy, periodic):
    """next_scan's rectangle for a sphere in cell (cx, cy) crossing through ``side`` (None: another event),
    as the set of existing cells, wrapped as the loop wraps it."""
    tags = np.zeros((1, NTAGS), dtype=INDEX)
    pred_t = np.zeros((1, NPRED_T))
    pred_i = np.zeros((1, 4), dtype=INDEX)
    settings_int = np.zeros(NSETTINGS_INT, dtype=np.int64)
    settings_int[NCX], settings_int[NCY], settings_int[PERIODIC] = ncx, ncy, int(periodic)
    tags[0, CELL] = cy * ncx + cx
    pred_t[0, EVENT_TIME] = 2.0
    pred_t[0, CROSSING_TIME] = 1.0 if side is not None else 3.0
    pred_i[0, SIDE] = -1 if side is None else side
    x0, y0, w, h = next_scan(tags, pred_t, pred_i, settings_int, 0)
    out = set()
    for a in range(w):
        for b in range(h):
            c = cells.neighbour(x0 + a, y0 + b, ncx, ncy, periodic)
            if c >= 0:
                out.add(c)
    return out


@pytest.mark.parametrize("periodic", [False, True])
@pytest.mark.parametrize("ncx, ncy", [(5, 4), (3, 7), (8, 8)])
def test_next_scan_is_what_the_event_scans(ncx, ncy, periodic):
    for cx, cy in itertools.product(range(ncx), range(ncy)):
        assert scanned(cx, cy, None, ncx, ncy, periodic) == around(cx, cy, ncx, ncy, periodic)
        for side, (dx, dy) in STEPS.items():
            nx, ny = cx + dx, cy + dy
            if not periodic and not (0 <= nx < ncx and 0 <= ny < ncy):
                continue  # a walled box's outer faces are never crossed
            if periodic and (ncx == 3 and dx or ncy == 3 and dy):
                continue  # every cell stays adjacent: the loop predicts the sphere anew (all 3 × 3)
            new = around(nx % ncx, ny % ncy, ncx, ncy, periodic) - around(cx, cy, ncx, ncy, periodic)
            assert scanned(cx, cy, side, ncx, ncy, periodic) == new, (cx, cy, side)
