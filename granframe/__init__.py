"""granframe: exact event-driven simulation of spheres sliding and rolling on a substrate.

Compose a :class:`Simulation` from a :class:`State` and three strategies — a collision rule, a
substrate model and a boundary — and run it. All quantities are SI (m, s, kg, rad).
"""

__version__ = "0.1.0"

from ._lazy import lazy_names as _lazy_names
from .core.errors import InelasticCollapseError
from .physics.boundary import Periodic, Walls
from .physics.collision import ConstantRestitution, VelocityDependentRestitution
from .physics.substrate import NoSubstrate, RollingFriction, RollingKineticFriction
from .simulation import Observer, Simulation
from .core.state import State
from .engine.scheduler import Scheduler
from .physics.base import Boundary, CollisionRule, SubstrateModel
from .initial import lattice_state, paper_initial_state, thermalize
from .direct_start import box_at_density, direct_initial_state
from .core import startup as _startup

# numba's registries loaded now if a compile is coming; what exists is kept out of Python's cyclic collector
# (granframe.core.startup)
_startup.settle_numba(registries=not _startup.kernels_cached())

# Configurations (granframe.config, with cattrs and the TOML reader) and the workflow that reads them load
# on first use: a simulation composed in Python needs neither, and they were about 5 % of a cached start.
__getattr__, __dir__ = _lazy_names(__name__, {"ConfigError": "config", "load_config": "config", "config": "config",
                                              "workflow": "workflow"})


def _build_from_config(config, state=None):
    """:meth:`Simulation.from_config` until :mod:`granframe.workflow.build` is imported (which installs its own)."""
    from .workflow.build import build_simulation

    return build_simulation(config, state)


Simulation.config_builder = _build_from_config

__all__ = [
    "Boundary",
    "ConfigError",
    "CollisionRule",
    "ConstantRestitution",
    "InelasticCollapseError",
    "NoSubstrate",
    "Observer",
    "Periodic",
    "RollingFriction",
    "RollingKineticFriction",
    "Scheduler",
    "Simulation",
    "State",
    "SubstrateModel",
    "VelocityDependentRestitution",
    "Walls",
    "box_at_density",
    "direct_initial_state",
    "lattice_state",
    "load_config",
    "paper_initial_state",
    "thermalize",
]
