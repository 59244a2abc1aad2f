"""A run session: one config run to completion with H5MD output, checkpoints and a progress bar.

* Time triggers are :meth:`Simulation.add_observer` observers anchored at t = 0, so a resumed run
  samples the same exact times as the original.
* Event triggers (:class:`EventObserver`) fire after the chunk of events in which the event count
  (the sum of ``sim.event_counts``) reached another multiple of ``every_events``.
* :func:`drive` runs a simulation in chunks of about half a second of wall time, honours event
  triggers and calls ``on_chunk`` after each chunk (progress bars). Chunking never changes the trajectory.
* :class:`RunSession` ties them together: frames and observables, atomic checkpoints, progress,
  and resume after a kill with a bit-identical continuation.
"""

from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Callable

from ..config import load_config, parse_toml, to_dict, to_toml
from ..core.state import State
from ..io import checkpoint, h5md
from .build import build_simulation
from .progress import FractionBar, Progress, total_events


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
        budget = min([chunk, *(eo.next_at - done for eo in event_observers)])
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
        self.cfg = cfg
        self.out = out
        self.sim = sim
        self.writer = writer
        self.quiet = quiet
        self.config_text = to_toml(cfg)
        self.checkpoint_file = checkpoint.checkpoint_path(out)

    # ------------------------------------------------------------------ entry points
    @classmethod
    def start(cls, cfg, out: Path, quiet=False, resume=False, overwrite=False) -> Path:
        if resume and checkpoint.checkpoint_path(out).exists():
            return cls.resume(out, quiet=quiet)
        if out.exists() and not (overwrite or resume):
            raise FileExistsError(f"{str(out)!r} exists: continue it with resume, or overwrite it")
        out.parent.mkdir(parents=True, exist_ok=True)
        with FractionBar("thermalise", quiet=quiet) as bar:
            sim = build_simulation(cfg, progress=bar)
        checkpoint.checkpoint_path(out).unlink(missing_ok=True)
        writer = h5md.H5MDWriter.create(out, sim, cfg.output.what, to_toml(cfg), to_dict(cfg))
        self = cls(cfg, out, sim, writer, quiet)
        self._attach(frame_index=0, sample_index=0)
        self._checkpoint()
        return self._execute()

    @classmethod
    def resume(cls, out: Path, quiet=False) -> Path:
        saved = checkpoint.load(checkpoint.checkpoint_path(out))
        if saved["status"] == "finished" and h5md.run_status(out) == "finished":
            return out
        cfg = load_config(parse_toml(saved["config"], str(out)))
        sim = build_simulation(cfg, State.from_table(saved["initial_table"].copy()))
        checkpoint.restore(sim, saved)
        counters = saved["counters"]
        h5md.truncate(out, counters["frames"], counters["samples"])
        writer = h5md.H5MDWriter.reopen(out)
        self = cls(cfg, out, sim, writer, quiet)
        self._attach(frame_index=counters["frame_index"], sample_index=counters["sample_index"])
        return self._execute()

    # ------------------------------------------------------------------ machinery
    def _attach(self, frame_index: int, sample_index: int) -> None:
        out = self.cfg.output
        # observables first: at a shared time a reader never sees more frames than observable samples
        self.samples_observer = self.sim.add_observer(self.writer.write_observables, every=out.sample_every,
                                                      start=0.0, index=sample_index)
        self.frames_observer = None
        if out.what:
            self.frames_observer = self.sim.add_observer(self.writer.write_frame, every=out.every, start=0.0,
                                                         index=frame_index)

    def _counters(self) -> dict:
        return {"frame_index": self.frames_observer.index if self.frames_observer else 0,
                "sample_index": self.samples_observer.index,
                "frames": self.writer.frames, "samples": self.writer.samples}

    def _checkpoint(self, status="running", stop_reason="") -> None:
        checkpoint.save(self.checkpoint_file, self.sim, self.config_text, self._counters(), status, stop_reason)

    def _execute(self) -> Path:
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
        observers = [o for o in (self.samples_observer, self.frames_observer) if o is not None]
        if any(o.next_time(sim.time) - o.every < sim.time for o in observers):
            # the run stopped between sampling times: record the final state as one more sample
            self.writer.write_observables(sim)
            if self.frames_observer is not None:
                self.writer.write_frame(sim)
        self.writer.close("finished", stop_reason=reason, final_time=sim.time,
                          wall_seconds=_time.perf_counter() - t0, events=total_events(sim))
        self._checkpoint("finished", reason)
        return self.out


def run(config, out, quiet: bool = False, resume: bool = False, overwrite: bool = False) -> Path:
    """Run ``config`` (path, dict or RunConfig) to completion, writing H5MD output to ``out`` and
    atomic checkpoints beside it (``OUT.ckpt``).

    ``resume=True`` continues from the checkpoint if there is one (else starts afresh). An existing
    ``out`` is replaced only with ``overwrite=True``. Returns the output path.
    """
    return RunSession.start(load_config(config), Path(out), quiet=quiet, resume=resume, overwrite=overwrite)


def resume(path, quiet: bool = False) -> Path:
    """Continue the run whose output is ``path`` from its last checkpoint (bit-identical continuation)."""
    return RunSession.resume(Path(path), quiet=quiet)
