"""Initial conditions: a lattice with random velocities, and the paper's thermalisation protocol."""

from __future__ import annotations

import math

import numpy as np

from .core import layout as L
from .core.state import State


def lattice_state(n: int, size=(0.25, 0.25), radius: float = 0.0025, rms_speed: float = 0.4, seed=None,
                  mass=None) -> State:
    """``n`` spheres on random sites of a square lattice filling the box, random velocities.

    Velocities have random directions and speeds (uniform in [0, 1) before scaling), zero total
    momentum, and root-mean-square speed ``rms_speed`` (m/s). Spins are zero.
    """
    if not (isinstance(n, (int, np.integer)) and n >= 1):
        raise ValueError(f"n = {n!r} is out of range: allowed integer n ≥ 1")
    if not rms_speed >= 0:
        raise ValueError(f"rms_speed = {rms_speed!r} is out of range: allowed rms_speed ≥ 0 (m/s)")
    lx, ly = map(float, size)
    rng = np.random.default_rng(seed)
    kx = max(1, int(math.ceil(math.sqrt(n * lx / ly))))
    ky = int(math.ceil(n / kx))
    if min(lx / kx, ly / ky) < 2 * radius or ky * kx < n:
        raise ValueError(f"n = {n} spheres of radius {radius} m do not fit on a square lattice in a {size} m box")
    sites = rng.choice(kx * ky, size=n, replace=False)
    sites.sort()
    pos = np.column_stack(((sites % kx + 0.5) * lx / kx, (sites // kx + 0.5) * ly / ky))
    return State(pos, random_velocities(n, rms_speed, rng), radius=radius, mass=mass)


def random_velocities(n: int, rms_speed: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) velocities, m/s: random directions and speeds, zero total momentum, rms speed ``rms_speed``."""
    angle = rng.uniform(0, 2 * np.pi, n)
    speed = rng.uniform(0, 1, n)
    vel = np.column_stack((speed * np.cos(angle), speed * np.sin(angle)))
    if n > 1:
        vel -= vel.mean(axis=0)
    rms = math.sqrt(float(np.mean(np.sum(vel**2, axis=1))))
    if rms > 0:
        vel *= rms_speed / rms
    return vel


class Thermalisation:
    """The paper's start protocol, step by step: elastic, frictionless evolution of ``state`` until
    each sphere has had ~``collisions_per_particle`` collisions, then spins set to rolling.

    Uses ``ConstantRestitution(1, -1)``, ``NoSubstrate()`` and the given boundary with elastic
    walls (a periodic boundary is used as it is). Collisions per particle count each pair collision
    for both spheres and each wall collision for one. Starts in which no collision can happen are
    refused at once (no motion; one sphere in a periodic box). ``sim`` is the elastic simulation,
    so a run session can checkpoint it between :meth:`step` calls; stepping is deterministic.
    """

    def __init__(self, state: State, boundary, collisions_per_particle: float = 1000.0):
        from .physics.boundary import Walls
        from .physics.collision import ConstantRestitution
        from .physics.substrate import NoSubstrate
        from .simulation import Simulation

        if not collisions_per_particle >= 0:
            raise ValueError(f"collisions_per_particle = {collisions_per_particle!r} is out of range: allowed ≥ 0")
        self.target = collisions_per_particle * state.n
        if self.target > 0 and not np.any(state.velocities):
            raise ValueError(f"collisions_per_particle = {collisions_per_particle!r} can never be reached: every "
                             f"sphere is at rest (rms_speed = 0), so no collision happens; give rms_speed > 0 "
                             f"(m/s) or collisions_per_particle = 0")
        if self.target > 0 and boundary.periodic and state.n == 1:
            raise ValueError(f"collisions_per_particle = {collisions_per_particle!r} can never be reached: one sphere "
                             f"in a periodic box has neither partner nor wall to collide with; use n ≥ 2, walls, "
                             f"or collisions_per_particle = 0")
        box = boundary if boundary.periodic else Walls(boundary.size, alpha=1.0, beta=-1.0)
        start = state.copy()
        start.spins[:] = 0.0
        self.sim = Simulation(start, ConstantRestitution(1.0, -1.0), NoSubstrate(), box)

    @property
    def collisions(self) -> int:
        """Collisions so far, counted per sphere (a pair collision counts twice)."""
        counts = self.sim.event_counts
        return 2 * counts["pair"] + counts["wall"]

    @property
    def fraction(self) -> float:
        """Share of the target collisions done (0 … 1)."""
        return min(1.0, self.collisions / self.target) if self.target > 0 else 1.0

    @property
    def done(self) -> bool:
        return self.collisions >= self.target

    def step(self, progress=None, progress_events: int = 100_000) -> None:
        """Advance by about half the collisions still missing (at least 1000 events).

        ``progress(fraction)`` is called about every ``progress_events`` events within the step; the
        events are the same with or without it.
        """
        left = max(1000, int((self.target - self.collisions) // 2))
        while left > 0:  # the same events as one run(max_events=left), reported in parts
            part = left if progress is None else min(left, progress_events)
            self.sim.run(max_events=part)
            left -= part
            if progress is not None and left > 0:
                progress(self.fraction)

    def result(self) -> State:
        """The thermalised state, spins set to rolling."""
        out = self.sim.state
        out.set_rolling()
        return out


def thermalize(state: State, boundary, collisions_per_particle: float = 1000.0, progress=None,
               progress_events: int = 100_000) -> State:
    """Elastic, frictionless evolution until each sphere has had ~``collisions_per_particle`` collisions
    (see :class:`Thermalisation`). Returns the state with spins set to rolling.

    ``progress``, if given, is called with the fraction of the collisions done (0 … 1) about every
    ``progress_events`` events; the trajectory is the same with or without it.
    """
    protocol = Thermalisation(state, boundary, collisions_per_particle)
    while True:
        if progress is not None:
            progress(protocol.fraction)
        if protocol.done:
            return protocol.result()
        protocol.step(progress, progress_events)


def paper_initial_state(n: int = 500, seed=None, size=(0.25, 0.25), diameter: float = 0.005,
                        rms_speed: float = 0.4, collisions_per_particle: float = 1000.0, periodic: bool = False,
                        mass=None, progress=None) -> State:
    """The paper's start: lattice, random velocities with zero net momentum, ~1000 elastic collisions
    per particle with substrate friction off, then spins set to rolling (a ω = ẑ × v).

    ``rms_speed`` (m/s) sets the energy; the paper does not state it fully. The default 0.4 m/s
    makes the largest speed in a 500-sphere Maxwell–Boltzmann state about 1 m/s, which matches
    the paper's Fig. 6 (largest local velocity 0.99 m/s at t = 0). ``progress``: see :func:`thermalize`.
    """
    from .physics.boundary import Periodic, Walls

    box = Periodic(size) if periodic else Walls(size)
    start = lattice_state(n, size=size, radius=diameter / 2, rms_speed=rms_speed, seed=seed, mass=mass)
    return thermalize(start, box, collisions_per_particle, progress)


#: what sets the speed scale of a start (config key ``particles.initial.calibration``)
CALIBRATIONS = ("rms_speed", "field_max", "sphere_max")
#: random reassignments of the velocities over which the longest field arrow is averaged (field_max)
FIELD_DRAWS = 200


def expected_field_max(positions, velocities, size, field_cells: int = 10, draws: int = FIELD_DRAWS) -> float:
    """The longest arrow (m/s) of the coarse-grained velocity field — the largest cell-mean velocity on a
    ``field_cells`` × ``field_cells`` grid over the box ``size`` (m) — averaged over ``draws`` random
    reassignments of the given velocities to the spheres (fixed random seed, so deterministic).

    The arrow of one configuration is a maximum over noisy cell means (for 500 spheres in 100 cells its
    relative scatter is ~25 %); the average is that of an equilibrium start, whose velocities are
    independent of the positions, and depends on the start's speed scale, not on one draw.
    """
    from .analysis.fields import velocity_field

    rng = np.random.default_rng(0)
    v = np.asarray(velocities, dtype=float)
    total = 0.0
    for _ in range(draws):
        field = velocity_field(positions, v[rng.permutation(len(v))], size, field_cells)
        total += float(np.nanmax(np.hypot(field["vx"], field["vy"])))
    return total / draws


def calibrate_speed(state: State, size, calibration: str, max_speed: float | None = None,
                    field_cells: int = 10) -> State:
    """A copy of ``state`` with velocities and spins scaled by one factor λ so that its speed scale is
    ``max_speed`` (m/s).

    ``calibration``: ``"field_max"`` — the longest arrow of the coarse-grained velocity field (as the
    paper's Fig. 6 draws it; :func:`expected_field_max`, the average over reassignments of the velocities)
    is ``max_speed``; ``"sphere_max"`` — the largest sphere speed is ``max_speed``; ``"rms_speed"`` —
    unchanged (the lattice rms speed sets the scale). A rolling start stays rolling, and since elastic
    frictionless dynamics is scale-free, a thermalised start scaled by λ is a start thermalised at λ times
    the speed.
    """
    if calibration not in CALIBRATIONS:
        raise ValueError(f"calibration = {calibration!r} is not allowed: choose one of {', '.join(CALIBRATIONS)}")
    out = state.copy()
    if calibration == "rms_speed":
        return out
    if not (max_speed is not None and max_speed > 0 and math.isfinite(max_speed)):
        raise ValueError(f"max_speed = {max_speed!r} is out of range: calibration = {calibration!r} needs "
                         "0 < max_speed < inf (m/s)")
    if calibration == "field_max":
        now = expected_field_max(state.positions, state.velocities, size, field_cells)
    else:
        now = float(np.max(np.hypot(state.velocities[:, 0], state.velocities[:, 1])))
    if not now > 0:
        raise ValueError(f"calibration = {calibration!r}: the start has no motion to scale to max_speed = "
                         f"{max_speed!r} m/s (give rms_speed > 0)")
    out.table[:, [L.VX, L.VY, L.WX, L.WY, L.WZ]] *= max_speed / now  # velocities and every spin component
    return out
