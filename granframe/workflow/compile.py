"""Compile the event loops of several physics compositions ahead of their runs, in parallel.

Each composition of collision rule, substrate model and boundary has its own compiled event loop
(cached on disk: :mod:`granframe.engine.codegen`). A study that uses several compositions pays
their cold compiles one after the other unless they are compiled ahead: the first composition here
(which also compiles the kernels all loops share), the others at once in worker processes, after
which every loop loads from the cache in this process.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

from ..engine import ahead
from ..engine.compiled import kernel_map
from ..engine.codegen import loop_module
from ..simulation import Simulation

#: the compositions a forked worker compiles (set before the pool forks)
_PENDING: list = []


def _compile(composition) -> None:
    """Build a Simulation of ``(state, collision, substrate, boundary)`` and run a few events (compiles its loop)."""
    state, collision, substrate, boundary = composition
    Simulation(state, collision, substrate, boundary).run(max_events=20)


def _compile_pending(k: int) -> None:
    ahead.disabled = True  # the workers keep the processors busy already: no compile helpers of their own
    _compile(_PENDING[k])


def compile_loops(compositions, processes: int = 1) -> int:
    """Compile (or load from the cache) the event loop of every composition; returns how many loops.

    ``compositions``: ``(state, collision, substrate, boundary)`` tuples, the state a small one that
    fits the boundary (a few spheres). Compositions that share a loop are compiled once. With
    ``processes`` > 1, loops after the first compile in that many forked worker processes at once
    (where the platform can fork; else one after the other).
    """
    if not (isinstance(processes, int) and processes >= 1):
        raise ValueError(f"processes = {processes!r} is out of range: an integer ≥ 1")
    loops = {}
    for comp in compositions:
        name = loop_module(kernel_map(*comp[1:])).__name__
        loops.setdefault(name, comp)
    todo = list(loops.values())
    if not todo:
        return 0
    _compile(todo[0])  # the kernels every loop shares are compiled and cached with the first
    rest = todo[1:]
    if processes > 1 and len(rest) > 1 and "fork" in mp.get_all_start_methods():
        _PENDING[:] = rest
        try:
            with ProcessPoolExecutor(max_workers=min(processes, len(rest)), mp_context=mp.get_context("fork")) as pool:
                list(pool.map(_compile_pending, range(len(rest))))
        finally:
            _PENDING.clear()
    for comp in rest:
        _compile(comp)  # loads from the cache the workers wrote (or compiles, without workers)
    return len(todo)
