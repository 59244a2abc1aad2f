"""The decorator of every compiled function the event loop calls: numba without reference counting.

numba manages array memory with reference counts (its runtime, NRT): each array handed to a
function is counted up on entry and down on exit, with an atomic instruction each time. The event
loop's arrays belong to the Python scheduler and outlive every call, so those counts buy nothing,
and measured on this project's loop they took two thirds of its cycles. :func:`kernel` compiles a
function without them.

A kernel must not allocate: no ``np.empty``, ``np.array`` or other new arrays (numba refuses to
compile one that does); scalars, tuples and indexing of the arrays it is given are all it needs.

numba offers this only through its private option ``_nrt``. granframe uses it on the numba versions
it was tested with (``TESTED_NUMBA``) and wherever the option exists; where it does not, kernels
are compiled as ordinary ``numba.njit`` functions (the same results, a loop about 3× slower) and
:data:`NRT_FREE` is False. ``tests/test_nrt_free.py`` fails if a compiled loop calls the runtime's
reference counting, so a numba upgrade or a new kernel cannot bring it back unnoticed.

A kernel is also compiled without numba's Python and C wrappers, which only calls from Python
need; such calls go to the kernel's Python entry (:class:`Kernel`).
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numba
from numba.core.caching import CompileResultCacheImpl, FunctionCache
from numba.core.cpu import CPUTargetOptions
from numba.core.registry import CPUDispatcher
from numba.core.runtime import rtsys

#: numba versions (major, minor) on which NRT-free kernels were tested
TESTED_NUMBA = ((0, 68),)

#: True if kernels compile without reference counting on this numba
NRT_FREE = hasattr(CPUTargetOptions, "_nrt")

_NUMBA = tuple(int(p) for p in numba.__version__.split(".")[:2])
if NRT_FREE and _NUMBA not in TESTED_NUMBA:
    warnings.warn(f"granframe: numba {numba.__version__} is not among the versions its NRT-free kernels were "
                  f"tested with ({', '.join('%d.%d' % v for v in TESTED_NUMBA)}); run tests/test_nrt_free.py",
                  stacklevel=2)


#: the package's compiled sources: the kernels and everything they can call
KERNEL_SOURCES = ("core/*.py", "engine/*.py", "physics/*.py")
_PACKAGE = Path(__file__).resolve().parents[1]


def kernel_sources_digest() -> str:
    """SHA-256 (hex) of every file of :data:`KERNEL_SOURCES`, in name order."""
    h = hashlib.sha256()
    for pattern in KERNEL_SOURCES:
        for path in sorted(_PACKAGE.glob(pattern)):
            h.update(path.read_bytes())
    return h.hexdigest()


#: part of every kernel's cache stamp: the digest of granframe's compiled sources (the table layout's
#: constants included), so that a cached kernel is compiled anew when any of them changes
SOURCES_STAMP = kernel_sources_digest()


class _SourcesStampedImpl(CompileResultCacheImpl):
    """numba's cache of one function, stamped with its source file *and* granframe's compiled sources.

    numba invalidates a cached function when its own source file changes, not when a function it
    calls from another module does (its machine code holds the callee's code as it was compiled then)
    or a constant it imported changes (the table layout's, in every kernel). A kernel stamped with the
    digest of all of granframe's compiled sources is compiled anew after any change to them.
    """

    def __init__(self, py_func):
        super().__init__(py_func)
        source_stamp = self._locator.get_source_stamp
        self._locator.get_source_stamp = lambda: (source_stamp(), SOURCES_STAMP)


#: True if this numba's cache can be read without its registry refresh (the private steps it takes after it)
READS_WITHOUT_REGISTRIES = all(hasattr(FunctionCache, name) for name in ("_load_overload",
                                                                          "_guard_against_spurious_io_errors"))


class _SourcesStampedCache(FunctionCache):
    """A kernel's disk cache, loaded without numba's typing and lowering registries.

    numba's own cache loads every registry before it reads a function from disk (about 0.1 s of a
    process, :mod:`granframe.core.startup`). Machine code read from disk needs none of them, and code
    without reference counting needs no part of numba's runtime either; where kernels count references
    (``NRT_FREE`` False), the runtime is set up here (once; it compiles its own functions, 30–45 ms).
    A compile loads the registries when it starts, as always. On a numba without the private steps
    this takes (``READS_WITHOUT_REGISTRIES`` False), the cache is read numba's own way.
    """

    _impl_class = _SourcesStampedImpl

    def load_overload(self, sig, target_context):
        if not READS_WITHOUT_REGISTRIES:
            return super().load_overload(sig, target_context)
        if not NRT_FREE:
            rtsys.initialize(target_context)
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


class _PythonEntryImpl(_SourcesStampedImpl):
    """The cache files of a kernel's Python entry (:class:`Kernel`): named apart from the kernel's own."""

    def __init__(self, py_func):
        super().__init__(py_func)
        self._filename_base += "-python"


class _PythonEntryCache(_SourcesStampedCache):
    _impl_class = _PythonEntryImpl


def disk_cached(dispatcher) -> bool:
    """True if the Python entry of ``dispatcher`` (a kernel) is cached on disk (a kernel made with ``cache=True``)."""
    return isinstance(dispatcher, Kernel) and isinstance(getattr(dispatcher.python_entry, "_cache", None),
                                                         _SourcesStampedCache)


def cached_for_these_sources(dispatcher) -> bool:
    """True if numba's disk cache holds the Python entry of ``dispatcher`` (a kernel) compiled from today's sources.

    An index written for other sources (granframe or the kernel's file changed since) does not count. On a
    numba whose cache index cannot be read this way, a kernel that is disk-cached counts as cached.
    """
    if not disk_cached(dispatcher):
        return False
    try:
        return bool(dispatcher.python_entry._cache._cache_file._load_index())
    except AttributeError:  # another numba's internals
        return True


class Kernel(CPUDispatcher):
    """A compiled kernel: compiled code calls it directly; a call from Python goes to its Python entry.

    numba gives every compiled function a wrapper that converts Python objects to machine types, and
    a C-callable one. Compiled callers need neither, and generating them was about a fifth of a cold
    compile of the loop (``benchmarks/compile_profile.py``). A kernel is therefore compiled without
    them; a call from Python (the scheduler starting ``run``, a test, a user's check of a plug-in)
    uses :attr:`python_entry`, the same function compiled with the Python wrapper on its first call
    and cached apart. ``inspect_llvm``, ``inspect_asm`` and ``inspect_types`` show the Python entry's
    code, and ``stats`` its cache hits and misses, where the kernel itself was never compiled (a
    function only Python calls, such as ``run``).
    """

    def __call__(self, *args, **kwargs):
        return self.python_entry(*args, **kwargs)

    @property
    def python_entry(self):
        """The kernel compiled with numba's Python wrapper (built on first use)."""
        entry = self.__dict__.get("_python_entry")
        if entry is None:
            options = {k: v for k, v in self.targetoptions.items() if k not in ("no_cpython_wrapper", "nopython")}
            entry = numba.njit(**options)(self.py_func)
            if isinstance(self._cache, _SourcesStampedCache):  # the entry is cached on disk where the kernel is
                entry._cache = _PythonEntryCache(self.py_func)
            self._python_entry = entry
        return entry

    def _shown(self):
        """The Python entry where only it was compiled (its code and cache figures are shown), else the kernel."""
        entry = self.__dict__.get("_python_entry")
        return entry if entry is not None and not self.overloads else super()

    @property
    def stats(self):
        return self._shown().stats

    def inspect_llvm(self, signature=None):
        return self._shown().inspect_llvm(signature)

    def inspect_asm(self, signature=None):
        return self._shown().inspect_asm(signature)

    def inspect_types(self, *args, **kwargs):
        return self._shown().inspect_types(*args, **kwargs)


def kernel(func=None, *, inline: bool = False, **options):
    """``numba.njit(cache=True, ...)`` without reference counting; use it as ``@kernel`` or ``@kernel(...)``.

    Returns a :class:`Kernel`: compiled without numba's Python and C wrappers for compiled callers,
    with a Python entry for calls from Python. ``inline=True`` asks LLVM to inline the function into
    every caller (numba's ``forceinline``): for the small helpers of the event loop, compiled and
    cached once and still free to call. Other ``options`` are passed to ``numba.njit`` (e.g.
    ``cache=False``).
    """
    options.setdefault("cache", True)
    if inline:
        options["forceinline"] = True
    if NRT_FREE:
        options["_nrt"] = False
    options["no_cpython_wrapper"] = True
    options["no_cfunc_wrapper"] = True

    def decorate(f):
        if numba.config.DISABLE_JIT:
            return f  # NUMBA_DISABLE_JIT=1: every kernel runs as plain Python, to debug a plug-in's kernels
        dispatcher = numba.njit(**options)(f)
        dispatcher.__class__ = Kernel
        if options["cache"]:
            dispatcher._cache = _SourcesStampedCache(dispatcher.py_func)
        return dispatcher

    return decorate if func is None else decorate(func)


def is_nrt_free(dispatcher) -> bool:
    """True if a numba dispatcher was compiled without reference counting (by :func:`kernel`)."""
    return dispatcher.targetoptions.get("_nrt", True) is False


def uncached_kernel(func=None, **options):
    """:func:`kernel` that is not cached on disk (for functions defined where they cannot be imported again)."""
    return kernel(func, **{**options, "cache": False})


def uncached_njit(func=None, **options):
    """``numba.njit`` that is not cached on disk (for KernelSource code written with ``@njit``)."""
    options["cache"] = False
    decorate = numba.njit(**options)
    return decorate if func is None else decorate(func)
