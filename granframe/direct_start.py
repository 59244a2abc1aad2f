"""The direct start: random non-overlapping positions (random sequential placement on a cell grid, O(N)),
2-D Maxwell–Boltzmann velocities and rolling spins, then a few collisions of the paper's elastic protocol; and
square boxes that keep the paper's density at any N (SI units). docs/user-guide/starts.md shows it equivalent to
the paper's start (:func:`granframe.initial.paper_initial_state`)."""

from __future__ import annotations

import math

import numpy as np

from .core.kernel import kernel
from .core.state import State
from .initial import thermalize

#: area fraction of the paper's main system: 500 spheres of d = 5 mm in a 0.25 m × 0.25 m box
PAPER_AREA_FRACTION = 500 * math.pi * 0.0025**2 / 0.25**2
#: densest area fraction the direct start places: random sequential placement of disks jams at 0.547 (and slows
#: down without bound before); denser starts come from the lattice and the thermalisation (kind = "paper")
PLACEMENT_LIMIT = 0.5
#: candidate positions drawn per sphere before random sequential placement gives up
PLACEMENT_ATTEMPTS = 2000

def _check_count(n) -> None:
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"n = {n!r} is out of range: allowed integer n ≥ 1")


def box_at_density(n: int, area_fraction: float = PAPER_AREA_FRACTION, diameter: float = 0.005) -> tuple:
    """The square box (Lx, Ly) in m that holds ``n`` spheres of ``diameter`` (m) at ``area_fraction``
    (n π a² / (Lx Ly)). The default keeps the paper's density, 500 spheres in 0.25 m × 0.25 m (0.157):
    L = 0.25 m × √(n / 500) for d = 5 mm."""
    _check_count(n)
    if not 0 < area_fraction < 1:
        raise ValueError(f"area_fraction = {area_fraction!r} is out of range: allowed 0 < area_fraction < 1")
    side = math.sqrt(n * math.pi * (diameter / 2) ** 2 / area_fraction)
    return (side, side)


