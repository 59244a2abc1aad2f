"""The strategy interfaces: what the event loop asks of the physics, and named kernel parameters.

The event loop (:mod:`granframe.engine`) knows no concrete physics. It is composed from three
strategy objects, each an attrs class that holds validated parameters (SI units) and hands the
loop a few compiled kernels plus a float64 parameter array:

* :class:`CollisionRule` maps pre-collision velocities and spins to post-collision ones.
* :class:`SubstrateModel` owns the motion between events: the phase of each sphere, its constant
  linear and angular accelerations during a motion segment, and what happens when a segment ends.
* :class:`Boundary` owns the box: wall contact times, wall normals, minimum-image displacement and
  periodic images. Walls carry their own :class:`CollisionRule`.

**Parameters by name.** A strategy's kernel parameters are its fields declared with
:func:`parameter` (a float with units and a doc string), then the values it derives from them
(:attr:`Strategy.derived`, computed by :meth:`Strategy.derive`), then at most one nested strategy's
parameters (:func:`nested`). :meth:`Strategy.params` lays them out in one float64 array and
:meth:`Strategy.index` names the position of each: a kernel module writes
``PAR = MyRule.index()`` once and reads ``params[PAR.alpha]``, never a literal index. A subclass
appends its own parameters after its base's, so the base's kernels keep working.

**Kernels** operate on the particle table ``P`` (see :mod:`granframe.core.layout`) in place. To run
in the compiled loop they are functions decorated with :func:`granframe.core.kernel.kernel` (numba,
no reference counting), defined at module level in an importable file; plain Python functions with
the same signatures run in the pure-Python reference scheduler. The kernel signatures are:

CollisionRule
    ``pair(P, i, j, nx, ny, t, tlast, params) -> None`` — sphere ``i`` and ``j`` touch; ``(nx, ny)``
    is the unit vector from ``j`` to ``i``; ``t`` the collision time (s); ``tlast[k]`` the time of the
    last collision of sphere ``k`` (s; −inf if none). Update velocities and spins of both rows.
    ``wall(P, i, nx, ny, t, tlast, params) -> None`` — sphere ``i`` touches an immovable wall whose
    unit normal ``(nx, ny)`` points from the contact point to the centre.
SubstrateModel
    ``begin(P, i, params) -> (phase, channel, duration)`` — called whenever the state of row ``i``
    changed (collision, segment end, start of a run). Classify the motion, write the constant
    accelerations (``P[i, AX]``, ``AY``, ``BX``, ``BY``, ``BZ``) of the new segment and return its
    phase (``layout.REST`` etc.),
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
import collections
from typing import Callable, ClassVar

import attrs
import numpy as np

from ..core.validation import to_float

KernelMap = dict[str, Callable]


def parameter(default=attrs.NOTHING, *, units: str, doc: str, validator=None, converter=to_float):
    """A kernel parameter: an attrs field holding a float, with its SI units ("1" if none) and a doc string."""
    return attrs.field(default=default, converter=converter, validator=validator,
                       metadata={"units": units, "doc": doc, "kernel": True})


def setting(default=attrs.NOTHING, *, doc: str, units: str | None = None, **field_options):
    """A strategy field that the kernels do not read as such (a choice, a size, a wall rule), with its doc."""
    return attrs.field(default=default, metadata={"units": units, "doc": doc}, **field_options)


def nested(default=attrs.NOTHING, *, doc: str, kind=None, **field_options):
    """A strategy inside a strategy (a wrapper's inner rule) whose parameters follow the outer ones.

    ``params()`` appends them, and ``index()`` names where they start: the wrapper hands
    ``params[PAR.<field>:]`` to the inner kernels. A strategy has at most one nested strategy.
    """
    validator = attrs.validators.instance_of(kind) if kind is not None else None
    return attrs.field(default=default, validator=validator,
                       metadata={"units": None, "doc": doc, "kernel": "nested"}, **field_options)


class Strategy(abc.ABC):
    """A physics component: validated, named parameters (SI units) plus compiled kernels."""

    #: kernel roles this kind of strategy must provide
    roles: ClassVar[tuple[str, ...]] = ()
    #: kernel parameters derived from the fields: name -> number of float64 values (1 for a scalar)
    derived: ClassVar[dict[str, int]] = {}

    @abc.abstractmethod
    def kernels(self) -> KernelMap:
        """Return ``{role: kernel}`` for every role in :attr:`roles`."""

    def derive(self) -> dict:
        """Values of the :attr:`derived` parameters (floats, or 1-D arrays of the declared sizes)."""
        return {}

    @property
    def conserves_energy(self) -> bool:
        """True if this strategy can never remove kinetic energy (False unless a strategy knows better)."""
        return False

    @classmethod
    def parameter_layout(cls) -> list[tuple[str, int, str]]:
        """``(name, size, source)`` of every kernel parameter in array order; source is "field",
        "derived" or "nested" (the nested strategy's block, size −1: it runs to the end)."""
        layout: list[tuple[str, int, str]] = []
        seen: set[str] = set()
        inner = []
        for klass in reversed(cls.__mro__):
            if not (attrs.has(klass) or "derived" in vars(klass)):
                continue
            for f in (attrs.fields(klass) if attrs.has(klass) else ()):
                if f.name in seen:
                    continue
                seen.add(f.name)
                role = f.metadata.get("kernel")
                if role is True:
                    layout.append((f.name, 1, "field"))
                elif role == "nested":
                    inner.append((f.name, -1, "nested"))
            for name, size in vars(klass).get("derived", {}).items():
                layout.append((name, int(size), "derived"))
        if len(inner) > 1:
            raise TypeError(f"{cls.__name__} has {len(inner)} nested strategies; at most one is allowed")
        return layout + inner

    @classmethod
    def index(cls):
        """A namedtuple of the position of each kernel parameter in :meth:`params` (for ``PAR = Cls.index()``)."""
        if "_index" not in vars(cls):
            names, offsets, at = [], [], 0
            for name, size, _ in cls.parameter_layout():
                names.append(name)
                offsets.append(at)
                at += max(size, 0)
            cls._index = collections.namedtuple(f"{cls.__name__}Index", names or ["_empty"])(*(offsets or [0]))
        return cls._index

    def params(self) -> np.ndarray:
        """The flat float64 parameter array handed to the kernels (SI units), laid out by :meth:`index`."""
        derived = self.derive()
        out = []
        for name, size, source in self.parameter_layout():
            if source == "field":
                out.append(np.array([getattr(self, name)], dtype=np.float64))
            elif source == "derived":
                value = np.atleast_1d(np.asarray(derived[name], dtype=np.float64))
                if value.shape != (size,):
                    raise ValueError(f"{type(self).__name__}.derive()[{name!r}] has shape {value.shape}, "
                                     f"declared size {size}")
                out.append(value)
            else:
                out.append(np.asarray(getattr(self, name).params(), dtype=np.float64))
        return np.concatenate(out) if out else np.zeros(1)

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
