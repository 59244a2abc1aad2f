"""granframe.paper: the paper's scenario configs, the start-energy scaling, and the quick reproduction
end to end (figures, tables, claims, report)."""

import csv
import json
import math
import re
import shutil
import string
import warnings
from pathlib import Path

import numpy as np
import pytest

import granframe as gf
from granframe.config import load_config
from granframe.initial import expected_field_max
from granframe.workflow import build_state
from granframe.paper import appendix as A
from granframe.paper import claims as C
from granframe.paper import measures as M
from granframe.paper import report as RP
from granframe.paper import reproduce as R
from granframe.paper import runs
from granframe.paper.provenance import MEASUREMENT_SOURCES, SIMULATION_SOURCES, digests, git_commit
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


def test_thermalised_start_is_the_start_of_the_config():
    """The reproduction's start of a scenario is the start granframe builds from the config (same seed, same
    trajectory), and calibrating it sets the longest field arrow the scenario asks for."""
    data = override(load_scenario("walls_friction"), n=30, collisions_per_particle=20)
    _, state, _ = runs._thermalise(data)
    start = runs.start_state(state, data)
    built = build_state(load_config(data))
    np.testing.assert_array_equal(start.table, built.table)
    init = load_config(data).particles.initial
    assert init.calibration == "field_max"
    assert expected_field_max(start.positions, start.velocities, (0.25, 0.25),
                              init.field_cells) == pytest.approx(init.max_speed, rel=1e-12)
    again = runs.start_state(runs._thermalise(data)[1], data)  # same seed, same start
    np.testing.assert_array_equal(again.table, start.table)


