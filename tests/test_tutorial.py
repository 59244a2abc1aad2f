"""The tutorial docs/tutorial/write-your-own-collision-rule.md works as printed.

Every code block that carries a file name (```python title="name.py"```) is written to a fresh
folder; the rule module is imported from there, the example script is run, the tutorial's own
tests are called, and its pyproject's entry point is installed (as a dist-info folder, the way pip
leaves it) so that the registry and a config file find the rule by name.
"""

import configparser
import re
import runpy
import sys
import tomllib

import numpy as np
import pytest

from granframe.physics import registry
from granframe.config import load_config

from conftest import TUTORIAL
from conftest import tutorial_blocks as blocks


@pytest.fixture(scope="module")
def plugin_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("granframe-threshold")
    for lang, title, code in blocks():
        if title:
            (root / title).write_text(code, encoding="utf-8")
    sys.path.insert(0, str(root))
    yield root
    sys.path.remove(str(root))
    for name in ("granframe_threshold", "test_threshold"):
        sys.modules.pop(name, None)
    registry.refresh()


def test_tutorial_has_the_files_it_promises():
    titles = [t for _, t, _ in blocks() if t]
    assert titles == ["granframe_threshold.py", "try_it.py", "test_threshold.py", "pyproject.toml"]


def test_rule_validates_as_the_text_says(plugin_dir):
    from granframe_threshold import ThresholdRestitution

    quoted = re.search(r"raises\n`ValueError: (.*?)`", TUTORIAL.read_text(encoding="utf-8")).group(1)
    with pytest.raises(ValueError) as err:
        ThresholdRestitution(alpha=1.5)
    assert str(err.value) == quoted


def test_example_runs_and_balances_energy(plugin_dir, capsys):
    out = runpy.run_path(str(plugin_dir / "try_it.py"))
    ledger = out["sim"].ledger
    assert abs(ledger["balance"]) < 1e-12 * ledger["initial"]
    assert 0 < ledger["kinetic"] < ledger["initial"]
    assert ledger["pair_collisions"] > 0 and ledger["wall_collisions"] > 0
    assert "E(1 s)/E(0)" in capsys.readouterr().out


def test_tutorial_tests_pass(plugin_dir):
    mod = runpy.run_path(str(plugin_dir / "test_threshold.py"))
    tests = [f for name, f in mod.items() if name.startswith("test_")]
    assert len(tests) == 2
    for test in tests:
        test()


def test_elastic_below_threshold_in_the_loop(plugin_dir):
    """A sphere bouncing between walls slower than v_elastic keeps its speed; a faster one loses it."""
    import granframe as gf
    from granframe_threshold import ThresholdRestitution

    rule = ThresholdRestitution(alpha=0.5, v_elastic=0.1)
    for speed, factor in ((0.05, 1.0), (0.4, 0.5)):
        sim = gf.Simulation(gf.State([[0.05, 0.05]], [[speed, 0.0]]), rule, gf.NoSubstrate(),
                            gf.Walls((0.1, 0.1), rule=rule))
        while sim.event_counts["wall"] < 1:
            sim.run(max_events=1)
        assert sim.state.velocities[0, 0] == pytest.approx(-factor * speed, rel=1e-12)


def test_entry_point_makes_it_a_registered_plugin(plugin_dir):
    project = tomllib.loads((plugin_dir / "pyproject.toml").read_text())
    info = plugin_dir / "granframe_threshold-0.1.0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['project']['name']}\nVersion: 0.1.0\n")
    eps = configparser.ConfigParser()
    for group, entries in project["project"]["entry-points"].items():
        eps[group] = entries
    with open(info / "entry_points.txt", "w") as fh:
        eps.write(fh)
    registry.refresh()
    from granframe_threshold import ThresholdRestitution

    assert registry.lookup("collision", "threshold") is ThresholdRestitution
    entry = next(e for e in registry.describe_all() if e["name"] == "threshold")
    assert entry["distribution"] == "granframe-threshold"
    assert {p["name"]: p["units"] for p in entry["parameters"]} == {"alpha": "1", "beta": "1", "v_elastic": "m/s"}
    config = next(code for lang, title, code in blocks() if lang == "toml" and not title)
    cfg = load_config(tomllib.loads(config))
    assert cfg.collision == ThresholdRestitution(alpha=0.5, v_elastic=1e-3)
    np.testing.assert_array_equal(cfg.collision.params(), [0.5, -1.0, 1e-3])
