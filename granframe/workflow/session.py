"""A run session: one config run to completion with H5MD output, checkpoints and a progress bar.

* Time triggers are :meth:`Simulation.add_observer` observers anchored at t = 0, so a resumed run
  samples the same exact times as the original.
* Event triggers (:class:`EventObserver`) fire after the chunk of events in which the event count
  (the sum of ``sim.event_counts``) reached another multiple of ``every_events``.
* :func:`drive` runs a simulation in chunks of about half a second of wall time, honours event
  triggers and calls ``on_chunk`` after each chunk (progress bars). Chunking never changes the trajectory.
* :class:`RunSession` ties them together: frames and observables, atomic checkpoints (also during
  the paper's thermalisation), progress, an exclusive lock on the run file, output and wall-time
  limits, and resume after a kill with a bit-identical continuation. A run is identified by the
  digest of its resolved config: resume with another config is refused (naming the changed keys)
  unless asked to continue with a change of run control only.
"""

from __future__ import annotations

import time as _time
from pathlib import Path
from typing import Callable

from ..config import ConfigError, RunConfig, load_config, parse_toml, to_dict, to_toml
from ..config.digest import changed_keys, config_digest, describe_changes
from ..core.state import State
from ..initial import Thermalisation
from ..io import checkpoint, h5md
from ..io.integrity import DamagedFileError
from .build import build_simulation, build_state, calibrated, lattice_start
from .cadence import OutputBudget, OutputVolumeError, check_output_volume, observer_grids
from .lock import RunFileLock
from .progress import FractionBar, Progress, total_events

#: config keys a run may be continued with a change of (``allow_change``): they do not alter the past
CONTINUABLE = ("run.",)


class RunTimeLimitError(TimeoutError):
    """A run reached its wall-clock limit; it is checkpointed and can be resumed."""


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


def check_deadline(deadline: float | None, sim) -> None:
    """Raise :class:`RunTimeLimitError` once ``time.monotonic()`` has passed ``deadline``."""
    if deadline is not None and _time.monotonic() > deadline:
        raise RunTimeLimitError(f"wall-clock limit reached at t = {sim.time:.6g} s")


def drive(sim, *, until=None, until_rest=False, max_events=None, event_observers=(), on_chunk=None,
          chunk_seconds: float = 0.5, deadline: float | None = None) -> str:
    """Run ``sim`` like :meth:`Simulation.run`, in chunks of about ``chunk_seconds`` of wall time.

    ``max_events`` counts all events since the start of the simulation (``total_events``), so a
    resumed run stops where the original would have. ``deadline`` (``time.monotonic()`` value):
    stop with :class:`RunTimeLimitError` after the first chunk that ends later. Returns the stop reason.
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
        check_deadline(deadline, sim)


def _conserves_energy(cfg: RunConfig) -> bool:
    """True if none of the config's strategies can remove energy (``conserves_energy`` of each)."""
    flags = [getattr(s, "conserves_energy", None) for s in (cfg.collision, cfg.substrate, cfg.boundary)]
    return all(flag is True for flag in flags)


def _refuse_endless(cfg: RunConfig, state: State) -> None:
    run = cfg.run
    if run.until_rest and run.until is None and run.max_events is None and _conserves_energy(cfg) \
            and state.kinetic_energy() > 0:
        raise ConfigError("run.until_rest = true can never be reached: no strategy of this config removes energy "
                          "(collision, substrate and boundary conserve it); set run.until (s) or run.max_events")


def _check_change(old: RunConfig, new: RunConfig, where, allow_change: bool) -> None:
    """Refuse to continue ``where`` (run with ``old``) with ``new`` unless only run control changed
    and ``allow_change`` is set."""
    keys = changed_keys(old, new)
    if not keys:
        return
    if not allow_change:
        raise ConfigError(f"{str(where)!r} was run with another config ({describe_changes(old, new)}): resume "
                          f"continues a run only with its own config; allow the change to continue with run "
                          f"control changes, or start a new run")
    fixed = [k for k in keys if not k.startswith(CONTINUABLE)]
    if fixed:
        raise ConfigError(f"{str(where)!r} cannot continue with a change of {', '.join(fixed)}: only run control "
                          f"(run.*) may change mid-run; start a new run")


