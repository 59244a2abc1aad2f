"""GSD export read back with gsd.hoomd (the HOOMD schema reader), against the run file and closed forms."""

import gsd.hoomd
import numpy as np
import pytest
from typer.testing import CliRunner

import granframe.config as C
import granframe.workflow as W
from granframe.cli import app
from granframe.io import h5md
from granframe.io.export import export
from granframe.io.gsd import APPLICATION


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("gsd")
    periodic = C.load_config({"particles": {"n": 12, "initial": {"kind": "lattice", "rms_speed": 0.3}},
                              "boundary": {"type": "periodic", "size": [0.04, 0.03]},
                              "run": {"until": 0.2}, "output": {"every": 0.05, "observables_every": 0.025}})
    walls = C.load_config({"seed": 3,
                           "particles": {"n": 10, "initial": {"kind": "paper", "collisions_per_particle": 5}},
                           "boundary": {"type": "walls", "size": [0.05, 0.05]},
                           "run": {"until": 0.3}, "output": {"every": 0.1}})
    # one sphere, no friction, periodic: it crosses the box three times along a straight line
    free = C.load_config({"seed": 1, "particles": {"n": 1, "initial": {"kind": "lattice", "rms_speed": 0.3}},
                          "collision": {"type": "constant", "alpha": 1.0, "beta": -1.0},  # the thermalisation's loop
                          "substrate": {"type": "none"}, "boundary": {"type": "periodic", "size": [0.02, 0.02]},
                          "run": {"until": 0.2}, "output": {"every": 0.01}})
    return {name: W.run(cfg, d / f"{name}.h5", quiet=True) for name, cfg in
            (("periodic", periodic), ("walls", walls), ("free", free))}


def test_round_trip_through_gsd_hoomd(runs, tmp_path):
    run = runs["periodic"]
    out = export(run, tmp_path / "p.gsd")
    data, obs = h5md.read_frames(run), h5md.read_observables(run)
    with gsd.hoomd.open(out) as traj:
        assert len(traj) == len(data["time"]) == 5
        assert traj.file.application == APPLICATION and traj.file.schema == "hoomd"
        for k, frame in enumerate(traj):
            lx, ly = data["box"][k][:2]
            assert frame.configuration.dimensions == 2
            # the box is single precision in the schema, exact in the log
            np.testing.assert_allclose(frame.configuration.box, [lx, ly, 0, 0, 0, 0], rtol=1e-7)
            np.testing.assert_array_equal(frame.log["granframe/box"], [lx, ly])
            assert frame.configuration.step == data["step"][k]
            p = frame.particles
            assert p.N == 12 and p.types == ["sphere"] and np.all(p.typeid == 0)
            assert p.position.dtype == np.float64  # SI metres kept at double precision
            assert np.all(np.abs(p.position[:, :2]) <= [lx / 2, ly / 2])
            np.testing.assert_allclose(p.position[:, :2] + [lx / 2, ly / 2], data["position"][k][:, :2],
                                       rtol=0, atol=1e-17)
            np.testing.assert_array_equal(p.position[:, 2], 0)
            np.testing.assert_array_equal(p.velocity, data["velocity"][k])
            np.testing.assert_array_equal(p.diameter, 2 * data["radius"])
            np.testing.assert_array_equal(p.mass, data["mass"])
            inertia = 0.4 * data["mass"] * data["radius"] ** 2  # solid sphere
            np.testing.assert_allclose(p.moment_inertia, np.repeat(inertia[:, None], 3, axis=1), rtol=1e-15)
            np.testing.assert_array_equal(p.angmom[:, 0], 0)
            np.testing.assert_allclose(p.angmom[:, 1:], 2 * inertia[:, None] * data["spin"][k], rtol=1e-15)
            log = frame.log
            np.testing.assert_array_equal(log["particles/phase"], data["phase"][k])
            assert log["granframe/periodic"].tolist() == [1, 1, 0]
            assert log["granframe/time"][0] == data["time"][k]
            # the frame's energy, computed from its own arrays, is the engine's ledger value at that time
            i = int(np.argmin(np.abs(obs["time"] - data["time"][k])))
            assert log["granframe/kinetic_energy"][0] == pytest.approx(obs["energy/kinetic"][i], rel=1e-12)
            for name in ("rest", "roll", "slip"):
                assert log[f"granframe/n_{name}"][0] == obs[f"phase/{name}"][i]
            for name in ("pair_collisions", "wall_collisions", "kinetic_friction", "rolling_friction", "other"):
                assert log[f"granframe/ledger/{name}"][0] == obs[f"energy/{name}"][i]
    series = gsd.hoomd.read_log(out, scalar_only=True)
    np.testing.assert_array_equal(series["log/granframe/time"], data["time"])


def test_images_unwrap_a_free_flight(runs, tmp_path):
    """A lone frictionless sphere moves at constant velocity: unwrapped x(t) = x(0) + v t exactly."""
    run = runs["free"]
    data = h5md.read_frames(run)
    with gsd.hoomd.open(export(run, tmp_path / "f.gsd")) as traj:
        box = np.array([0.02, 0.02])
        unwrapped = np.array([f.particles.position[0, :2] + f.particles.image[0, :2] * box for f in traj])
        exact = [f.log["granframe/images_exact"][0] for f in traj]
    v = data["velocity"][0][0, :2]
    expected = unwrapped[0] + np.outer(data["time"], v)
    np.testing.assert_allclose(unwrapped, expected, rtol=0, atol=1e-12)
    assert np.abs(unwrapped[-1] - unwrapped[0]).max() > 2 * box[0]  # it did cross the box more than twice
    assert all(exact)


def test_walled_box_flags_and_stride(runs, tmp_path):
    run = runs["walls"]
    data = h5md.read_frames(run)
    with gsd.hoomd.open(export(run, tmp_path / "w.gsd", stride=2)) as traj:
        assert len(traj) == len(range(0, len(data["time"]), 2))
        for frame in traj:
            assert frame.log["granframe/periodic"].tolist() == [0, 0, 0]
            assert np.all(frame.particles.image == 0)


def test_cli_export_gsd_and_bad_format(runs, tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["export", str(runs["walls"]), "--format", "gsd", "--out", str(tmp_path / "w.out")])
    assert res.exit_code == 0, res.output
    with gsd.hoomd.open(tmp_path / "w.out") as traj:
        assert len(traj) == len(h5md.read_frames(runs["walls"])["time"])
    res = runner.invoke(app, ["export", str(runs["walls"]), "--out", str(tmp_path / "w.dat")])
    assert res.exit_code == 1 and "give --format, one of xyz, gsd, h5md" in res.output
    res = runner.invoke(app, ["export", str(runs["walls"]), "--format", "pdb", "--out", str(tmp_path / "w.pdb")])
    assert res.exit_code == 1 and "format = 'pdb' is not allowed" in res.output
