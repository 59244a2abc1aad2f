"""The paper's initial state: lattice, random velocities with zero net momentum, elastic
thermalisation to a 2-D Maxwell–Boltzmann distribution, spins set to rolling (SI units).

The goodness-of-fit tests use the exact temperature: every start has rms speed ``rms_speed`` and
thermalisation is elastic, so the speeds must follow the Rayleigh law with σ = rms/√2 and each
velocity component a normal law N(0, rms²/2), with no fitted parameter (Kolmogorov–Smirnov).
"""

import math

import numpy as np
import pytest
from scipy import stats

import granframe as gf

from conftest import full_or, pair_gaps, wall_gaps

RMS = 0.4  # m/s, the paper's default energy
BOX = (0.25, 0.25)


def pooled(seeds, n, cpp, periodic=False):
    """Velocities of several independent thermalised starts, stacked."""
    return np.concatenate([gf.paper_initial_state(n=n, seed=s, collisions_per_particle=cpp,
                                                  periodic=periodic).velocities for s in seeds])


def ks_pvalues(v, rms=RMS):
    sigma = rms / math.sqrt(2)
    speed = np.hypot(v[:, 0], v[:, 1])
    return {
        "speed": stats.kstest(speed, "rayleigh", args=(0.0, sigma)).pvalue,
        "vx": stats.kstest(v[:, 0], "norm", args=(0.0, sigma)).pvalue,
        "vy": stats.kstest(v[:, 1], "norm", args=(0.0, sigma)).pvalue,
        "angle": stats.kstest(np.arctan2(v[:, 1], v[:, 0]), "uniform", args=(-math.pi, 2 * math.pi)).pvalue,
    }


def test_lattice_start_has_zero_momentum_and_the_rms_speed():
    for seed in range(5):
        s = gf.lattice_state(200, size=BOX, rms_speed=RMS, seed=seed)
        scale = float(np.sum(s.mass * np.hypot(*s.velocities.T)))
        np.testing.assert_allclose(s.momentum(), 0.0, atol=1e-15 * scale)
        assert math.sqrt(np.mean(np.sum(s.velocities**2, axis=1))) == pytest.approx(RMS, rel=1e-12)
        np.testing.assert_array_equal(s.spins, 0.0)
        assert pair_gaps(s).min() > 0 and wall_gaps(s, BOX).min() > 0


def test_thermalised_start_is_maxwell_boltzmann():
    seeds = range(full_or(5, 20))
    v = pooled(seeds, n=200, cpp=full_or(100, 1000))
    p = ks_pvalues(v)
    assert min(p.values()) > 1e-3, p
    # the test has power: the untreated lattice start (uniform speeds) is rejected
    v0 = np.concatenate([gf.lattice_state(200, size=BOX, rms_speed=RMS, seed=s).velocities for s in seeds])
    assert ks_pvalues(v0)["speed"] < 1e-4


@pytest.mark.slow
def test_paper_size_thermalised_start_is_maxwell_boltzmann():
    """500 spheres, ~1000 collisions per particle (the paper's protocol); GRANFRAME_FULL pools 10 seeds."""
    v = pooled(range(full_or(2, 10)), n=500, cpp=1000)
    p = ks_pvalues(v)
    assert min(p.values()) > 1e-3, p


@pytest.mark.parametrize("periodic", [False, True])
def test_thermalisation_keeps_energy_and_sets_rolling(periodic):
    start = gf.lattice_state(200, size=BOX, rms_speed=RMS, seed=9)
    out = gf.thermalize(start, gf.Periodic(BOX) if periodic else gf.Walls(BOX), collisions_per_particle=100)
    m = out.mass
    e_trans = 0.5 * np.sum(m * np.sum(out.velocities**2, axis=1))
    assert e_trans == pytest.approx(start.kinetic_energy(), rel=1e-12)
    # spins: rolling, a ω = ẑ × v
    a = out.radius[:, None]
    np.testing.assert_allclose(a * out.spins, np.column_stack((-out.velocities[:, 1], out.velocities[:, 0])),
                               rtol=0, atol=1e-15)
    # the spheres moved (collisions happened) and stayed apart and inside
    assert not np.allclose(out.positions, start.positions)
    assert pair_gaps(out, BOX, periodic).min() > -1e-9 * 0.005
    if periodic:
        np.testing.assert_allclose(out.momentum(), 0.0, atol=1e-13 * np.sum(m * np.hypot(*out.velocities.T)))
    else:
        assert wall_gaps(out, BOX).min() > -1e-9 * 0.005


def test_paper_size_thermalisation_keeps_energy():
    start = gf.lattice_state(500, size=BOX, rms_speed=RMS, seed=7)
    out = gf.paper_initial_state(n=500, seed=7)
    e_trans = 0.5 * np.sum(out.mass * np.sum(out.velocities**2, axis=1))
    assert e_trans == pytest.approx(start.kinetic_energy(), rel=1e-12)


@pytest.mark.parametrize("start", [lambda seed: gf.paper_initial_state(n=100, seed=seed, collisions_per_particle=50),
                                   lambda seed: gf.direct_initial_state(n=300, seed=seed, relax_collisions=1)],
                         ids=["paper", "direct"])
def test_same_seed_same_start(start):
    a, b, c = start(3), start(3), start(4)
    np.testing.assert_array_equal(a.table, b.table)
    assert not np.array_equal(a.positions, c.positions)


def test_no_thermalisation_returns_the_lattice_with_rolling_spins():
    start = gf.lattice_state(50, size=BOX, rms_speed=RMS, seed=1)
    out = gf.thermalize(start, gf.Walls(BOX), collisions_per_particle=0)
    np.testing.assert_array_equal(out.positions, start.positions)
    np.testing.assert_array_equal(out.velocities, start.velocities)
    np.testing.assert_allclose(out.radius[:, None] * out.spins,
                               np.column_stack((-start.velocities[:, 1], start.velocities[:, 0])), atol=1e-15)
