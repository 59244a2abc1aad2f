"""The cell-grid search for overlapping spheres against a brute-force search over all pairs (m)."""

import numpy as np
from hypothesis import given, strategies as st

import granframe as gf
from granframe.core.overlaps import first_overlap


def brute_force(pos, radius, period, tolerance):
    n = len(pos)
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[j] - pos[i]
            if period is not None:
                d -= np.asarray(period) * np.floor(d / np.asarray(period) + 0.5)
            if np.hypot(*d) < (radius[i] + radius[j]) * (1 - tolerance):
                return (i, j)
    return None


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 60), periodic=st.booleans(),
       side=st.floats(0.011, 0.2), unequal=st.booleans())
def test_first_overlap_is_the_brute_force_answer(seed, n, periodic, side, unequal):
    rng = np.random.default_rng(seed)
    size = (side, side * rng.uniform(0.5, 2.0))
    radius = rng.uniform(0.001, 0.0025, n) if unequal else np.full(n, 0.0025)
    # positions also outside the box (a wall box does not bound them here), and exact duplicates
    pos = rng.uniform(-0.2, 1.2, (n, 2)) * size
    if n > 3 and rng.uniform() < 0.3:
        pos[n - 1] = pos[1]
    period = size if periodic and min(size) >= 2 * radius.max(initial=0) else None
    assert first_overlap(pos, radius, period, 1e-9) == brute_force(pos, radius, period, 1e-9)


def test_touching_spheres_are_accepted_and_the_first_overlap_is_named():
    r = 0.0025
    row = [(0.01 + 2 * r * k, 0.05) for k in range(5)] + [(0.05, 0.05), (0.05 + 1.9 * r, 0.05)]
    assert first_overlap(np.array(row[:5]), np.full(5, r), None, 1e-9) is None
    assert first_overlap(np.array(row), np.full(7, r), None, 1e-9) == (5, 6)
    # across the periodic boundary
    pos = np.array([(0.001, 0.02), (0.039, 0.02)])
    assert first_overlap(pos, np.full(2, r), (0.04, 0.04), 1e-9) == (0, 1)
    assert first_overlap(pos, np.full(2, r), None, 1e-9) is None


def test_a_simulation_refuses_overlapping_spheres_naming_them():
    import pytest
    state = gf.State([(0.01, 0.01), (0.03, 0.03), (0.0345, 0.03)])
    with pytest.raises(ValueError, match=r"positions\[1\] and positions\[2\] overlap by 5\.000e-04 m"):
        gf.Simulation(state, gf.ConstantRestitution(), gf.NoSubstrate(), gf.Walls((0.05, 0.05)))
