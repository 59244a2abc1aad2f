"""Config files: defaults, round trip through the resolved TOML, one-line errors naming the key."""

import re
from pathlib import Path

import pytest

import granframe.config as C
from granframe.config.toml import field_types, strategy_kind
import granframe.workflow as W
from granframe.physics import registry
from granframe.physics.boundary import Periodic, Walls
from granframe.physics.collision import ConstantRestitution, VelocityDependentRestitution
from granframe.physics.substrate import RollingKineticFriction

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_are_the_paper_setup():
    cfg = C.load_config({})
    assert cfg.particles.n == 500 and cfg.particles.diameter == 0.005
    assert cfg.collision == VelocityDependentRestitution()
    assert cfg.substrate == RollingKineticFriction(mu_r=0.0025, mu_k=0.232)
    assert cfg.boundary == Walls((0.25, 0.25), alpha=0.9, beta=-0.85)
    assert cfg.run.until_rest and cfg.run.stop_ratio == 1e-10
    # steel: 7850 kg/m³ × 4/3 π (2.5 mm)³
    assert cfg.particles.particle_mass == pytest.approx(7850 * 4 / 3 * 3.141592653589793 * 0.0025**3, rel=1e-15)


def test_round_trip_of_every_example_and_nested_strategies(tmp_path):
    files = sorted((ROOT / "examples").rglob("*.toml"))
    assert files
    for path in files:
        data = C.parse_toml(path.read_text())
        data.pop("sweep", None)
        cfg = C.load_config(data)
        assert C.load_config(C.parse_toml(C.to_toml(cfg))) == cfg, path
    text = """
[collision]
type = "constant"
alpha = 0.5
[boundary]
type = "walls"
size = [0.1, 0.2]
[boundary.rule]
type = "velocity_dependent"
e0 = 0.7
[run]
until = 1.0
"""
    cfg = C.load_config(C.parse_toml(text))
    assert cfg.collision == ConstantRestitution(alpha=0.5)
    assert cfg.boundary.rule == VelocityDependentRestitution(e0=0.7) and cfg.boundary.size == (0.1, 0.2)
    assert cfg.run.until == 1.0 and not cfg.run.until_rest
    path = tmp_path / "c.toml"
    path.write_text(C.to_toml(cfg))
    assert C.load_config(path) == cfg


@pytest.mark.skipif("tc" not in registry.names("collision"), reason="TC plug-in not installed")
def test_plugin_rule_wrapping_an_inner_rule():
    cfg = C.load_config({"collision": {"type": "tc", "t_c": 2e-5, "inner": {"type": "constant", "alpha": 0.6}},
                         "run": {"until": 1.0}})
    assert cfg.collision.inner == ConstantRestitution(alpha=0.6) and cfg.collision.t_c == 2e-5
    assert C.load_config(C.parse_toml(C.to_toml(cfg))) == cfg
    with pytest.raises(C.ConfigError, match=r"^collision\.inner\.alpha = 2\.0 is out of range"):
        C.load_config({"collision": {"type": "tc", "inner": {"type": "constant", "alpha": 2.0}}})


