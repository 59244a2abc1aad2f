"""granframe.paper: the criteria of C8 (P(v)) and C13 (accumulation at the walls) on samples of known law.

C13 is decided against spheres spread uniformly over the box, whose distance to the nearest wall has the
closed-form mean L/6 and variance L²/72; C8 pools the speeds of every seed's N = 500 run, each in units of its
own rms speed, so that runs of different temperatures do not make a departure from Maxwell–Boltzmann."""

import re

import numpy as np
import pytest
from scipy import integrate

from granframe import analysis as an
from granframe.paper import claims as C
from granframe.paper import measures as M
from granframe.paper import runs

L = 0.25  # m, the paper's box


def _final_d(rng, n, near_walls=0.0):
    """6 d_average/L of n centres uniform over the box, a fraction ``near_walls`` of them moved to within 5 mm of
    the nearest wall."""
    p = rng.uniform(0.0, L, (n, 2))
    k = int(near_walls * n)
    side = rng.integers(0, 4, k)
    depth = rng.uniform(0.0, 0.005, k)
    p[:k, 0] = np.where(side == 0, depth, np.where(side == 1, L - depth, p[:k, 0]))
    p[:k, 1] = np.where(side == 2, depth, np.where(side == 3, L - depth, p[:k, 1]))
    return an.wall_distance_stats(p, (L, L), 0.005)[0]


def test_standard_error_of_a_uniform_spread_is_the_closed_form():
    rng = np.random.default_rng(5)
    for n in (50, 500):
        d = np.array([_final_d(rng, n) for _ in range(4000)])
        assert d.mean() == pytest.approx(1.0, abs=4 * np.sqrt(0.5 / n / 4000))
        assert d.std() == pytest.approx(M.accumulation_error(0.0, 1, n), rel=0.05)
    assert M.accumulation_error(0.2, 5, 100) == pytest.approx(0.1)  # the seeds' own, above the uniform floor
    assert M.accumulation_error(0.0, 5, 100) == pytest.approx(np.sqrt(0.5 / 500))


@pytest.mark.parametrize("seeds", [2, 5])
def test_accumulation_is_rarely_found_in_a_uniform_spread_and_always_at_the_walls(seeds):
    rng = np.random.default_rng(seeds)
    n = 200

    def found(near):
        d = np.array([_final_d(rng, n, near) for _ in range(seeds)])
        return M.accumulated(d.mean(), d.std(), seeds, n)

    assert np.mean([found(0.0) for _ in range(400)]) < 0.08  # a two-standard-error criterion, one-sided
    assert all(found(0.3) for _ in range(100))  # 6d/L about 0.72


def _snapshot(rng, speeds):
    angle = rng.uniform(0.0, 2 * np.pi, speeds.size)
    v = np.column_stack((speeds * np.cos(angle), speeds * np.sin(angle)))
    return {"velocities": v, "mass": np.ones(speeds.size), "phase": np.ones(speeds.size, dtype=np.int8)}


def _speed_runs(rng, mid_law, early_exponential=0.0):
    """N = 500 runs of seeds 1–20 (6–20 as extra seeds), each of its own temperature: Maxwell–Boltzmann speeds at
    0 s, and at 0.06 s but for a fraction ``early_exponential`` of them ∝ v e^(−v/θ), ``mid_law`` at 0.3 s,
    speeds ∝ v e^(−v/θ) from 1.18 s on."""
    out = []
    for seed in range(1, 21):
        s = 0.05 * (1 + seed / 10)
        k = int(early_exponential * 500)
        early = np.concatenate((rng.rayleigh(s, 500 - k), rng.gamma(2.0, s, k)))
        laws = {0.0: rng.rayleigh(s, 500), 0.06: early, 0.3: mid_law(s),
                1.18: rng.gamma(2.0, s, 500), 2.269: rng.gamma(2.0, s / 2, 500)}
        name, tag = ("walls_friction", 500) if seed <= 5 else (runs.REST_RUNS, runs.MAIN_POINT)
        out.append({"name": name, "tag": tag, "seed": seed, "reason": "all_rest",
                    "snapshots": {ts: _snapshot(rng, v) for ts, v in laws.items()}})
    return out


