"""Restart: a real `granframe run` subprocess killed with SIGKILL, then `granframe resume`.

The resumed run must end bit-identical to an uninterrupted run of the same config (engine arrays,
every frame, every observable), and the killed run's file must keep every finished frame readable.
"""

import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import granframe.config as C
import granframe.workflow as W
from granframe.io import checkpoint, h5md

CONFIG = """
seed = 7
[particles]
n = 40
diameter = 0.005
[particles.initial]
kind = "paper"
collisions_per_particle = 20
[collision]
type = "velocity_dependent"
[substrate]
type = "rolling_kinetic"
[boundary]
type = "walls"
size = [0.07, 0.07]
alpha = 0.9
beta = -0.85
[run]
until_rest = true
[output]
every = 0.001
checkpoint_every_events = 150
"""


def _cli(*args):
    return [sys.executable, "-m", "granframe.cli", *map(str, args)]


def _checkpoint_time(path):
    try:
        saved = checkpoint.load(path)
        return saved["saved"]["time"] if saved["phase"] == "running" else -1.0
    except (OSError, KeyError, ValueError):
        return -1.0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("reference")
    cfg_path = d / "run.toml"
    cfg_path.write_text(CONFIG)
    out = W.run(C.load_config(cfg_path), d / "ref.h5", quiet=True)
    return cfg_path, out


def test_checkpoint_restores_engine_bit_for_bit(reference):
    """Resuming in-process from the final checkpoint reproduces the engine arrays exactly."""
    cfg_path, out = reference
    ckpt = checkpoint.load(checkpoint.checkpoint_path(out))
    assert ckpt["status"] == "finished"
    from granframe.core.state import State

    sim = W.build_simulation(cfg_path, State.from_table(ckpt["saved"]["initial_table"].copy()))
    checkpoint.restore(sim, ckpt)
    for name, arr in sim.scheduler.arrays().items():
        np.testing.assert_array_equal(arr, ckpt["saved"]["engine"][name], err_msg=name)
    # the restored simulation's ledger balances to round-off, as the original did
    assert abs(sim.ledger["balance"]) < 1e-12 * sim.initial_energy


def test_kill_and_resume_is_bit_identical(reference, tmp_path):
    cfg_path, ref = reference
    out = tmp_path / "run.h5"
    ckpt_path = checkpoint.checkpoint_path(out)
    env = dict(os.environ)
    proc = subprocess.Popen(_cli("run", cfg_path, "--out", out, "--quiet"), env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while _checkpoint_time(ckpt_path) <= 0.0:  # wait for a checkpoint in the middle of the run
        assert proc.poll() is None, proc.communicate()[1].decode()[-2000:]
        assert time.monotonic() < deadline, "no mid-run checkpoint within 120 s"
        time.sleep(0.01)
    time.sleep(random.uniform(0.0, 0.4))  # then an arbitrary moment
    assert proc.poll() is None, "the run finished before it could be killed: make it longer"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL

    # every finished frame of the killed run is readable and equals the uninterrupted run's
    ref_frames = h5md.read_frames(ref)
    killed = h5md.read_frames(out)
    k = len(killed["time"])
    assert 0 < k <= len(ref_frames["time"])
    for name in ("time", "position", "velocity", "spin", "phase"):
        np.testing.assert_array_equal(killed[name], ref_frames[name][:k], err_msg=name)

    res = subprocess.run(_cli("resume", out, "--quiet"), env=env, capture_output=True, timeout=300)
    assert res.returncode == 0, res.stderr.decode()[-2000:]
    assert h5md.run_status(out) == "finished"

    a = checkpoint.load(checkpoint.checkpoint_path(ref))
    b = checkpoint.load(ckpt_path)
    assert a["saved"]["time"] == b["saved"]["time"] and a["stop_reason"] == b["stop_reason"] == "all_rest"
    for name in a["saved"]["engine"]:
        np.testing.assert_array_equal(a["saved"]["engine"][name], b["saved"]["engine"][name], err_msg=name)
    for read in (h5md.read_frames, h5md.read_observables):
        x, y = read(ref), read(out)
        assert x.keys() == y.keys()
        for name in x:
            np.testing.assert_array_equal(x[name], y[name], err_msg=name)


def test_resume_of_finished_run_changes_nothing(reference):
    _, ref = reference
    before = h5md.read_observables(ref)
    assert W.resume(ref, quiet=True) == ref
    after = h5md.read_observables(ref)
    for name in before:
        np.testing.assert_array_equal(before[name], after[name])


def test_resume_without_checkpoint_is_a_clear_error(tmp_path):
    res = subprocess.run(_cli("resume", tmp_path / "none.h5"), capture_output=True, timeout=120)
    assert res.returncode == 1
    err = res.stderr.decode().strip()
    assert err.startswith("granframe: error: no checkpoint") and "\n" not in err


def _elastic(n=64):
    import granframe as gf

    side = 20 * 2 * 0.5e-3
    return gf.Simulation(gf.lattice_state(n, size=(side, side), radius=0.5e-3, rms_speed=1.0, seed=3),
                         gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Periodic((side, side)))


def test_checkpoint_with_int64_tables_continues_bit_for_bit():
    """A checkpoint written when the engine's integer tables were int64 loads as int32 and continues exactly."""
    from granframe.engine.compiled import INDEX, INDEX_ARRAYS

    sim = _elastic()
    sim.run(max_events=500)
    saved = sim.checkpoint_state()
    old = {**saved, "engine": {name: (a.astype(np.int64) if name in INDEX_ARRAYS else a)
                               for name, a in saved["engine"].items()}}
    resumed = _elastic()
    resumed.restore(old)
    assert all(resumed.scheduler.arrays()[name].dtype == INDEX for name in INDEX_ARRAYS)
    sim.run(max_events=2000)
    resumed.run(max_events=2000)
    for name, arr in sim.scheduler.arrays().items():
        np.testing.assert_array_equal(resumed.scheduler.arrays()[name], arr, err_msg=name)


def test_checkpoint_with_counter_beyond_int32_is_a_clear_error():
    from granframe.engine import tables as T

    sim = _elastic()
    saved = sim.checkpoint_state()
    tags = saved["engine"]["tags"].astype(np.int64)
    tags[0, T.COUNT] = 2**40
    with pytest.raises(ValueError, match="'tags' holds values outside the int32 range"):
        _elastic().restore({**saved, "engine": {**saved["engine"], "tags": tags}})
