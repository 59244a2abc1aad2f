"""A run killed at any moment keeps every finished sample.

A chunk that appending rewrites fits in one page at a page-aligned address (the kernel writes it
whole or not at all); larger rows get a chunk each, written once; each sample's values are flushed
before its clock. A kill can therefore leave the values of the sample in flight without its clock,
or its clock half written (one clock row, the other still at its fill value). The files below are
made in those states by hand and must read back as the samples before the one in flight; damage
to a finished sample is still an error.
"""

import h5py
import numpy as np
import pytest

import granframe.workflow as W
from granframe.io import h5md
from granframe.io.integrity import DamagedFileError

SMALL = {"seed": 3, "particles": {"n": 12, "initial": {"kind": "lattice"}},
         "boundary": {"type": "walls", "size": [0.05, 0.05], "alpha": 0.9, "beta": -0.85},
         "run": {"until": 0.2}, "output": {"every": 0.02}}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("torn") / "run.h5"
    W.run(SMALL, out, quiet=True)
    return out


def _as_killed(src, dst):
    """A copy of ``src`` as its writer leaves it when killed: status still ``running``."""
    dst.write_bytes(src.read_bytes())
    with h5py.File(dst, "r+") as f:
        f.attrs["status"] = "running"
    return dst


def _damage_chunk(path, dataset, row):
    """Flip the bytes of the chunk that holds ``row`` of ``dataset`` (as a torn write leaves it)."""
    with h5py.File(path, "r") as f:
        dset = f[dataset]
        info = dset.id.get_chunk_info_by_coord((row, *(0,) * (dset.ndim - 1)))
        offset, size = info.byte_offset, info.size
    with open(path, "r+b") as fh:
        fh.seek(offset)
        data = fh.read(size)
        fh.seek(offset)
        fh.write(bytes(b ^ 0xA5 for b in data))


def _append_rows(path, names, k):
    """Add row k to each named dataset, as ``_append_row`` does, with values that are not the run's."""
    with h5py.File(path, "r+") as f:
        for name in names:
            dset = f[name]
            dset.resize(k + 1, axis=0)
            dset[k] = np.full(dset.shape[1:], 7.0) if dset.ndim > 1 else k


def test_rewritten_chunks_fit_one_aligned_page_and_larger_rows_are_written_once(finished, tmp_path):
    from granframe.io.h5md import PAGE

    seen = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
            seen.append(name)
            assert obj.fletcher32, name
            for c in range(obj.id.get_num_chunks()):
                info = obj.id.get_chunk_info(c)
                if obj.chunks[0] > 1:  # rewritten while samples are appended: one whole page
                    assert info.size <= PAGE and info.byte_offset % PAGE == 0, (name, info)

    with h5py.File(finished, "r") as f:
        f.visititems(visit)
        assert f["particles/trajectory/box/edges/step"].fillvalue == -1
        assert np.isnan(f["particles/trajectory/box/edges/time"].fillvalue)
        assert f["observables/energy/value"].chunks[0] > 1
    assert len(seen) >= 10
    big = tmp_path / "big.h5"  # 400 spheres: a frame does not fit a page, one chunk per frame
    W.run({**SMALL, "particles": {"n": 400, "initial": {"kind": "lattice"}}, "boundary": {
        "type": "walls", "size": [0.2, 0.2], "alpha": 0.9, "beta": -0.85}, "run": {"until": 0.02},
        "output": {"every": 0.01}}, big, quiet=True)
    with h5py.File(big, "r") as f:
        assert f["particles/trajectory/position/value"].chunks[0] == 1


def test_values_written_but_clock_not_is_the_sample_in_flight(tmp_path, finished):
    ref = h5md.read_frames(finished)
    k = len(ref["time"])
    killed = _as_killed(finished, tmp_path / "run.h5")
    traj = h5md.TRAJECTORY
    _append_rows(killed, [f"{traj}/position/value", f"{traj}/velocity/value"], k)
    got = h5md.read_frames(killed)
    assert len(got["time"]) == k
    np.testing.assert_array_equal(got["position"], ref["position"])


def test_a_half_written_clock_drops_only_its_own_sample(tmp_path, finished):
    ref = h5md.read_frames(finished)
    obs = h5md.read_observables(finished)
    k = len(ref["time"])
    killed = _as_killed(finished, tmp_path / "run.h5")
    traj = h5md.TRAJECTORY
    values = [f"{traj}/{name}/value" for name in ("position", "velocity", "spin", "phase") if name in ref]
    _append_rows(killed, [*values, f"{traj}/box/edges/value", f"{traj}/box/edges/step"], k)
    with h5py.File(killed, "r+") as f:  # the step row reached the disk, the time row did not
        f[f"{traj}/box/edges/time"].resize(k + 1, axis=0)
    got = h5md.read_frames(killed)
    assert len(got["time"]) == k
    np.testing.assert_array_equal(got["time"], ref["time"])
    np.testing.assert_array_equal(got["velocity"], ref["velocity"])
    assert len(h5md.read_observables(killed)["time"]) == len(obs["time"])
    assert h5md.complete_samples(killed) == (k, len(obs["time"]))


def test_an_unwritten_step_is_told_by_its_fill_value(tmp_path, finished):
    k = len(h5md.read_frames(finished)["time"])
    killed = _as_killed(finished, tmp_path / "run.h5")
    with h5py.File(killed, "r+") as f:  # the clock's extent grew, its row never reached the disk
        for name in ("step", "time"):
            f[f"{h5md.TRAJECTORY}/box/edges/{name}"].resize(k + 1, axis=0)
        for name in ("position", "velocity", "spin", "phase"):
            if name in f[h5md.TRAJECTORY]:
                f[f"{h5md.TRAJECTORY}/{name}/value"].resize(k + 1, axis=0)
        f[f"{h5md.TRAJECTORY}/box/edges/value"].resize(k + 1, axis=0)
    assert len(h5md.read_frames(killed)["time"]) == k


@pytest.mark.parametrize("status", ["running", "finished"])
def test_damage_to_a_finished_sample_is_still_an_error(tmp_path, finished, status):
    bad = tmp_path / "run.h5"
    bad.write_bytes(finished.read_bytes())
    with h5py.File(bad, "r+") as f:
        f.attrs["status"] = status
    _damage_chunk(bad, f"{h5md.TRAJECTORY}/position/value", 2)
    with pytest.raises(DamagedFileError, match="run.h5.*damaged"):
        h5md.read_frames(bad)


def test_a_closed_file_never_hides_damage_to_its_last_sample(tmp_path, finished):
    k = len(h5md.read_frames(finished)["time"])
    bad = tmp_path / "run.h5"
    bad.write_bytes(finished.read_bytes())
    _damage_chunk(bad, f"{h5md.TRAJECTORY}/box/edges/time", k - 1)
    with pytest.raises(DamagedFileError, match="run.h5.*damaged"):
        h5md.read_frames(bad)
