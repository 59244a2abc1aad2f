"""granframe.paper: the extra seeds of the times to rest (claims C10a–c). They add runs of their own name at
the three points of those claims only, thermalised as the main runs; the C10 measures pool them with the
main runs' seeds, C8 and C17 those at walls N = 500, and nothing else reads them (the quick reproduction's
isolation test is in test_paper.py)."""

import attrs
import numpy as np
import pytest

from granframe.paper import claims as C
from granframe.paper import measures as M
from granframe.paper import runs
from granframe.paper.report import _rest_seeds_text


def _key(task):
    name, tag, cfg, measure, times, snaps = task
    return name, tag, cfg, measure, tuple(np.asarray(times).tolist()), snaps


@pytest.mark.parametrize("plan", [runs.FULL, runs.QUICK], ids=["full", "quick"])
def test_extra_seeds_add_only_rest_runs_at_the_three_points(plan):
    assert plan.rest_seeds and not set(plan.rest_seeds) & set(plan.seeds)
    tasks = runs._tasks(plan)
    main = runs._tasks(attrs.evolve(plan, rest_seeds=()))
    assert [_key(t) for t in tasks[: len(main)]] == [_key(t) for t in main]  # the main runs are untouched
    extra = tasks[len(main):]
    points = {("walls_friction", 500), ("walls_friction", plan.big), ("periodic_friction", plan.big)}
    assert set(runs.rest_points(plan)) == points
    assert len(extra) == len(plan.rest_seeds) * len(points)
    assert {t[0] for t in extra} == {runs.REST_RUNS} and runs.REST_RUNS not in {t[0] for t in main}
    assert {(t[2]["seed"], t[1]) for t in extra} == {(s, p) for s in plan.rest_seeds for p in points}
    seed0 = plan.seeds[0]
    for name, tag, cfg, measure, times, snaps in extra:
        # the config of the main run at that point, with another seed: same start, same calibration
        twin = next(t for t in main if t[0] == tag[0] and t[1] == tag[1] and t[2]["seed"] == seed0)
        if tag == runs.MAIN_POINT:  # run to rest, sampled as the main run, the speeds of P(v) kept (C8, C17)
            assert not measure and snaps == runs.SPEED_TIMES and np.array_equal(times, twin[4])
        else:  # run to rest, nothing recorded
            assert not measure and snaps == () and np.array_equal(times, np.asarray(twin[4])[:2])
        assert {**cfg, "seed": seed0} == twin[2]
        assert runs._initial_key(cfg) == runs._initial_key(twin[2])[:1] + (cfg["seed"],) + runs._initial_key(
            twin[2])[2:]


def test_rest_seeds_may_not_repeat_a_main_seed():
    with pytest.raises(ValueError, match="overlap"):
        runs.Plan(seeds=(1, 2), rest_seeds=(2, 3))


def _run(task, measure_events):
    name, tag, cfg, measure, times, snaps = task
    _, state, _ = runs._thermalise(cfg)
    return runs._run({"name": name, "tag": tag, "cfg": cfg, "state": runs.start_state(state, cfg),
                      "measure": measure, "measure_events": measure_events, "times": np.asarray(times),
                      "snapshots": snaps})


def test_an_extra_seed_rests_when_the_main_run_of_that_seed_does():
    """The run of an extra seed (two sampling times; at walls N = 500 sampled as the main runs) comes to rest at
    exactly the time of the main run with that seed (N = 500 stepped event by event), with the same speeds at
    the times of P(v) and the same 6d/L."""
    plan = runs.Plan(seeds=(1,), rest_seeds=(2,), sizes=(50,), periodic_sizes=(50,), big=200, speed_factors=(),
                     big_speed_factors=(), collisions_per_particle=50, t_sample=8.0, measure_events=2000)
    main = runs._tasks(attrs.evolve(plan, seeds=(2,), rest_seeds=()))
    for task in runs._tasks(plan):
        if task[0] == runs.REST_RUNS:
            twin = next(t for t in main if (t[0], t[1]) == task[1])
            extra, ref = _run(task, plan.measure_events), _run(twin, plan.measure_events)
            assert extra["reason"] == ref["reason"] == "all_rest"
            assert extra["time"] == ref["time"], task[1]
            for ts in task[5]:
                assert np.array_equal(extra["snapshots"][ts]["velocities"], ref["snapshots"][ts]["velocities"])
            if task[1] == runs.MAIN_POINT:
                assert task[5] and np.array_equal(extra["series"]["d_all"], ref["series"]["d_all"])
            else:
                assert not task[5]


# ----------------------------------------------------------------------------- the C10 measures on known times


def _fake(name, tag, seed, time, reason="all_rest"):
    return {"name": name, "tag": tag, "seed": seed, "time": time, "reason": reason}


