"""A progress bar for long runs: physical time, events per second and ETA, updated per chunk.

Silent with ``quiet=True`` and whenever standard output is not a terminal (batch jobs, pipes).
"""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


def total_events(sim) -> int:
    """Events processed so far (all kinds in ``sim.event_counts``, bookkeeping included)."""
    return int(sum(sim.event_counts.values()))


class Progress:
    """``with Progress(sim, until=10.0) as bar: ... bar.update(sim)``.

    With ``until`` (s) the bar runs over physical time and tqdm estimates the ETA; without it
    (run to rest) it shows the time reached and the kinetic energy relative to the start.
    """

    def __init__(self, sim, until: float | None = None, quiet: bool = False, stream=None):
        stream = sys.stdout if stream is None else stream
        self.enabled = not quiet and hasattr(stream, "isatty") and stream.isatty()
        self.until = until
        self._t0 = sim.time
        self._events0 = total_events(sim)
        self._wall0 = time.perf_counter()
        self.bar = None
        if self.enabled:
            total = None if until is None else max(until - sim.time, 0.0)
            fmt = ("{percentage:3.0f}%|{bar}| {desc} [{elapsed}<{remaining}]" if total is not None
                   else "{desc} [{elapsed}]")
            self.bar = tqdm(total=total, file=stream, bar_format=fmt, dynamic_ncols=True, leave=True,
                            desc=self._text(sim))

    def _text(self, sim) -> str:
        wall = max(time.perf_counter() - self._wall0, 1e-9)
        rate = (total_events(sim) - self._events0) / wall
        text = f"t = {sim.time:.4g} s, {rate:,.0f} events/s"
        if self.until is None and sim.initial_energy > 0:
            text += f", E/E0 = {sim.ledger['kinetic'] / sim.initial_energy:.3g}"
        return text

    def update(self, sim) -> None:
        if self.bar is None:
            return
        if self.until is not None:
            self.bar.n = min(sim.time, self.until) - self._t0
        self.bar.set_description_str(self._text(sim), refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class FractionBar:
    """``with FractionBar("thermalise") as bar: work(progress=bar)``: a bar over a fraction 0 … 1.

    ``bar(fraction)`` moves it; silent with ``quiet=True`` or off a terminal, like :class:`Progress`.
    """

    def __init__(self, desc: str, quiet: bool = False, stream=None):
        stream = sys.stdout if stream is None else stream
        enabled = not quiet and hasattr(stream, "isatty") and stream.isatty()
        self.bar = tqdm(total=1000, file=stream, desc=desc, dynamic_ncols=True, leave=False,
                        bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]") if enabled else None

    def __call__(self, fraction: float) -> None:
        if self.bar is not None:
            self.bar.n = round(1000 * min(max(fraction, 0.0), 1.0))
            self.bar.refresh()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False
