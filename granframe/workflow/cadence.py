"""When a run writes, and how much: its sampling times and the bytes they add up to.

Linear spacing samples every ``output.every`` s (observables every ``output.sample_every`` s);
log spacing samples t = 0 and ``first``·10^(k/``per_decade``) s. Before a run starts,
:func:`check_output_volume` estimates the bytes it will write and refuses a run above
``output.max_bytes`` or above the free space of the disk, with a one-line error that suggests a
coarser or log-spaced cadence. A run whose end cannot be foreseen (``until_rest`` without
``until``) is watched while it runs (:class:`OutputBudget`).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np

from ..config import RunConfig
from ..io.h5md import frame_bytes, sample_bytes

#: log-spaced times are listed up to this time (s); every run ends long before
LOG_HORIZON = 1e12
#: bytes of HDF5 structure (groups, attributes, chunk indices) besides the data, roughly
FILE_OVERHEAD = 1_000_000


class OutputVolumeError(ValueError):
    """A run would write more than its output limit or the disk holds; one line with a remedy."""


def log_times(first: float, per_decade: int, last: float = LOG_HORIZON) -> np.ndarray:
    """t = 0 and ``first``·10^(k/``per_decade``) up to ``last`` (s)."""
    count = int(math.floor(per_decade * math.log10(max(last, first) / first) + 1e-9)) + 1
    return np.concatenate(([0.0], first * 10.0 ** (np.arange(count) / per_decade)))


def observer_grids(cfg: RunConfig) -> tuple[dict, dict]:
    """Keyword arguments of ``sim.add_observer`` for the observables and for the frames."""
    out = cfg.output
    if out.spacing == "log":
        times = log_times(out.first, out.per_decade, cfg.run.until if cfg.run.until is not None else LOG_HORIZON)
        return {"times": times}, {"times": times}
    return {"every": out.sample_every, "start": 0.0}, {"every": out.every, "start": 0.0}


def sample_counts(cfg: RunConfig) -> tuple[int, int] | None:
    """(observable samples, frames) the run writes at most; None if its end cannot be foreseen."""
    out, until = cfg.output, cfg.run.until
    if until is None:
        return None
    if out.spacing == "log":
        k = len(log_times(out.first, out.per_decade, until)) + 1  # + the final state
        return k, k if out.what else 0
    samples = int(math.floor(until / out.sample_every + 1e-9)) + 2
    frames = int(math.floor(until / out.every + 1e-9)) + 2 if out.what else 0
    return samples, frames


def checkpoint_bytes(n: int) -> int:
    """Rough size of one checkpoint of ``n`` spheres (engine arrays, initial state), B."""
    return 1_000 * n + FILE_OVERHEAD


def estimate_bytes(cfg: RunConfig) -> int | None:
    """Bytes the run file and its checkpoint will hold at the end; None if the end cannot be foreseen."""
    counts = sample_counts(cfg)
    if counts is None:
        return None
    samples, frames = counts
    n = cfg.particles.n
    return samples * sample_bytes() + frames * frame_bytes(n, cfg.output.what) + checkpoint_bytes(n) + FILE_OVERHEAD


def _remedy(cfg: RunConfig) -> str:
    if cfg.output.spacing == "log":
        return "use fewer output.per_decade or fewer output.what fields"
    return ("use a coarser output.every, spacing = \"log\" (output.first, output.per_decade), or fewer "
            "output.what fields")


def check_output_volume(cfg: RunConfig, out) -> None:
    """Refuse, before anything is written, a run that would write more than ``output.max_bytes``
    or than the free space of the disk that holds ``out``."""
    need = estimate_bytes(cfg)
    if need is None:
        return
    limit = cfg.output.max_bytes
    if need > limit:
        raise OutputVolumeError(f"the run would write about {_size(need)} (output.max_bytes = {_size(limit)}): "
                                f"{_remedy(cfg)}, or raise output.max_bytes")
    free = shutil.disk_usage(Path(out).resolve().parent).free
    if need > free:
        raise OutputVolumeError(f"the run would write about {_size(need)} but the disk of {str(out)!r} has "
                                f"{_size(free)} free: {_remedy(cfg)}, or free some space")


class OutputBudget:
    """Counts the bytes a run writes and refuses the sample that would pass ``output.max_bytes``."""

    def __init__(self, cfg: RunConfig, frames: int = 0, samples: int = 0):
        self.cfg = cfg
        self.frame = frame_bytes(cfg.particles.n, cfg.output.what)
        self.sample = sample_bytes()
        self.used = frames * self.frame + samples * self.sample + checkpoint_bytes(cfg.particles.n) + FILE_OVERHEAD

    def spend(self, nbytes: int, time: float) -> None:
        if self.used + nbytes > self.cfg.output.max_bytes:
            raise OutputVolumeError(f"the run reached output.max_bytes = {_size(self.cfg.output.max_bytes)} at "
                                    f"t = {time:.6g} s (checkpointed): {_remedy(self.cfg)}, or raise "
                                    f"output.max_bytes and resume")
        self.used += nbytes


def _size(nbytes: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.0f} B"
