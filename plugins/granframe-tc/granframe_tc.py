"""The TC model of Luding & McNamara (Granular Matter 1, 113 (1998)) as a granframe collision rule.

Inelastic hard spheres can undergo *inelastic collapse*: a group of spheres collides infinitely
often in a finite time, each collision removing a fixed fraction of the relative normal speed.
Real collisions last a finite time t_c (≈ 1e-5 s for millimetre steel spheres); a sphere that is
hit again within t_c of its previous collision is still in contact, and dissipation at such
multiple contacts is much weaker than at binary ones. The TC model expresses this with one rule:
a collision is *elastic* (α = 1, β = −1: the normal relative velocity is reversed, no tangential
impulse) when either partner collided less than ``t_c`` ago, and follows the ``inner`` rule
otherwise. Walls count as partners that never collided, so at a wall only the sphere's own
history matters.

:class:`TCModel` wraps any granframe collision rule. Its kernels are
:class:`granframe.physics.base.KernelSource` wrappers, so the inner rule's kernels are compiled into
the event loop and cached like a built-in; with ``t_c = 0`` the trajectory is bit-identical to
the inner rule's. Elastic collisions conserve energy and in-plane momentum exactly, so the
wrapper never dissipates more than the inner rule would.
"""

from __future__ import annotations

import attrs
import numpy as np

from granframe.physics.collision import ConstantRestitution
from granframe.physics.impulse import pair_impulse, wall_impulse
from granframe.physics.base import CollisionRule, KernelSource
from granframe.core.validation import in_range

__all__ = ["TCModel"]

_PAIR = '''
@njit(cache=True)
def {name}(P, i, j, nx, ny, t, tlast, params):
    tc = params[0]
    if t - tlast[i] < tc or t - tlast[j] < tc:
        {elastic}(P, i, j, nx, ny, 1.0, -1.0)
    else:
        {inner}(P, i, j, nx, ny, t, tlast, params[1:])
'''

_WALL = '''
@njit(cache=True)
def {name}(P, i, nx, ny, t, tlast, params):
    if t - tlast[i] < params[0]:
        {elastic}(P, i, nx, ny, 1.0, -1.0)
    else:
        {inner}(P, i, nx, ny, t, tlast, params[1:])
'''


@attrs.define(frozen=True)
class TCModel(CollisionRule):
    """TC model: elastic collisions for spheres that collided less than ``t_c`` ago, else ``inner``.

    ``t_c`` (s) — the contact duration; 0 turns the model off (every collision follows ``inner``).
    ``inner`` — any collision rule (default ``ConstantRestitution()``); in a config file it is the
    ``[collision.inner]`` sub-table. Reference: S. Luding and S. McNamara, "How to handle the
    inelastic collapse of a dissipative hard-sphere gas with the TC model", Granular Matter 1,
    113 (1998).
    """

    t_c: float = attrs.field(default=1e-5, converter=float, validator=in_range(0.0, 1.0),
                             metadata={"units": "s", "doc": "contact duration: collisions of a sphere that "
                                       "collided less than t_c ago are elastic (0 disables the model)"})
    inner: CollisionRule = attrs.field(factory=ConstantRestitution,
                                       validator=attrs.validators.instance_of(CollisionRule),
                                       metadata={"units": None, "doc": "the collision rule used outside t_c"})

    def kernels(self):
        inner = self.inner.kernels()
        return {
            "pair": KernelSource(_PAIR, uses={"elastic": pair_impulse, "inner": inner["pair"]}),
            "wall": KernelSource(_WALL, uses={"elastic": wall_impulse, "inner": inner["wall"]}),
        }

    def params(self):
        return np.concatenate(([self.t_c], np.asarray(self.inner.params(), dtype=np.float64)))