def test_thermalisation_is_scale_free():
    """Elastic frictionless dynamics is scale-free: thermalising at λ times the speed gives, up to round-off,
    the same configuration with λ times the velocities (checked after one collision per sphere, before
    round-off differences are amplified by the chaotic dynamics)."""
    slow = gf.paper_initial_state(n=30, seed=1, collisions_per_particle=1, rms_speed=1.0)
    fast = gf.paper_initial_state(n=30, seed=1, collisions_per_particle=1, rms_speed=0.4)
    np.testing.assert_allclose(fast.positions, slow.positions, atol=1e-10)
    np.testing.assert_allclose(fast.velocities, 0.4 * slow.velocities, atol=1e-10)
    np.testing.assert_allclose(fast.spins, 0.4 * slow.spins, atol=1e-7)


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
    with open(out / "claims.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["id"] for r in rows] == [c.id for c in C.CLAIMS]
    for r in rows:
        assert f"| {r['id']} |" in report and f"**{r['verdict']}**" in report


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


#: the verdicts quick mode must give for the claims it can decide (2 seeds, N ≤ 1000, 200 collisions per
#: sphere of thermalisation); each is decided by the runs, and changes of the physics can change it
QUICK_VERDICTS = {
    "C1": C.REPRODUCED, "C7": C.REPRODUCED, "C9": C.REPRODUCED,
    "T1": C.NOT_REPRODUCED, "T1b": C.NOT_REPRODUCED, "T2": C.REPRODUCED,
    "C10b": C.NOT_DECIDED, "C10c": C.NOT_DECIDED, "C11b": C.NOT_DECIDED, "C12": C.NOT_DECIDED, "C13": C.NOT_DECIDED,
}
#: C10a in quick mode: its time to rest (about 3.4 s) is far from the paper's 8.64 s, so it is never
#: reproduced; whether the qualitative part holds (N = 1000 rests sooner than N = 500) turns on a few
#: hundredths of a second over 3 seeds (0.04 s at 775abe9, 0.06 s the other way over seeds 1 and 2 alone),
#: so either of the two is accepted
QUICK_C10A = {C.QUALITATIVE, C.NOT_REPRODUCED}


def test_quick_verdicts(quick):
    _, summary = quick
    got = {c["id"]: c["verdict"] for c in summary["claims"]}
    assert {k: got[k] for k in QUICK_VERDICTS} == QUICK_VERDICTS
    assert got["C10a"] in QUICK_C10A
    assert {c["id"]: c["verdict"] for c in summary["start"] + summary["checks"]} == {
        "S1": C.PASS, "S2": C.PASS, "S3": C.PASS, "K1": C.PASS, "K2": C.PASS, "K3": C.PASS}


def test_extra_seeds_of_the_times_to_rest_change_nothing_else(quick, tmp_path):
    """The runs of the extra seeds (runs.REST_RUNS) are read by C8, C10a–c and C17 alone: without them every other
    claim, listed item, table and figure comes out the same (K3 lists them in a clause of its own)."""
    from granframe.paper.figures import write_figures
    from granframe.paper.tables import write_tables

    out, summary = quick
    plan, results = summary["plan"], summary["results"]
    extra = [r for r in results if r["name"] == runs.REST_RUNS]
    assert len(extra) == 3 * len(plan.rest_seeds) and {r["seed"] for r in extra} == set(plan.rest_seeds)
    assert {r["tag"] for r in extra} == set(runs.rest_points(plan)) and all(r["reason"] == "all_rest" for r in extra)
    main = [r for r in results if r["name"] != runs.REST_RUNS]
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)  # as granframe.paper.reproduce.main
        rows1, rows2 = write_tables(plan, main, tmp_path, log=lambda *a: None)
        figs = write_figures(plan, main, tmp_path, log=lambda *a: None)
        alone = C.evaluate(plan, main, rows1, rows2)
    assert repr((rows1, rows2)) == repr((summary["table1"], summary["table2"]))  # repr: NaN equals NaN
    assert figs == summary["figures"]
    for name in [*(f"{name}.png" for name in figs), "table1.md", "table1.csv", "table2.md", "table2.csv"]:
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name
    pooling = {"C8", "C10a", "C10b", "C10c", "C17"}
    assert repr([r for r in alone["claims"] if r["id"] not in pooling]) == repr(
        [r for r in summary["claims"] if r["id"] not in pooling])
    assert repr(alone["start"]) == repr(summary["start"])
    k3 = {r["id"]: r for r in summary["checks"]}["K3"]
    assert repr([r for r in alone["checks"] if r["id"] != "K3"]) == repr(
        [r for r in summary["checks"] if r["id"] != "K3"])
    assert k3["measured"].startswith({r["id"]: r for r in alone["checks"]}["K3"]["measured"] + "; over the ")
    pooled = len(plan.seeds) + len(plan.rest_seeds)
    assert "N = 500: " in (c10a := {r["id"]: r for r in summary["claims"]}["C10a"]["measured"])
    assert f"s over {pooled} seeds;" in c10a
    assert f"means over {pooled} seeds" in (out / "report.md").read_text()
    c8 = {r["id"]: r for r in summary["claims"]}["C8"]["measured"]
    assert c8 != {r["id"]: r for r in alone["claims"]}["C8"]["measured"]
    speed_runs = [r for r in results if (r["name"], r["tag"]) in {("walls_friction", 500), (runs.REST_RUNS,
                                                                                           runs.MAIN_POINT)}]
    assert f"; {sum(r['reason'] != 'collapse' for r in speed_runs)} runs (" in c8  # the extra seeds' speeds count


def test_tolerances_and_verdicts():
    rel = C.Tolerance(relative=0.1, seeds=2.0)
    assert rel.allows(8.64, 9.4, 0.0) and not rel.allows(8.64, 9.6, 0.0)
    assert rel.allows(8.64, 9.6, 0.5)  # two seed standard deviations cover it
    assert not rel.allows(8.64, float("nan"), 0.0)
    fac = C.Tolerance(factor=2.0, seeds=0.0)
    assert fac.allows(0.1, 0.05, 0.0) and fac.allows(0.1, 0.2, 0.0) and not fac.allows(0.1, 0.21, 0.0)
    claim = C.Claim("X", "-", "x = {paper} {unit}", None, "ordering", 8.64, "s", rel)
    assert claim.text == "x = 8.64 s"
    assert C.verdict(claim, M.Measured(8.7, 0.1, "", False)) == C.REPRODUCED
    assert C.verdict(claim, M.Measured(3.4, 0.1, "", True)) == C.QUALITATIVE
    assert C.verdict(claim, M.Measured(3.4, 0.1, "", False)) == C.NOT_REPRODUCED
    statement = C.Claim("Y", "-", "s", None, "criterion")
    assert C.verdict(statement, M.Measured(None, 0.0, "", True)) == C.REPRODUCED
    assert C.verdict(statement, M.Measured(None, 0.0, "", False)) == C.NOT_REPRODUCED


