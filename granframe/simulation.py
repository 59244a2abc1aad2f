"""Simulation: a state, three strategies, a scheduler, observers and the energy ledger."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .core import layout as L
from .engine import scheduler as S
from .core.errors import InelasticCollapseError
from .core.state import State
from .engine.scheduler import Scheduler
from .core.overlaps import first_overlap
from .physics.base import Boundary, CollisionRule, SubstrateModel


#: largest overlap accepted in a start state, as a fraction of the pair's contact distance
OVERLAP_TOLERANCE = 1e-9


def check_overlaps(state: State, boundary: Boundary) -> None:
    """Raise ``ValueError`` naming the first pair of spheres that overlap (beyond round-off)."""
    period = boundary.size if boundary.periodic else None
    pair = first_overlap(state.positions, state.radius, period, OVERLAP_TOLERANCE)
    if pair is None:
        return
    i, j = pair
    d = state.positions[i] - state.positions[j]
    if boundary.periodic:
        box = np.asarray(boundary.size)
        d -= box * np.floor(d / box + 0.5)
    dist = float(np.hypot(*d))
    sigma = float(state.radius[i] + state.radius[j])
    raise ValueError(f"positions[{i}] and positions[{j}] overlap by {sigma - dist:.3e} m "
                     f"(allowed: at most {OVERLAP_TOLERANCE:g} of the contact distance {sigma:g} m)")


def _is_real(value) -> bool:
    """True for a real number (int or float, NumPy's included), not a bool or a string."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


class Observer:
    """A callback ``f(sim)`` called at exact times (``every`` s, or the given ``times``)."""

    def __init__(self, callback: Callable, every: float | None = None, times=None, start: float = 0.0,
                 index: int = 0):
        if (every is None) == (times is None):
            raise ValueError("Observer needs exactly one of every= (s) or times= (s)")
        if every is not None and not (_is_real(every) and 0 < every < math.inf):
            raise ValueError(f"Observer.every = {every!r} is out of range: allowed every > 0, finite (s)")
        self.callback = callback
        self.every = every
        self.times = None if times is None else np.sort(np.asarray(times, dtype=float))
        if self.times is not None and not np.all(np.isfinite(self.times)):
            raise ValueError(f"Observer.times = {times!r}: every sampling time must be a finite number (s)")
        if not (isinstance(index, (int, np.integer)) and index >= 0):
            raise ValueError(f"Observer.index = {index!r} is out of range: allowed integer index ≥ 0")
        self._k = int(index)
        self.start = float(start)

    @property
    def index(self) -> int:
        """How many sampling times have fired (the next one is number ``index``)."""
        return self._k

    def next_time(self, now: float) -> float:
        """The first sampling time ≥ now that has not fired yet (inf if none)."""
        if self.every is not None:
            return self.start + self._k * self.every
        return self.times[self._k] if self._k < len(self.times) else math.inf

    def fire(self, sim) -> None:
        self.callback(sim)
        self._k += 1


class Simulation:
    """An event-driven simulation of spheres on a substrate.

    Parameters
    ----------
    state : State — initial state at time ``time`` (s).
    collision : CollisionRule — particle–particle collisions.
    substrate : SubstrateModel — motion between collisions.
    boundary : Boundary — walls (with their own collision rule) or a periodic box.
    scheduler : ``"compiled"`` (default), ``"reference"`` (pure Python, O(N²)) or a Scheduler.
    collapse_dt, collapse_count : a sphere that collides more than ``collapse_count`` times in a row
        at intervals shorter than ``collapse_dt`` (s) signals an inelastic collapse. ``collapse_dt``
        is also the engine's time resolution for bounces: a pair (or a sphere at a wall) pressed
        together whose next bounce would come sooner is a sustained contact whatever the rule
        (:func:`granframe.engine.clusters.unresolved_pair_bounce`)
        (:class:`~granframe.core.errors.InelasticCollapseError`).
    stop_ratio : ``run(until_rest=True)`` also stops once E/E0 < stop_ratio (the paper: 1e-10); 0: only
        when every sphere rests (the energy left is known from the ledger only to round-off of E0, so
        a test against 0 would stop by chance once that little is left).
    """

    def __init__(self, state: State, collision: CollisionRule, substrate: SubstrateModel, boundary: Boundary, *,
                 scheduler: str | Scheduler = "compiled", time: float = 0.0, collapse_dt: float = 1e-9,
                 collapse_count: int = 100_000, stop_ratio: float = 1e-10):
        for name, obj, kind in (("collision", collision, CollisionRule), ("substrate", substrate, SubstrateModel),
                                ("boundary", boundary, Boundary)):
            if not isinstance(obj, kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {type(obj).__name__}")
        if not collapse_dt >= 0:
            raise ValueError(f"collapse_dt = {collapse_dt!r} is out of range: allowed collapse_dt ≥ 0 (s)")
        if not (isinstance(collapse_count, int) and collapse_count >= 1):
            raise ValueError(f"collapse_count = {collapse_count!r} is out of range: allowed integer ≥ 1")
        if not (_is_real(stop_ratio) and 0 <= stop_ratio < 1):
            raise ValueError(f"stop_ratio = {stop_ratio!r} is out of range: allowed 0 ≤ stop_ratio < 1")
        if not math.isfinite(time):
            raise ValueError(f"time = {time!r} is out of range: allowed a finite start time (s)")
        self.collision = collision
        self.substrate = substrate
        self.boundary = boundary
        self.collapse_dt = float(collapse_dt)
        self.collapse_count = collapse_count
        self.stop_ratio = float(stop_ratio)
        self.observers: list[Observer] = []
        self.stop_reason: str | None = None
        if isinstance(scheduler, str):
            from .engine.compiled import CompiledScheduler
            from .engine.reference import ReferenceScheduler

            choices = {"compiled": CompiledScheduler, "reference": ReferenceScheduler}
            if scheduler not in choices:
                raise ValueError(f"scheduler = {scheduler!r} is not allowed: choose 'compiled' or 'reference'")
            scheduler = choices[scheduler]()
        self.scheduler = scheduler
        self._set_state(state, float(time))

    #: ``f(config, state) -> Simulation``: installed by :mod:`granframe.workflow.build`, the layer that reads
    #: configurations (it sits above this module, which therefore never imports it)
    config_builder: Callable | None = None

    @classmethod
    def from_config(cls, config, state: State | None = None) -> "Simulation":
        """Build the simulation a run configuration describes (a RunConfig, a TOML path or a dict).

        The initial state follows the configuration (e.g. the paper's protocol) unless ``state`` is given.
        """
        if Simulation.config_builder is None:
            raise RuntimeError("Simulation.from_config needs granframe.workflow: import granframe first")
        return Simulation.config_builder(config, state)

    # ------------------------------------------------------------------ state
    def _set_state(self, state: State, time: float) -> None:
        self.scheduler.compile_ahead(self)  # on a cold cache, compiling starts while the state is checked
        self.boundary.check_inside(state.positions, state.radius)
        check_overlaps(state, self.boundary)
        self.time = time
        self._initial_table = np.ascontiguousarray(state.table.copy())
        self._initial_table[:, L.TLOC] = time
        self.scheduler.prepare(self)
        self._snap = None
        # energy reference: kinetic energy after the first segment set-up (which may snap spins)
        table, _, ledger = self.scheduler.snapshot(time)
        self.initial_energy = float(State.from_table(table).kinetic_energy())
        self.total_energy = self.initial_energy + float(ledger.sum())

    def _snapshot(self):
        """(state, ledger) at :attr:`time`, computed once per time (not to be edited)."""
        # events at the same time (a collision, its segment starts) change the state but not the clock
        key = (self.time, int(self.scheduler.counts.sum()))
        if self._snap is None or self._snap[0] != key:
            table, phase, ledger = self.scheduler.snapshot(self.time)
            self._snap = (key, State.from_table(table, phase), ledger)
        return self._snap[1], self._snap[2]

    @property
    def state(self) -> State:
        """The exact state at :attr:`time` (a copy; the simulation is not affected by edits)."""
        return self._snapshot()[0].copy()

    @state.setter
    def state(self, state: State) -> None:
        self._set_state(state, self.time)

    def checkpoint_state(self) -> dict:
        """Everything needed to continue this run exactly (arrays and scalars; see :meth:`restore`)."""
        return {"time": self.time, "initial_energy": self.initial_energy, "total_energy": self.total_energy,
                "initial_table": self._initial_table.copy(), "engine": self.scheduler.arrays()}

    def restore(self, saved: dict) -> None:
        """Continue bit for bit from :meth:`checkpoint_state` output (on a simulation of the same physics)."""
        self.scheduler.load_arrays({name: np.asarray(a) for name, a in saved["engine"].items()})
        self.time = float(saved["time"])
        self.initial_energy = float(saved["initial_energy"])
        self.total_energy = float(saved["total_energy"])
        self._snap = None

    @property
    def conserves_energy(self) -> bool:
        """True if no strategy of this simulation can remove kinetic energy (it can never come to rest)."""
        rules = (self.collision, self.substrate, self.boundary, self.boundary.wall_rule or self.collision)
        return all(s.conserves_energy for s in rules)

    @property
    def collapse_possible(self) -> bool:
        """False if every collision is elastic: an inelastic collapse cannot happen, and is not looked for."""
        return not (self.collision.conserves_energy and (self.boundary.wall_rule or self.collision).conserves_energy)

    @property
    def n(self) -> int:
        return self._initial_table.shape[0]

    @property
    def event_counts(self) -> dict:
        """Events processed so far, by kind (``layout.EVENT_NAMES``)."""
        return {name: int(c) for name, c in zip(L.EVENT_NAMES, self.scheduler.counts)}

    @property
    def last_event(self):
        """The last physical event: ``(kind, i, j)`` with kind "pair", "wall", "slip_end" or "stop",
        i the sphere, j the partner sphere, the wall id, or -1; None before any event."""
        return self.scheduler.last_event

    @property
    def ledger(self) -> dict:
        """Energy removed per channel (J) up to :attr:`time`, the kinetic energy, and the balance.

        ``initial + (energy already removed at the start) = kinetic + Σ channels`` up to round-off;
        ``balance`` is the difference.
        """
        snap, ledger = self._snapshot()
        out = {name: float(v) for name, v in zip(L.LEDGER_NAMES, ledger)}
        kinetic = snap.kinetic_energy()
        out["kinetic"] = kinetic
        out["initial"] = self.initial_energy
        out["balance"] = self.total_energy - kinetic - float(ledger.sum())
        return out

    # ------------------------------------------------------------------ observers
    def add_observer(self, callback: Callable, every: float | None = None, times=None, start: float | None = None,
                     index: int | None = None) -> Observer:
        """Call ``callback(sim)`` at exact times; returns the :class:`Observer`.

        ``every`` — at ``start + k·every`` (s) for k ≥ ``index`` (defaults: start = now, index = 0);
        ``times`` — at the given times (s) not yet passed.
        """
        obs = Observer(callback, every=every, times=times, start=self.time if start is None else start,
                       index=0 if index is None else index)
        if obs.times is not None and index is None:
            obs._k = int(np.searchsorted(obs.times, self.time))
        self.observers.append(obs)
        return obs

    def _fire_due(self) -> None:
        for obs in self.observers:
            while obs.next_time(self.time) <= self.time:
                obs.fire(self)

    # ------------------------------------------------------------------ running
    def run(self, until: float | None = None, *, until_rest: bool = False, max_events: int | None = None,
            stop_ratio: float | None = None) -> str:
        """Advance the simulation; returns the reason it stopped (``engine.scheduler.NAMES``).

        ``until`` — stop at exactly this time (s). ``until_rest`` — stop when every sphere rests or
        the kinetic energy falls below ``stop_ratio`` × the initial kinetic energy (at the first
        event where it does). ``max_events`` — stop after this many events. Observers fire at their
        exact times on the way.
        """
        if until is None and not until_rest and max_events is None:
            raise ValueError("run() needs until=, until_rest=True or max_events=")
        if until is not None and not _is_real(until):
            raise TypeError(f"until = {until!r} must be a number (s)")
        target = math.inf if until is None else float(until)
        if not target >= self.time:
            raise ValueError(f"until = {until!r} is out of range: allowed until ≥ current time {self.time!r} s")
        if max_events is not None and not (isinstance(max_events, (int, np.integer)) and max_events >= 1):
            raise ValueError(f"max_events = {max_events!r} is out of range: allowed integer max_events ≥ 1")
        if stop_ratio is not None and not (_is_real(stop_ratio) and 0 <= stop_ratio < 1):
            raise ValueError(f"stop_ratio = {stop_ratio!r} is out of range: allowed 0 ≤ stop_ratio < 1")
        if until_rest and until is None and max_events is None and self.conserves_energy:
            raise ValueError("until_rest = True can never stop: no strategy of this simulation removes energy "
                             "(elastic collisions, no substrate friction); give until= or max_events=")
        ratio = self.stop_ratio if stop_ratio is None else float(stop_ratio)
        stop_energy = ratio * self.initial_energy if until_rest and ratio > 0 else -1.0  # -1: no energy stop
        budget = math.inf if max_events is None else int(max_events)
        self._fire_due()
        reason = S.NAMES[S.UNTIL]
        if until_rest and self.scheduler.all_at_rest():
            self.stop_reason = S.NAMES[S.ALL_REST]
            return self.stop_reason
        while True:
            next_obs = min((o.next_time(self.time) for o in self.observers), default=math.inf)
            chunk_until = min(target, next_obs)
            code, t, n = self.scheduler.advance(self, chunk_until, min(budget, 2**62), stop_energy,
                                                stop_at_rest=until_rest)
            self.time = t
            budget -= n
            if code == S.COLLAPSE:
                raise InelasticCollapseError(self.scheduler.collapse_particles, t, self.collapse_count)
            self._fire_due()
            if code in (S.ALL_REST, S.ENERGY):
                reason = S.NAMES[code]
                break
            if code == S.UNTIL and (self.time >= target or chunk_until == math.inf):
                reason = S.NAMES[S.UNTIL]
                break
            if target == math.inf and n == 0 and self.scheduler.all_at_rest():
                reason = S.NAMES[S.ALL_REST]  # nothing will ever happen again: only observers would fire
                break
            if budget <= 0:
                reason = S.NAMES[S.MAX_EVENTS]
                break
        self.stop_reason = reason
        return reason
