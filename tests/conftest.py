"""Shared helpers for the engine tests (SI units throughout: m, s, kg, rad).

``GRANFRAME_FULL=1`` selects the full-size variants of the tests marked ``slow`` and more
hypothesis examples; by default every test is sized to keep the suite short on 2 cores.
"""

from __future__ import annotations

import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

import granframe as gf

# The test modules import these helpers with ``from conftest import ...``; under pytest's importlib
# import mode that needs this directory on sys.path (the same as pytest's ``pythonpath = tests``).
if os.path.dirname(os.path.abspath(__file__)) not in sys.path:
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

FULL = os.environ.get("GRANFRAME_FULL") == "1"
G = 9.80665  #: standard gravity, m/s² (the engine's default g)
A = 0.0025  #: the paper's sphere radius, m (d = 5 mm)
Q = 0.4  #: I = q m a² for a solid sphere

settings.register_profile(
    "granframe",
    deadline=None,  # the first call of a numba kernel compiles it
    max_examples=1000 if FULL else 150,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=os.environ.get("CI") == "true",  # reproducible in CI, exploratory locally
)
settings.load_profile("granframe")


#: the tutorial the tests run as printed (docs/tutorial)
TUTORIAL = Path(__file__).resolve().parents[1] / "docs" / "tutorial" / "write-your-own-collision-rule.md"
_BLOCK = re.compile(r'```(\w+)(?: title="([^"]+)")?\n(.*?)```', re.S)


def tutorial_blocks():
    """The tutorial's code blocks as (language, file name or '', code)."""
    return _BLOCK.findall(TUTORIAL.read_text(encoding="utf-8"))


def full_or(small, full):
    """``full`` when GRANFRAME_FULL=1, else ``small`` (sizes of the slow variants)."""
    return full if FULL else small


def slow_sizes(small, full):
    """Parameters for a test that runs small by default and at full size under @slow + GRANFRAME_FULL."""
    return [pytest.param(small, id="small"), pytest.param(full, id="full", marks=pytest.mark.slow)]


def table(positions, velocities, spins=None, radius=A, mass=None):
    """A particle table (see granframe.core.layout) for direct kernel calls."""
    return np.ascontiguousarray(gf.State(positions, velocities, spins, radius=radius, mass=mass).table.copy())


def energy(P) -> float:
    """Kinetic energy of a particle table, translational + rotational (horizontal and vertical spin), J."""
    return float(gf.State.from_table(P).kinetic_energy())


def random_positions(n, size, radius, rng, periodic=False, gap=1e-4, max_tries=200_000):
    """``n`` non-overlapping centres (m) placed by rejection; spheres of radius ``radius`` (float or (n,))."""
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    lx, ly = size
    pos = np.empty((n, 2))
    k = 0
    tries = 0
    while k < n:
        tries += 1
        if tries > max_tries:
            raise RuntimeError("could not place the spheres; lower the density")
        a = radius[k]
        if periodic:
            p = rng.uniform((0.0, 0.0), (lx, ly))
        else:
            p = rng.uniform((a + gap, a + gap), (lx - a - gap, ly - a - gap))
        d = pos[:k] - p
        if periodic:
            d -= np.array(size) * np.rint(d / np.array(size))
        if k == 0 or np.all(np.hypot(d[:, 0], d[:, 1]) > radius[:k] + a + gap):
            pos[k] = p
            k += 1
    return pos


def random_state(n, size, rng, radius=A, mass=None, speed=0.3, periodic=False, rolling=True, gap=1e-4):
    """Random non-overlapping state: Gaussian velocities of rms ``speed`` (m/s), rolling or random spins."""
    pos = random_positions(n, size, radius, rng, periodic=periodic, gap=gap)
    vel = rng.normal(0.0, speed / math.sqrt(2.0), (n, 2))
    a = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    spins = None if rolling else rng.normal(0.0, speed / math.sqrt(2.0), (n, 2)) / a[:, None]
    state = gf.State(pos, vel, spins, radius=radius, mass=mass)
    if rolling:
        state.set_rolling()
    return state


def pair_gaps(state: gf.State, size=None, periodic=False) -> np.ndarray:
    """Surface gaps |r_i − r_j| − (a_i + a_j) of all pairs (m), minimum image in a periodic box."""
    pos = state.positions
    d = pos[:, None, :] - pos[None, :, :]
    if periodic:
        box = np.asarray(size, dtype=float)
        d -= box * np.rint(d / box)
    dist = np.hypot(d[..., 0], d[..., 1])
    sig = state.radius[:, None] + state.radius[None, :]
    iu = np.triu_indices(state.n, 1)
    return (dist - sig)[iu]


def wall_gaps(state: gf.State, size) -> np.ndarray:
    """Distance of each sphere's surface from the nearest wall of the box [0, Lx] × [0, Ly] (m)."""
    x, y = state.positions.T
    a = state.radius
    return np.minimum.reduce([x - a, size[0] - a - x, y - a, size[1] - a - y])
