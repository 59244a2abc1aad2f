"""What importing granframe does once per process: settle numba's registries and Python's collector.

numba loads its typing and lowering registries before its first compile and before it loads a
function from its disk cache: some 10⁵ Python objects that live as long as the process, about 0.1 s
to load. A process whose kernels are all in the disk cache needs none of them, since machine code
read from disk is not typed or lowered again; granframe's kernels are read without them
(:mod:`granframe.core.kernel`), and numba loads them when something is compiled.

:func:`settle_numba` therefore loads them at import only where a compile is coming: when the first
kernel every simulation calls (the overlap check of a start) is not in the cache for today's
sources. Then it moves every object alive at that moment (the imported modules and, if loaded,
the registries) into the collector's permanent generation (:func:`gc.freeze`): Python's cyclic
collector would otherwise walk them all at every full collection, and again while the interpreter
shuts down; on this project's machine that cost a cached process start about 0.3 s, and leaving
the registries (and numba's own BLAS probe) to a cold compile cost it 1.14 times its time
(benchmarks/performance-notes.md). Objects made afterwards, a user's simulations among them, are
collected as before; :func:`gc.unfreeze` undoes the move. A process that finds the shared kernels
cached and compiles a new composition's loop loads the registries then (:func:`load_registries`,
called by the compiled scheduler), outside the frozen generation.

While the registries load, numba's module of array functions asks once whether a BLAS can be had
(``numba.np.arraymath._HAVE_BLAS``, which only chooses how a compiled ``np.convolve`` or
``np.correlate`` is written) and answers by importing ``scipy.linalg``: 0.13–0.18 s of a process
on this project's machine, for a module no simulation uses. :func:`load_registries` has that one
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

from . import kernel
from .overlaps import _first_overlap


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


def load_registries() -> None:
    """Load numba's typing and lowering registries now (a no-op once loaded), its BLAS probe deferred."""
    if numba.config.DISABLE_JIT:
        return  # no compiled calls: numba's registries are never loaded
    with _blas_probe_deferred():
        cpu_target.typing_context.refresh()
        cpu_target.target_context.refresh()


def settle_numba(registries: bool = True) -> None:
    """Load numba's registries if ``registries``, then freeze the collector's view of what exists."""
    if numba.config.DISABLE_JIT:
        return
    if registries:
        load_registries()
    gc.freeze()


def kernels_cached() -> bool:
    """True if the first kernel every simulation calls (the overlap check of its start) is in numba's disk
    cache for today's sources, and granframe's caches read without the registries: this process will most
    likely compile nothing of granframe's and need none of them."""
    return kernel.READS_WITHOUT_REGISTRIES and kernel.cached_for_these_sources(_first_overlap)
