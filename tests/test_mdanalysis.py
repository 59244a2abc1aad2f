"""MDAnalysis opens granframe runs: the nm export with no keyword, the SI run file with convert_units=False."""

import shutil

import MDAnalysis as mda
import numpy as np
import pytest
from MDAnalysis.lib.distances import self_distance_array

import granframe.config as C
import granframe.workflow as W
from granframe.io import h5md
from granframe.io.export import export


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cfg = C.load_config({"seed": 5, "particles": {"n": 16, "initial": {"kind": "paper", "collisions_per_particle": 5}},
                         "boundary": {"type": "periodic", "size": [0.05, 0.04]},
                         "run": {"until": 0.3}, "output": {"every": 0.1, "observables_every": 0.05}})
    return W.run(cfg, tmp_path_factory.mktemp("mda") / "run.h5", quiet=True)


def _min_image_distances(pos, box):
    """Pair distances under the minimum-image convention, condensed like scipy's pdist (m)."""
    d = pos[:, None, :] - pos[None, :, :]
    d -= box * np.rint(d / box)
    i, j = np.triu_indices(len(pos), 1)
    return np.linalg.norm(d, axis=-1)[i, j]


def test_export_opens_with_no_keyword_in_mdanalysis_units(run, tmp_path):
    data, obs = h5md.read_frames(run), h5md.read_observables(run)
    u = mda.Universe(str(export(run, tmp_path / "run.h5md")))
    assert u.atoms.n_atoms == 16 and u.trajectory.n_frames == len(data["time"]) == 4
    assert u.trajectory.units == {"time": "s", "length": "nm", "velocity": "m/s", "force": None}  # file units
    for k, ts in enumerate(u.trajectory):
        assert ts.time == pytest.approx(data["time"][k] * 1e12, rel=1e-12)  # s → ps
        np.testing.assert_allclose(ts.dimensions[:3], data["box"][k] * 1e10, rtol=1e-7)  # m → Å (float32)
        np.testing.assert_allclose(u.atoms.positions, data["position"][k] * 1e10, rtol=1e-6, atol=1e3)
        np.testing.assert_allclose(u.atoms.velocities, data["velocity"][k] * 1e-2, rtol=1e-6, atol=1e-9)  # Å/ps
        # MDAnalysis' own periodic distances agree with the minimum image in SI
        box = data["box"][k][:2]
        ours = _min_image_distances(data["position"][k][:, :2], box)
        theirs = self_distance_array(u.atoms.positions, box=ts.dimensions) * 1e-10
        np.testing.assert_allclose(theirs, ours, rtol=1e-6, atol=1e-9)
        i = int(np.argmin(np.abs(obs["time"] - data["time"][k])))
        assert ts.data["kinetic_energy"] == pytest.approx(obs["energy/kinetic"][i], rel=1e-12)
        assert ts.data["n_roll"] == obs["phase/roll"][i]
        assert ts.data["ledger/kinetic_friction"] == obs["energy/kinetic_friction"][i]


def test_run_file_opens_in_si_when_named_h5md(run, tmp_path):
    """The SI run file itself: MDAnalysis knows no length unit m, so it reads it with convert_units=False (values
    stay SI); MDAnalysis 2.11 hands that keyword to its minimal topology parser too, which then needs n_atoms."""
    data = h5md.read_frames(run)
    path = tmp_path / "run.h5md"
    shutil.copy(run, path)
    with pytest.raises(ValueError, match="convert_units"):
        mda.Universe(str(path))
    u = mda.Universe(str(path), n_atoms=16, convert_units=False)
    assert u.trajectory.n_frames == len(data["time"])
    for k, ts in enumerate(u.trajectory):
        assert ts.time == data["time"][k]
        np.testing.assert_allclose(u.atoms.positions, data["position"][k], rtol=1e-7)  # m, float32


def test_export_refuses_to_overwrite_the_run_file(run):
    with pytest.raises(ValueError, match="is the run file itself"):
        export(run, run, "h5md")
