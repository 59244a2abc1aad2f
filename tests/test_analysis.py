"""granframe.analysis against hand-computed cases, uniform-placement closed forms and synthetic samples."""

import math

import numpy as np
import pytest

import granframe as gf
from granframe import analysis as an
from granframe.core.layout import REST, ROLL, SLIP


# ----------------------------------------------------------------------------- spatial


def test_wall_distances_by_hand():
    pos = [[0.1, 0.5], [0.5, 1.9], [0.9, 1.0], [0.3, 0.2]]
    np.testing.assert_allclose(an.wall_distances(pos, (1.0, 2.0)), [0.1, 0.1, 0.1, 0.2])


def test_uniform_wall_distance_closed_forms():
    assert an.uniform_wall_distance((0.25, 0.25)) == pytest.approx(0.25 / 6)
    rng = np.random.default_rng(0)
    for size in ((1.0, 1.0), (1.0, 3.0), (2.0, 0.5)):
        p = rng.uniform(0, 1, (400_000, 2)) * size
        d = an.wall_distances(p, size)
        assert d.mean() == pytest.approx(an.uniform_wall_distance(size), rel=3e-3)
    # square: variance L²/72, i.e. 6 d_average/L → 1 and fluctuation / D² → (L/D)²/72
    p = rng.uniform(0, 0.25, (400_000, 2))
    ratio, var, count = an.wall_distance_stats(p, (0.25, 0.25), 0.005)
    assert ratio == pytest.approx(1.0, rel=3e-3)
    assert var == pytest.approx((0.25 / 0.005) ** 2 / 72, rel=1e-2)
    assert count == p.shape[0]


def test_wall_distance_stats_mask_and_empty_group():
    pos = np.array([[0.01, 0.1], [0.02, 0.1], [0.1, 0.1]])
    ratio, var, count = an.wall_distance_stats(pos, (0.2, 0.2), 0.01, mask=[True, True, False])
    assert count == 2
    assert ratio == pytest.approx(0.015 / (0.2 / 6))
    assert var == pytest.approx((0.005**2) / 0.01**2)
    r, v, c = an.wall_distance_stats(pos, (0.2, 0.2), 0.01, mask=[False, False, False])
    assert c == 0 and math.isnan(r) and math.isnan(v)


def test_dispersion_index_by_hand():
    # one sphere per cell: no variance
    xs = (np.arange(4) + 0.5) / 4
    lattice = np.array([[x, y] for x in xs for y in xs])
    assert an.dispersion_index(lattice, (1.0, 1.0), 4) == pytest.approx(0.0)
    # all N in one of c² cells: mean N/c², variance N²/c² (1 − 1/c²), ratio N (1 − 1/c²)
    packed = np.full((32, 2), 0.1)
    assert an.dispersion_index(packed, (1.0, 1.0), 4) == pytest.approx(32 * (1 - 1 / 16))
    # independent uniform placement: ≈ 1
    p = np.random.default_rng(1).uniform(0, 1, (20_000, 2))
    assert an.dispersion_index(p, (1.0, 1.0), 10) == pytest.approx(1.0, abs=0.15)
    with pytest.raises(ValueError, match="cells"):
        an.dispersion_index(p, (1.0, 1.0), 0)


# ----------------------------------------------------------------------------- phases, temperature


def test_phase_counts():
    c = an.phase_counts(np.array([SLIP, ROLL, ROLL, REST, SLIP, ROLL], dtype=np.int8))
    assert c == {"slip": 2, "roll": 3, "move": 5, "rest": 1}


def test_granular_temperature_by_hand():
    v = np.array([[1.0, 0.0], [-1.0, 0.0], [3.0, 4.0], [3.0, 4.0]])
    # all: mean (1.5, 2); deviations² = 2.5²+2² = 10.25, 0.5²+2²... computed explicitly
    dev = v - v.mean(axis=0)
    assert an.granular_temperature(v) == pytest.approx(np.mean(np.sum(dev**2, axis=1)))
    assert an.granular_temperature(v, [True, True, False, False]) == pytest.approx(1.0)
    assert an.granular_temperature(v, [False, False, True, True]) == pytest.approx(0.0)
    assert math.isnan(an.granular_temperature(v, [False] * 4))


def test_temperature_near_and_away_from_walls():
    pos = np.array([[0.01, 0.5], [0.99, 0.5], [0.5, 0.5], [0.5, 0.4]])
    vel = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 2.0], [0.0, -2.0]])
    t = an.temperature_by_wall_distance(pos, vel, (1.0, 1.0), d_thres=0.015)
    assert t["n_near"] == 2
    assert t["near"] == pytest.approx(1.0)
    assert t["away"] == pytest.approx(4.0)
    assert t["all"] == pytest.approx(2.5)
    # the threshold is inclusive: a centre exactly d_thres from a wall counts as near
    pos = np.array([[0.25, 0.5], [0.75, 0.5], [0.5, 0.5], [0.5, 0.375]])
    assert an.temperature_by_wall_distance(pos, vel, (1.0, 1.0), d_thres=0.25)["n_near"] == 2


