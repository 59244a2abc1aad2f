"""Nothing lost, nothing silent (issue 11, outside the engine): runs and sweeps keyed by the config
digest, fail-fast starts, damaged files, one writer per file, output guards, resume from any kill.

Cost: about a minute on 2 cores (small systems; a few CLI subprocesses and kills).
"""

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import granframe as gf
import granframe.config as C
import granframe.workflow as W
from granframe.cli import app
from granframe.config.digest import changed_keys, config_digest
from granframe.io import checkpoint, h5md
from granframe.workflow.cadence import OutputVolumeError, log_times
from granframe.workflow.lock import RunFileLock
from granframe.workflow.session import RunTimeLimitError

runner = CliRunner()

SMALL = {"seed": 3, "particles": {"n": 20, "initial": {"kind": "paper", "collisions_per_particle": 20}},
         "boundary": {"type": "walls", "size": [0.05, 0.05], "alpha": 0.9, "beta": -0.85},
         "run": {"until": 0.3}, "output": {"every": 0.02, "checkpoint_every_events": 200}}


def _cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "granframe.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def _one_line_error(res, *needles):
    assert res.returncode == 1, res.stderr[-2000:]
    err = res.stderr.strip()
    assert "\n" not in err and err.startswith("granframe: error: "), err
    for needle in needles:
        assert needle in err, err
    return err


#: a lattice start (no thermalisation) long enough to be stopped mid-run by a tiny time limit
LONG = {**SMALL, "particles": {"n": 20, "initial": {"kind": "lattice"}}, "run": {"until": 2.0}}


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("long") / "run.h5"
    W.run(LONG, out, quiet=True)
    return out


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run.h5"
    W.run(SMALL, out, quiet=True)
    return out


def _same_run_files(a, b):
    for read in (h5md.read_frames, h5md.read_observables):
        x, y = read(a), read(b)
        assert x.keys() == y.keys()
        for name in x:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)


# ----------------------------------------------------------------------------- 2: keyed by the config digest


def test_digest_names_the_changed_keys_and_ignores_administrative_ones():
    a = C.load_config(SMALL)
    b = C.load_config({**SMALL, "collision": {"type": "velocity_dependent", "e0": 0.8}})
    c = C.load_config({**SMALL, "output": {**SMALL["output"], "max_bytes": 1e8, "checkpoint_every_events": 7}})
    assert config_digest(a) != config_digest(b) and changed_keys(a, b) == ["collision.e0"]
    assert config_digest(a) == config_digest(c)


def test_resume_with_another_config_is_refused_naming_the_keys(tmp_path, finished):
    other = tmp_path / "other.toml"
    other.write_text(C.to_toml(C.load_config({**SMALL, "seed": 4})))
    err = _one_line_error(_cli("resume", finished, "--config", other), "seed 3 → 4", "another config")
    assert "run.h5" in err
    with pytest.raises(C.ConfigError, match="seed 3 → 4"):
        W.run({**SMALL, "seed": 4}, finished, quiet=True, resume=True)


def test_continue_with_a_change_of_run_control_only(tmp_path):
    """A run stopped at its time limit continues with a longer until; physics changes stay refused."""
    out = tmp_path / "run.h5"
    data = {**SMALL, "run": {"until": 0.1}}
    W.run(data, out, quiet=True)
    with pytest.raises(C.ConfigError, match="finished run is not continued"):
        W.resume(out, config={**SMALL, "run": {"until": 0.3}}, allow_change=True)
    killed = tmp_path / "killed.h5"
    with pytest.raises(RunTimeLimitError):
        W.run({**data, "run": {"until": 0.3}}, killed, quiet=True, time_limit=1e-9)
    with pytest.raises(C.ConfigError, match=r"cannot continue with a change of collision\.e0"):
        W.resume(killed, config={**data, "collision": {"type": "velocity_dependent", "e0": 0.5}}, allow_change=True)
    W.resume(killed, config={**SMALL, "run": {"until": 0.25}}, allow_change=True, quiet=True)
    reference = tmp_path / "reference.h5"
    W.run({**SMALL, "run": {"until": 0.25}}, reference, quiet=True)
    _same_run_files(killed, reference)
    assert W.config_of_run(killed).run.until == 0.25


SWEEP = """
[particles]
n = 12
[particles.initial]
kind = "lattice"
[boundary]
type = "walls"
size = [0.04, 0.04]
[run]
until = 0.05
[output]
every = 0.05
[sweep]
seeds = [1]
[sweep.grid]
"collision.e0" = [0.8, 0.9]
"""


