"""What importing granframe does once per process: load numba's registries, then keep them out of the collector.

numba loads its typing and target registries on a process's first compiled call: some 10⁵ Python
objects that live as long as the process. Python's cyclic garbage collector would walk all of them
at every full collection, and again while the interpreter shuts down; on this project's machine
that cost a cached process start about 0.3 s, as much as loading them (benchmarks/performance-notes.md).
:func:`settle_numba` loads them when granframe is imported and then moves every object alive at that
moment (the imported modules and these registries) into the collector's permanent generation
(:func:`gc.freeze`). Objects made afterwards, a user's simulations among them, are collected as
before; :func:`gc.unfreeze` undoes the move.
"""

from __future__ import annotations

import gc

import numba
from numba.core.registry import cpu_target


def settle_numba() -> None:
    """Load numba's typing and target registries now and freeze the collector's view of what exists."""
    if numba.config.DISABLE_JIT:
        return  # no compiled calls: numba's registries are never loaded
    cpu_target.typing_context.refresh()
    cpu_target.target_context.refresh()
    gc.freeze()
