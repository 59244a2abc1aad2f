"""Extended XYZ export, checked by an independent parser of the format."""

import numpy as np
import pytest

import granframe.config as C
import granframe.workflow as W
from granframe.io import h5md
from granframe.io.export import write_extxyz


def _parse_extxyz(path):
    """Minimal reader of the extended XYZ format: frames of (comment dict, {column: array})."""
    lines = path.read_text().splitlines()
    frames, i = [], 0
    while i < len(lines):
        n = int(lines[i])
        comment = lines[i + 1]
        info = {}
        for part in __import__("shlex").split(comment):
            key, value = part.split("=", 1)
            info[key] = value
        spec = info["Properties"].split(":")
        rows = [line.split() for line in lines[i + 2:i + 2 + n]]
        cols, c = {}, 0
        for name, kind, width in zip(spec[::3], spec[1::3], spec[2::3]):
            width = int(width)
            conv = {"S": str, "R": float, "I": int}[kind]
            cols[name] = np.array([[conv(r[c + k]) for k in range(width)] for r in rows]).squeeze()
            c += width
        frames.append((info, cols))
        i += 2 + n
    return frames


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    cfg = C.load_config({"particles": {"n": 12, "initial": {"kind": "lattice", "rms_speed": 0.3}},
                         "boundary": {"type": "periodic", "size": [0.04, 0.03]},
                         "run": {"until": 0.2}, "output": {"every": 0.05}})
    return W.run(cfg, tmp_path_factory.mktemp("export") / "p.h5", quiet=True)


def test_extxyz_round_trip_is_exact(run_file, tmp_path):
    out = write_extxyz(run_file, tmp_path / "p.xyz")
    data = h5md.read_frames(run_file)
    frames = _parse_extxyz(out)
    assert len(frames) == len(data["time"]) == 5
    for k, (info, cols) in enumerate(frames):
        assert float(info["Time"]) == data["time"][k]
        assert info["pbc"] == "T T F"
        lattice = np.array(info["Lattice"].split(), dtype=float).reshape(3, 3)
        np.testing.assert_array_equal(np.diag(lattice), data["box"][k])
        np.testing.assert_array_equal(cols["pos"], data["position"][k])  # repr() round-trips floats exactly
        np.testing.assert_array_equal(cols["velo"], data["velocity"][k])
        np.testing.assert_array_equal(cols["spin"], data["spin"][k])
        np.testing.assert_array_equal(cols["radius"], data["radius"])
        np.testing.assert_array_equal(cols["mass"], data["mass"])
        np.testing.assert_array_equal(cols["phase"], data["phase"][k])


def test_stride_and_frame_selection(run_file, tmp_path):
    assert len(_parse_extxyz(write_extxyz(run_file, tmp_path / "a.xyz", stride=2))) == 3
    info, _ = _parse_extxyz(write_extxyz(run_file, tmp_path / "b.xyz", frames=[-1]))[0]
    assert float(info["Time"]) == pytest.approx(0.2, abs=1e-15)
    with pytest.raises(ValueError, match="stride = 0 is out of range"):
        write_extxyz(run_file, tmp_path / "c.xyz", stride=0)