def test_an_edited_sweep_is_never_relabelled(tmp_path):
    first = tmp_path / "a.toml"
    first.write_text(SWEEP)
    out = tmp_path / "sweep"
    result = W.run_sweep(first, out, workers=1)
    assert sorted(result.finished) == ["p000_s1", "p001_s1"] and not result.failed
    edited = tmp_path / "b.toml"
    edited.write_text(SWEEP.replace("[0.8, 0.9]", "[0.8, 0.85]"))
    manifest = (out / "sweep.json").read_text()
    with pytest.raises(C.ConfigError, match=r"p001_s1.*collision\.e0 0\.9 → 0\.85.*--rerun-changed"):
        W.run_sweep(edited, out, workers=1)
    assert (out / "sweep.json").read_text() == manifest  # nothing was touched
    assert W.config_of_run(out / "p001_s1.h5").collision.e0 == 0.9
    result = W.run_sweep(edited, out, workers=1, rerun_changed=True)
    assert result.skipped == ["p000_s1"] and result.finished == ["p001_s1"]
    assert W.config_of_run(out / "p001_s1.h5").collision.e0 == 0.85


def test_a_sweep_run_past_its_time_limit_is_reported_with_its_point(tmp_path):
    path = tmp_path / "s.toml"
    endless = SWEEP.replace("until = 0.05", "until = 30.0")
    path.write_text(endless.replace("[sweep]", '[substrate]\ntype = "none"\n[sweep]\ntime_limit = 1e-3'))
    result = W.run_sweep(path, tmp_path / "sweep", workers=1)
    assert not result.finished and sorted(result.failed) == ["p000_s1", "p001_s1"]
    assert "collision.e0 = 0.8, seed 1" in result.failed["p000_s1"]
    assert "wall-clock limit" in result.failed["p000_s1"]
    assert h5md.run_status(tmp_path / "sweep" / "p000_s1.h5") == "stopped"


# ----------------------------------------------------------------------------- 3: starts that cannot progress


@pytest.mark.parametrize("kwargs, needle", [(dict(n=20, rms_speed=0.0), "rms_speed = 0"),
                                            (dict(n=1, periodic=True, size=(0.05, 0.05)), "one sphere")])
def test_starts_without_collisions_fail_at_once(kwargs, needle):
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=needle):
        gf.paper_initial_state(seed=1, **kwargs)
    assert time.monotonic() - t0 < 30


@pytest.mark.skipif(not hasattr(gf.ConstantRestitution(), "conserves_energy"),
                    reason="needs the strategies' conserves_energy property (issue 11, lead)")
def test_until_rest_without_dissipation_fails_at_once(tmp_path):
    data = {"particles": {"n": 10, "initial": {"kind": "lattice"}},
            "collision": {"type": "constant", "alpha": 1.0, "beta": -1.0}, "substrate": {"type": "none"},
            "boundary": {"type": "walls", "size": [0.05, 0.05]}, "run": {"until_rest": True}}
    with pytest.raises(C.ConfigError, match="until_rest = true can never be reached"):
        W.run(data, tmp_path / "r.h5", quiet=True)
    assert not (tmp_path / "r.h5").exists()


# ----------------------------------------------------------------------------- 4: damaged files


def test_written_datasets_carry_fletcher32(finished):
    with h5py.File(finished, "r") as f:
        assert f["particles/trajectory/position/value"].fletcher32
        assert f["observables/energy/value"].fletcher32 and f["particles/trajectory/radius"].fletcher32
    with h5py.File(checkpoint.checkpoint_path(finished), "r") as f:
        assert f["initial_table"].fletcher32 and len(f.attrs["sha256"]) == 64


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9])
def test_truncated_run_file_is_a_quick_one_line_error_in_every_command(tmp_path, finished, fraction):
    bad = tmp_path / "run.h5"
    bad.write_bytes(finished.read_bytes()[: int(finished.stat().st_size * fraction)])
    (tmp_path / "run.h5.ckpt").write_bytes(checkpoint.checkpoint_path(finished).read_bytes())
    before = bad.read_bytes()
    for args in (("info", bad), ("plot", bad, "--out", tmp_path / "fig"), ("export", bad, "--out", tmp_path / "x.xyz"),
                 ("resume", bad)):
        t0 = time.monotonic()
        _one_line_error(_cli(*args), "truncated")
        assert time.monotonic() - t0 < 60, args
    assert bad.read_bytes() == before


KILLED_WRITER = """
import os, sys, h5py
f = h5py.File(sys.argv[1], "w", libver="latest")
d = f.create_dataset("x", (0, 100, 3), maxshape=(None, 100, 3), chunks=(4, 100, 3), fletcher32=True)
f.swmr_mode = True
for k in range(50):
    d.resize(k + 1, axis=0)
    d[k] = k
    f.flush()
os._exit(0)  # killed: the file stays marked open for writing
"""


