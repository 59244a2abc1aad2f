"""One writer per run file: an exclusive lock (``RUN.h5.lock``, through filelock) held while a run,
a resume or a sweep worker writes the run file and its checkpoint.

The holder records who it is (process id, host, start time, command) in the lock file, so a
second writer is refused with a message naming the holder. The operating system releases the
lock when its process ends, also when it is killed.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path

import filelock


class RunFileBusyError(OSError):
    """Another process writes this run file; the message names it."""


def lock_path(out) -> Path:
    """The lock file of the run file ``out`` (``RUN.h5`` → ``RUN.h5.lock``)."""
    out = Path(out)
    return out.with_name(out.name + ".lock")


class RunFileLock:
    """``with RunFileLock(out): ...`` — refuse at once if another process holds the lock of ``out``."""

    def __init__(self, out):
        self.out = Path(out)
        self.path = lock_path(out)
        self._lock = filelock.FileLock(str(self.path), timeout=0)

    def _holder(self) -> str:
        try:
            who = json.loads(self.path.read_text(encoding="utf-8"))
            return (f"process {who['pid']} on {who['host']} since {who['since']} ({who['command']})")
        except (OSError, ValueError, KeyError):
            return "another process (it has not recorded itself yet)"

    def __enter__(self):
        self.out.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._lock.acquire()
        except filelock.Timeout:
            raise RunFileBusyError(f"{str(self.out)!r} is being written by {self._holder()}: wait for it to end "
                                   f"or stop it") from None
        me = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.strftime("%Y-%m-%dT%H:%M:%S"),
              "command": " ".join(os.path.basename(a) if i == 0 else a for i, a in enumerate(sys.argv))[:200]}
        with open(self.path, "r+", encoding="utf-8") as fh:  # not truncated on open: waiters never see it empty
            fh.write(json.dumps(me))
            fh.truncate()
        return self

    def __exit__(self, *exc):
        self._lock.release()
        return False