def test_speed_claim_on_runs_of_known_laws():
    rng = np.random.default_rng(3)
    claim = next(c for c in C.CLAIMS if c.id == "C8")
    departs = _speed_runs(rng, lambda s: rng.gamma(2.0, s, 500))
    m = claim.measure(M.Context(runs.FULL, departs, [], []), claim)
    assert m.holds and "; 20 runs (10000 at 0.06 s, 10000 at 0.3 s, 10000 at 2.269 s speeds)" in m.text
    assert "best AIC exponential" in m.text
    still_mb = _speed_runs(rng, lambda s: rng.rayleigh(s, 500))
    assert not claim.measure(M.Context(runs.FULL, still_mb, [], []), claim).holds
    # the main seeds alone: a fifth of the speeds
    assert "; 5 runs (2500 at 0.06 s" in claim.measure(M.Context(runs.FULL, departs[:5], [], []), claim).text
    # at 0.06 s as one run of 500 shows it: 5 % of the speeds off the law is seen only when 20 runs are pooled
    # (median of the runs' p about 0.35, pooled p about 1e-5), 15 % in one run too (median p about 0.01)
    slight = claim.measure(M.Context(runs.FULL, _speed_runs(rng, lambda s: rng.gamma(2.0, s, 500), 0.05), [], []),
                           claim)
    assert slight.holds and re.search(r"pooled shape [0-9.]+e-0[5-9]\)", slight.text)
    clear = _speed_runs(rng, lambda s: rng.gamma(2.0, s, 500), 0.15)
    assert not claim.measure(M.Context(runs.FULL, clear, [], []), claim).holds


def test_flow_onset_pools_the_extra_seeds_of_the_main_system():
    """C17 per seed over the main and the extra seeds at walls N = 500; other runs are not read."""
    t = np.linspace(0.0, 2.0, 201)

    def run(name, tag, seed, onset):
        d = np.where(t < onset, 1.0, 0.9)  # 6d/L drops 10 % at the onset
        return {"name": name, "tag": tag, "seed": seed, "reason": "all_rest", "times": t, "series": {"d_all": d}}

    results = [run("walls_friction", 500, s, 0.3) for s in range(1, 6)]
    results += [run(runs.REST_RUNS, runs.MAIN_POINT, s, 0.5) for s in range(6, 21)]
    results += [run(runs.REST_RUNS, ("walls_friction", 1600), s, 1.5) for s in range(6, 21)]
    results += [run("walls_friction", 1600, s, 1.5) for s in range(1, 6)]
    claim = next(c for c in C.CLAIMS if c.id == "C17")
    m = claim.measure(M.Context(runs.FULL, results, [], []), claim)
    onsets = np.array([0.3] * 5 + [0.5] * 15)
    assert m.value == pytest.approx(onsets.mean(), abs=0.011) and m.spread == pytest.approx(onsets.std(), abs=0.011)
    assert "20 seeds" in m.text


def _coincidence_runs(rate, n_slip_peak):
    """Five seeds of the main system (walls, N = 500) whose energy per unit mass falls at the given rate
    −d⟨e⟩/dt = rate(t) (m²/s³) and whose n_slip peaks (485 of 500) at ``n_slip_peak`` (s), n_roll = N − n_slip."""
    t = np.concatenate(([0.0], np.logspace(-4, 0.3, 400)))
    fine = np.linspace(1e-9, t[-1], 200_001)
    e = 1.0 - np.interp(t, fine, integrate.cumulative_trapezoid(rate(fine), fine, initial=0.0))
    slip = 485.0 * np.exp(-(np.log(np.maximum(t, 1e-12) / n_slip_peak) / 1.5) ** 2)
    return [{"name": "walls_friction", "tag": 500, "seed": s, "reason": "all_rest", "time": t[-1], "n": 500,
             "mass": 1.0, "times": t, "series": {"E_tot": 500.0 * e, "n_slip": slip, "n_roll": 500.0 - slip}}
            for s in range(1, 6)]


def test_coincidence_of_the_dissipation_and_slip_peaks_is_judged_on_the_top_of_the_rate():
    """C3: the n_slip peak must lie where −dE/dt is within 20 % of its maximum. Where the highest sample of
    the rate's top falls does not decide it: below, that sample lies inside the slip window (about
    0.015–0.17 s) at 0.02 s, but the rate at the n_slip peak (0.05 s) is only a third of its top."""
    claim = next(c for c in C.CLAIMS if c.id == "C3")

    def measure(rate, peak):
        return claim.measure(M.Context(runs.FULL, _coincidence_runs(rate, peak), [], []), claim)

    together = measure(lambda t: 10.0 * np.exp(-(np.log(t / 0.05) / 0.5) ** 2), 0.05)
    assert together.holds and together.value == pytest.approx(1.0, rel=0.3)
    early = measure(lambda t: 10.0 / (1.0 + (t / 0.04) ** 4) * (1.0 + 0.1 * np.exp(-(np.log(t / 0.02) / 0.3) ** 2)),
                    0.05)
    t_max = float(re.search(r"−d⟨e⟩/dt at t = ([0-9.e-]+) s", early.text).group(1))
    window = [float(x) for x in re.search(r"window n_slip > n_roll \[([0-9.e-]+), ([0-9.e-]+)\]", early.text).groups()]
    assert window[0] <= t_max <= window[1]  # the highest sample inside the slip window ...
    at_peak = float(re.search(r"at the n_slip peak ([0-9.]+) of it", early.text).group(1))
    assert at_peak < 0.5 and not early.holds  # ... yet the slip peak is far below the rate's top