@pytest.mark.parametrize("data, message", [
    ({"collision": {"type": "constant", "alpha": 1.5}}, "collision.alpha = 1.5 is out of range: allowed 0 ≤ alpha ≤ 1"),
    ({"collision": {"type": "constant", "alfa": 0.5}},
     "collision.alfa is not a parameter of collision type 'constant'"),
    ({"collision": {"type": "nope"}}, "collision.type = 'nope' is not a registered collision strategy"),
    ({"collision": {"alpha": 0.5}}, "collision.type is missing"),
    # the keys of version 0.1 (rule, model, kind) name the new one
    ({"collision": {"rule": "constant"}},
     "collision.rule is the old name of the strategy key: write type = 'constant'"),
    ({"substrate": {"model": "none"}}, "substrate.model is the old name of the strategy key: write type = 'none'"),
    ({"boundary": {"kind": "walls", "size": [0.1, 0.1]}},
     "boundary.kind is the old name of the strategy key: write type"),
    ({"boundary": {"type": "walls", "size": [0.1, 0.1], "rule": {"rule": "constant"}}},
     "boundary.rule.rule is the old name of the strategy"),
    ({"substrate": {"type": "rolling_kinetic", "mu_k": -0.1}}, "substrate.mu_k = -0.1 is out of range"),
    ({"boundary": {"type": "walls", "size": [0.1, 0.1], "rule": {"type": "constant", "beta": 2}}},
     "boundary.rule.beta = 2.0 is out of range: allowed -1 ≤ beta ≤ 1"),
    ({"boundary": {"type": "periodic"}}, "boundary.size is missing: a required parameter of boundary type 'periodic'"),
    ({"particles": {"n": 0}}, "particles.n = 0 is out of range: allowed integer n ≥ 1"),
    ({"particles": {"n": 2.5}}, "particles.n = 2.5 is not an integer"),
    ({"particles": {"diameter": "5 mm"}}, "particles.diameter = '5 mm' is not a number"),
    ({"particles": {"colour": "red"}}, "particles.colour is not a known key"),
    ({"particles": {"initial": {"kind": "grid"}}}, "particles.initial.kind = 'grid' is not allowed"),
    ({"particles": {"initial": {"kind": "file"}}}, "particles.initial.path is missing"),
    ({"run": {"stop_ratio": 1.0, "until_rest": True}}, "run.stop_ratio = 1.0 is out of range"),
    ({"run": {}}, "run.until is missing: set until (s) or until_rest = true"),
    ({"run": {"max_events": 10}}, "run.until is missing: set until (s) or until_rest = true"),
    ({"run": {"until_rest": "yes"}}, "run.until_rest = 'yes' is not true or false"),
    ({"output": {"every": 0}}, "output.every = 0.0 is out of range"),
    ({"output": {"every": 0.01, "observables_every": 0.02}}, "output.observables_every = 0.02 is out of range"),
    ({"output": {"what": ["position", "force"]}}, "output.what = ['position', 'force'] is not allowed"),
    ({"seed": -1}, "seed = -1 is out of range"),
    ({"sed": 1}, "sed is not a known key: allowed keys are seed, particles"),
])
def test_bad_configs_give_one_line_errors_naming_the_key(data, message):
    with pytest.raises(C.ConfigError) as info:
        C.load_config(data)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(message), text


def test_toml_syntax_and_missing_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[particles\nn = 3\n")
    with pytest.raises(C.ConfigError, match=r"bad\.toml: invalid TOML"):
        C.load_config(bad)
    with pytest.raises(C.ConfigError, match="cannot read config file"):
        C.load_config(tmp_path / "missing.toml")


def test_relative_initial_file_is_taken_from_the_config_folder(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "c.toml"
    path.write_text('[particles.initial]\nkind = "file"\npath = "start.npz"\n[run]\nuntil = 1.0\n')
    assert C.load_config(path).particles.initial.path == str(tmp_path / "sub" / "start.npz")


def test_same_seed_same_state_other_seed_other_state():
    small = {"particles": {"n": 12, "initial": {"kind": "paper", "collisions_per_particle": 5}},
             "boundary": {"type": "walls", "size": [0.04, 0.04]}, "run": {"until": 1.0}}
    a = W.build_state(C.load_config({**small, "seed": 5}))
    b = W.build_state(C.load_config({**small, "seed": 5}))
    c = W.build_state(C.load_config({**small, "seed": 6}))
    assert (a.table == b.table).all() and not (a.table == c.table).all()
    sim = W.build_simulation({**small, "seed": 5})
    assert (sim.state.positions == a.positions).all() and sim.boundary.size == (0.04, 0.04)
    import granframe as gf

    same = gf.Simulation.from_config(gf.load_config({**small, "seed": 5}))
    assert (same.state.table == sim.state.table).all()


def test_config_reference_page_is_in_sync():
    """docs/user-guide/config-reference.md carries the tables generated from the attrs classes.

    Regenerate with: python -c "import granframe.config as c; c.write_reference('docs/user-guide/config-reference.md')"
    """
    page = (ROOT / "docs" / "user-guide" / "config-reference.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- reference:start -->\n(.*)\n<!-- reference:end -->", page, re.S)
    assert block, "markers missing"
    assert block.group(1) == C.reference_markdown()
    # and every documented section key exists in the schema (catches hand edits around the tables)
    for name in ("seed", "particles", "collision", "substrate", "boundary", "run", "output"):
        assert f"| `{name}` |" in block.group(1)


def test_reference_shows_units_and_doc_of_every_builtin_strategy_field():
    missing = []
    for entry in registry.describe_all():
        if not entry["class"].startswith("granframe."):
            continue
        cls = registry.lookup(entry["kind"], entry["name"])
        nested = {name for name, tp in field_types(cls).items() if strategy_kind(tp)}
        for p in entry["parameters"]:
            if not p["doc"] or (p["units"] is None and p["name"] not in nested):
                missing.append(f"{entry['kind']} {entry['name']}.{p['name']}")
    assert missing == []
    reference = C.reference_markdown()
    assert "| `mu_k` | float | `0.232` | 1 |" in reference and "| `t_contact` | float | `1e-05` | s |" in reference
