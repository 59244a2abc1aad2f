"""Sweeps: a 2-worker LocalCluster sweep of 2 parameters × 3 seeds, restart skipping, failure handling,
aggregation over seeds against a direct computation from the run files."""

import json

import h5py
import numpy as np
import pytest

from typer.testing import CliRunner

import granframe.config as C
from granframe.cli import app
from granframe.workflow import sweep as S
from granframe.workflow import config_of_run
from granframe.io import h5md

BASE = """
[particles]
n = 24
[particles.initial]
kind = "paper"
collisions_per_particle = 10
[boundary]
type = "walls"
size = [0.05, 0.05]
alpha = 0.9
beta = -0.85
[run]
until = 0.3
[output]
every = 0.05
"""


def test_expand_grid_points_and_errors():
    data = C.parse_toml(BASE + '[sweep]\nseeds = [4, 5]\n[sweep.grid]\n"substrate.mu_k" = [0.1, 0.2]\n'
                               'collision.e0 = [0.7, 0.8, 0.9]\n')
    runs = S.expand(data)
    assert len(runs) == 2 * 3 * 2
    assert {(r.params["substrate.mu_k"], r.params["collision.e0"], r.seed) for r in runs} == {
        (mu, e, s) for mu in (0.1, 0.2) for e in (0.7, 0.8, 0.9) for s in (4, 5)}
    cfg = C.load_config(C.parse_toml(runs[-1].config_text))
    assert (cfg.substrate.mu_k, cfg.collision.e0, cfg.seed) == (0.2, 0.9, 5)
    assert cfg.substrate.mu_r == 0.0025  # untouched parameters keep their values
    points = S.expand(C.parse_toml(BASE + '[sweep]\npoints = [{ "boundary.alpha" = 1.0 }, { "seed" = 9 }]\n'))
    assert [r.name for r in points] == ["p000_s1", "p001_s1"]
    assert C.load_config(C.parse_toml(points[0].config_text)).boundary.rule.alpha == 1.0
    with pytest.raises(C.ConfigError, match=r"sweep point 1 \(collision.e0 = 1.5\), seed 1: collision.e0 = 1.5 is out"):
        S.expand(C.parse_toml(BASE + '[sweep]\n[sweep.grid]\n"collision.e0" = [0.5, 1.5]\n'))
    with pytest.raises(C.ConfigError, match="sweep.seed is not a known key"):
        S.expand(C.parse_toml(BASE + "[sweep]\nseed = [1]\n"))


def test_local_cluster_sweep_restart_and_aggregate(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    sweep_file.write_text(BASE + '[sweep]\nseeds = [1, 2, 3]\n[sweep.grid]\n"substrate.mu_k" = [0.1, 0.232]\n')
    out = tmp_path / "out"
    result = S.run_sweep(sweep_file, out, workers=2)
    assert sorted(result.finished) == [f"p{p:03d}_s{s}" for p in (0, 1) for s in (1, 2, 3)]
    assert not result.failed and not result.skipped
    manifest = json.loads((out / "sweep.json").read_text())
    for r in manifest["runs"]:
        cfg = config_of_run(out / r["file"])
        assert cfg.substrate.mu_k == r["params"]["substrate.mu_k"] and cfg.seed == r["seed"]

    # interrupted sweep: one run lost its output; starting it again (from the command line) runs only that one
    (out / "p001_s3.h5").unlink()
    (out / "p001_s3.h5.ckpt").unlink()
    res = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--workers", "2"])
    assert res.exit_code == 0, res.output
    assert "finished p001_s3" in res.output and "1 finished, 5 skipped (already done), 0 failed" in res.output
    assert (out / "p000_s1.h5.log").read_text().count("attempt") == 1
    assert h5md.run_status(out / "p001_s3.h5") == "finished"

    # aggregation over seeds equals the mean and spread computed directly from the run files
    agg = S.aggregate(out, "energy/kinetic")
    assert agg.with_suffix(".png").stat().st_size > 0
    with h5py.File(agg) as h:
        for point in (0, 1):
            runs = [h5md.read_observables(out / f"p{point:03d}_s{s}.h5")["energy/kinetic"] for s in (1, 2, 3)]
            g = h[f"point_{point:03d}"]
            np.testing.assert_allclose(g["mean"][:], np.mean(runs, axis=0), rtol=1e-13)
            np.testing.assert_allclose(g["std"][:], np.std(runs, axis=0, ddof=1), rtol=1e-10)
            assert g.attrs["n"] == 3
        assert h["point_000"].attrs["substrate.mu_k"] == 0.1
    # more kinetic friction dissipates faster: lower mean energy at the end
    with h5py.File(agg) as h:
        assert h["point_001"]["mean"][-1] < h["point_000"]["mean"][-1]


def test_failed_run_is_retried_once_reported_and_others_finish(tmp_path):
    sweep_file = tmp_path / "sweep.toml"
    # 5000 spheres do not fit in the 5 cm box: that run fails on the worker, the others must not suffer
    sweep_file.write_text(BASE + '[sweep]\nseeds = [1]\n[sweep.grid]\n"particles.n" = [24, 5000, 20]\n')
    out = tmp_path / "out"
    result = S.run_sweep(sweep_file, out, workers=2)
    assert sorted(result.finished) == ["p000_s1", "p002_s1"]
    assert list(result.failed) == ["p001_s1"] and "do not fit" in result.failed["p001_s1"]
    log = (out / "p001_s1.h5.log").read_text()
    assert log.count("attempt") == 2 and log.count("failed:") == 2
    assert h5md.run_status(out / "p000_s1.h5") == "finished"
    res = CliRunner().invoke(app, ["sweep", str(sweep_file), "--out", str(out), "--quiet"])
    assert res.exit_code == 1
    assert res.output.startswith("granframe: run p001_s1 failed: particles.n = 5000, seed 1: ValueError:")
