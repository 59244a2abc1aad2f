"""The contract between a Simulation and the event loop that advances it.

A :class:`Scheduler` owns the dynamic state of a run: every sphere's row of the particle table at
its own local time, the motion phases, the energy ledger and the event counts. The
:class:`~granframe.Simulation` asks it to prepare, to advance up to a time, for snapshots at exact
times, and for its complete state (checkpoints). Two implementations exist: the compiled one
(:mod:`granframe.engine.compiled`) and the pure-Python reference (:mod:`granframe.engine.reference`).
"""

from __future__ import annotations

import abc

import numpy as np

# status codes returned by Scheduler.advance
UNTIL = 0  #: reached the requested time
MAX_EVENTS = 1  #: processed the requested number of events (the state is at the last event)
ALL_REST = 2  #: every sphere is at rest
ENERGY = 3  #: the kinetic energy fell below the stop energy
COLLAPSE = 4  #: inelastic collapse detected (see Scheduler.collapse_particles)
NAMES = ("until", "max_events", "all_rest", "energy", "collapse")


class Scheduler(abc.ABC):
    """Drives the strategies: predicts events, pops the earliest, applies it, re-predicts."""

    def compile_ahead(self, sim) -> None:
        """Start, in the background, what :meth:`prepare` will need for ``sim`` (called first; by default nothing)."""

    @abc.abstractmethod
    def prepare(self, sim) -> None:
        """Start from ``sim._initial_table`` at ``sim.time``: begin every segment, predict every event."""

    @abc.abstractmethod
    def advance(self, sim, until: float, max_events: int, stop_energy: float,
                stop_at_rest: bool = False) -> tuple[int, float, int]:
        """Process events in time order up to time ``until`` (s).

        Stops early after ``max_events`` events, at the first event after which every sphere rests
        (if ``stop_at_rest``), or at the first event after which the kinetic energy (``sim.total_energy``
        minus the ledger) is at most ``stop_energy`` (J; negative: never). Returns
        ``(status, time, events)``: a status code of this module, the time reached (s) and the
        number of events processed.
        """

    @abc.abstractmethod
    def all_at_rest(self) -> bool:
        """True if every sphere is at rest."""

    @abc.abstractmethod
    def snapshot(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(table, phase, ledger)`` with every sphere moved to time ``t`` (s), in the original order.

        ``t`` lies between the last event and the time reached; the scheduler itself is not changed.
        """

    @property
    @abc.abstractmethod
    def counts(self) -> np.ndarray:
        """Events processed so far, by kind (int64, indexed as ``granframe.core.layout.EVENT_NAMES``)."""

    @property
    @abc.abstractmethod
    def last_event(self) -> tuple[str, int, int] | None:
        """``(kind, i, j)`` of the last physical event in original sphere indices (j a sphere, a wall id
        or −1), or None before any."""

    @property
    @abc.abstractmethod
    def collapse_particles(self) -> tuple[int, ...]:
        """The spheres of the inelastic collapse that stopped :meth:`advance` (original indices)."""

    @abc.abstractmethod
    def arrays(self) -> dict[str, np.ndarray]:
        """The complete dynamic state as named arrays (copies), for checkpoints."""

    @abc.abstractmethod
    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Continue exactly from :meth:`arrays` output (of a scheduler of the same kind and physics)."""