def _stored_spans(path):
    """(offset, size, name) of every stored chunk and contiguous dataset of ``path``, by offset."""
    spans = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.chunks:
            for c in range(obj.id.get_num_chunks()):
                info = obj.id.get_chunk_info(c)
                spans.append((info.byte_offset, info.size, name))
        elif isinstance(obj, h5py.Dataset) and obj.id.get_offset() is not None:
            spans.append((obj.id.get_offset(), obj.id.get_storage_size(), name))

    with h5py.File(path, "r") as f:
        f.visititems(visit)
    return sorted(spans)


@pytest.mark.parametrize("group, fraction", [("particles/trajectory", 0.3), ("particles/trajectory", 0.6),
                                             ("particles/trajectory", 0.95), ("observables", 0.5)])
def test_corrupted_run_file_is_a_quick_one_line_error_naming_it(tmp_path, finished, group, fraction):
    """Damage to stored data wherever it lies in the file (bytes HDF5 left unused cannot matter), in every
    command that reads it: the trajectory is read by all, the observables by info and plot."""
    bad = tmp_path / "run.h5"
    data = bytearray(finished.read_bytes())
    spans = [span for span in _stored_spans(finished) if span[2].startswith(group)]
    at, size, _ = next(span for span in spans if span[0] >= len(data) * fraction * 0.999 or span is spans[-1])
    data[at:at + size] = bytes(b ^ 0x5A for b in data[at:at + size])
    bad.write_bytes(bytes(data))
    commands = [("info", bad), ("plot", bad, "--out", tmp_path / "fig")]
    if group == "particles/trajectory":
        commands.append(("export", bad, "--out", tmp_path / "x.xyz"))
    for args in commands:
        t0 = time.monotonic()
        _one_line_error(_cli(*args), "run.h5", "damaged")
        assert time.monotonic() - t0 < 60, args


def test_file_of_a_killed_writer_with_damaged_metadata_is_an_error_not_a_hang(tmp_path, monkeypatch):
    """A file left open by its writer is read in SWMR mode, in which HDF5 retries damaged metadata for ever."""
    from granframe.io import integrity

    path = tmp_path / "killed.h5"
    subprocess.run([sys.executable, "-c", KILLED_WRITER, str(path)], check=True, timeout=60)
    with integrity.open_readable(path) as f:  # intact: read as a SWMR reader
        assert f["x"].shape == (50, 100, 3)
    data = bytearray(path.read_bytes())
    data[200:216] = bytes(b ^ 0xFF for b in data[200:216])  # object headers right after the superblock
    path.write_bytes(bytes(data))
    monkeypatch.setattr(integrity, "SWMR_PROBE_SECONDS", 3.0)
    t0 = time.monotonic()
    with pytest.raises(integrity.DamagedFileError, match="killed.h5.*damaged"):
        integrity.open_readable(path).close()
    assert time.monotonic() - t0 < 30


def test_corrupted_and_foreign_checkpoints_are_refused_before_anything_is_touched(tmp_path, long_run):
    killed = tmp_path / "killed.h5"
    with pytest.raises(RunTimeLimitError):
        W.run(LONG, killed, quiet=True, time_limit=1e-9)
    ckpt = checkpoint.checkpoint_path(killed)
    good = ckpt.read_bytes()
    before = killed.read_bytes()
    with h5py.File(ckpt, "r+") as f:  # flip the engine state: a valid HDF5 file with other content
        name = sorted(f["engine"])[0]
        data = f[f"engine/{name}"][()]
        f[f"engine/{name}"][...] = data + 1 if data.dtype.kind in "fi" else data
    _one_line_error(_cli("resume", killed), "damaged checkpoint")
    assert killed.read_bytes() == before
    other = tmp_path / "other.h5"
    with pytest.raises(RunTimeLimitError):
        W.run({**LONG, "seed": 9}, other, quiet=True, time_limit=1e-9)
    ckpt.write_bytes(checkpoint.checkpoint_path(other).read_bytes())
    _one_line_error(_cli("resume", killed), "belongs to another run")
    assert killed.read_bytes() == before
    ckpt.write_bytes(good)
    assert _cli("resume", killed, "--quiet").returncode == 0
    _same_run_files(killed, long_run)


# ----------------------------------------------------------------------------- 5: one writer per file