class RunSession:
    """A run of a config to completion: output file, writers, checkpoints, progress, limits."""

    def __init__(self, cfg: RunConfig, out: Path, quiet: bool = False, deadline: float | None = None):
        self.cfg = cfg
        self.out = out
        self.quiet = quiet
        self.deadline = deadline
        self.config_text = to_toml(cfg)
        self.digest = config_digest(cfg)
        self.checkpoint_file = checkpoint.checkpoint_path(out)
        self.sim = None
        self.writer = None
        self.budget = None

    # ------------------------------------------------------------------ entry points
    @classmethod
    def start(cls, cfg: RunConfig, out: Path, quiet=False, resume=False, overwrite=False, deadline=None) -> Path:
        """Run ``cfg`` into ``out``; with ``resume`` continue it if a checkpoint or run file is there."""
        _refuse_folder(out)
        with RunFileLock(out):
            if resume and (checkpoint.checkpoint_path(out).exists() or out.exists()):
                return cls._resume_locked(out, cfg, False, quiet, deadline)
            if out.exists() and not overwrite:
                raise FileExistsError(f"{str(out)!r} exists: continue it with resume, or overwrite it")
            return cls(cfg, out, quiet, deadline)._start()

    @classmethod
    def resume(cls, out: Path, config=None, allow_change=False, quiet=False, deadline=None) -> Path:
        """Continue the run of ``out`` from its checkpoint (see :func:`resume`)."""
        _refuse_folder(out)
        cfg = None if config is None else load_config(config)
        with RunFileLock(out):
            return cls._resume_locked(out, cfg, allow_change, quiet, deadline)

    @classmethod
    def _resume_locked(cls, out: Path, cfg, allow_change, quiet, deadline) -> Path:
        ckpt_file = checkpoint.checkpoint_path(out)
        if not ckpt_file.exists():
            return cls._restart(out, cfg, allow_change, quiet, deadline)
        saved = checkpoint.load(ckpt_file)
        stored = load_config(parse_toml(saved["config"], str(ckpt_file)))
        if config_digest(stored) != saved["config_digest"]:
            raise DamagedFileError(f"{str(ckpt_file)!r} is damaged: its config does not match its digest")
        if cfg is not None:
            _check_change(stored, cfg, out, allow_change)
        self = cls(stored if cfg is None else cfg, out, quiet, deadline)
        if saved["phase"] == "thermalising":
            return self._start(thermalised=saved)
        if saved["status"] == "finished":
            self._verify_run_file(saved)
            if cfg is not None and changed_keys(stored, cfg):
                raise ConfigError(f"{str(out)!r} has finished: a finished run is not continued with a change; "
                                  f"start a new run")
            return out
        return self._continue(saved, stored)

    @classmethod
    def _restart(cls, out: Path, cfg, allow_change, quiet, deadline) -> Path:
        """A run killed before its first checkpoint: start it again from the config its file stores."""
        if not out.exists():
            raise FileNotFoundError(f"no checkpoint {str(checkpoint.checkpoint_path(out))!r} and no run file: "
                                    f"nothing to resume (start the run)")
        stored = load_config(parse_toml(h5md.read_config_text(out), str(out)))
        if h5md.run_status(out) == "finished":
            raise FileNotFoundError(f"no checkpoint {str(checkpoint.checkpoint_path(out))!r} beside the finished "
                                    f"run {str(out)!r}: nothing to resume")
        if cfg is not None:
            _check_change(stored, cfg, out, allow_change)
        return cls(stored if cfg is None else cfg, out, quiet, deadline)._start()

    # ------------------------------------------------------------------ phases
    def _start(self, thermalised: dict | None = None) -> Path:
        """From the config's start: initial state (thermalisation checkpointed), run file, run."""
        cfg, out = self.cfg, self.out
        check_output_volume(cfg, out)
        if thermalised is None:  # a fresh start: nothing of an earlier run may be resumed by mistake
            self.checkpoint_file.unlink(missing_ok=True)
            out.unlink(missing_ok=True)
        init = cfg.particles.initial
        if init.kind == "paper":
            lattice = lattice_start(cfg)
            _refuse_endless(cfg, lattice)
            protocol = Thermalisation(lattice, cfg.boundary, init.collisions_per_particle)
            if thermalised is not None:
                checkpoint.restore(protocol.sim, thermalised)
            else:
                self._save(protocol.sim, "thermalising")
            state = calibrated(cfg, self._thermalise(protocol))
        else:
            state = build_state(cfg)
            _refuse_endless(cfg, state)
        self.sim = build_simulation(cfg, state)
        self.writer = h5md.H5MDWriter.create(out, self.sim, cfg.output.what, self.config_text, to_dict(cfg),
                                             {"config_digest": self.digest})
        self._attach(frame_index=0, sample_index=0)
        self._checkpoint()
        return self._execute()

    def _thermalise(self, protocol: Thermalisation) -> State:
        """Run the start protocol to its end, checkpointed every ``checkpoint_every_events`` events."""
        every = self.cfg.output.checkpoint_every_events
        saved_at = total_events(protocol.sim)
        with FractionBar("thermalise", quiet=self.quiet) as bar:
            while not protocol.done:
                bar(protocol.fraction)
                protocol.step(bar)
                saved_at = self._thermalisation_checkpoint(protocol, saved_at, every)
        return protocol.result()

    def _thermalisation_checkpoint(self, protocol: Thermalisation, saved_at: int, every: int) -> int:
        """Checkpoint the start protocol if ``every`` events have passed; stop at the deadline. Returns
        the event count of the last checkpoint."""
        done = total_events(protocol.sim)
        if done - saved_at >= every:
            self._save(protocol.sim, "thermalising")
            saved_at = done
        try:
            check_deadline(self.deadline, protocol.sim)
        except RunTimeLimitError as exc:
            self._save(protocol.sim, "thermalising")
            raise RunTimeLimitError(f"{exc} of the start's thermalisation (checkpointed: resume it)") from None
        return saved_at

    def _verify_run_file(self, saved: dict) -> tuple[int, int]:
        """Refuse, before anything is touched, a run file that the checkpoint cannot continue."""
        out = self.out
        if not out.exists():
            raise FileNotFoundError(f"the checkpoint {str(self.checkpoint_file)!r} has no run file {str(out)!r}: "
                                    f"start the run again (overwrite)")
        attributes = h5md.run_attributes(out)
        digest = attributes.get("config_digest")
        if digest is None:
            digest = config_digest(load_config(parse_toml(h5md.read_config_text(out), str(out))))
        if digest != saved["config_digest"]:
            raise ConfigError(f"{str(self.checkpoint_file)!r} belongs to another run than {str(out)!r} (their config "
                              f"digests differ): nothing was changed")
        frames, samples = h5md.complete_samples(out)
        need = saved["counters"]
        if frames < need["frames"] or samples < need["samples"]:
            raise DamagedFileError(f"{str(out)!r} holds {frames} frames and {samples} samples, fewer than its "
                                   f"checkpoint's {need['frames']} and {need['samples']}: it is damaged")
        return frames, samples

    def _continue(self, saved: dict, stored: RunConfig) -> Path:
        """Continue a killed or stopped run from its (verified) checkpoint."""
        self._verify_run_file(saved)
        cfg = self.cfg
        self.sim = build_simulation(cfg, State.from_table(saved["saved"]["initial_table"].copy()))
        checkpoint.restore(self.sim, saved)
        counters = saved["counters"]
        h5md.truncate(self.out, counters["frames"], counters["samples"])
        changed = bool(changed_keys(stored, cfg))
        self.writer = h5md.H5MDWriter.reopen(self.out, (self.config_text, to_dict(cfg)) if changed else None,
                                             {"config_digest": self.digest})
        self._attach(frame_index=counters["frame_index"], sample_index=counters["sample_index"])
        return self._execute()

    # ------------------------------------------------------------------ machinery
    def _attach(self, frame_index: int, sample_index: int) -> None:
        sample_grid, frame_grid = observer_grids(self.cfg)
        self.budget = OutputBudget(self.cfg, self.writer.frames, self.writer.samples)
        # observables first: at a shared time a reader never sees more frames than observable samples
        self.samples_observer = self.sim.add_observer(self._write_sample, index=sample_index, **sample_grid)
        self.frames_observer = None
        if self.cfg.output.what:
            self.frames_observer = self.sim.add_observer(self._write_frame, index=frame_index, **frame_grid)

    def _write_sample(self, sim) -> None:
        check_deadline(self.deadline, sim)  # also here: a run of few events may spend its time writing
        self.budget.spend(self.budget.sample, sim.time)
        self.writer.write_observables(sim)

    def _write_frame(self, sim) -> None:
        self.budget.spend(self.budget.frame, sim.time)
        self.writer.write_frame(sim)

    def _counters(self) -> dict:
        return {"frame_index": self.frames_observer.index if self.frames_observer else 0,
                "sample_index": self.samples_observer.index,
                "frames": self.writer.frames, "samples": self.writer.samples}

    def _save(self, sim, phase: str, counters=None, status="running", stop_reason="") -> None:
        checkpoint.save(self.checkpoint_file, sim, phase=phase, config_text=self.config_text,
                        config_digest=self.digest, counters=counters or {}, status=status, stop_reason=stop_reason)

    def _checkpoint(self, status="running", stop_reason="") -> None:
        self._save(self.sim, "running", self._counters(), status, stop_reason)

    def _execute(self) -> Path:
        run = self.cfg.run
        sim = self.sim
        t0 = _time.perf_counter()
        saver = EventObserver(lambda s: self._checkpoint(), self.cfg.output.checkpoint_every_events,
                              done=total_events(sim))
        with Progress(sim, until=run.until, quiet=self.quiet) as bar:
            try:
                reason = drive(sim, until=run.until, until_rest=run.until_rest, max_events=run.max_events,
                               event_observers=[saver], on_chunk=bar.update, deadline=self.deadline)
            except (RunTimeLimitError, OutputVolumeError) as exc:  # raised where the state is consistent
                self._checkpoint()
                self.writer.close("stopped", error=f"{exc}"[:500])
                raise
            except BaseException as exc:
                self.writer.close("failed", error=f"{type(exc).__name__}: {exc}"[:500])
                raise
        observers = [o for o in (self.samples_observer, self.frames_observer) if o is not None]
        if any(_last_sampled(o, sim.time) < sim.time for o in observers):
            # the run stopped between sampling times: record the final state as one more sample
            self.writer.write_observables(sim)
            if self.frames_observer is not None:
                self.writer.write_frame(sim)
        self.writer.close("finished", stop_reason=reason, final_time=sim.time,
                          wall_seconds=_time.perf_counter() - t0, events=total_events(sim))
        self._checkpoint("finished", reason)
        return self.out


