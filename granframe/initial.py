"""Initial conditions: a lattice with random velocities, and the paper's thermalisation protocol."""

from __future__ import annotations

import math

import numpy as np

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


def thermalize(state: State, boundary, collisions_per_particle: float = 1000.0, progress=None,
               progress_events: int = 100_000) -> State:
    """Elastic, frictionless evolution until each sphere has had ~``collisions_per_particle`` collisions.

    Uses ``ConstantRestitution(1, -1)``, ``NoSubstrate()`` and the given boundary with elastic
    walls (a periodic boundary is used as it is). Collisions per particle count each pair collision
    for both spheres and each wall collision for one. Returns the state with spins set to rolling.
    ``progress``, if given, is called with the fraction of the collisions done (0 … 1) about every
    ``progress_events`` events; the trajectory is the same with or without it.
    """
    from .physics.boundary import Walls
    from .physics.collision import ConstantRestitution
    from .physics.substrate import NoSubstrate
    from .simulation import Simulation

    if not collisions_per_particle >= 0:
        raise ValueError(f"collisions_per_particle = {collisions_per_particle!r} is out of range: allowed ≥ 0")
    box = boundary if boundary.periodic else Walls(boundary.size, alpha=1.0, beta=-1.0)
    start = state.copy()
    start.spins[:] = 0.0
    sim = Simulation(start, ConstantRestitution(1.0, -1.0), NoSubstrate(), box)
    n = start.n
    target = collisions_per_particle * n
    while True:
        c = sim.event_counts
        done = 2 * c["pair"] + c["wall"]
        if progress is not None:
            progress(min(1.0, done / target) if target > 0 else 1.0)
        if done >= target:
            break
        left = max(1000, int((target - done) // 2))
        while left > 0:  # the same events as one run(max_events=left), reported in parts
            part = left if progress is None else min(left, progress_events)
            sim.run(max_events=part)
            left -= part
            if progress is not None and left > 0:
                c = sim.event_counts
                progress(min(1.0, (2 * c["pair"] + c["wall"]) / target))
    out = sim.state
    out.set_rolling()
    return out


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
