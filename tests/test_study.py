"""granframe.paper.study: the sensitivity study's settings, its sweep file, the observables read from a run
file, the sustained contacts counted in a stepped run, the wall rules' accumulation verdicts, and the joint
search for the setting closest to the paper. Cost: ~25 s (two short runs of 40-60 spheres)."""

import math

import numpy as np
import pytest

import granframe as gf
from granframe.config import parse_toml
from granframe.paper import claims as C
from granframe.paper import study as S
from granframe.paper import study_results as SR
from granframe.workflow import expand, run


@pytest.fixture(scope="module")
def points():
    return S.variants(0.77)


def slide_label(points):
    return next(p.label for p in points if p.axis == S.WALL_RULE_AXIS)


def test_every_setting_is_a_valid_config_of_the_sweep(points):
    """The sweep file round-trips through TOML and the sweep validates every run's config."""
    data = parse_toml(S.sweep_toml(S.sweep_data(points, seeds=(1, 2), sizes=(500, 1600))), "study")
    specs = expand(data)
    assert len(specs) == len(points) * 2 * 2
    cfgs = [gf.load_config(parse_toml(s.config_text, s.name)) for s in specs]
    base = cfgs[0]
    assert base.boundary.wall_rule == gf.ConstantRestitution(0.9, -0.85)  # the scenario's walls
    by_label = {points[s.point // 2].label: c for s, c in zip(specs, cfgs)}
    assert type(by_label["velocity-dependent (the pair rule)"].boundary.wall_rule).__name__ == \
        "VelocityDependentRestitution"
    assert by_label["α_w = 0.8"].boundary.wall_rule.alpha == 0.8
    t_small = by_label[f"{base.collision.t_contact / 10:g} s (pairs and walls)"]
    assert t_small.collision.t_contact == t_small.boundary.wall_rule.t_contact == base.collision.t_contact / 10
    assert by_label["(5/7) μ_r g"].substrate.rolling_law == "force"
    slide = by_label["slides along the wall (sustained_wall = slide)"]
    assert slide.boundary.wall_rule.sustained_wall == "slide" and base.boundary.wall_rule.sustained_wall == "stop"
    assert slide.collision == base.collision  # only the wall rule changes
    assert {p.axis for p in points} >= {"start", "rolling law", "e0", "v0", "β0", "Walton μ", "walls",
                                        "thermalisation", "μ_k", "t_contact", S.WALL_RULE_AXIS}
    assert [p.label for p in S.wall_rules(points)] == [points[0].label, slide_label(points)]
    assert all(len([p for p in points if p.axis == a]) >= 1 for a in {p.axis for p in points})


def test_combined_variants_apply_dotted_wall_keys_to_a_whole_wall_table(points):
    vd = next(p for p in points if p.label.startswith("velocity-dependent"))
    small_t = next(p for p in points if p.axis == "t_contact")
    merged = S.combine([small_t.overrides, vd.overrides])
    assert list(merged)[0] == "boundary.rule"
    data = parse_toml(S.sweep_toml(S.sweep_data([S.Variant("x", "y", merged)], seeds=(1,), sizes=(500,))), "x")
    cfg = gf.load_config(parse_toml(expand(data)[0].config_text, "x"))
    assert type(cfg.boundary.wall_rule).__name__ == "VelocityDependentRestitution"
    assert cfg.boundary.wall_rule.t_contact == small_t.overrides["boundary.rule.t_contact"]


def test_disk_check_refuses_what_the_disk_cannot_hold(tmp_path):
    assert S.check_disk(tmp_path, 1, 1, (500,)) == S.BYTES_PER_RUN[500]
    with pytest.raises(OSError, match="GB are free"):
        S.check_disk(tmp_path, 10**9, 5)


def test_observables_of_a_run_file(tmp_path):
    cfg = {"seed": 4, "particles": {"n": 60, "initial": {"kind": "paper", "collisions_per_particle": 20,
                                                           "calibration": "field_max", "max_speed": 0.5}},
           "boundary": {"type": "walls", "size": [0.1, 0.1], "alpha": 0.9, "beta": -0.85},
           "run": {"until_rest": True}, "output": {"every": 0.02, "observables_every": 0.001}}
    path = run(cfg, tmp_path / "r.h5", quiet=True)
    got = SR.observe(path)
    assert set(got) == SR.OBSERVED
    assert got["n"] == 60 and got["t_rest"] > 0 and 0 < got["final_d"] < 1.5
    assert 0 < got["slip_peak"] < got["t_rest"]
    assert len(got["rate_curve"]) == SR.RATE_GRID.size - 1 and max(got["rate_curve"]) > 0
    assert min(got["rate_curve"]) >= 0  # the kinetic energy never rises
    assert got["wall_pair"] > 0 and got["events"] > 100
    assert (got["arrow_1"] > 0) == (got["t_rest"] > 1.18)


def _rows(values):
    """Synthetic study rows: {(axis, label): {key@n: value}} for 3 seeds with a small spread (no rate curves:
    the −dE/dt targets drop out of the search)."""
    rows = []
    for (axis, label), obs in values.items():
        for seed in (1, 2, 3):
            for key, n, *_ in SR.OBSERVABLES:
                if key in ("rate_peak", "rate_ratio"):
                    continue
                rows.append({"axis": axis, "label": label, "seed": seed, "n": n,
                             key: obs.get(f"{key}@{n}", 1.0) * (1 + 0.001 * seed)})
    merged = {}
    for r in rows:
        merged.setdefault((r["axis"], r["label"], r["seed"], r["n"]), {}).update(r)
    return list(merged.values())


def test_closest_setting_combines_the_variants_that_reach_the_paper():
    """Two axes: one doubles t_rest (N = 500), the other triples t_rest (N = 1600); the paper is reached by
    taking both, and the search must find that combination and predict the paper's values."""
    paper = {c.id: c.paper for c in C.CLAIMS}
    base = {"t_rest@500": paper["C10a"] / 2, "t_rest@1600": paper["C10b"] / 3, "arrow_1@500": paper["C14a"],
            "arrow_2@500": paper["C14b"], "slip_peak@500": paper["C2"], "window_end@500": paper["C4"]}
    points = [S.Variant("paper scenario", "base"), S.Variant("a", "a1"), S.Variant("a", "a2"), S.Variant("b", "b1")]
    rows = _rows({("paper scenario", "base"): base,
                  ("a", "a1"): {**base, "t_rest@500": paper["C10a"]},
                  ("a", "a2"): {**base, "arrow_1@500": paper["C14a"] * 3},
                  ("b", "b1"): {**base, "t_rest@1600": paper["C10b"]}})
    best = SR.closest_settings(rows, points)
    for name in SR.TARGETS:
        assert [(v.axis, v.label) for v in best[name]["variants"]] == [("a", "a1"), ("b", "b1")]
        assert best[name]["distance"] < 0.05 < 1 < best[name]["base_distance"]
        assert best[name]["predicted"]["t_rest@500"] == pytest.approx(paper["C10a"], rel=0.01)
    assert math.isclose(best["all"]["predicted"]["t_rest@1600"], paper["C10b"], rel_tol=0.01)
    verdicts = SR.verdicts(rows, "a", "a1")
    assert verdicts["C10a"]["verdict"] == C.REPRODUCED and verdicts["C10b"]["verdict"] != C.REPRODUCED
    assert np.isfinite(verdicts["C10a"]["std"])


def test_sustained_contacts_are_counted_in_a_stepped_run(tmp_path):
    """_count_sustained steps a small pressed packing (friction, walls, long t_contact) to rest: its counts are
    those of measure_collision_losses and the energy they remove lies between 0 and E0 (t_contact = 10 ms:
    sustained contacts at walls as well as between pairs; walls of α_w = 0.3, against which a sphere's spin
    drives it back after a bounce, so that every realisation has some: 9–16 in seeds 1–4, where α_w = 0.9 had
    0–4)."""
    cfg = {"seed": 1, "particles": {"n": 60, "initial": {"kind": "paper", "collisions_per_particle": 20}},
           "collision": {"type": "velocity_dependent", "t_contact": 1e-2},
           "boundary": {"type": "walls", "size": [0.06, 0.06],
                        "rule": {"type": "constant", "alpha": 0.3, "beta": -0.85, "t_contact": 1e-2}},
           "run": {"until_rest": True}}
    from granframe.config import to_toml
    from granframe.paper.appendix import measure_collision_losses
    from granframe.workflow import build_state

    name, got = S._count_sustained(("small", to_toml(gf.load_config(cfg))))
    assert name == "small" and got["stop"] in ("all_rest", "energy")
    assert got["sustained_wall"] > 0 and got["sustained_pair"] > 0
    assert 0 < got["sustained_wall_energy"] + got["sustained_pair_energy"] < got["e0"]
    c = gf.load_config(cfg)
    rec = measure_collision_losses(gf.Simulation.from_config(c, build_state(c)), until_rest=True)
    for kind, label in ((0, "pair"), (1, "wall")):
        assert got[f"sustained_{label}"] == int(np.sum(rec["sustained"] & (rec["kind"] == kind)))


def test_accumulation_verdicts_per_wall_rule(points):
    """C1 (friction part) and C13 per wall rule from the rows; a size missing leaves C13 undecided."""
    rules = S.wall_rules(points)
    rows = []
    for v, final in ((rules[0], 0.6), (rules[1], 0.95)):
        for n in SR.ACCUMULATION_SIZES:
            for seed in (1, 2):
                rows.append({"axis": v.axis, "label": v.label, "seed": seed, "n": n, "final_d": final,
                             "t_rest": 3.0})
    counts = {(v.axis, v.label, seed): {"e0": 0.1, "sustained_pair": 2, "sustained_wall": 5,
                                        "sustained_pair_energy": 0.001, "sustained_wall_energy": 0.004}
              for v in rules for seed in (1, 2)}
    SR.add_sustained(rows, counts, 500)
    r500 = next(r for r in rows if r["n"] == 500)
    assert r500["sustained_wall"] == 5 and r500["sustained_energy"] == pytest.approx(0.05)
    assert "sustained_wall" not in next(r for r in rows if r["n"] == 50)
    acc = SR.accumulation(rows, rules)
    assert (acc[rules[0].label]["C1"], acc[rules[0].label]["C13"]) == (C.REPRODUCED, C.REPRODUCED)
    assert (acc[rules[1].label]["C1"], acc[rules[1].label]["C13"]) == (C.NOT_REPRODUCED, C.NOT_REPRODUCED)
    assert acc[rules[0].label]["sustained"]["sustained_wall"][0] == 5
    rows = [r for r in rows if r["n"] != 50]
    assert SR.accumulation(rows, rules)[rules[0].label]["C13"] == C.NOT_DECIDED


def test_runs_of_other_simulation_sources_are_not_resumed(tmp_path, monkeypatch):
    """The first study in a runs folder records the simulation sources; a later one with other sources is
    refused (its results would mix two engines) instead of summarising the old runs under the new digest."""
    from granframe.paper import provenance

    assert S.check_provenance(tmp_path) == provenance.digests()["simulation"]
    assert S.check_provenance(tmp_path) == provenance.digests()["simulation"]  # the same sources: resumed
    monkeypatch.setattr(provenance, "digests", lambda: {"simulation": "0" * 16, "measurement": "0" * 16})
    with pytest.raises(ValueError, match="give --runs a new folder"):
        S.check_provenance(tmp_path)
