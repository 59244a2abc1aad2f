"""Compile the far end of an event loop's kernels ahead, in a helper process, on a cold cache.

numba compiles a loop's kernels one after the other, each when it first types a call to it, and
a cold compile is that one long chain. On a machine with a second processor, a forked helper
compiles the kernels this process reaches last (a plan of kernels and argument types, in the
order given) and stores them in numba's disk cache; when this process reaches one of them, numba
finds it there and loads it instead of compiling it. The two meet somewhere in the middle, and a
kernel that both reach at once is compiled twice, with the same result. The machine code is the
same as that of a compile in one process; only who compiles it changes.

The helper starts only where it can help: the loop can be cached on disk and is not yet (for today's
sources), a second processor is there, the platform can fork and this process runs one thread
(forking a threaded process is unsafe), and ``GRANFRAME_COMPILE_HELPER`` is not ``0``. It writes
nothing but numba's cache files, prints nothing, keeps none of this process's files open, runs
none of its signal or exit handlers, and exits when its plan is done; a failure in it costs only
time, since this process compiles whatever it does not find.
"""

from __future__ import annotations

import os
import signal
import threading

_MAX_FD = os.sysconf("SC_OPEN_MAX") if hasattr(os, "sysconf") else 1024
#: the helpers started and not yet collected (process ids)
_RUNNING: list[int] = []
#: set in processes that must not start helpers (workers that already keep every processor busy)
disabled = False


def enabled() -> bool:
    """True if this process may start a helper now (see the module's docstring)."""
    return (not disabled and os.environ.get("GRANFRAME_COMPILE_HELPER", "1") != "0" and hasattr(os, "fork")
            and (os.cpu_count() or 1) >= 2 and threading.active_count() == 1)


def compile_plan(plan) -> None:
    """Compile every ``(dispatcher, argument types)`` of ``plan`` in turn (each a no-op if compiled or cached)."""
    for dispatcher, types in plan:
        dispatcher.compile(tuple(types))


def start(plan) -> int | None:
    """Fork a helper that runs :func:`compile_plan` on ``plan``; its process id (None if none was started)."""
    collect()
    if not enabled():
        return None
    pid = os.fork()
    if pid:
        _RUNNING.append(pid)
        return pid
    status = 1
    try:  # the helper: quiet, holding none of this process's files, and gone without its exit handlers
        for sig in (signal.SIGINT, signal.SIGTERM):  # a user's handlers (saving their work) must not run here
            signal.signal(sig, signal.SIG_DFL)
        os.closerange(3, _MAX_FD)  # no file (or lock on one) of this process stays open in the helper
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        os.close(devnull)
        compile_plan(plan)
        status = 0
    finally:
        os._exit(status)


def collect(wait: bool = False) -> list[int]:
    """Exit statuses of the helpers that have finished (all of them, waiting, with ``wait``)."""
    done = []
    for pid in list(_RUNNING):
        try:
            got, status = os.waitpid(pid, 0 if wait else os.WNOHANG)
        except ChildProcessError:  # collected elsewhere
            _RUNNING.remove(pid)
            continue
        if got:
            _RUNNING.remove(pid)
            done.append(os.waitstatus_to_exitcode(status))
    return done