# ----------------------------------------------------------------------------- energy


def test_energy_components_of_rolling_spheres():
    s = gf.State([[0.1, 0.1], [0.2, 0.2]], [[0.3, 0.4], [0.0, -1.0]])
    s.set_rolling()
    e = an.energy_components(s)
    m = s.mass[0]
    assert e["translational"] == pytest.approx(0.5 * m * (0.25 + 1.0))
    assert e["rotational"] == pytest.approx(0.4 * e["translational"])  # ½ q m a²ω² = q × ½ m v² when rolling
    assert e["total"] == pytest.approx(1.4 * e["translational"])


def test_normalized_and_dissipation_rate():
    np.testing.assert_allclose(an.normalized([4.0, 2.0, 1.0]), [1.0, 0.5, 0.25])
    with pytest.raises(ValueError):
        an.normalized([0.0, 1.0])
    t = np.array([0.0, 0.5, 1.5, 4.0])
    mid, rate = an.dissipation_rate(t, 10.0 - 3.0 * t)
    np.testing.assert_allclose(mid, [0.25, 1.0, 2.75])
    np.testing.assert_allclose(rate, 3.0)
    mid, rate = an.dissipation_rate(t, np.exp(-t))  # interval mean of −dE/dt of e^{−t}
    np.testing.assert_allclose(rate, (np.exp(-t[:-1]) - np.exp(-t[1:])) / np.diff(t))
    with pytest.raises(ValueError, match="increase"):
        an.dissipation_rate([0.0, 0.0], [1.0, 1.0])


# ----------------------------------------------------------------------------- speeds


def test_fluctuation_speeds_remove_the_mass_weighted_centre_of_mass_velocity():
    v = np.array([[1.0, 0.0], [0.0, 0.0]])
    s = an.fluctuation_speeds(v, mass=[3.0, 1.0])  # v_cm = (0.75, 0)
    np.testing.assert_allclose(s, [0.25, 0.75])
    np.testing.assert_allclose(an.fluctuation_speeds(v, mass=[3.0, 1.0], mask=[False, True]), [0.75])


def test_speed_histogram_is_normalised():
    h = an.speed_histogram(np.random.default_rng(2).rayleigh(0.3, 5000), bins=25)
    assert np.sum(h["p"] * h["width"]) == pytest.approx(1.0)
    assert h["count"].sum() == 5000


def test_fits_recover_the_parameters_of_synthetic_samples():
    rng = np.random.default_rng(3)
    mb = rng.rayleigh(0.25, 20_000)  # 2-D Maxwell–Boltzmann speeds, σ = 0.25 m/s
    fit = an.fit_speed_distribution(mb, "maxwell_boltzmann", bins=30)
    assert fit.params["sigma"] == pytest.approx(0.25, rel=0.02)
    assert fit.chi2_red < 2.0 and fit.p_value > 1e-3 and fit.r2 > 0.98
    assert an.maxwell_boltzmann_test(mb)[1] > 0.01
    expo = rng.gamma(2.0, 1 / 8.0, 20_000)  # density ∝ v e^{−8 v}: A0 v exp(−A3 v) with A3 = 8, A0 = 64
    fit = an.fit_speed_distribution(expo, "exponential", bins=30)
    assert fit.params["A3"] == pytest.approx(8.0, rel=0.03)
    assert fit.params["A0"] == pytest.approx(64.0, rel=0.05)
    assert an.maxwell_boltzmann_test(expo)[1] < 1e-6  # and the MB test rejects it
    # the exponential sample is described better by its own form than by MB (AIC)
    assert fit.aic < an.fit_speed_distribution(expo, "maxwell_boltzmann", bins=30).aic
    power = rng.beta(2.5, 1.0, 20_000)  # density 2.5 v^1.5 on [0, 1]
    fit = an.fit_speed_distribution(power, "power_law", bins=30)
    assert fit.params["alpha"] == pytest.approx(1.5, abs=0.08)
    assert fit.params["A0"] == pytest.approx(2.5, rel=0.06)
    shifted = np.abs(rng.normal(0.5, 0.05, 20_000))  # ≈ v exp(−A0 (v − A1)²) with A1 slightly below 0.5
    fit = an.fit_speed_distribution(shifted, "shifted_gaussian", bins=30)
    assert fit.params["A1"] == pytest.approx(0.5, rel=0.03)
    assert fit.r2 > 0.98


