"""The start calibration (granframe.initial.calibrate_speed and [particles.initial] calibration): the paper
measures its start by the longest arrow of a coarse-grained velocity field (Fig. 6: 0.99 m/s at t = 0).
Cost: ~10 s (a few thermalised starts of 100–500 spheres)."""

import numpy as np
import pytest

import granframe as gf
from granframe.analysis import velocity_field
from granframe.initial import calibrate_speed, expected_field_max
from granframe.workflow import build_state

BOX = (0.25, 0.25)


@pytest.fixture(scope="module")
def start():
    return gf.paper_initial_state(n=500, seed=3, collisions_per_particle=50)


def _field_max(positions, velocities, cells=10):
    f = velocity_field(positions, velocities, BOX, cells)
    return float(np.nanmax(np.hypot(f["vx"], f["vy"])))


def test_field_calibration_sets_the_average_longest_arrow(start):
    out = calibrate_speed(start, BOX, "field_max", 0.99)
    assert expected_field_max(out.positions, out.velocities, BOX) == pytest.approx(0.99, rel=1e-12)
    # the average over reassignments is the mean of independent draws, computed here without the helper
    rng = np.random.default_rng(11)
    draws = [_field_max(out.positions, out.velocities[rng.permutation(out.n)]) for _ in range(400)]
    assert np.mean(draws) == pytest.approx(0.99, rel=0.05)
    np.testing.assert_array_equal(out.positions, start.positions)
    assert np.abs(out.slip_velocities()).max() < 1e-12  # still rolling
    ratio = out.velocities / start.velocities
    assert np.allclose(ratio[np.isfinite(ratio)], ratio[np.isfinite(ratio)].flat[0])  # one factor for all


def test_sphere_calibration_sets_the_largest_speed(start):
    out = calibrate_speed(start, BOX, "sphere_max", 0.99)
    assert np.hypot(*out.velocities.T).max() == pytest.approx(0.99, rel=1e-12)
    assert calibrate_speed(start, BOX, "rms_speed").table.tolist() == start.table.tolist()


def test_bad_calibration_input_is_refused(start):
    with pytest.raises(ValueError, match="calibration = 'fastest' is not allowed"):
        calibrate_speed(start, BOX, "fastest", 1.0)
    with pytest.raises(ValueError, match="max_speed = None is out of range"):
        calibrate_speed(start, BOX, "field_max")
    resting = gf.State(start.positions, radius=start.radius)
    with pytest.raises(ValueError, match="no motion"):
        calibrate_speed(resting, BOX, "sphere_max", 1.0)


def _config(**initial):
    return {"seed": 2, "particles": {"n": 100, "initial": {"kind": "paper", "collisions_per_particle": 20,
                                                            **initial}},
            "boundary": {"type": "walls", "size": list(BOX), "alpha": 0.9, "beta": -0.85},
            "run": {"until_rest": True}}


def test_config_field_builds_the_calibrated_start():
    cfg = gf.load_config(_config(calibration="field_max", max_speed=0.5, field_cells=5))
    state = build_state(cfg)
    assert expected_field_max(state.positions, state.velocities, BOX, 5) == pytest.approx(0.5, rel=1e-12)
    plain = build_state(gf.load_config(_config()))
    np.testing.assert_allclose(state.positions, plain.positions)  # same thermalised start, rescaled


def test_config_calibration_without_speed_is_a_one_line_error():
    with pytest.raises(gf.ConfigError, match=r"particles\.initial\.max_speed is missing"):
        gf.load_config(_config(calibration="sphere_max"))
    with pytest.raises(gf.ConfigError, match=r"particles\.initial\.calibration"):
        gf.load_config(_config(calibration="loudest", max_speed=1.0))
