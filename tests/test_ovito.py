"""OVITO (the granframe[viz] extra) reads both exports: particle count, positions, radii and cell per frame."""

import os

import numpy as np
import pytest

import granframe.config as C
import granframe.workflow as W
from granframe.io import h5md
from granframe.io.export import export

if os.environ.get("CI") != "true":  # CI installs the viz extra and must run these tests
    pytest.importorskip("ovito")
from ovito.io import import_file  # noqa: E402


@pytest.fixture(scope="module", params=["periodic", "walls"])
def run(request, tmp_path_factory):
    cfg = C.load_config({"seed": 4, "particles": {"n": 14, "initial": {"kind": "paper", "collisions_per_particle": 5}},
                         "boundary": {"type": request.param, "size": [0.05, 0.04]},
                         "run": {"until": 0.3}, "output": {"every": 0.1}})
    return W.run(cfg, tmp_path_factory.mktemp("ovito") / f"{request.param}.h5", quiet=True)


@pytest.mark.parametrize("suffix", [".xyz", ".gsd"])
def test_ovito_reads_every_frame(run, suffix, tmp_path):
    data = h5md.read_frames(run)
    pipeline = import_file(str(export(run, tmp_path / f"run{suffix}")))
    assert pipeline.source.num_frames == len(data["time"]) == 4
    periodic = data["boundary"][0] == "periodic"
    for k in range(pipeline.source.num_frames):
        frame = pipeline.compute(k)
        assert frame.particles.count == 14
        cell = np.asarray(frame.cell[...])
        lx, ly = data["box"][k][:2]
        np.testing.assert_allclose(np.diag(cell)[:2], [lx, ly], rtol=1e-7)
        # OVITO's cell origin is 0 for the XYZ box and −L/2 for HOOMD's centred box (stored in single precision)
        shift = np.array([lx, ly]) / 2 if suffix == ".gsd" else np.zeros(2)
        np.testing.assert_allclose(cell[:2, 3], -shift, rtol=1e-7, atol=0)
        pos = np.asarray(frame.particles.positions)[:, :2] + shift
        np.testing.assert_allclose(pos, data["position"][k][:, :2], rtol=0, atol=1e-17)
        np.testing.assert_allclose(np.asarray(frame.particles["Radius"]), data["radius"], rtol=1e-7)  # float32
        np.testing.assert_array_equal(np.asarray(frame.particles["phase"]), data["phase"][k])
        if suffix == ".xyz":
            assert tuple(frame.cell.pbc) == (periodic, periodic, False)
        else:
            assert frame.cell.is2D and tuple(frame.attributes["granframe/periodic"])[:2] == (int(periodic),) * 2
            assert frame.attributes["granframe/time"] == data["time"][k]
