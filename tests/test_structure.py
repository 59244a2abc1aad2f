"""granframe.analysis.structure (freud) against configurations whose answer is known by construction."""

import math

import numpy as np
import pytest

from granframe.analysis import structure as S

R = 0.0025  # m, the paper's spheres
D = 2 * R
BOX = (0.25, 0.25)


def _row(x0, y0, count, spacing):
    return [(x0 + k * spacing, y0) for k in range(count)]


def test_hand_built_clusters_walls():
    pos = (_row(0.02, 0.02, 4, D)                      # chain of 4 in contact
           + _row(0.10, 0.10, 3, 1.05 * D)              # 3 with 5 % gaps: bonded at delta = 0.1
           + _row(0.20, 0.20, 2, 1.2 * D)               # 20 % gap: two singletons at 0.1, a pair at 0.25
           + [(0.05, 0.20), (0.20, 0.05)])              # isolated
    sizes = S.cluster_sizes(pos, R, BOX, periodic=False, delta=0.1)
    assert sizes.tolist() == [4, 3, 1, 1, 1, 1]
    assert S.cluster_sizes(pos, R, BOX, periodic=False, delta=0.25).tolist() == [4, 3, 2, 1, 1]
    assert S.cluster_sizes(pos, R, BOX, periodic=False, delta=0.01).tolist() == [4] + [1] * 7
    labels = S.cluster_labels(pos, R, BOX, periodic=False)
    assert set(labels[:4]) == {0} and set(labels[4:7]) == {1}
    assert S.mean_cluster_size(pos, R, BOX, False) == pytest.approx((16 + 9 + 4) / 11)
    assert S.mean_cluster_size(pos, R, BOX, False, weighted=False) == pytest.approx(11 / 6)


def test_clusters_across_the_periodic_boundary_only_when_periodic():
    pos = [(0.001, 0.1), (0.25 - 0.004, 0.1), (0.1, 0.249), (0.1, 0.0015)]  # two pairs touching through edges
    assert S.cluster_sizes(pos, R, BOX, periodic=True).tolist() == [2, 2]
    assert S.cluster_sizes(pos, R, BOX, periodic=False).tolist() == [1, 1, 1, 1]


def test_mask_removes_spheres_from_clusters_and_bridges():
    pos = _row(0.05, 0.05, 5, D)
    keep = np.array([True, True, False, True, True])
    assert S.cluster_sizes(pos, R, BOX, False, mask=keep).tolist() == [2, 2]
    assert S.cluster_labels(pos, R, BOX, False, mask=keep)[2] == -1
    assert S.cluster_sizes(pos, R, BOX, False, mask=np.zeros(5, bool)).size == 0
    assert math.isnan(S.mean_cluster_size(pos, R, BOX, False, mask=np.zeros(5, bool)))


def test_polydisperse_contact_distance():
    pos = [(0.1, 0.1), (0.1 + 0.0042, 0.1), (0.2, 0.2), (0.2 + 0.0042, 0.2)]
    radii = [0.001, 0.003, 0.001, 0.001]  # 4.2 mm: within 1.1 × 4 mm for the first pair, not 1.1 × 2 mm
    assert S.cluster_sizes(pos, radii, BOX, False).tolist() == [2, 1, 1]


def _uniform(n, size, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(0, 1, (n, 2)) * np.asarray(size)


@pytest.mark.parametrize("periodic", [True, False])
def test_ideal_gas_has_g_of_r_one(periodic):
    size = (0.25, 0.15)  # not square: the wall normalisation depends on both sides
    r_max = 0.07 if periodic else 0.1
    n, seeds, bins = 1000, 6, 10
    g = np.array([S.radial_distribution(_uniform(n, size, s), size, periodic, r_max, bins)[1] for s in range(seeds)])
    r, _ = S.radial_distribution(_uniform(n, size, 0), size, periodic, r_max, bins)
    # pair counts at distances comparable to the box are correlated through density fluctuations; over
    # these 6 seeds the mean deviates from 1 by < 1.5 % in every bin, the band below is twice that
    g = g.mean(axis=0)
    assert np.all(np.abs(g - 1) < 0.03), g
    if not periodic:
        # the edge correction matters: pairs counted against the bulk expectation fall far below 1
        naive = g * S._pair_fraction_walls(r_max, *size) / (math.pi * r_max**2 / (size[0] * size[1]))
        assert naive.mean() < 0.8


def _hexagonal(a, cols, rows):
    """Triangular lattice filling a periodic (cols a) × (rows a √3/2) box (rows even)."""
    pts = [((i + 0.5 * (j % 2) + 0.25) * a, (j + 0.5) * a * math.sqrt(3) / 2) for j in range(rows) for i in range(cols)]
    return np.array(pts), (cols * a, rows * a * math.sqrt(3) / 2)


def test_hexagonal_lattice_peaks_and_coordination():
    a = 0.006
    pos, size = _hexagonal(a, 40, 46)
    r, g = S.radial_distribution(pos, size, True, 2.2 * a, bins=220)
    dr = r[1] - r[0]
    assert np.all(g[r < 0.95 * a] == 0)
    peaks = r[g > 0]
    for shell in (1.0, math.sqrt(3), 2.0):  # neighbour shells of the triangular lattice
        assert np.min(np.abs(peaks - shell * a)) < dr
    assert np.all(np.min(np.abs(peaks[:, None] - np.array([1.0, math.sqrt(3), 2.0]) * a), axis=1) < dr)
    rho = len(pos) / (size[0] * size[1])
    first = (r > 0.9 * a) & (r < 1.1 * a)
    assert rho * np.sum(g[first] * 2 * math.pi * r[first] * dr) == pytest.approx(6, rel=0.02)  # 6 neighbours


def test_local_area_fraction_close_packed_and_random():
    pos, size = _hexagonal(D, 40, 46)
    phi = S.local_area_fraction(pos, R, size, True, r_max=8 * R)
    assert phi.mean() == pytest.approx(math.pi / (2 * math.sqrt(3)), rel=0.01)
    rand = _uniform(600, BOX, 3)
    phi = S.local_area_fraction(rand, R, BOX, True, r_max=10 * R)
    assert phi.mean() == pytest.approx(600 * math.pi * R**2 / (BOX[0] * BOX[1]) + (R / (10 * R)) ** 2, rel=0.03)
    walls = S.local_area_fraction(rand, R, BOX, False, r_max=10 * R)
    near = np.min(np.minimum(rand, np.asarray(BOX) - rand), axis=1) < 11 * R
    assert np.all(np.isnan(walls[near])) and np.allclose(walls[~near], phi[~near], rtol=1e-5)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="r_max"):
        S.radial_distribution(_uniform(10, BOX, 0), BOX, True, 0.2)
    with pytest.raises(ValueError, match="delta"):
        S.cluster_sizes(_uniform(10, BOX, 0), R, BOX, True, delta=-1)
    with pytest.raises(ValueError, match="common radius"):
        S.local_area_fraction(_uniform(2, BOX, 0), [R, 2 * R], BOX, True, 4 * R)