def test_window_end_is_the_interpolated_first_crossing():
    """The slip-dominated window ends where slip − roll crosses 0 between two samples; a later stretch with one
    sphere slipping does not extend it."""
    from granframe.paper.results import window_end

    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    slip, roll = np.array([0, 5, 3, 1, 2, 0]), np.array([10, 1, 1, 3, 1, 1])
    assert window_end(t, slip, roll) == pytest.approx(2.5)
    assert math.isnan(window_end(t, np.zeros(6), roll))


def test_claims_are_unique_and_decidable_in_the_full_plan():
    ids = [c.id for c in C.CLAIMS]
    assert len(ids) == len(set(ids))
    assert all(c.decidable(runs.FULL) for c in C.CLAIMS)
    assert all((c.paper is None) == (c.tolerance is None) for c in C.CLAIMS)


def test_report_template_types_no_number():
    """Every number of the report prose comes from a placeholder (configs or results); the template itself
    holds none apart from the paper's figure and table numbers and formula constants."""
    text = RP._template()
    names = {name for _, name, _, _ in string.Formatter().parse(text) if name}
    prose = re.sub(r"\{[^{}]*\}", "", text)
    prose = re.sub(r"Fig(ure)?s?\. \d+|Tables? I+|2-D|⟨v²⟩/2|E/E0|E0", "", prose)
    assert not re.search(r"\d", prose), re.findall(r".{20}\d.{20}", prose)
    assert {"simulation_digest", "measurement_digest", "commit", "claims_table", "start_energy"} <= names



DOCS = Path(__file__).resolve().parents[1] / "docs" / "reproduction"


def _report_provenance(text):
    """(commit, simulation digest, measurement digest) named by a generated report."""
    found = re.search(r"at git commit `([^`]+)`; digests of the\s+simulation sources \([^)]*\) `([0-9a-f]+)` and of "
                      r"the measurement\s+sources \([^)]*\) `([0-9a-f]+)`", text)
    assert found, "the report does not name its commit and source digests"
    return found.groups()


def test_committed_reproduction_belongs_to_the_sources_of_head():
    """docs/reproduction was generated from the simulation and measurement sources of this checkout, at a
    clean commit; its study (if run) from the same simulation sources. Regenerate with
    ``granframe reproduce --out docs/reproduction`` (and ``--study``) when this fails."""
    commit, simulation, measurement = _report_provenance((DOCS / "report.md").read_text())
    now = digests()
    assert not commit.endswith("-dirty"), f"docs/reproduction was generated from uncommitted sources ({commit})"
    assert (simulation, measurement) == (now["simulation"], now["measurement"]), (
        f"docs/reproduction (commit {commit}) was generated from other sources: digests {simulation}/{measurement}, "
        f"HEAD {now['simulation']}/{now['measurement']}; regenerate: granframe reproduce --out docs/reproduction")
    study = DOCS / "study" / "summary.json"
    if study.exists():
        summary = json.loads(study.read_text())
        assert summary["digests"]["simulation"] == now["simulation"], (
            f"the study in docs/reproduction (commit {summary['commit']}) ran on other simulation sources")


def test_digests_see_every_source_change(tmp_path):
    """A changed, added or renamed file of the simulation or measurement sources changes its digest only."""
    root = tmp_path / "granframe"
    for name in SIMULATION_SOURCES + MEASUREMENT_SOURCES:
        src = Path(gf.__file__).parent / name
        (shutil.copy2 if src.is_file() else shutil.copytree)(src, root / name)
    base = digests(root)
    assert base == digests()
    engine = root / "engine" / "loop.py"
    engine.write_text(engine.read_text() + "\n")
    assert digests(root)["simulation"] != base["simulation"] and digests(root)["measurement"] == base["measurement"]
    scenario = root / "paper" / "scenarios" / "walls_friction.toml"
    scenario.rename(scenario.with_name("walls.toml"))
    assert digests(root)["measurement"] != base["measurement"]


def test_report_names_its_sources(quick):
    out, _ = quick
    commit, simulation, measurement = _report_provenance((out / "report.md").read_text())
    assert (simulation, measurement) == (digests()["simulation"], digests()["measurement"])
    assert commit == git_commit()


def test_verdicts_of_a_real_reproduction_compared_with_themselves(quick):
    from granframe.paper.compare import compare_verdicts

    out, summary = quick
    text = compare_verdicts(out, out)
    n = len(summary["claims"])
    assert f"{n} of {n} claims have the same verdict in both." in text and "**differs**" not in text
    assert "(`granframe reproduce --quick` at `" in text and "seeds 1, 2)" in text
