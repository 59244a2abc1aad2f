"""Running configs: build (config → State → Simulation), run sessions (output, checkpoints,
progress, resume), parameter sweeps on Dask.

The names below are loaded from their modules on first use (PEP 562), so that ``import granframe``,
which needs only :mod:`.build`, does not load h5py, the file lock and Dask's glue as well.
"""

import importlib

_HOMES = {
    "build_simulation": "build", "build_state": "build", "config_of_run": "build",
    "EventObserver": "session", "RunSession": "session", "drive": "session", "resume": "session", "run": "session",
    "aggregate": "sweep", "expand": "sweep", "run_sweep": "sweep",
}

__all__ = sorted(_HOMES, key=str.lower)


def __getattr__(name):
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # the next look-up is a plain one
    return value


def __dir__():
    return sorted(set(globals()) | set(_HOMES))
