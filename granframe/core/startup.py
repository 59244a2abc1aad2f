"""What importing granframe does once per process: load numba's registries, then keep them out of the collector.

numba loads its typing and target registries on a process's first compiled call: some 10⁵ Python
objects that live as long as the process. Python's cyclic garbage collector would walk all of them
at every full collection, and again while the interpreter shuts down; on this project's machine
that cost a cached process start about 0.3 s, as much as loading them (benchmarks/performance-notes.md).
:func:`settle_numba` loads them when granframe is imported and then moves every object alive at that
moment (the imported modules and these registries) into the collector's permanent generation
(:func:`gc.freeze`). Objects made afterwards, a user's simulations among them, are collected as
before; :func:`gc.unfreeze` undoes the move.

While the registries load, numba's module of array functions asks once whether a BLAS can be had
(``numba.np.arraymath._HAVE_BLAS``, which only chooses how a compiled ``np.convolve`` or
``np.correlate`` is written) and answers by importing ``scipy.linalg``: 0.13–0.18 s of a cached
start on this project's machine, for a module no simulation uses. :func:`settle_numba` has that one
question answered by whether ``scipy.linalg`` is installed (:func:`_blas_findable`, which imports
nothing) and puts numba's own check back at once, so every later BLAS use (``np.dot``, ``np.linalg``
in a compiled function) imports scipy and checks its integer width exactly as numba does.
"""

from __future__ import annotations

import contextlib
import gc
import importlib.util
import sys

import numba
from numba.core.registry import cpu_target


def _blas_findable() -> None:
    """numba's BLAS probe without the import: ImportError unless scipy.linalg is installed."""
    if importlib.util.find_spec("scipy") is None or importlib.util.find_spec("scipy.linalg") is None:
        raise ImportError("scipy.linalg is required for linear algebra")


@contextlib.contextmanager
def _blas_probe_deferred():
    """Within the block, numba's first BLAS probe (made while ``numba.np.arraymath`` is imported) is
    :func:`_blas_findable`; afterwards numba's own ``ensure_blas`` is back in both modules. A no-op if
    that module is already imported or numba has no ``ensure_blas`` (another numba version)."""
    if "numba.np.arraymath" in sys.modules:
        yield
        return
    import numba.np.linalg as linalg

    real = getattr(linalg, "ensure_blas", None)
    if real is None:
        yield
        return
    linalg.ensure_blas = _blas_findable
    try:
        yield
    finally:
        linalg.ensure_blas = real
        arraymath = sys.modules.get("numba.np.arraymath")
        if arraymath is not None and getattr(arraymath, "ensure_blas", None) is _blas_findable:
            arraymath.ensure_blas = real


def settle_numba() -> None:
    """Load numba's typing and target registries now and freeze the collector's view of what exists."""
    if numba.config.DISABLE_JIT:
        return  # no compiled calls: numba's registries are never loaded
    with _blas_probe_deferred():
        cpu_target.typing_context.refresh()
        cpu_target.target_context.refresh()
    gc.freeze()
