"""The first overlapping pair of a set of spheres, found on a cell grid in O(N).

Used to refuse a start state whose spheres overlap. Cells are at least one largest contact
distance wide, so every overlapping pair lies in one cell or in two neighbouring ones. In a
periodic box the grid covers the box and distances are taken to the nearest image; otherwise it
covers the spheres' bounding rectangle. Units: m.
"""

from __future__ import annotations

import math

import numpy as np

from .kernel import kernel


@kernel
def _first_overlap(pos, radius, origin, size, periodic, ncx, ncy, tolerance, head, link):
    """(i, j) of the overlapping pair with the smallest i, then j, or (−1, −1) (see :func:`first_overlap`)."""
    n = pos.shape[0]
    lx = size[0]
    ly = size[1]
    for k in range(ncx * ncy):
        head[k] = -1
    for i in range(n - 1, -1, -1):  # each cell's list in increasing index order
        c = _cell(pos[i, 0] - origin[0], pos[i, 1] - origin[1], lx, ly, ncx, ncy, periodic)
        link[i] = head[c]
        head[c] = i
    best_i = -1
    best_j = -1
    for i in range(n):
        ci = _cell(pos[i, 0] - origin[0], pos[i, 1] - origin[1], lx, ly, ncx, ncy, periodic)
        cx = ci % ncx
        cy = ci // ncx
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                nx = cx + ox
                ny = cy + oy
                if periodic:
                    nx %= ncx
                    ny %= ncy
                elif nx < 0 or nx >= ncx or ny < 0 or ny >= ncy:
                    continue
                j = head[ny * ncx + nx]
                while j >= 0:
                    if j > i and (best_j < 0 or j < best_j):
                        dx = pos[j, 0] - pos[i, 0]
                        dy = pos[j, 1] - pos[i, 1]
                        if periodic:
                            dx -= lx * math.floor(dx / lx + 0.5)
                            dy -= ly * math.floor(dy / ly + 0.5)
                        sigma = (radius[i] + radius[j]) * (1.0 - tolerance)
                        if dx * dx + dy * dy < sigma * sigma:
                            best_i = i
                            best_j = j
                    j = link[j]
        if best_j >= 0:
            return best_i, best_j
    return best_i, best_j


@kernel(inline=True)
def _cell(x, y, lx, ly, ncx, ncy, periodic):
    """Cell of a point (m from the grid's origin); points on the far edge go to the last cell."""
    if periodic:
        x -= lx * math.floor(x / lx)
        y -= ly * math.floor(y / ly)
    cx = min(max(int(math.floor(x / lx * ncx)), 0), ncx - 1)
    cy = min(max(int(math.floor(y / ly * ncy)), 0), ncy - 1)
    return cy * ncx + cx


def first_overlap(positions, radius, period=None, tolerance: float = 0.0) -> tuple[int, int] | None:
    """The overlapping pair (i < j) with the smallest i, then j, or None.

    ``positions`` (N, 2) in m, ``radius`` (N,) in m, ``period`` (Lx, Ly) in m of a periodic box
    (None: no periodicity); two spheres overlap when their distance is below (1 − ``tolerance``) of
    their contact distance.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    radius = np.ascontiguousarray(radius, dtype=np.float64)
    n = pos.shape[0]
    if n < 2:
        return None
    periodic = period is not None
    if periodic:
        origin = np.zeros(2)
        size = np.asarray(period, dtype=np.float64)
    else:
        origin = pos.min(axis=0)
        size = np.maximum(pos.max(axis=0) - origin, 1e-300)
    width = 2.0 * float(radius.max())
    cells = [max(1, min(int(L // width), 1 << 20)) if width > 0 else 1 for L in size]
    while cells[0] * cells[1] > 4 * n:  # wider cells than needed rather than a grid larger than the spheres
        cells = [max(1, c // 2) for c in cells]
    if periodic:  # fewer than 3 cells on an axis would name one cell twice: one cell then holds all
        cells = [c if c >= 3 else 1 for c in cells]
    head = np.empty(cells[0] * cells[1], dtype=np.int64)
    link = np.empty(n, dtype=np.int64)
    i, j = _first_overlap(pos, radius, origin, size, periodic, cells[0], cells[1], tolerance, head, link)
    return None if i < 0 else (int(i), int(j))
