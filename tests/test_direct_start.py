"""The direct start (random sequential placement, Maxwell–Boltzmann velocities, rolling spins, a short elastic
relaxation) against independent references: exact constraints (no overlap, zero momentum, the rms speed),
normal velocity components (KS, no fitted parameter), the contact value of the pair correlation of an
equilibrium hard-disk fluid (Henderson's equation of state), and the paper's thermalised start (two-sample KS).

Cost: ~7 s once the elastic loops are compiled (8 paper starts of 500 spheres are 4 s of it; the loops are the
thermalisation's, compiled for other tests too). benchmarks/start_equivalence.py runs the full comparison
(docs/user-guide/starts.md).
"""

import math

import numpy as np
import pytest
from scipy import stats
from scipy.spatial import cKDTree

import granframe as gf
from granframe import direct_start
from granframe.analysis.spatial import wall_distances
from granframe.analysis.structure import radial_distribution
from granframe.config import load_config
from granframe.config.digest import config_digest
from granframe.workflow.build import build_state

from conftest import pair_gaps, wall_gaps

BOX = (0.25, 0.25)
D = 0.005
RMS = 0.4


def rms(state):
    return math.sqrt(float(np.mean(np.sum(state.velocities**2, axis=1))))


@pytest.mark.parametrize("periodic", [False, True])
def test_placement_keeps_spheres_apart_and_inside_with_zero_momentum_and_rolling_spins(periodic):
    size = (0.2, 0.15)
    s = gf.direct_initial_state(n=600, seed=4, size=size, rms_speed=RMS, relax_collisions=0, periodic=periodic)
    assert pair_gaps(s, size, periodic).min() > 0
    if periodic:
        assert np.all((s.positions >= 0) & (s.positions < size))
    else:
        assert wall_gaps(s, size).min() > 0
    scale = float(np.sum(s.mass * np.hypot(*s.velocities.T)))
    np.testing.assert_allclose(s.momentum(), 0.0, atol=1e-15 * scale)
    assert rms(s) == pytest.approx(RMS, rel=1e-12)
    np.testing.assert_allclose(s.radius[:, None] * s.spins, np.column_stack((-s.velocities[:, 1], s.velocities[:, 0])),
                               atol=1e-15)


def test_relaxation_is_elastic_and_keeps_rolling_spins():
    s = gf.direct_initial_state(n=500, seed=2, relax_collisions=5)
    assert rms(s) == pytest.approx(RMS, rel=1e-12)
    assert pair_gaps(s).min() > -1e-9 * D and wall_gaps(s, BOX).min() > -1e-9 * D
    np.testing.assert_allclose(s.radius[:, None] * s.spins, np.column_stack((-s.velocities[:, 1], s.velocities[:, 0])),
                               atol=1e-15)
    placed = gf.direct_initial_state(n=500, seed=2, relax_collisions=0)
    assert not np.allclose(s.positions, placed.positions)


def test_velocity_components_are_normal_with_the_given_rms():
    v = np.concatenate([gf.direct_initial_state(n=500, seed=s, relax_collisions=0).velocities for s in range(20)])
    sigma = RMS / math.sqrt(2)
    for component in v.T:
        assert stats.kstest(component, "norm", args=(0.0, sigma)).pvalue > 1e-3
    assert stats.kstest(np.hypot(*v.T), "rayleigh", args=(0.0, sigma)).pvalue > 1e-3
    # the tests have power: speeds 5 % too high, and the lattice start's uniform speeds, are rejected
    assert stats.kstest(1.05 * np.hypot(*v.T), "rayleigh", args=(0.0, sigma)).pvalue < 1e-9
    uniform = np.concatenate([gf.lattice_state(500, size=BOX, rms_speed=RMS, seed=s).velocities for s in range(20)])
    assert max(stats.kstest(c, "norm", args=(0.0, sigma)).pvalue for c in uniform.T) < 1e-5


def contact_g(states, size):
    """Mean and standard error of g(d⁺) over [d, 1.1 d] in a periodic box."""
    g = [radial_distribution(s.positions, size, True, r_max=1.1 * D, bins=11)[1][-1] for s in states]
    return float(np.mean(g)), float(np.std(g, ddof=1) / math.sqrt(len(g)))


def test_relaxed_placement_has_the_contact_correlation_of_a_hard_disk_fluid():
    """Random placement has too few pairs at contact; 5 elastic collisions per sphere give the equilibrium value
    (Henderson: g(d⁺) = (1 − 7φ/16)/(1 − φ)² = 1.311 at the paper's φ = 0.157; periodic box, no walls)."""
    phi = direct_start.PAPER_AREA_FRACTION
    henderson = (1 - 7 * phi / 16) / (1 - phi) ** 2
    seeds = range(150)
    placed = contact_g([gf.direct_initial_state(n=500, seed=s, periodic=True, relax_collisions=0) for s in seeds], BOX)
    relaxed = contact_g([gf.direct_initial_state(n=500, seed=s, periodic=True) for s in seeds], BOX)
    assert abs(relaxed[0] - henderson) < max(0.04, 3 * relaxed[1]), (relaxed, henderson)
    assert placed[0] < henderson - 0.06 and placed[0] < relaxed[0] - 4 * math.hypot(placed[1], relaxed[1]), placed


