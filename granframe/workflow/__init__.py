"""Running configs: build (config → State → Simulation), run sessions (output, checkpoints,
progress, resume), parameter sweeps on Dask."""

from .build import build_simulation, build_state, config_of_run
from .session import EventObserver, RunSession, drive, resume, run
from .sweep import aggregate, expand, run_sweep

__all__ = ["EventObserver", "RunSession", "aggregate", "build_simulation", "build_state", "config_of_run", "drive",
           "expand", "resume", "run", "run_sweep"]