def test_a_second_writer_is_refused_naming_the_holder(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(C.to_toml(C.load_config(SMALL)))
    out = tmp_path / "run.h5"
    with RunFileLock(out):
        for args in (("run", cfg, "--out", out, "--overwrite"), ("resume", out)):
            _one_line_error(_cli(*args), "is being written by process", str(os.getpid()))
    assert not out.exists()


# ----------------------------------------------------------------------------- 6: output volume


def test_a_run_that_would_write_too_much_is_refused_before_it_starts(tmp_path):
    data = {"particles": {"n": 500}, "run": {"until": 1.0e4}, "output": {"every": 0.01}}
    t0 = time.monotonic()
    with pytest.raises(OutputVolumeError, match=r"about 36\.\d GB.*coarser output\.every, spacing = \"log\""):
        W.run(data, tmp_path / "big.h5", quiet=True)
    assert time.monotonic() - t0 < 5 and not (tmp_path / "big.h5").exists()
    log = C.load_config({**data, "output": {"spacing": "log", "first": 1e-3, "per_decade": 20}})
    from granframe.workflow.cadence import estimate_bytes

    assert estimate_bytes(log) < 10e6


def test_log_spaced_output_times(tmp_path):
    times = log_times(1e-3, 4, 1.0)
    np.testing.assert_allclose(times, [0.0] + [1e-3 * 10 ** (k / 4) for k in range(13)], rtol=1e-15)
    out = tmp_path / "log.h5"
    W.run({**SMALL, "output": {"spacing": "log", "first": 1e-3, "per_decade": 5}}, out, quiet=True)
    t = h5md.read_frames(out)["time"]
    np.testing.assert_array_equal(t, [*log_times(1e-3, 5, 0.3), 0.3])  # and the final state at until
    np.testing.assert_array_equal(h5md.read_observables(out)["time"], t)


def test_an_unforeseeable_run_stops_checkpointed_at_its_output_limit(tmp_path):
    out = tmp_path / "r.h5"
    data = {**SMALL, "run": {"until_rest": True}, "output": {"every": 1e-3, "max_bytes": 2.2e6}}
    with pytest.raises(OutputVolumeError, match="reached output.max_bytes"):
        W.run(data, out, quiet=True)
    assert h5md.run_status(out) == "stopped"
    W.resume(out, config={**data, "output": {"every": 1e-3, "max_bytes": 1e9}}, quiet=True)
    reference = tmp_path / "reference.h5"
    W.run({**data, "output": {"every": 1e-3}}, reference, quiet=True)
    _same_run_files(out, reference)


# ----------------------------------------------------------------------------- 7: kills before the first checkpoint


def test_resume_of_a_run_killed_during_its_thermalisation_is_bit_identical(tmp_path, finished):
    data = {**SMALL, "particles": {"n": 20, "initial": {"kind": "paper", "collisions_per_particle": 4000}},
            "output": {"every": 0.02, "checkpoint_every_events": 2000}}
    cfg = tmp_path / "c.toml"
    cfg.write_text(C.to_toml(C.load_config(data)))
    out = tmp_path / "run.h5"
    proc = subprocess.Popen([sys.executable, "-m", "granframe.cli", "run", cfg, "--out", out, "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    ckpt = checkpoint.checkpoint_path(out)
    deadline = time.monotonic() + 120
    while True:  # wait for a thermalisation checkpoint past the start
        assert proc.poll() is None, proc.communicate()[1].decode()[-2000:]
        assert time.monotonic() < deadline
        try:
            saved = checkpoint.load(ckpt)
            if saved["phase"] == "thermalising" and saved["saved"]["time"] > 0:
                break
        except (OSError, KeyError, ValueError):
            pass
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    assert _cli("resume", out, "--quiet").returncode == 0
    reference = tmp_path / "reference.h5"
    W.run(data, reference, quiet=True)
    _same_run_files(out, reference)


def test_a_run_file_without_checkpoint_restarts_from_its_stored_config(tmp_path, finished):
    out = tmp_path / "run.h5"
    out.write_bytes(finished.read_bytes())
    with h5py.File(out, "r+") as f:  # as if killed at once after creating the file
        f.attrs["status"] = "running"
    W.resume(out, quiet=True)
    _same_run_files(out, finished)


# ----------------------------------------------------------------------------- 9: small items


def test_unreadable_config_names_the_file(tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(C.ConfigError, match="cannot read config file .*binary.toml"):
        C.load_config(path)


def test_empty_config_file_is_an_error_not_a_default_run(tmp_path):
    path = tmp_path / "empty.toml"
    path.write_text("# nothing yet\n")
    _one_line_error(_cli("run", path, "--out", tmp_path / "r.h5"), "is empty")
    assert not (tmp_path / "r.h5").exists()


def test_huge_seed_is_a_clear_error_and_leaves_no_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(C.to_toml(C.load_config(SMALL)).replace("seed = 3", f"seed = {2**64}"))
    _one_line_error(_cli("run", path, "--out", tmp_path / "r.h5"), "seed = 18446744073709551616 is out of range",
                    "2**64")
    assert not (tmp_path / "r.h5").exists()
    assert C.load_config({**SMALL, "seed": 2**64 - 1}).seed == 2**64 - 1


def test_output_path_that_is_a_folder(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(C.to_toml(C.load_config(SMALL)))
    (tmp_path / "out").mkdir()
    _one_line_error(_cli("run", cfg, "--out", tmp_path / "out"), "is a folder: give the run file's name")
