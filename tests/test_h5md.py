"""H5MD output: layout (H5MD 1.1), units, MDAnalysis compatibility, observables that balance."""

import warnings

import h5py
import numpy as np
import pytest

import granframe.config as C
import granframe.workflow as W
from granframe.workflow.progress import total_events
from granframe.io import h5md

N = 30


@pytest.fixture(scope="module")
def walls_run(tmp_path_factory):
    cfg = C.load_config({
        "seed": 3,
        "particles": {"n": N, "initial": {"kind": "paper", "collisions_per_particle": 20}},
        "boundary": {"type": "walls", "size": [0.06, 0.06], "alpha": 0.9, "beta": -0.85},
        "run": {"until": 0.6},
        "output": {"every": 0.02, "checkpoint_every_events": 200},
    })
    out = W.run(cfg, tmp_path_factory.mktemp("h5md") / "walls.h5", quiet=True)
    return cfg, out


def test_h5md_layout_and_units(walls_run):
    cfg, out = walls_run
    with h5py.File(out, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert "name" in f["h5md/author"].attrs and f["h5md/creator"].attrs["name"] == "granframe"
        assert f["h5md/modules/units"].attrs["system"] == "SI"
        traj = f["particles/trajectory"]
        for name in ("position", "velocity", "spin", "phase"):
            for part in ("step", "time", "value"):
                assert part in traj[name], (name, part)
        assert traj["position/value"].shape == (31, N, 3)
        assert traj["position/value"].attrs["si_unit"] == "m" and "unit" not in traj["position/value"].attrs
        assert traj["velocity/value"].attrs["unit"] == "m s-1"
        assert traj["position/time"].attrs["unit"] == "s"
        np.testing.assert_array_equal(traj["position/value"][:, :, 2], 0.0)  # z padded
        box = traj["box"]
        assert box.attrs["dimension"] == 3
        assert [b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["none"] * 3
        np.testing.assert_array_equal(box["edges/value"][:, :2], np.tile([0.06, 0.06], (31, 1)))
        np.testing.assert_allclose(traj["position/time"][:], 0.02 * np.arange(31), rtol=0, atol=1e-15)
        assert f.attrs["status"] == "finished" and f.attrs["stop_reason"] == "until"
        assert f["parameters/collision"].attrs["type"] == "velocity_dependent"


def test_output_is_a_valid_input_and_reproduces_the_run(walls_run, tmp_path):
    cfg, out = walls_run
    again = W.config_of_run(out)
    assert again == cfg
    second = W.run(again, tmp_path / "again.h5", quiet=True)
    a, b = h5md.read_frames(out), h5md.read_frames(second)
    for name in ("time", "position", "velocity", "spin", "phase"):
        np.testing.assert_array_equal(a[name], b[name])


def test_observables_balance_and_agree_with_frames(walls_run):
    _, out = walls_run
    obs = h5md.read_observables(out)
    frames = h5md.read_frames(out)
    np.testing.assert_array_equal(obs["time"], frames["time"])
    e0 = obs["energy/kinetic"][0]
    removed = sum(obs[f"energy/{k}"] for k in ("pair_collisions", "wall_collisions", "kinetic_friction",
                                                 "rolling_friction", "other"))
    # energy conservation: kinetic + removed = initial, to round-off
    np.testing.assert_allclose(obs["energy/kinetic"] + removed, e0, rtol=1e-9)
    np.testing.assert_allclose(obs["energy/translational"] + obs["energy/rotational"], obs["energy/kinetic"],
                               rtol=1e-12)
    assert np.all(np.diff(obs["energy/kinetic"]) <= 1e-15 * e0)  # dissipative: never increases
    # kinetic energy recomputed from the stored frames: 1/2 m v^2 + 1/2 (2/5 m a^2) w^2
    m, a = frames["mass"], frames["radius"]
    v2 = (frames["velocity"] ** 2).sum(axis=2)
    w2 = (frames["spin"] ** 2).sum(axis=2)
    np.testing.assert_allclose((0.5 * m * v2 + 0.2 * m * a * a * w2).sum(axis=1), obs["energy/kinetic"], rtol=1e-12)
    counts = np.stack([obs[f"phase/{k}"] for k in ("rest", "roll", "slip")])
    np.testing.assert_array_equal(counts.sum(axis=0), N)
    for k in (0, 1, 2):
        np.testing.assert_array_equal(counts[k], (frames["phase"] == k).sum(axis=1))
    for name in ("pair", "wall"):
        assert np.all(np.diff(obs[f"events/{name}"]) >= 0) and obs[f"events/{name}"][-1] > 0


def test_mdanalysis_reads_the_trajectory(walls_run):
    mda = pytest.importorskip("MDAnalysis")
    _, out = walls_run
    frames = h5md.read_frames(out)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        u = mda.Universe.empty(N, trajectory=True)
        u.load_new(str(out), format="H5MD", convert_units=False)
        assert len(u.trajectory) == 31
        for k in (0, 17, 30):
            ts = u.trajectory[k]
            assert ts.time == pytest.approx(frames["time"][k], abs=1e-12)
            np.testing.assert_allclose(u.atoms.positions, frames["position"][k], rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(ts.velocities, frames["velocity"][k], rtol=1e-6, atol=1e-9)
            np.testing.assert_allclose(ts.dimensions[:3], [0.06, 0.06, 0.005], rtol=1e-6)
            assert len(ts.data["energy"]) == len(h5md.ENERGY_NAMES)
        # an open h5py file (e.g. a SWMR reader of a running or killed run) works with the reader itself
        from MDAnalysis.coordinates.H5MD import H5MDReader

        with h5md.open_run(out) as f:
            reader = H5MDReader(f, convert_units=False)
            assert reader.n_frames == 31
            np.testing.assert_allclose(reader[30].positions, frames["position"][30], rtol=1e-6, atol=1e-9)


def test_periodic_box_is_marked_periodic(tmp_path):
    cfg = C.load_config({
        "particles": {"n": 20, "initial": {"kind": "lattice", "rms_speed": 0.2}},
        "boundary": {"type": "periodic", "size": [0.05, 0.05]},
        "run": {"until": 0.1}, "output": {"every": 0.05, "what": ["position", "phase"]},
    })
    out = W.run(cfg, tmp_path / "p.h5", quiet=True)
    frames = h5md.read_frames(out)
    assert frames["boundary"] == ["periodic", "periodic", "none"]
    assert "velocity" not in frames and frames["position"].shape == (3, 20, 3)
    assert np.all((frames["position"][:, :, :2] >= 0) & (frames["position"][:, :, :2] < 0.05))


def test_existing_output_is_not_overwritten_silently(walls_run):
    cfg, out = walls_run
    with pytest.raises(FileExistsError, match="exists"):
        W.run(cfg, out, quiet=True)


def test_initial_state_from_a_run_file(walls_run, tmp_path):
    _, out = walls_run
    frames = h5md.read_frames(out)
    state = h5md.load_state(out, frame=5)
    np.testing.assert_array_equal(state.positions, frames["position"][5][:, :2])
    np.testing.assert_array_equal(state.velocities, frames["velocity"][5][:, :2])
    cfg = C.load_config({"particles": {"n": N, "initial": {"kind": "file", "path": str(out), "frame": 5}},
                         "boundary": {"type": "walls", "size": [0.06, 0.06]}, "run": {"until": 0.0}})
    np.testing.assert_array_equal(W.build_state(cfg).positions, state.positions)
    with pytest.raises(C.ConfigError, match="particles.n = 31 does not match the 30 spheres"):
        W.build_state(C.load_config({"particles": {"n": 31, "initial": {"kind": "file", "path": str(out)}},
                                     "run": {"until": 0.0}}))


def test_writers_time_and_event_triggers(tmp_path):

    cfg = C.load_config({"particles": {"n": 20, "initial": {"kind": "paper", "collisions_per_particle": 10}},
                         "boundary": {"type": "walls", "size": [0.05, 0.05]}, "run": {"until": 1.0}})
    sim = W.build_simulation(cfg)
    h5 = h5md.H5MDWriter.create(tmp_path / "w.h5", sim, ("position",), C.to_toml(cfg), C.to_dict(cfg))
    sim.add_observer(h5.write_observables, every=0.004)
    sim.add_observer(h5.write_frame, every=0.02)
    fired = []
    log = W.EventObserver(lambda s: fired.append(total_events(s)), every_events=50)
    with pytest.raises(ValueError, match="needs until= or until_rest=True"):
        W.drive(sim, max_events=300)
    reason = W.drive(sim, until=1.0, max_events=300, event_observers=[log])
    h5.close("finished", stop_reason=reason)
    assert reason == "max_events" and total_events(sim) == 300
    # one firing per 50 events passed, each at a chunk end at or after its multiple of 50
    assert len(fired) == len(set(f // 50 for f in fired)) and all(f >= 50 for f in fired)
    assert fired[-1] == 300
    obs = h5md.read_observables(tmp_path / "w.h5")
    k = np.arange(len(obs["time"]))
    np.testing.assert_array_equal(obs["time"], 0.0 + k * 0.004)  # exact sampling times
    assert obs["time"][-1] <= sim.time < obs["time"][-1] + 0.004
    assert len(h5md.read_frames(tmp_path / "w.h5")["time"]) == int(sim.time // 0.02) + 1
