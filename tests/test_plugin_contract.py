"""The plug-in contract: one public surface, parameters by name, a Scheduler contract both schedulers keep."""

from __future__ import annotations

import ast
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import granframe as gf
from granframe import plugin
from granframe.engine.compiled import CompiledScheduler
from granframe.engine.reference import ReferenceScheduler
from granframe.engine.scheduler import Scheduler
from granframe.physics.base import CollisionRule, nested, parameter

ROOT = Path(__file__).resolve().parents[1]
PLUGIN_MODULES = sorted(ROOT.glob("plugins/*/granframe_*.py"))
TUTORIAL = ROOT / "docs" / "tutorial" / "write-your-own-collision-rule.md"


def _granframe_imports(source: str) -> set[str]:
    """Modules of granframe that a Python source imports (``granframe`` itself included)."""
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found.update(n for n in names if n == "granframe" or n.startswith("granframe."))
    return found


def _tutorial_blocks() -> dict[str, str]:
    text = TUTORIAL.read_text()
    return dict(re.findall(r'```python title="([^"]+)"\n(.*?)```', text, re.S))


def test_the_plugins_import_only_the_plugin_surface():
    assert len(PLUGIN_MODULES) == 4
    for path in PLUGIN_MODULES:
        assert _granframe_imports(path.read_text()) == {"granframe.plugin"}, path.name


def test_the_tutorials_plugin_imports_only_the_plugin_surface():
    blocks = _tutorial_blocks()
    assert _granframe_imports(blocks["granframe_threshold.py"]) == {"granframe.plugin"}
    for name, code in blocks.items():
        assert _granframe_imports(code) <= {"granframe", "granframe.plugin"}, name


def test_everything_the_surface_names_exists():
    missing = [name for name in plugin.__all__ if not hasattr(plugin, name)]
    assert missing == []


def test_no_kernel_reads_a_parameter_by_a_literal_index():
    sources = list((ROOT / "granframe" / "physics").glob("*.py")) + PLUGIN_MODULES
    literal = re.compile(r"params\[\s*-?\d")
    offenders = [f"{p.name}:{n}" for p in sources for n, line in enumerate(p.read_text().splitlines(), 1)
                 if literal.search(line)]
    offenders += [f"tutorial:{n}" for n, line in enumerate(_tutorial_blocks()["granframe_threshold.py"].splitlines(), 1)
                  if literal.search(line)]
    assert offenders == []


def test_no_plugin_writes_its_own_params():
    for path in PLUGIN_MODULES:
        assert "def params(" not in path.read_text(), path.name


def test_builtin_parameters_have_units_and_docs():
    for cls in (gf.ConstantRestitution, gf.VelocityDependentRestitution, gf.RollingFriction,
                gf.RollingKineticFriction, gf.Walls, gf.Periodic):
        for f in cls.__attrs_attrs__:
            assert f.metadata.get("doc"), f"{cls.__name__}.{f.name} has no doc"
            if f.metadata.get("kernel") is True:
                assert f.metadata.get("units"), f"{cls.__name__}.{f.name} has no units"


# ----------------------------------------------------------------------------- the parameter index


def test_index_names_the_parameter_array():
    rule = gf.VelocityDependentRestitution(e0=0.8, v0=0.3, beta0=0.1, mu=0.2, t_contact=2e-5)
    par = type(rule).index()
    values = rule.params()
    for name in ("e0", "v0", "beta0", "mu", "t_contact"):
        assert values[getattr(par, name)] == getattr(rule, name)
    sub = gf.RollingKineticFriction(mu_r=0.01, mu_k=0.3, g=9.0, rolling_law="force")
    p, idx = sub.params(), type(sub).index()
    assert p[idx.kinetic_deceleration] == pytest.approx(0.3 * 9.0, rel=1e-15)
    assert p[idx.rolling_deceleration] == pytest.approx(0.01 * 9.0 / 1.4, rel=1e-15)


def test_a_subclass_keeps_its_bases_positions_and_a_nested_rule_follows():
    import attrs

    @attrs.define(frozen=True)
    class Extended(gf.RollingKineticFriction):
        extra: float = parameter(7.0, units="1", doc="an extra parameter")

    base, ext = gf.RollingKineticFriction.index(), Extended.index()
    for name in base._fields:
        assert getattr(ext, name) == getattr(base, name)
    assert Extended().params()[ext.extra] == 7.0

    @attrs.define(frozen=True)
    class Wrapper(CollisionRule):
        gain: float = parameter(2.0, units="1", doc="a gain")
        inner: CollisionRule = nested(attrs.Factory(gf.ConstantRestitution), kind=CollisionRule, doc="inner rule")

        def kernels(self):
            return self.inner.kernels()

    w = Wrapper(inner=gf.ConstantRestitution(0.5, 0.25))
    idx = Wrapper.index()
    assert w.params()[idx.gain] == 2.0
    np.testing.assert_array_equal(w.params()[idx.inner:], gf.ConstantRestitution(0.5, 0.25).params())


def test_walls_refuse_two_wall_rules():
    with pytest.raises(ValueError, match="alpha.*rule"):
        gf.Walls((1.0, 1.0), alpha=0.5, rule=gf.ConstantRestitution(0.9))
    assert gf.Walls((1.0, 1.0), alpha=0.5, beta=0.2).wall_rule == gf.ConstantRestitution(0.5, 0.2)
    assert gf.Walls((1.0, 1.0), rule=gf.ConstantRestitution(0.9)).wall_rule == gf.ConstantRestitution(0.9)


