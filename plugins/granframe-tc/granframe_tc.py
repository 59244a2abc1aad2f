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
:class:`granframe.plugin.KernelSource` wrappers, so the inner rule's kernels are compiled into
the event loop and cached like a built-in; with ``t_c = 0`` the trajectory is bit-identical to
the inner rule's. Elastic collisions conserve energy and in-plane momentum exactly, so the
wrapper never dissipates more than the inner rule would.
"""

from __future__ import annotations

import attrs

from granframe.plugin import CollisionRule, ConstantRestitution, KernelSource, in_range, nested, pair_impulse, \
    parameter, wall_impulse

__all__ = ["TCModel"]

_PAIR = '''
@kernel
def {name}(P, i, j, nx, ny, t, tlast, params):
    tc = params[{par}.t_c]
    if t - tlast[i] < tc or t - tlast[j] < tc:
        {elastic}(P, i, j, nx, ny, 1.0, -1.0)
    else:
        {inner}(P, i, j, nx, ny, t, tlast, params[{par}.inner:])
'''

_WALL = '''
@kernel
def {name}(P, i, nx, ny, t, tlast, params):
    if t - tlast[i] < params[{par}.t_c]:
        {elastic}(P, i, nx, ny, 1.0, -1.0)
    else:
        {inner}(P, i, nx, ny, t, tlast, params[{par}.inner:])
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

    t_c: float = parameter(1e-5, units="s", validator=in_range(0.0, 1.0),
                           doc="contact duration: collisions of a sphere that collided less than t_c ago are elastic "
                               "(0 disables the model)")
    inner: CollisionRule = nested(attrs.Factory(ConstantRestitution), kind=CollisionRule,
                                  doc="the collision rule used outside t_c")

    def kernels(self):
        inner = self.inner.kernels()
        par = TCModel.index()
        return {
            "pair": KernelSource(_PAIR, uses={"elastic": pair_impulse, "inner": inner["pair"], "par": par}),
            "wall": KernelSource(_WALL, uses={"elastic": wall_impulse, "inner": inner["wall"], "par": par}),
        }

    @property
    def conserves_energy(self) -> bool:
        return self.inner.conserves_energy
