"""Writers attachable to a Simulation, with time or event-count triggers, and the run driver.

* Time triggers use :meth:`Simulation.add_observer` semantics: a callback fires at the exact times
  ``start + k·every`` (s), seeing the exact state there (``every_time``).
* Event triggers fire after the chunk of events in which the event count (the sum of
  ``sim.event_counts``) reached a multiple of ``every_events`` (:class:`EventObserver`).
* :func:`drive` runs a simulation in chunks of about half a second, honours event triggers and
  calls ``on_chunk`` after each chunk (progress bars). Splitting a run into chunks does not change its trajectory.
* :class:`RunSession` is a complete run: H5MD frames and observables, atomic checkpoints,
  progress, resume after a kill with a bit-identical continuation.
"""

from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Callable

from .simulation import Observer


def total_events(sim) -> int:
    """Events processed so far (all kinds in ``sim.event_counts``, bookkeeping included)."""
    return int(sum(sim.event_counts.values()))


def every_time(sim, callback: Callable, every: float, start: float = 0.0, index: int = 0) -> Observer:
    """Attach ``callback(sim)`` at times ``start + k·every`` (s) for k ≥ ``index``; returns the Observer.

    Unlike ``sim.add_observer`` the sampling grid is anchored at ``start`` (not at ``sim.time``),
    so a resumed run samples the same times as the original.
    """
    return sim.add_observer(callback, every=every, start=start, index=index)


