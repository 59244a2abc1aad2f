"""What a plug-in may use: the public surface of granframe for authors of strategies.

A plug-in is an attrs subclass of :class:`CollisionRule`, :class:`SubstrateModel` or
:class:`Boundary` whose kernel parameters are fields declared with :func:`parameter` and whose
kernels are decorated with :func:`kernel` (numba without reference counting, so a plug-in runs
exactly as fast as a built-in). Kernels read their parameters by name through the class's index
(``PAR = MyRule.index()``, then ``params[PAR.alpha]``) and the particle table through the column
constants below (``P[i, VX]``). Wrappers around other rules are :class:`KernelSource` texts; their
code sees every name of this module. The tutorial (docs/tutorial/write-your-own-collision-rule.md)
builds one from scratch; plugins/ holds four more.

Plug-ins import from this module only: everything else in granframe may move between releases,
this surface may not. SI units throughout.
"""

from .core.constants import G_STANDARD
from .core.kernel import kernel
from .core.layout import (
    APPROACH_FLOOR,
    AX,
    AY,
    BX,
    BY,
    BZ,
    INERTIA,
    LEDGER_KINETIC,
    LEDGER_OTHER,
    LEDGER_PAIR,
    LEDGER_ROLLING,
    LEDGER_WALL,
    MASS,
    NCOL,
    RADIUS,
    REST,
    ROLL,
    SLIP,
    TLOC,
    VX,
    VY,
    WX,
    WY,
    WZ,
    X,
    Y,
)
from .core.roots import first_contact
from .core.state import State
from .core.validation import in_range, non_negative, one_of, positive, to_float, to_optional_float
from .initial import random_velocities
from .physics.base import Boundary, CollisionRule, SubstrateModel, nested, parameter, setting
from .physics.boundary import Periodic, Rectangle, Walls, wall_rule_from
from .physics.kernel_source import KernelSource
from .physics.collision import ConstantRestitution, VelocityDependentRestitution, bizon_restitution
from .physics.impulse import (
    coulomb_capped_beta,
    pair_contact_velocity,
    pair_impulse,
    sustained_contact,
    sustained_wall_contact,
    wall_contact_velocity,
    wall_impulse,
)
from .physics.substrate import (
    NoSubstrate,
    RollingFriction,
    RollingKineticFriction,
    slip_velocity,
    snap_to_rolling,
)

__all__ = [
    # writing a strategy
    "Boundary", "CollisionRule", "KernelSource", "SubstrateModel", "kernel", "nested", "parameter", "setting",
    # validators for fields
    "in_range", "non_negative", "one_of", "positive", "to_float", "to_optional_float",
    # the particle table (columns of P), motion phases and ledger channels
    "APPROACH_FLOOR", "AX", "AY", "BX", "BY", "BZ", "INERTIA", "MASS", "NCOL", "RADIUS", "TLOC", "VX", "VY",
    "WX", "WY", "WZ", "X", "Y", "REST", "ROLL", "SLIP", "LEDGER_KINETIC", "LEDGER_OTHER", "LEDGER_PAIR",
    "LEDGER_ROLLING", "LEDGER_WALL",
    # kernels to build on: contact velocities, the Appendix impulse, sustained contacts, restitution laws
    "bizon_restitution", "coulomb_capped_beta", "pair_contact_velocity", "pair_impulse", "sustained_contact",
    "sustained_wall_contact", "wall_contact_velocity", "wall_impulse", "slip_velocity", "snap_to_rolling",
    # exact contact times of polynomial gaps
    "first_contact",
    # built-in strategies to wrap or extend, states, constants
    "ConstantRestitution", "NoSubstrate", "Periodic", "Rectangle", "RollingFriction", "RollingKineticFriction",
    "VelocityDependentRestitution", "Walls", "wall_rule_from", "State", "random_velocities", "G_STANDARD",
]
