"""Entry-point discovery: built-ins are registered like plug-ins; a new distribution is found lazily."""

import sys
import textwrap

import pytest

from granframe.physics import registry
from granframe.physics.boundary import Walls
from granframe.physics.collision import ConstantRestitution
from granframe.physics.base import CollisionRule


def test_builtins_are_registered_by_name():
    assert {"constant", "velocity_dependent"} <= set(registry.names("collision"))
    assert {"none", "rolling", "rolling_kinetic"} <= set(registry.names("substrate"))
    assert {"walls", "periodic"} <= set(registry.names("boundary"))
    assert registry.lookup("collision", "constant") is ConstantRestitution
    assert registry.lookup("boundary", "walls") is Walls


def test_unknown_names_list_the_choices():
    with pytest.raises(ValueError, match="not a registered collision strategy: choose one of .*constant"):
        registry.lookup("collision", "no_such_rule")
    with pytest.raises(ValueError, match="unknown strategy kind 'walls'"):
        registry.names("walls")


def test_describe_all_lists_builtins_with_parameters():
    entries = {(e["kind"], e["name"]): e for e in registry.describe_all()}
    const = entries[("collision", "constant")]
    assert const["class"] == "granframe.physics.collision:ConstantRestitution"
    assert const["distribution"] == "granframe"
    assert const["summary"].startswith("Constant normal restitution")
    params = {p["name"]: p for p in const["parameters"]}
    assert list(params) == ["alpha", "beta", "t_contact", "sustained_wall"]
    assert params["sustained_wall"]["default"] == "stop" and "'slide'" in params["sustained_wall"]["doc"]
    assert params["alpha"]["default"] == 1.0 and params["beta"]["default"] == -1.0
    assert params["t_contact"]["units"] == "s" and "sustained contacts" in params["t_contact"]["doc"]
    walls = {p["name"]: p for p in entries[("boundary", "walls")]["parameters"]}
    assert walls["size"]["required"] and walls["size"]["default"] is None
    assert not walls["rule"]["required"]  # computed from alpha, beta
    rk = {p["name"]: p for p in entries[("substrate", "rolling_kinetic")]["parameters"]}
    assert rk["mu_k"]["doc"].startswith("kinetic (sliding) friction") and rk["mu_k"]["units"] == "1"
    kinds = [e["kind"] for e in registry.describe_all()]
    assert kinds == sorted(kinds, key=list(registry.GROUPS).index)


@pytest.fixture
def fake_distribution(tmp_path, monkeypatch):
    """A distribution on sys.path that registers a rule, as ``pip install`` would leave it."""
    (tmp_path / "fake_rule_mod.py").write_text(textwrap.dedent('''
        import attrs
        import numpy as np
        from granframe.physics.base import CollisionRule
        from granframe.core.validation import in_range

        @attrs.define(frozen=True)
        class HalfRule(CollisionRule):
            """A test rule."""
            alpha: float = attrs.field(default=0.5, validator=in_range(0, 1),
                                       metadata={"doc": "normal restitution", "units": "1"})

            def kernels(self):
                return {}

            def params(self):
                return np.array([self.alpha])
    '''))
    (tmp_path / "broken_mod.py").write_text("raise ImportError('needs a missing library')\n")
    info = tmp_path / "fake_rule-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-rule\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(
        "[granframe.collision_rules]\nhalf = fake_rule_mod:HalfRule\nbroken = broken_mod:Nothing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.refresh()
    yield
    monkeypatch.undo()
    for mod in ("fake_rule_mod", "broken_mod"):
        sys.modules.pop(mod, None)
    registry.refresh()


def test_new_distribution_is_discovered_after_refresh(fake_distribution):
    assert "half" in registry.names("collision")
    assert "fake_rule_mod" not in sys.modules  # listing names imports nothing
    cls = registry.lookup("collision", "half")
    assert issubclass(cls, CollisionRule) and cls().alpha == 0.5
    assert registry.lookup("collision", "half") is cls  # cached
    entries = {e["name"]: e for e in registry.describe_all() if e["kind"] == "collision"}
    half = entries["half"]
    assert half["distribution"] == "fake-rule"
    assert half["parameters"] == [{"name": "alpha", "default": 0.5, "required": False, "units": "1",
                                   "doc": "normal restitution"}]
    # a broken plug-in is reported, and the others are still listed
    assert "ImportError: needs a missing library" in entries["broken"]["error"]
    assert "constant" in entries


def test_refresh_forgets_uninstalled_distributions(fake_distribution, monkeypatch):
    assert "half" in registry.names("collision")
    monkeypatch.undo()
    registry.refresh()
    assert "half" not in registry.names("collision")