def test_maxwell_boltzmann_shape_test_pools_samples_of_different_temperatures():
    """Rayleigh samples of three temperatures: pooled as they are they make a mixture that the plain test
    rejects; in units of their own rms speeds they pool into one Rayleigh law. Speeds ∝ v e^(−v/θ) are rejected
    either way; samples of fewer than 5 speeds are left out."""
    rng = np.random.default_rng(11)
    mb = [rng.rayleigh(s, 3000) for s in (0.1, 0.2, 0.4)]
    assert an.maxwell_boltzmann_test(np.concatenate(mb))[1] < 1e-6
    d, p, count = an.maxwell_boltzmann_shape_test(mb + [np.ones(4)])
    assert p > 0.01 and count == 9000 and d < 0.02
    expo = [rng.gamma(2.0, s, 3000) for s in (0.1, 0.2, 0.4)]
    assert an.maxwell_boltzmann_shape_test(expo)[1] < 1e-6
    with pytest.raises(ValueError, match="at least one sample"):
        an.maxwell_boltzmann_shape_test([np.ones(3), np.zeros(10)])


def test_power_law_fitted_to_the_tail():
    """Density ∝ v below 1 m/s and ∝ v^−3 above: the tail fit finds α = −3."""
    rng = np.random.default_rng(4)
    u = rng.uniform(size=40_000)
    v = np.where(rng.uniform(size=u.size) < 0.5, np.sqrt(u), u ** -0.5)
    v = v[v < 4.0]
    fit = an.fit_speed_distribution(v, "power_law", bins=40, tail=True)
    assert fit.params["alpha"] == pytest.approx(-3.0, abs=0.15)
    assert fit.dof < 40 - 2  # only the bins from the maximum on


def test_fit_input_errors():
    with pytest.raises(ValueError, match="model"):
        an.fit_speed_distribution(np.ones(10), "lognormal")
    with pytest.raises(ValueError, match="5 non-zero"):
        an.fit_speed_distribution(np.zeros(10), "exponential")


# ----------------------------------------------------------------------------- fields


def test_velocity_field_averages_per_cell():
    pos = np.array([[0.1, 0.1], [0.2, 0.2], [0.9, 0.9]])
    vel = np.array([[1.0, 0.0], [0.0, 1.0], [-2.0, 2.0]])
    f = an.velocity_field(pos, vel, (1.0, 1.0), 2)
    np.testing.assert_allclose(f["x"], [0.25, 0.75])
    assert f["count"][0, 0] == 2 and f["count"][1, 1] == 1
    assert (f["vx"][0, 0], f["vy"][0, 0]) == (0.5, 0.5)
    assert (f["vx"][1, 1], f["vy"][1, 1]) == (-2.0, 2.0)
    assert np.isnan(f["vx"][0, 1]) and np.isnan(f["vy"][1, 0])


# ----------------------------------------------------------------------------- time series


def test_sampling_times():
    t = an.sampling_times(5.0, n_log=20, n_lin=11, t_min=1e-3)
    assert t[0] == 0.0 and t[-1] == 5.0 and np.all(np.diff(t) > 0)
    assert 1e-3 in t and 2.5 in t
    with pytest.raises(ValueError):
        an.sampling_times(1e-4, t_min=1e-3)


def test_seed_statistics_ignores_nan():
    st = an.seed_statistics([[1.0, 2.0, np.nan], [3.0, np.nan, np.nan]])
    np.testing.assert_allclose(st["mean"][:2], [2.0, 2.0])
    np.testing.assert_allclose(st["std"][:2], [1.0, 0.0])
    np.testing.assert_array_equal(st["n"], [2, 1, 0])
    assert np.isnan(st["mean"][2])


def test_recorder_on_a_frictionless_elastic_run():
    """Elastic spheres without substrate: energies stay at their start values, every sphere moves, and
    each recorded observable equals the function applied to the exact state at that time."""
    state = gf.paper_initial_state(n=30, seed=5, collisions_per_particle=5)
    sim = gf.Simulation(state, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Walls((0.25, 0.25)))
    rec = an.Recorder((0.25, 0.25), 0.005, snapshot_times=[0.02])
    times = np.array([0.0, 0.01, 0.02, 0.05])
    sim.add_observer(rec, times=times)
    sim.run(until=0.05)
    s = rec.series()
    np.testing.assert_array_equal(s["t"], times)
    np.testing.assert_allclose(s["E_tot"], s["E_tot"][0], rtol=1e-12)
    assert np.all(s["n_move"] == 30)
    final = sim.state
    d, var, _ = an.wall_distance_stats(final.positions, (0.25, 0.25), 0.005)
    assert s["d_all"][-1] == pytest.approx(d) and s["var_all"][-1] == pytest.approx(var)
    t = an.temperature_by_wall_distance(final.positions, final.velocities, (0.25, 0.25), 0.015)
    assert (s["T_all"][-1], s["T_near"][-1], s["n_near"][-1]) == pytest.approx((t["all"], t["near"], t["n_near"]))
    assert s["v_max"][-1] == pytest.approx(np.linalg.norm(final.velocities, axis=1).max())
    assert rec.snapshots[0.02]["t"] == 0.02
    rec.pad([0.05, 0.1, 0.2], final)
    assert rec.series()["t"].tolist() == [0.0, 0.01, 0.02, 0.05, 0.1, 0.2]