class EventObserver:
    """Calls ``callback(sim)`` each time the event count has passed another ``every_events`` events."""

    def __init__(self, callback: Callable, every_events: int, done: int = 0):
        if not (isinstance(every_events, int) and every_events >= 1):
            raise ValueError(f"every_events = {every_events!r} is out of range: allowed integer ≥ 1")
        self.callback = callback
        self.every_events = every_events
        self.next_at = (done // every_events + 1) * every_events

    def due(self, done: int) -> bool:
        return done >= self.next_at

    def fire(self, sim, done: int) -> None:
        self.callback(sim)
        self.next_at = (done // self.every_events + 1) * self.every_events


def drive(sim, *, until=None, until_rest=False, max_events=None, event_observers=(), on_chunk=None,
          chunk_seconds: float = 0.5) -> str:
    """Run ``sim`` like :meth:`Simulation.run`, in chunks of about ``chunk_seconds`` of wall time.

    ``max_events`` counts all events since the start of the simulation (``total_events``), so a
    resumed run stops where the original would have. Returns the stop reason.
    """
    if until is None and not until_rest and sim.observers:
        raise ValueError("drive(max_events=...) with time observers needs until= or until_rest=True as well: "
                         "once every sphere rests no events come and the observers would fire forever")
    chunk = 10_000
    while True:
        done = total_events(sim)
        if max_events is not None and done >= max_events:
            return "max_events"
        budget = chunk
        for eo in event_observers:
            budget = min(budget, eo.next_at - done)
        if max_events is not None:
            budget = min(budget, max_events - done)
        wall = _time.perf_counter()
        reason = sim.run(until=until, until_rest=until_rest, max_events=max(1, budget))
        wall = _time.perf_counter() - wall
        done_now = total_events(sim)
        if done_now - done >= budget // 2 and wall > 0:  # a full chunk: adapt its size to the event rate
            chunk = int(min(max(1_000, chunk * chunk_seconds / wall), 5_000_000))
        for eo in event_observers:
            if eo.due(done_now):
                eo.fire(sim, done_now)
        if on_chunk is not None:
            on_chunk(sim)
        if reason != "max_events":
            return reason


class RunSession:
    """A run of a config to completion: output file, writers, checkpoints, progress."""

    def __init__(self, cfg, out: Path, sim, writer, quiet: bool):
        from .config import to_toml

        self.cfg = cfg
        self.out = out
        self.sim = sim
        self.writer = writer
        self.quiet = quiet
        self.config_text = to_toml(cfg)
        from .io.checkpoint import checkpoint_path

        self.ckpt = checkpoint_path(out)

    # ------------------------------------------------------------------ entry points
    @classmethod
    def start(cls, cfg, out: Path, quiet=False, resume=False, overwrite=False) -> Path:
        from .io.checkpoint import checkpoint_path
        from .io.h5md import H5MDWriter

        if resume and checkpoint_path(out).exists():
            return cls.resume(out, quiet=quiet)
        if out.exists() and not (overwrite or resume):
            raise FileExistsError(f"{str(out)!r} exists: continue it with resume, or overwrite it")
        out.parent.mkdir(parents=True, exist_ok=True)
        sim = cfg.build_simulation()
        checkpoint_path(out).unlink(missing_ok=True)
        writer = H5MDWriter.create(out, cfg, sim, cfg.output.what)
        self = cls(cfg, out, sim, writer, quiet)
        self._attach(frame_index=0, sample_index=0)
        self._checkpoint()
        return self._execute()

    @classmethod
    def resume(cls, out: Path, quiet=False) -> Path:
        from .config import load_config, parse_toml
        from .io import checkpoint, h5md
        from .core.state import State

        ckpt = checkpoint.load(checkpoint.checkpoint_path(out))
        if ckpt["status"] == "finished" and h5md.run_status(out) == "finished":
            return out
        cfg = load_config(parse_toml(ckpt["config"], str(out)))
        sim = cfg.build_simulation(State.from_table(ckpt["initial_table"].copy()))
        checkpoint.restore(sim, ckpt)
        c = ckpt["counters"]
        h5md.truncate(out, c["frames"], c["samples"])
        writer = h5md.H5MDWriter.reopen(out)
        self = cls(cfg, out, sim, writer, quiet)
        self._attach(frame_index=c["frame_index"], sample_index=c["sample_index"])
        return self._execute()

    # ------------------------------------------------------------------ machinery
    def _attach(self, frame_index: int, sample_index: int) -> None:
        out = self.cfg.output
        w = self.writer
        # observables first: at a shared time a reader never sees more frames than observable samples
        self.samples_obs = every_time(self.sim, w.write_observables,
                                      out.sample_every, index=sample_index)
        self.frames_obs = None
        if out.what:
            self.frames_obs = every_time(self.sim, w.write_frame, out.every,
                                         index=frame_index)

    def _counters(self) -> dict:
        return {"frame_index": self.frames_obs.index if self.frames_obs else 0, "sample_index": self.samples_obs.index,
                "frames": self.writer.frames, "samples": self.writer.samples}

    def _checkpoint(self, status="running", stop_reason="") -> None:
        from .io import checkpoint

        checkpoint.save(self.ckpt, self.sim, self.config_text, self._counters(), status, stop_reason)

    def _execute(self) -> Path:
        from .progress import Progress

        run = self.cfg.run
        sim = self.sim
        t0 = _time.perf_counter()
        saver = EventObserver(lambda s: self._checkpoint(), self.cfg.output.checkpoint_every_events,
                              done=total_events(sim))
        with Progress(sim, until=run.until, quiet=self.quiet) as bar:
            try:
                reason = drive(sim, until=run.until, until_rest=run.until_rest, max_events=run.max_events,
                               event_observers=[saver], on_chunk=bar.update)
            except BaseException as exc:
                self.writer.close("failed", error=f"{type(exc).__name__}: {exc}"[:500])
                raise
        last = [o.next_time(sim.time) - o.every for o in (self.samples_obs, self.frames_obs) if o is not None]
        if any(t < sim.time for t in last):
            # the run stopped between sampling times: record the final state as one more sample
            self.writer.write_observables(sim)
            if self.frames_obs is not None:
                self.writer.write_frame(sim)
        self.writer.close("finished", stop_reason=reason, final_time=sim.time,
                          wall_seconds=_time.perf_counter() - t0, events=total_events(sim))
        self._checkpoint("finished", reason)
        return self.out