def maxwell_boltzmann_velocities(n: int, rms_speed: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) velocities, m/s, of a 2-D Maxwell–Boltzmann distribution: each component normal, then the
    mean removed (zero total momentum for equal masses; not for n = 1) and scaled to the rms speed ``rms_speed``
    exactly (the energy of the start is fixed, as in an elastic thermalisation)."""
    vel = rng.standard_normal((n, 2))
    if n > 1:
        vel -= vel.mean(axis=0)
    rms = math.sqrt(float(np.mean(np.sum(vel**2, axis=1))))
    return vel * (rms_speed / rms) if rms > 0 else vel


@kernel(inline=True)
def _minimum_image(d, period):
    """The separation ``d`` (m) shifted by a period into [−period/2, period/2]."""
    if d > 0.5 * period:
        return d - period
    if d < -0.5 * period:
        return d + period
    return d


@kernel(inline=True)
def _neighbour_cell(c, offset, count, periodic):
    """Index of the cell ``offset`` cells from cell ``c`` along an axis of ``count`` cells: wrapped around if
    ``periodic``, else −1 outside the box."""
    k = c + offset
    if periodic:
        return k % count
    return k if 0 <= k < count else -1


@kernel
def _place(uniform, origin, span, period, sigma, cell_width, ncell, periodic, pos, count, head, link):
    """Random sequential placement: candidate k is ``origin + span * uniform[k]``; it is kept if no sphere
    placed so far is closer than ``sigma`` (minimum image if ``periodic``). Spheres sit in a linked-cell grid
    (``head`` per cell, ``link`` per sphere) of cells at least ``sigma`` wide, so a test looks at 3 × 3 cells.
    Returns the new count of placed spheres and the number of candidates used."""
    n = pos.shape[0]
    ncx = ncell[0]
    ncy = ncell[1]
    s2 = sigma * sigma
    used = 0
    for k in range(uniform.shape[0]):
        if count == n:
            break
        used += 1
        x = origin[0] + span[0] * uniform[k, 0]
        y = origin[1] + span[1] * uniform[k, 1]
        if periodic and (x >= period[0] or y >= period[1]):
            continue  # round-off at the upper edge of a periodic box
        cx = min(int(x / cell_width[0]), ncx - 1)
        cy = min(int(y / cell_width[1]), ncy - 1)
        free = True
        for oy in range(-1, 2):
            iy = _neighbour_cell(cy, oy, ncy, periodic)
            if iy < 0:
                continue
            for ox in range(-1, 2):
                ix = _neighbour_cell(cx, ox, ncx, periodic)
                if ix < 0:
                    continue
                j = head[iy * ncx + ix]
                while j >= 0:
                    dx = x - pos[j, 0]
                    dy = y - pos[j, 1]
                    if periodic:
                        dx = _minimum_image(dx, period[0])
                        dy = _minimum_image(dy, period[1])
                    if dx * dx + dy * dy < s2:
                        free = False
                        break
                    j = link[j]
                if not free:
                    break
            if not free:
                break
        if free:
            pos[count, 0] = x
            pos[count, 1] = y
            c = cy * ncx + cx
            link[count] = head[c]
            head[c] = count
            count += 1
    return count, used


def random_positions(n: int, size, radius: float, rng: np.random.Generator, periodic: bool = False) -> np.ndarray:
    """(n, 2) centres (m) of ``n`` non-overlapping spheres of ``radius`` (m) placed one by one at uniformly random
    points of the box ``size`` (walls: centres at least one radius from each wall; periodic: anywhere), a candidate
    that overlaps a placed sphere being drawn again (random sequential placement, O(n) with a cell grid).

    Rows are ordered by cell (row by row), so that neighbours are close in memory. Refused above the area
    fraction :data:`PLACEMENT_LIMIT`, and if :data:`PLACEMENT_ATTEMPTS` candidates per sphere do not suffice.
    Note: this is not an equilibrium hard-disk fluid (pairs near contact are rarer; see docs/user-guide/starts.md).
    """
    lx, ly = map(float, size)
    sigma = 2.0 * float(radius)
    fraction = n * math.pi * radius**2 / (lx * ly)
    if fraction > PLACEMENT_LIMIT:
        raise ValueError(f"area fraction {fraction:.4g} ({n} spheres of radius {radius:g} m in a {lx:g} m × {ly:g} m "
                         f"box) is out of range for random placement: allowed ≤ {PLACEMENT_LIMIT} (it jams at 0.547); "
                         f"use the lattice start with thermalisation (kind = 'paper')")
    if periodic:
        origin, span = (0.0, 0.0), (lx, ly)
    else:
        if min(lx, ly) <= sigma:
            raise ValueError(f"size = {tuple(size)} m is out of range: a sphere of radius {radius:g} m needs "
                             f"Lx, Ly > {sigma:g} m between walls")
        origin, span = (radius, radius), (lx - sigma, ly - sigma)
    ncell = np.array([max(1, int(lx // sigma)), max(1, int(ly // sigma))], dtype=np.int64)
    cell_width = np.array([lx, ly]) / ncell
    head = np.full(int(ncell[0] * ncell[1]), -1, dtype=np.int64)
    link = np.full(n, -1, dtype=np.int64)
    pos = np.empty((n, 2))
    count, attempts, budget = 0, 0, PLACEMENT_ATTEMPTS * n
    while count < n:
        if attempts >= budget:
            reached = count * math.pi * radius**2 / (lx * ly)
            raise ValueError(f"area fraction {fraction:.4g} was not reached by random placement: {count} of {n} "
                             f"spheres (area fraction {reached:.4g}) in {attempts} attempts (limit "
                             f"{PLACEMENT_ATTEMPTS} per sphere); use a larger box or kind = 'paper'")
        batch = min(max(4096, 2 * (n - count)), 1 << 20, budget - attempts)
        count, used = _place(rng.random((batch, 2)), np.array(origin), np.array(span), np.array([lx, ly]), sigma,
                             cell_width, ncell, periodic, pos, count, head, link)
        attempts += used
    cell = np.minimum((pos[:, 1] // cell_width[1]).astype(np.int64), ncell[1] - 1) * ncell[0] + np.minimum(
        (pos[:, 0] // cell_width[0]).astype(np.int64), ncell[0] - 1)
    return pos[np.argsort(cell, kind="stable")]


def direct_initial_state(n: int = 500, seed=None, size=(0.25, 0.25), diameter: float = 0.005, rms_speed: float = 0.4,
                         relax_collisions: float = 5.0, periodic: bool = False, mass=None) -> State:
    """A start drawn directly: random non-overlapping positions (:func:`random_positions`), 2-D Maxwell–Boltzmann
    velocities with zero total momentum and rms speed ``rms_speed`` (m/s, :func:`maxwell_boltzmann_velocities`),
    spins set to rolling (a ω = ẑ × v), as the paper's start has after its thermalisation.

    ``relax_collisions`` > 0 then runs the paper's elastic frictionless protocol (:func:`thermalize`) for that
    many collisions per sphere, which gives the placement the pair correlations of a hard-disk fluid. The
    parameters mean what they mean for :func:`paper_initial_state`; the cost is O(n) (10⁶ spheres in seconds).
    """
    from .physics.boundary import Periodic, Walls

    _check_count(n)
    if not (rms_speed >= 0 and math.isfinite(rms_speed)):
        raise ValueError(f"rms_speed = {rms_speed!r} is out of range: allowed 0 ≤ rms_speed < inf (m/s)")
    if not relax_collisions >= 0:
        raise ValueError(f"relax_collisions = {relax_collisions!r} is out of range: allowed ≥ 0")
    if relax_collisions > 0 and (rms_speed == 0 or (periodic and n == 1)):
        why = "every sphere is at rest (rms_speed = 0)" if rms_speed == 0 else "one sphere in a periodic box"
        raise ValueError(f"relax_collisions = {relax_collisions!r} can never be reached: {why} has no collision; "
                         f"give relax_collisions = 0")
    box = Periodic(size) if periodic else Walls(size)
    rng = np.random.default_rng(seed)
    radius = diameter / 2
    state = State(random_positions(n, box.size, radius, rng, periodic), maxwell_boltzmann_velocities(n, rms_speed, rng),
                  radius=radius, mass=mass)
    box.check_inside(state.positions, state.radius)  # a periodic box narrower than 3 contact distances is refused
    if relax_collisions > 0:
        return thermalize(state, box, relax_collisions)
    state.set_rolling()
    return state