@pytest.fixture
def fake():
    """Known times to rest at the three points (main seeds 1–5, extra seeds 6–20; one extra run at N = 500
    collapsed) and runs that must not be pooled (other sizes, the speed sweep, the force rolling law). The main
    seeds alone order the periodic and walled N = 1600 the other way round from all seeds."""
    plan = runs.FULL
    rng = np.random.default_rng(7)
    centre = {("walls_friction", 500): (8.0, 8.6), ("walls_friction", 1600): (3.0, 2.9),
              ("periodic_friction", 1600): (2.8, 3.6)}
    times, results = {}, []
    for (name, n), (a, b) in centre.items():
        main = a + 0.1 * rng.standard_normal(len(plan.seeds))
        extra = b + 0.1 * rng.standard_normal(len(plan.rest_seeds))
        results += [_fake(name, n, s, t) for s, t in zip(plan.seeds, main)]
        results += [_fake(runs.REST_RUNS, (name, n), s, t) for s, t in zip(plan.rest_seeds, extra)]
        times[name, n] = np.concatenate((main, extra))
    results[len(plan.seeds)]["reason"] = "collapse"  # walls N = 500, seed 6: left out
    results[len(plan.seeds)]["time"] = 0.5
    times["walls_friction", 500] = np.delete(times["walls_friction", 500], len(plan.seeds))
    results += [_fake("walls_friction", 200, s, 99.0) for s in plan.seeds]
    results += [_fake("periodic_friction", 1000, s, 99.0) for s in plan.seeds]
    results += [_fake("speed_sweep", (500, 0.5), s, 99.0) for s in plan.seeds]
    results += [_fake("rolling_law_force", 1600, s, 99.0) for s in plan.seeds]
    rng.shuffle(results)
    return M.Context(plan, results, [], []), times


def _claim(cid):
    return next(c for c in C.CLAIMS if c.id == cid)


@pytest.mark.parametrize("cid, n", [("C10a", 500), ("C10b", 1600)])
def test_walled_rest_times_pool_main_and_extra_seeds(fake, cid, n):
    ctx, times = fake
    claim = _claim(cid)
    m = claim.measure(ctx, claim)
    t, other = times["walls_friction", n], times["walls_friction", 2100 - n]
    assert m.value == pytest.approx(np.mean(t), rel=1e-12) and m.spread == pytest.approx(np.std(t), rel=1e-12)
    assert f"N = {n}: {np.mean(t):.3g} ± {np.std(t):.2g} s over {t.size} seeds" in m.text
    assert f"N = {2100 - n}: {np.mean(other):.3g} ± {np.std(other):.2g} s over {other.size} seeds" in m.text
    assert {500: 19, 1600: 20}[n] == t.size
    assert ("1 of 20 seeds ended in an inelastic collapse" in m.text) == (n == 500)
    assert m.holds == bool(np.mean(times["walls_friction", 1600]) < np.mean(times["walls_friction", 500]))


def test_periodic_rest_time_pools_both_sides_of_its_comparison(fake):
    ctx, times = fake
    claim = _claim("C10c")
    m = claim.measure(ctx, claim)
    per, walls = times["periodic_friction", 1600], times["walls_friction", 1600]
    assert per.size == walls.size == 20
    assert m.value == pytest.approx(np.mean(per), rel=1e-12) and m.spread == pytest.approx(np.std(per), rel=1e-12)
    assert f"with walls {np.mean(walls):.3g} ± {np.std(walls):.2g} s over 20 seeds" in m.text
    assert m.holds and np.mean(per[:5]) < np.mean(walls[:5])  # decided by all seeds, not by the main ones


def test_report_names_the_seeds_of_the_times_to_rest():
    text = _rest_seeds_text(runs.FULL)
    assert "over 20 seeds: seeds 1–5 and seeds 6–20" in text and "C10a–c" in text
    assert "over 3 seeds: seeds 1, 2 and seeds 3" in _rest_seeds_text(runs.QUICK)


@pytest.mark.parametrize("shift", [0.0, 0.05, 0.1, 0.2, 0.3, 0.4])
def test_sooner_is_welchs_t_beyond_two(shift):
    """"Comes to rest sooner" holds where Welch's t statistic of the two samples (scipy) exceeds 2, and
    the text gives the difference and its standard error."""
    from scipy import stats

    rng = np.random.default_rng(7)
    early = 3.0 + 0.2 * rng.standard_normal(20)
    late = 3.0 + shift + 0.25 * rng.standard_normal(15)
    t = stats.ttest_ind(late, early, equal_var=False).statistic
    sooner, text = M._sooner(early, late)
    assert sooner == (t > M.SOONER_STANDARD_ERRORS)
    diff = late.mean() - early.mean()
    assert f"difference {diff:.2g} s, standard error {diff / t:.2g} s" in text


def test_sooner_needs_two_seeds_on_each_side():
    assert M._sooner([1.0], [2.0, 2.1]) == (False, "too few seeds to compare")


def test_runs_table_names_the_point_of_each_extra_run():
    from granframe.paper.report import _tag_text

    assert _tag_text(runs.REST_RUNS, ("periodic_friction", 1600)) == "1600 (periodic)"
    assert _tag_text(runs.REST_RUNS, runs.MAIN_POINT) == "500 (walls)"
    assert _tag_text("speed_sweep", (500, 0.495)) == "500 (max_speed 0.495 m/s)"
    assert _tag_text("walls_friction", 200) == "200"