def _last_sampled(observer, now: float) -> float:
    """The last sampling time of ``observer`` that has fired (−inf before the first)."""
    if observer.every is not None:
        return observer.start + (observer.index - 1) * observer.every
    return observer.times[observer.index - 1] if observer.index > 0 else -float("inf")


def _refuse_folder(out: Path) -> None:
    if out.is_dir():
        raise IsADirectoryError(f"{str(out)!r} is a folder: give the run file's name, e.g. {str(out / 'run.h5')!r}")


def run(config, out, quiet: bool = False, resume: bool = False, overwrite: bool = False,
        time_limit: float | None = None) -> Path:
    """Run ``config`` (path, dict or RunConfig) to completion, writing H5MD output to ``out`` and
    atomic checkpoints beside it (``OUT.ckpt``).

    ``resume=True`` continues the run of ``out`` if there is one, provided it was run with this
    config (else a one-line :class:`ConfigError` names the changed keys), and starts afresh
    otherwise. An existing ``out`` is replaced only with ``overwrite=True``. ``time_limit`` (s of
    wall time): stop, checkpointed, with :class:`RunTimeLimitError` once it has passed. Returns the
    output path.
    """
    return RunSession.start(load_config(config), Path(out), quiet=quiet, resume=resume, overwrite=overwrite,
                            deadline=_deadline(time_limit))


def resume(path, quiet: bool = False, config=None, allow_change: bool = False, time_limit: float | None = None) -> Path:
    """Continue the run whose output is ``path`` from its last checkpoint (bit-identical continuation).

    A run killed before its first checkpoint is started again from the config its file stores.
    ``config`` — the config to continue with: refused if it differs from the run's own, unless
    ``allow_change`` and only run control (``run.*``) changed.
    """
    return RunSession.resume(Path(path), config=config, allow_change=allow_change, quiet=quiet,
                             deadline=_deadline(time_limit))


def _deadline(time_limit: float | None) -> float | None:
    if time_limit is None:
        return None
    if not time_limit > 0:
        raise ValueError(f"time_limit = {time_limit!r} is out of range: allowed time_limit > 0 (s)")
    return _time.monotonic() + time_limit