def test_conserves_energy_only_for_elastic_physics():
    box = (0.05, 0.05)
    start = gf.lattice_state(9, size=box, radius=0.002, rms_speed=0.1, seed=1)
    elastic = gf.Simulation(start, gf.ConstantRestitution(1, -1), gf.NoSubstrate(), gf.Periodic(box))
    assert elastic.conserves_energy
    for collision, substrate, boundary in (
            (gf.ConstantRestitution(1, 1), gf.NoSubstrate(), gf.Periodic(box)),  # the projection drops energy
            (gf.ConstantRestitution(1, -1), gf.RollingFriction(), gf.Periodic(box)),
            (gf.ConstantRestitution(1, -1), gf.NoSubstrate(), gf.Walls(box, alpha=0.9))):
        assert not gf.Simulation(start, collision, substrate, boundary).conserves_energy


# ----------------------------------------------------------------------------- the Scheduler contract


def test_the_scheduler_contract_is_complete():
    for cls in (CompiledScheduler, ReferenceScheduler):
        assert issubclass(cls, Scheduler)
        assert not getattr(cls, "__abstractmethods__", None), cls.__abstractmethods__


@pytest.mark.parametrize("scheduler", ["compiled", "reference"])
def test_checkpoint_round_trip_under_both_schedulers(scheduler):
    box = (0.04, 0.04)
    start = gf.lattice_state(16, size=box, radius=0.002, rms_speed=0.3, seed=4)

    def build():
        return gf.Simulation(start, gf.ConstantRestitution(0.8, 0.1), gf.RollingKineticFriction(),
                             gf.Walls(box, alpha=0.7), scheduler=scheduler)

    straight = build()  # the same run, continued without a checkpoint
    straight.run(until=0.1)
    straight.run(until=0.3)
    halfway = build()
    halfway.run(until=0.1)
    saved = halfway.checkpoint_state()
    resumed = build()
    resumed.restore(saved)
    assert resumed.time == 0.1 and resumed.event_counts == halfway.event_counts
    resumed.run(until=0.3)
    assert resumed.event_counts == straight.event_counts
    np.testing.assert_array_equal(resumed.state.table, straight.state.table)
    assert resumed.ledger == straight.ledger
    assert resumed.last_event == straight.last_event
    assert math.isfinite(resumed.ledger["balance"])


def test_a_checkpoint_of_the_other_scheduler_is_refused():
    box = (0.04, 0.04)
    start = gf.lattice_state(4, size=box, radius=0.002, rms_speed=0.3, seed=4)
    args = (start, gf.ConstantRestitution(), gf.NoSubstrate(), gf.Walls(box))
    saved = gf.Simulation(*args, scheduler="reference").checkpoint_state()
    with pytest.raises(ValueError, match="not a compiled-scheduler state"):
        gf.Simulation(*args).restore(saved)


_INDEX_TYPES = """
import json
import granframe as gf
from granframe.engine.compiled import wall_rule_of

rule, substrate = gf.VelocityDependentRestitution(), gf.RollingKineticFriction()
walls = gf.Walls((0.05, 0.05), alpha=0.9, beta=-0.85)
sim = gf.Simulation(gf.lattice_state(30, size=(0.05, 0.05), rms_speed=0.5, seed=2), rule, substrate, walls)
sim.run(until_rest=True)
indices = {  # kernel: positions of its index arguments
    "pair": (rule.kernels()["pair"], (1, 2)), "wall": (wall_rule_of(rule, walls).kernels()["wall"], (1,)),
    "begin": (substrate.kernels()["begin"], (1,)), "end": (substrate.kernels()["end"], (1, 2)),
    "wall_time": (walls.kernels()["wall_time"], (1,)), "wall_normal": (walls.kernels()["wall_normal"], (1, 2)),
}
print(json.dumps({"events": sim.event_counts,
                  "types": {name: [[str(signature[k]) for k in positions] for signature in dispatcher.signatures]
                            for name, (dispatcher, positions) in indices.items()}}))
"""


def test_kernels_receive_row_indices_as_int64(tmp_path):
    """The loop's tables hold int32, but every row, wall and phase index reaches a plug-in kernel as int64.

    A kernel that builds a tuple of (i, ...) and (j, ...) needs both of one type, and one type means one
    compiled version of each kernel. A kernel's types are known only in a process that compiles the loop
    calling it (a loop loaded from numba's cache types nothing), so the loop is generated afresh in a
    child process: its own loop directory, the suite's numba cache for the kernels themselves, and no
    compile helper (granframe.engine.ahead), which would type some of the kernels in a process of its own.
    """
    env = {**os.environ, "GRANFRAME_CACHE_DIR": str(tmp_path / "gf"), "GRANFRAME_COMPILE_HELPER": "0"}
    out = subprocess.run([sys.executable, "-c", _INDEX_TYPES], env=env, capture_output=True, text=True, check=True)
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen["events"]["pair"] and seen["events"]["wall"] and seen["events"]["stop"]
    for name, signatures in seen["types"].items():
        assert signatures, name  # compiled by this run's loop
        for types in signatures:
            assert all(t == "int64" for t in types), (name, types)