def observables(states):
    pos = np.concatenate([s.positions for s in states])
    nearest = np.concatenate([cKDTree(s.positions).query(s.positions, k=2)[0][:, 1] for s in states])
    return {"speed": np.hypot(*np.concatenate([s.velocities for s in states]).T), "x": pos[:, 0], "y": pos[:, 1],
            "wall": wall_distances(pos, BOX), "neighbour": nearest}


def test_direct_start_is_equivalent_to_the_paper_start():
    """Two-sample KS on speeds, x, y, wall and nearest-neighbour distances (8 starts of 500 spheres each); the
    full version is benchmarks/start_equivalence.py. The test has power: speeds 10 % too high are rejected, and
    so is the lattice start (its speeds, wall and neighbour distances)."""
    seeds = range(1, 9)
    paper = observables([gf.paper_initial_state(n=500, seed=s) for s in seeds])
    direct = observables([gf.direct_initial_state(n=500, seed=100 + s) for s in seeds])
    p = {name: stats.ks_2samp(paper[name], direct[name]).pvalue for name in paper}
    assert min(p.values()) > 1e-3, p
    assert stats.ks_2samp(paper["speed"], 1.1 * direct["speed"]).pvalue < 1e-6
    lattice = observables([gf.lattice_state(500, size=BOX, rms_speed=RMS, seed=s) for s in seeds])
    for name in ("speed", "wall", "neighbour"):
        assert stats.ks_2samp(paper[name], lattice[name]).pvalue < 1e-6, name


def test_unreachable_density_is_refused_naming_the_area_fraction_and_the_limit():
    n = 2000  # in 0.25 m: area fraction 0.628
    with pytest.raises(ValueError, match=r"area fraction 0\.628.*allowed ≤ 0\.5") as err:
        gf.direct_initial_state(n=n, seed=1)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="Lx, Ly > 0.005 m"):
        gf.direct_initial_state(n=1, size=(0.004, 0.25), relax_collisions=0)


def test_placement_that_runs_out_of_attempts_says_how_far_it_got(monkeypatch):
    monkeypatch.setattr(direct_start, "PLACEMENT_ATTEMPTS", 1)
    with pytest.raises(ValueError,
                       match=r"area fraction 0\.3142 was not reached by random placement: \d+ of 1000 spheres"):
        gf.direct_initial_state(n=1000, seed=1, relax_collisions=0)


def test_box_at_density_keeps_the_paper_density():
    assert gf.box_at_density(500) == pytest.approx(BOX, rel=1e-14)
    lx, ly = gf.box_at_density(10**6)
    assert lx == ly == pytest.approx(0.25 * math.sqrt(2000), rel=1e-14)
    assert 10**6 * math.pi * (D / 2) ** 2 / (lx * ly) == pytest.approx(direct_start.PAPER_AREA_FRACTION, rel=1e-14)


def test_config_kind_direct():
    data = {"seed": 5, "particles": {"n": 200, "initial": {"kind": "direct", "rms_speed": 0.3, "relax_collisions": 0}},
            "boundary": {"type": "walls", "size": [0.2, 0.2], "alpha": 0.9, "beta": -0.85}, "run": {"until_rest": True}}
    cfg = load_config(data)
    state = build_state(cfg)
    expected = gf.direct_initial_state(n=200, seed=5, size=(0.2, 0.2), rms_speed=0.3, relax_collisions=0,
                                       mass=cfg.particles.particle_mass)
    np.testing.assert_array_equal(state.table, expected.table)
    # relax_collisions is part of a direct start's identity, and of no other kind's
    other = {**data, "particles": {"n": 200, "initial": {"kind": "direct", "rms_speed": 0.3, "relax_collisions": 2}}}
    assert config_digest(load_config(data)) != config_digest(load_config(other))
    paper = {**data, "particles": {"n": 200, "initial": {"kind": "paper", "relax_collisions": 2}}}
    assert config_digest(load_config(paper)) == config_digest(load_config({**paper, "particles": {"n": 200}}))


def test_relaxation_without_collisions_is_refused():
    with pytest.raises(ValueError, match=r"relax_collisions = 5\.0 can never be reached: every sphere is at rest"):
        gf.direct_initial_state(n=10, rms_speed=0.0)
    with pytest.raises(ValueError, match="one sphere in a periodic box"):
        gf.direct_initial_state(n=1, periodic=True)
    with pytest.raises(ValueError, match="at least 3 contact distances"):
        gf.direct_initial_state(n=1, size=(0.012, 0.25), periodic=True, relax_collisions=0)
    assert gf.direct_initial_state(n=10, rms_speed=0.0, relax_collisions=0).kinetic_energy() == 0.0
