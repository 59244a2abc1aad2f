"""Abstract strategy interfaces: what the event loop asks of the physics.

The event loop (``granframe.engine``) knows no concrete physics. It is composed from three
strategy objects, each an attrs class that holds validated parameters (SI units) and hands the
loop a few compiled kernels plus a flat ``float64`` parameter array:

* :class:`CollisionRule` maps pre-collision velocities and spins to post-collision ones.
* :class:`SubstrateModel` owns the motion between events: the phase of each sphere, its constant
  linear and angular accelerations during a motion segment, and what happens when a segment ends.
* :class:`Boundary` owns the box: wall contact times, wall normals, minimum-image displacement and
  periodic images. Walls carry their own :class:`CollisionRule`.

Kernels operate on the particle table ``P`` (see :mod:`granframe.core.layout`) in place. They must be
``numba.njit`` functions (ideally ``cache=True``, defined at module level in an importable file) to
run in the compiled loop; plain Python functions with the same signatures run in the pure-Python
reference scheduler. The kernel signatures are:

CollisionRule
    ``pair(P, i, j, nx, ny, t, tlast, params) -> None`` — sphere ``i`` and ``j`` touch; ``(nx, ny)``
    is the unit vector from ``j`` to ``i``; ``t`` the collision time (s); ``tlast[k]`` the time of the
    last collision of sphere ``k`` (s; −inf if none). Update velocities and spins of both rows.
    ``wall(P, i, nx, ny, t, tlast, params) -> None`` — sphere ``i`` touches an immovable wall whose
    unit normal ``(nx, ny)`` points from the contact point to the centre.
SubstrateModel
    ``begin(P, i, params) -> (phase, channel, duration)`` — called whenever the state of row ``i``
    changed (collision, segment end, start of a run). Classify the motion, write the constant
    accelerations ``P[i, AX:BZ+1]`` of the new segment and return its phase (``layout.REST`` etc.),
    the ledger channel that the energy lost along it is booked to, and its duration in s (``inf``
    for a segment that never ends). It may snap the row onto an exact phase (e.g. ``a ω = ẑ × v``).
    ``end(P, i, phase, params) -> None`` — the segment of the given phase has just run its course;
    put the row into the exact state that ends it (rolling, at rest, ...).
Boundary
    ``wall_time(P, i, t_from, t_to, params) -> (t, wall)`` — earliest absolute time in
    ``[t_from, t_to]`` at which sphere ``i``, moving on its current segment from ``P[i, TLOC]``,
    touches a wall while approaching it (or ``(inf, -1)``).
    ``wall_normal(P, i, wall, params) -> (nx, ny)`` — the unit normal at that contact.
    ``image(dx, dy, params) -> (dx, dy)`` — minimum-image displacement.
    A periodic boundary (``periodic = True``) is wrapped by the event loop itself: a sphere that
    leaves the box through one side re-enters through the other, shifted by exactly one period.
"""

from __future__ import annotations

import abc
from typing import Callable

import attrs
import numpy as np

KernelMap = dict[str, Callable]


@attrs.frozen
class KernelSource:
    """A kernel given as source text that calls other kernels: the way to write a *wrapper*.

    ``code`` defines one function named ``{name}`` (a format placeholder) decorated with
    ``@kernel``; every kernel it calls is a placeholder too, bound in ``uses``
    (``{placeholder: kernel}``, each a numba function or another KernelSource). The code generator
    pastes the text into the generated loop module with the placeholders replaced by imported
    names, so a wrapper around any rule is compiled into the loop and cached like a built-in.
    Example (a rule that is elastic for slow impacts, else defers to ``inner``)::

        KernelSource('''
        @kernel
        def {name}(P, i, j, nx, ny, t, tlast, params):
            if ...:
                {elastic}(P, i, j, nx, ny, 1.0, -1.0)
            else:
                {inner}(P, i, j, nx, ny, t, tlast, params[1:])
        ''', uses={"elastic": pair_impulse, "inner": rule.kernels()["pair"]})
    """

    code: str
    uses: dict = attrs.field(factory=dict)

    def build(self):
        """Compile this kernel on its own (not cached): for direct calls and the reference scheduler."""
        import textwrap

        from ..core.kernel import uncached_kernel

        names = {key: f"_use_{key}" for key in self.uses}
        namespace = {"kernel": uncached_kernel, "np": np, "math": __import__("math")}
        for key, func in self.uses.items():
            namespace[names[key]] = func.build() if isinstance(func, KernelSource) else func
        src = textwrap.dedent(self.code).format(name="_kernel", **names)
        exec(compile(src, "<granframe.KernelSource>", "exec"), namespace)
        return namespace["_kernel"]


class Strategy(abc.ABC):
    """A physics component: validated parameters plus compiled kernels."""

    #: kernel roles this kind of strategy must provide
    roles: tuple[str, ...] = ()

    @abc.abstractmethod
    def kernels(self) -> KernelMap:
        """Return ``{role: kernel}`` for every role in :attr:`roles`."""

    @abc.abstractmethod
    def params(self) -> np.ndarray:
        """Return the flat float64 parameter array handed to the kernels (SI units)."""

    def describe(self) -> dict:
        """Parameters as a plain dict (for output metadata and configs)."""
        return {"type": type(self).__name__, **attrs.asdict(self, recurse=False, value_serializer=_plain)}


def _plain(inst, field, value):
    if isinstance(value, Strategy):
        return value.describe()
    if isinstance(value, tuple):
        return list(value)
    return value


class CollisionRule(Strategy):
    """Instantaneous collision: pre- to post-collision velocities and spins (kernels ``pair``, ``wall``)."""

    roles = ("pair", "wall")


class SubstrateModel(Strategy):
    """Motion between events: phases, constant accelerations, segment ends (kernels ``begin``, ``end``)."""

    roles = ("begin", "end")


class Boundary(Strategy):
    """The container: wall times and normals, minimum image, wrapping.

    Subclasses provide :attr:`size` (Lx, Ly) in m of the rectangle that contains every sphere (the
    cell grid covers it), :attr:`periodic` and :attr:`wall_rule` (the collision rule at walls, or
    ``None`` for a box without walls).
    """

    roles = ("wall_time", "wall_normal", "image")
    size: tuple[float, float]
    periodic: bool = False

    @property
    def wall_rule(self) -> CollisionRule | None:
        return None

    def check_inside(self, positions: np.ndarray, radius: np.ndarray) -> None:
        """Raise ``ValueError`` if a sphere is not inside the container."""
