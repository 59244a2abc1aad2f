"""The contract between a Simulation and the event loop that advances it."""

from __future__ import annotations

import abc


class Scheduler(abc.ABC):
    """Drives the strategies: predicts events, pops the earliest, applies it, re-predicts."""

    @abc.abstractmethod
    def prepare(self, sim) -> None:
        """(Re)build every prediction from the synchronised state of ``sim``."""

    @abc.abstractmethod
    def advance(self, sim, until: float, max_events: int, stop_energy: float) -> int:
        """Process events up to time ``until`` (s) and synchronise every sphere to the stop time.

        Stops early after at most ``max_events`` events, when every sphere rests, or when the
        kinetic energy booked so far falls below ``stop_energy`` (J). Returns a status code
        (``granframe.engine.status``).
        """

    @abc.abstractmethod
    def all_at_rest(self) -> bool:
        """True if every sphere is at rest."""
