"""Compose a simulation's kernels into a compiled, disk-cached event loop.

numba caches a function on disk only if everything it calls is a global of an importable module.
A closure over the kernels would be recompiled in every process, so instead this module writes a
copy of :mod:`granframe.engine.loop` whose kernel imports name the kernels of the chosen
strategies, stores it under the cache directory (``$GRANFRAME_CACHE_DIR``, default
``~/.cache/granframe``) with a name derived from a hash of every source it depends on, and
imports it. A second process with the same physics imports the cached machine code in
milliseconds. Kernels defined where they cannot be imported again (an interactive session, a
notebook) still run compiled, but the loop is then compiled anew in each process.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import sys
import tempfile
import textwrap
import warnings
from pathlib import Path

import numba
from numba.core.registry import CPUDispatcher

from .. import __version__
from ..core.kernel import NRT_FREE, SOURCES_STAMP, is_nrt_free
from ..physics.kernel_source import KernelSource, is_index

_TEMPLATE = Path(__file__).with_name("loop.py")
_START, _END = "# <kernels>\n", "# </kernels>\n"
_DYNAMIC: dict[str, object] = {}
_LOADED: dict[str, object] = {}


def cache_dir() -> Path:
    """Directory of generated loop modules (``$GRANFRAME_CACHE_DIR`` or ``~/.cache/granframe``)."""
    root = os.environ.get("GRANFRAME_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "granframe")
    path = Path(root) / "loops"
    path.mkdir(parents=True, exist_ok=True)
    return path


def dynamic_kernel(key: str):
    """The kernel registered under ``key`` in this process (used by uncacheable generated loops)."""
    return _DYNAMIC[key]


def _importable(func) -> tuple[str, str] | None:
    py = getattr(func, "py_func", func)  # a plain function where NUMBA_DISABLE_JIT=1
    mod = sys.modules.get(py.__module__)
    name = py.__qualname__
    if mod is None or py.__module__ == "__main__" or "<" in name or not getattr(mod, "__file__", None):
        return None
    if getattr(mod, name, None) is not func:
        return None
    return py.__module__, name


def loop_module(kernels: dict[str, object]):
    """Import (generating it if needed) the event loop compiled with ``kernels``.

    ``kernels`` maps the loop's kernel names (``collision_pair``, ``wallrule_wall``,
    ``substrate_begin``, ``substrate_end``, ``boundary_wall_time``, ``boundary_wall_normal``,
    ``boundary_image``) to numba dispatchers.
    """
    lines: list[str] = []
    defs: list[str] = []
    digest = hashlib.sha256()
    digest.update(SOURCES_STAMP.encode())
    digest.update(f"{__version__} {numba.__version__} {sys.version}".encode())
    cacheable = True
    for alias in sorted(kernels):
        cacheable &= _emit(alias, kernels[alias], lines, defs, digest)
    if not cacheable:
        lines.insert(0, "from granframe.engine.codegen import dynamic_kernel as _dynamic_kernel\n")
    if defs:
        # KernelSource code sees the names of granframe.physics.kernel_source
        lines.insert(0, "from collections import namedtuple as _namedtuple\n"
                        "from granframe.physics.kernel_source import *  # noqa: F403\n")
    template = _TEMPLATE.read_text()
    head, rest = template.split(_START)
    _, tail = rest.split(_END)
    body = head + _START + "".join(lines) + "\n\n".join(defs) + _END + tail
    if not cacheable:
        body = body.replace("from granframe.core.kernel import kernel\n",
                            "from granframe.core.kernel import uncached_kernel as kernel\n")
    digest.update(body.encode())
    name = f"granframe_loop_{digest.hexdigest()[:20]}"
    if name in _LOADED:
        return _LOADED[name]
    directory = cache_dir()
    path = directory / f"{name}.py"
    if not path.exists() or path.read_text() != body:
        fd, tmp = tempfile.mkstemp(dir=directory, suffix=".tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write(body)
        os.replace(tmp, path)  # atomic: concurrent workers never see a half-written module
    if str(directory) not in sys.path:
        sys.path.insert(0, str(directory))
    module = importlib.import_module(name)
    _LOADED[name] = module
    return module


class ReferenceCountingWarning(UserWarning):
    """A kernel in the event loop is compiled with numba's reference counting (correct, but slower)."""


def _warn_counted(alias, what):
    warnings.warn(f"kernel {alias!r}: {what}, compiled with reference counting, which slows every event; "
                  "decorate it with granframe.plugin.kernel", ReferenceCountingWarning, stacklevel=4)


def _emit(alias, func, lines, defs, digest) -> bool:
    """Bind ``alias`` to ``func`` in the generated module; False if the result cannot be cached."""
    if is_index(func):
        fields = " ".join(func._fields)
        line = f"{alias} = _namedtuple({type(func).__name__!r}, {fields!r})(*{tuple(func)!r})\n"
        lines.append(line)
        digest.update(line.encode())
        return True
    if isinstance(func, KernelSource):
        ok = True
        names = {}
        for key in sorted(func.uses):
            names[key] = f"{alias}__{key}"
            ok &= _emit(names[key], func.uses[key], lines, defs, digest)
        code = func.text(alias, names)
        if NRT_FREE and "@njit" in code:
            _warn_counted(alias, "its KernelSource code is decorated with @njit")
        defs.append(code)
        digest.update(code.encode())
        return ok
    plain = numba.config.DISABLE_JIT and inspect.isfunction(func)  # NUMBA_DISABLE_JIT=1: the loop runs as Python
    if not (plain or isinstance(func, CPUDispatcher)):
        raise TypeError(
            f"kernel {alias!r} = {func!r} is not a numba.njit function; use scheduler='reference' "
            "to run plain-Python kernels"
        )
    if NRT_FREE and not plain and not is_nrt_free(func):
        _warn_counted(alias, f"{func.py_func.__module__}.{func.py_func.__qualname__} is a plain numba.njit function")
    where = _importable(func)
    if where is None:
        key = f"{alias}:{id(func)}"
        _DYNAMIC[key] = func
        lines.append(f"{alias} = _dynamic_kernel({key!r})\n")
        digest.update(key.encode())
        return False
    module, name = where
    lines.append(f"from {module} import {name} as {alias}\n")
    src = inspect.getsourcefile(sys.modules[module])
    digest.update(module.encode() + name.encode())
    if src and os.path.exists(src):
        digest.update(Path(src).read_bytes())
    return True
