"""granframe.paper: the paper's scenario configs, the start-energy scaling, and the quick reproduction
end to end (figures, tables, claims, report)."""

import csv
import math

import numpy as np
import pytest

import granframe as gf
from granframe.config import load_config
from granframe.paper import appendix as A
from granframe.paper import reproduce as R
from granframe.paper import runs
from granframe.paper.scenarios import NAMES, load_scenario, override

@pytest.mark.parametrize("name", NAMES)
def test_scenario_configs_are_valid_and_paper_like(name):
    cfg = load_config(load_scenario(name))
    assert cfg.boundary.size == (0.25, 0.25)
    assert cfg.particles.diameter == 0.005 and cfg.particles.particle_mass == pytest.approx(
        7850 * 4 / 3 * math.pi * 0.0025**3)
    assert cfg.particles.initial.kind == "paper" and cfg.particles.initial.collisions_per_particle == 1000
    assert cfg.run.until_rest
    if "friction" in name and not name.startswith("no"):
        assert (cfg.substrate.mu_r, cfg.substrate.mu_k) == (0.0025, 0.232)
    if name.startswith("constant"):
        assert (cfg.collision.alpha, cfg.collision.beta) == (0.9, -0.85)


def test_override_changes_only_the_named_entries():
    base = load_scenario("walls_friction")
    out = override(base, seed=7, n=1600, rms_speed=0.8)
    cfg = load_config(out)
    assert (cfg.seed, cfg.particles.n, cfg.particles.initial.rms_speed) == (7, 1600, 0.8)
    assert load_config(base).particles.n == 500  # the base is untouched
    assert cfg.substrate == load_config(base).substrate


def test_scaled_start_is_the_same_configuration_at_another_energy():
    """Elastic frictionless thermalisation is scale-free: scaling by λ keeps positions and multiplies the
    energy by λ²; in exact arithmetic it is what thermalising at λ times the speed gives (checked after one
    collision per sphere, before round-off differences are amplified by the chaotic dynamics)."""
    data = override(load_scenario("walls_friction"), n=30, collisions_per_particle=1)
    _, unit, _ = runs._thermalise(data)
    scaled = runs._scaled(unit, 0.4)
    np.testing.assert_array_equal(scaled.positions, unit.positions)
    assert scaled.kinetic_energy() == pytest.approx(0.16 * unit.kinetic_energy(), rel=1e-12)
    direct = gf.paper_initial_state(n=30, seed=1, collisions_per_particle=1, rms_speed=0.4)
    np.testing.assert_allclose(scaled.positions, direct.positions, atol=1e-10)
    np.testing.assert_allclose(scaled.velocities, direct.velocities, atol=1e-10)
    np.testing.assert_allclose(scaled.spins, direct.spins, atol=1e-7)
    again = runs._scaled(runs._thermalise(data)[1], 0.4)  # same seed, same start
    np.testing.assert_array_equal(again.table, scaled.table)


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    return out, R.main(out, quick=True, log=lambda *a: None)


def test_quick_reproduction_writes_every_figure_and_table(quick):
    out, summary = quick
    for k in (2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19):
        assert (out / f"fig{k:02d}.png").stat().st_size > 10_000, f"fig{k:02d}"
    report = (out / "report.md").read_text()
    for name in summary["figures"]:
        assert f"({name}.png)" in report
    for c in summary["claims"]:
        assert c["id"] in report
    with open(out / "claims.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == [c["id"] for c in summary["claims"]]
    assert {r["pass"] for r in rows} <= {"True", "False"}


def test_quick_tables(quick):
    out, summary = quick
    with open(out / "table2.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(A.PAPER_TABLE_II)
    for r in rows:  # Table II: closed form = simulation = exact, and = print to 3 decimals
        cf, sim, paper = float(r["closed_form"]), float(r["simulation"]), float(r["paper"])
        assert sim == pytest.approx(cf, abs=1e-9)
        assert round(cf, 3) == pytest.approx(paper, abs=1e-9)
        if r["exact"]:
            assert cf == pytest.approx(float(r["exact"]), abs=1e-12)
    with open(out / "table1.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(A.PAPER_TABLE_I) + len(A.PAPER_TABLE_I_SIMULATION)
    for r in rows:
        assert float(r["simulation"]) == pytest.approx(float(r["closed_form"]), abs=1e-9)
    measured = [r for r in rows if r["case"] == "200-particle simulation"]
    assert all(int(r["collisions"]) > 100 and 0 < float(r["measured_in_run"]) < 1 for r in measured)


def test_quick_claims_that_must_hold_in_any_version(quick):
    """Claims that follow from the model itself (not from the paper's numbers) pass even in quick mode."""
    _, summary = quick
    by_id = {c["id"]: c for c in summary["claims"]}
    for cid in ("T2", "T1a", "C9", "C14"):
        assert by_id[cid]["pass"], by_id[cid]
