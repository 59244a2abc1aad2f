"""Kernels given as source text: wrappers around other kernels, and the names such code sees.

A wrapper rule (the TC model, a rule that defers to an inner one) cannot name the inner kernel in
its source, because the inner rule is a parameter. It is written as a :class:`KernelSource`:
text with placeholders, which the code generator pastes into the generated loop module (and
:meth:`KernelSource.build` compiles on its own). The pasted code sees the names listed in this
module's ``__all__``, imported here from the layers below.
"""

import math
import textwrap

import attrs
import numpy as np

from ..core.kernel import kernel, uncached_kernel, uncached_njit
from ..core.layout import (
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
from ..core.roots import first_contact
from .collision import bizon_restitution
from .impulse import (
    coulomb_capped_beta,
    pair_contact_velocity,
    pair_impulse,
    sustained_contact,
    sustained_wall_contact,
    wall_contact_velocity,
    wall_impulse,
)
from .substrate import slip_velocity, snap_to_rolling

#: the names KernelSource code sees
__all__ = [
    "math", "np", "kernel", "first_contact",
    "APPROACH_FLOOR", "AX", "AY", "BX", "BY", "BZ", "INERTIA", "MASS", "NCOL", "RADIUS", "TLOC", "VX", "VY",
    "WX", "WY", "WZ", "X", "Y", "REST", "ROLL", "SLIP", "LEDGER_KINETIC", "LEDGER_OTHER", "LEDGER_PAIR",
    "LEDGER_ROLLING", "LEDGER_WALL",
    "bizon_restitution", "coulomb_capped_beta", "pair_contact_velocity", "pair_impulse", "sustained_contact",
    "sustained_wall_contact", "wall_contact_velocity", "wall_impulse", "slip_velocity", "snap_to_rolling",
]


@attrs.frozen
class KernelSource:
    """A kernel given as source text that calls other kernels: the way to write a *wrapper*.

    ``code`` defines one function named ``{name}`` (a format placeholder) decorated with
    ``@kernel``; every kernel it calls is a placeholder too, bound in ``uses``
    (``{placeholder: value}``, each a compiled kernel, another KernelSource, or a parameter index
    from :meth:`Strategy.index`). The code generator pastes the text into the generated loop module
    with the placeholders replaced by the names it binds, so a wrapper around any rule is compiled
    into the loop and cached like a built-in. The code sees the names of this module's ``__all__``
    (the table's columns, phases and channels, ``kernel``, ``first_contact``, the impulse and substrate
    building blocks, ``math`` and ``np``). Example (a rule that is elastic for slow impacts,
    else defers to ``inner``; its fields ``threshold = parameter(...)``, ``inner = nested(...)``)::

        KernelSource('''
        @kernel
        def {name}(P, i, j, nx, ny, t, tlast, params):
            if ... < params[{par}.threshold]:
                {elastic}(P, i, j, nx, ny, 1.0, -1.0)
            else:
                {inner}(P, i, j, nx, ny, t, tlast, params[{par}.inner:])
        ''', uses={"elastic": pair_impulse, "inner": rule.kernels()["pair"], "par": MyRule.index()})
    """

    code: str
    uses: dict = attrs.field(factory=dict)

    def text(self, name: str, names: dict) -> str:
        """The code with ``{name}`` and every placeholder replaced by the given names."""
        return textwrap.dedent(self.code).strip("\n").format(name=name, **names) + "\n"

    def build(self):
        """Compile this kernel on its own (not cached): for direct calls and the reference scheduler."""
        names = {key: f"_use_{key}" for key in self.uses}
        namespace = {name: globals()[name] for name in __all__}
        namespace.update({"kernel": uncached_kernel, "njit": uncached_njit})
        for key, value in self.uses.items():
            namespace[names[key]] = value.build() if isinstance(value, KernelSource) else value
        exec(compile(self.text("_kernel", names), "<granframe.KernelSource>", "exec"), namespace)
        return namespace["_kernel"]


def is_index(value) -> bool:
    """True for a parameter index (a namedtuple of ints, as :meth:`Strategy.index` returns)."""
    return isinstance(value, tuple) and hasattr(value, "_fields") and all(isinstance(v, int) for v in value)
