"""Running configs: build (config → State → Simulation), run sessions (output, checkpoints,
progress, resume), parameter sweeps on Dask.

The names below are loaded from their modules on first use (PEP 562): a run that only builds a
simulation does not load h5py, the file lock and Dask's glue as well.
"""

from .._lazy import lazy_names as _lazy_names

_HOMES = {
    "build_simulation": "build", "build_state": "build", "config_of_run": "build",
    "EventObserver": "session", "RunSession": "session", "drive": "session", "resume": "session", "run": "session",
    "aggregate": "sweep", "expand": "sweep", "run_sweep": "sweep",
}

__all__ = sorted(_HOMES, key=str.lower)
__getattr__, __dir__ = _lazy_names(__name__, _HOMES)
