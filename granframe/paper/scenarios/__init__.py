"""The paper's scenarios as run configurations shipped with granframe (package data).

Each ``<name>.toml`` beside this module is a complete granframe run configuration (SI units) for
one scenario of the paper; the reproduction runs it for several seeds and sizes by overriding
entries. They are read with :mod:`importlib.resources`, so ``granframe reproduce`` works from an
installed wheel as well as from a checkout.
"""

from __future__ import annotations

from importlib import resources

from ...config import load_config, parse_toml, with_overrides

#: every scenario of the reproduction, by file name (without ``.toml``)
NAMES = ("walls_friction", "no_friction", "constant_elastic_walls", "constant_inelastic_walls",
         "periodic_friction", "table1_constant_0_1", "table1_constant_1_m1")


def text(name: str) -> str:
    """The TOML text of scenario ``name``."""
    if name not in NAMES:
        raise ValueError(f"scenario = {name!r} is not a paper scenario: choose one of {', '.join(NAMES)}")
    return resources.files(__name__).joinpath(f"{name}.toml").read_text(encoding="utf-8")


def load_scenario(name: str) -> dict:
    """The TOML data of scenario ``name``, validated by :func:`granframe.load_config`."""
    data = parse_toml(text(name), f"granframe/paper/scenarios/{name}.toml")
    load_config(data)
    return data


def override(data: dict, *, seed=None, n=None, collisions_per_particle=None, rms_speed=None, until=None) -> dict:
    """A copy of config data with the given entries replaced (None: keep)."""
    keys = {"seed": seed, "particles.n": n, "particles.initial.collisions_per_particle": collisions_per_particle,
            "particles.initial.rms_speed": rms_speed, "run.until": until}
    return with_overrides(data, {k: v for k, v in keys.items() if v is not None})
