"""From a config to a simulation: the initial State (lattice, the paper's protocol, the direct start or a file),
then the Simulation."""

from __future__ import annotations

from ..config import ConfigError, RunConfig, load_config, parse_toml
from ..core.state import State
from ..direct_start import direct_initial_state
from ..initial import calibrate_speed, lattice_state, thermalize
from ..simulation import Simulation


def lattice_start(cfg: RunConfig) -> State:
    """The lattice start of ``cfg`` (kind = "lattice" or "paper"): random sites, random velocities."""
    p, init = cfg.particles, cfg.particles.initial
    return lattice_state(p.n, size=cfg.boundary.size, radius=p.diameter / 2, rms_speed=init.rms_speed,
                         seed=cfg.seed, mass=p.particle_mass)


def calibrated(cfg: RunConfig, state: State) -> State:
    """``state`` with its speed scale set as ``particles.initial.calibration`` says."""
    init = cfg.particles.initial
    return calibrate_speed(state, cfg.boundary.size, init.calibration, init.max_speed, init.field_cells)


def build_state(cfg: RunConfig, progress=None) -> State:
    """The initial :class:`~granframe.State` of ``cfg`` (thermalised for kind = "paper", reporting the
    fraction done to ``progress`` if given; drawn directly for kind = "direct"; then calibrated as
    ``particles.initial.calibration`` says)."""
    p, init = cfg.particles, cfg.particles.initial
    if init.kind == "file":
        from ..io.h5md import load_state  # h5py, loaded only where a file is read

        state = load_state(init.path, frame=init.frame)
        if state.n != p.n:
            raise ConfigError(f"particles.n = {p.n} does not match the {state.n} spheres in {init.path!r}")
        return state
    if init.kind == "direct":
        start = direct_initial_state(p.n, seed=cfg.seed, size=cfg.boundary.size, diameter=p.diameter,
                                     rms_speed=init.rms_speed, relax_collisions=init.relax_collisions,
                                     periodic=cfg.boundary.periodic, mass=p.particle_mass)
        return calibrated(cfg, start)
    start = lattice_start(cfg)
    if init.kind == "paper":
        start = thermalize(start, cfg.boundary, init.collisions_per_particle, progress)
    return calibrated(cfg, start)


def build_simulation(config, state: State | None = None, progress=None) -> Simulation:
    """The :class:`~granframe.Simulation` a config (path, dict or RunConfig) describes.

    ``state`` replaces the config's initial state; ``progress`` is handed to :func:`build_state`.
    """
    cfg = load_config(config)
    start = build_state(cfg, progress) if state is None else state
    return Simulation(start, cfg.collision, cfg.substrate, cfg.boundary, collapse_dt=cfg.run.collapse_dt,
                      collapse_count=cfg.run.collapse_count, stop_ratio=cfg.run.stop_ratio)


Simulation.config_builder = build_simulation  # Simulation.from_config: this layer knows configurations


def config_of_run(path) -> RunConfig:
    """The :class:`~granframe.config.RunConfig` stored in a run file (an output is a valid input)."""
    from ..io.h5md import read_config_text  # h5py, loaded only where a file is read

    return load_config(parse_toml(read_config_text(path), str(path)))
