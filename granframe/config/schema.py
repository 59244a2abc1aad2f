"""The run configuration as attrs tables: seed, particles, the three strategies, run control, output.

Every field carries ``metadata`` with its ``doc`` and, where it has one, its SI ``units``; the
config reference page is generated from them (:mod:`granframe.config.reference`). Defaults that
belong to the simulation (``collapse_dt``, ``stop_ratio`` …) or to the paper's start
(``rms_speed``, ``collisions_per_particle``) are read from the signatures that define them.
"""

from __future__ import annotations

import inspect
import math
import typing

import attrs

from ..core.state import STEEL_DENSITY
from ..core.validation import in_range, non_negative, one_of, positive
from ..direct_start import direct_initial_state
from ..initial import CALIBRATIONS, paper_initial_state
from ..physics.base import Boundary, CollisionRule, SubstrateModel
from ..physics.boundary import Walls
from ..physics.collision import VelocityDependentRestitution
from ..physics.substrate import RollingKineticFriction
from ..simulation import Simulation


class ConfigError(ValueError):
    """A configuration error; the message is one line that names the key path."""


#: strategy kind → base class of its strategies (the table names of RunConfig)
STRATEGY_BASES = {"collision": CollisionRule, "substrate": SubstrateModel, "boundary": Boundary}
OUTPUT_FIELDS = ("position", "velocity", "spin", "phase")
OUTPUT_SPACINGS = ("linear", "log")
#: seeds are unsigned 64-bit integers (numpy generators and HDF5 attributes take them)
SEED_LIMIT = 2**64


def _keyword_defaults(function) -> dict:
    return {name: p.default for name, p in inspect.signature(function).parameters.items()
            if p.default is not inspect.Parameter.empty}


SIMULATION_DEFAULTS = _keyword_defaults(Simulation.__init__)
PAPER_START_DEFAULTS = _keyword_defaults(paper_initial_state)
DIRECT_START_DEFAULTS = _keyword_defaults(direct_initial_state)


def _optional(validator):
    def check(inst, attribute, value):
        if value is not None:
            validator(inst, attribute, value)

    return check


def _integer_at_least(lo):
    def check(inst, attribute, value):
        if value < lo:
            raise ValueError(f"{type(inst).__name__}.{attribute.name} = {value!r} is out of range: "
                             f"allowed integer {attribute.name} ≥ {lo}")

    return check


def _integer_in(lo, hi, hi_text: str):
    def check(inst, attribute, value):
        if not lo <= value < hi:
            raise ValueError(f"{type(inst).__name__}.{attribute.name} = {value!r} is out of range: "
                             f"allowed integer {lo} ≤ {attribute.name} < {hi_text}")

    return check


def _subset_of(choices):
    def check(inst, attribute, value):
        for v in value:
            if v not in choices:
                raise ValueError(f"{type(inst).__name__}.{attribute.name} = {list(value)!r} is not allowed: "
                                 f"entries must be among {', '.join(map(repr, choices))}")
        if len(set(value)) != len(value):
            raise ValueError(f"{type(inst).__name__}.{attribute.name} = {list(value)!r} repeats an entry")

    return check


def _doc(text: str, units: str | None = None) -> dict:
    return {"doc": text} if units is None else {"doc": text, "units": units}


@attrs.frozen
class InitialConfig:
    """Initial condition.

    ``kind``: ``"paper"`` (lattice, random velocities, ``collisions_per_particle`` elastic frictionless
    collisions per sphere, then spins set to rolling — the paper's protocol), ``"direct"`` (random
    non-overlapping positions, Maxwell–Boltzmann velocities, spins rolling, then ``relax_collisions`` elastic
    collisions per sphere: :func:`granframe.direct_start.direct_initial_state`, O(n)), ``"lattice"`` (lattice and
    random velocities, zero spins, no thermalisation) or ``"file"`` (the last frame, or ``frame``, of a
    granframe H5MD file, or an ``.npz`` file with ``positions``, ``velocities``, ``spins``, ``radius``,
    ``mass``). ``rms_speed`` (m/s) sets the root-mean-square speed of the start; ``calibration``
    may instead scale the (thermalised) start to a speed ``max_speed`` (m/s) measured on it
    (:func:`granframe.initial.calibrate_speed`).
    """

    kind: str = attrs.field(default="paper", validator=one_of("paper", "direct", "lattice", "file"),
                            metadata=_doc("initial condition: paper, direct, lattice or file"))
    rms_speed: float = attrs.field(default=PAPER_START_DEFAULTS["rms_speed"], validator=non_negative,
                                   metadata=_doc("root-mean-square speed of the start (kind = paper, direct or "
                                                 "lattice; before any calibration)", "m/s"))
    collisions_per_particle: float = attrs.field(
        default=PAPER_START_DEFAULTS["collisions_per_particle"], validator=non_negative,
        metadata=_doc("elastic frictionless collisions per sphere before the run (kind = paper)", "1"))
    relax_collisions: float = attrs.field(
        default=DIRECT_START_DEFAULTS["relax_collisions"], validator=non_negative,
        metadata=_doc("elastic frictionless collisions per sphere after the random placement (kind = direct)", "1"))
    path: typing.Optional[str] = attrs.field(
        default=None, metadata=_doc("H5MD run file or .npz (kind = file); relative to the config file"))
    frame: int = attrs.field(default=-1, metadata=_doc("frame of the run file to start from (-1: last)"))
    calibration: str = attrs.field(default="rms_speed", validator=one_of(*CALIBRATIONS), metadata=_doc(
        "what sets the start's speed scale (kind = paper, direct or lattice; applied after the thermalisation): "
        "rms_speed, field_max (longest arrow of the coarse-grained velocity field, averaged over reassignments of the "
        "velocities, = max_speed) or sphere_max (largest sphere speed = max_speed)"))
    max_speed: typing.Optional[float] = attrs.field(default=None, validator=_optional(positive), metadata=_doc(
        "speed the start is scaled to (calibration = field_max or sphere_max)", "m/s"))
    field_cells: int = attrs.field(default=10, validator=_integer_at_least(1), metadata=_doc(
        "cells per side of the coarse-grained velocity field (calibration = field_max)", "1"))

    def __attrs_post_init__(self):
        if self.kind == "file" and not self.path:
            raise ValueError("InitialConfig.path is missing: kind = 'file' needs path = '<file.h5 or file.npz>'")
        if self.calibration != "rms_speed" and self.max_speed is None:
            raise ValueError(f"InitialConfig.max_speed is missing: calibration = {self.calibration!r} needs "
                             "max_speed = <m/s>")


@attrs.frozen
class ParticlesConfig:
    """The spheres: count ``n``, ``diameter`` (m), and ``density`` (kg/m³) or ``mass`` (kg) —
    at most one of the two; neither means steel, 7850 kg/m³."""

    n: int = attrs.field(default=PAPER_START_DEFAULTS["n"], validator=_integer_at_least(1),
                         metadata=_doc("number of spheres", "1"))
    diameter: float = attrs.field(default=PAPER_START_DEFAULTS["diameter"], validator=positive,
                                  metadata=_doc("sphere diameter", "m"))
    density: typing.Optional[float] = attrs.field(
        default=None, validator=_optional(positive),
        metadata=_doc(f"material density (default steel, {STEEL_DENSITY:g})", "kg/m³"))
    mass: typing.Optional[float] = attrs.field(default=None, validator=_optional(positive),
                                               metadata=_doc("mass of one sphere (instead of density)", "kg"))
    initial: InitialConfig = attrs.field(factory=InitialConfig, metadata=_doc("initial condition table"))

    def __attrs_post_init__(self):
        if self.density is not None and self.mass is not None:
            raise ValueError("ParticlesConfig.mass: give density (kg/m³) or mass (kg), not both")

    @property
    def particle_mass(self) -> float:
        """Mass of one sphere, kg."""
        if self.mass is not None:
            return self.mass
        rho = STEEL_DENSITY if self.density is None else self.density
        return rho * 4.0 / 3.0 * math.pi * (self.diameter / 2) ** 3


@attrs.frozen
class RunControl:
    """When the run stops: at time ``until`` (s), at rest (``until_rest``: every sphere at rest, or
    E/E0 < ``stop_ratio``), or after ``max_events`` events — whichever comes first.
    ``collapse_dt`` (s) and ``collapse_count`` tune inelastic-collapse detection (see Simulation)."""

    until: typing.Optional[float] = attrs.field(default=None, validator=_optional(non_negative),
                                                metadata=_doc("stop at this time", "s"))
    until_rest: bool = attrs.field(default=False,
                                   metadata=_doc("stop when every sphere rests or E/E0 < stop_ratio"))
    stop_ratio: float = attrs.field(default=SIMULATION_DEFAULTS["stop_ratio"],
                                    validator=in_range(0.0, 1.0, hi_open=True),
                                    metadata=_doc("kinetic-energy ratio E/E0 that counts as rest (0: only all at rest)",
                                                  "1"))
    max_events: typing.Optional[int] = attrs.field(
        default=None, validator=_optional(_integer_at_least(1)),
        metadata=_doc("stop after this many events (all kinds, since t = 0)"))
    collapse_dt: float = attrs.field(
        default=SIMULATION_DEFAULTS["collapse_dt"], validator=non_negative,
        metadata=_doc("collision interval below which repeated collisions count towards inelastic collapse", "s"))
    collapse_count: int = attrs.field(default=SIMULATION_DEFAULTS["collapse_count"], validator=_integer_at_least(1),
                                      metadata=_doc("that many rapid collisions in a row signal inelastic collapse"))

    def __attrs_post_init__(self):
        if self.until is None and not self.until_rest:
            raise ValueError("RunControl.until is missing: set until (s) or until_rest = true (max_events alone "
                             "would never end once every sphere rests)")


@attrs.frozen
class OutputConfig:
    """What is written and how often.

    ``spacing = "linear"``: trajectory frames (fields ``what``) every ``every`` s from t = 0, and
    observables (energies, phase counts, event counts) every ``observables_every`` s (default:
    ``every``; at most ``every``). ``spacing = "log"``: frames and observables at t = 0 and at
    ``first``·10^(k/``per_decade``) s, k = 0, 1, … (a cooling run spans decades). A checkpoint every
    ``checkpoint_every_events`` events. A run that would write more than ``max_bytes`` is refused
    before it starts (or stopped, checkpointed, where its end cannot be foreseen).
    """

    every: float = attrs.field(default=0.01, validator=positive,
                               metadata=_doc("interval between trajectory frames (spacing = linear)", "s"))
    observables_every: typing.Optional[float] = attrs.field(
        default=None, validator=_optional(positive),
        metadata=_doc("interval between observable samples (default: every; at most every)", "s"))
    spacing: str = attrs.field(default="linear", validator=one_of(*OUTPUT_SPACINGS),
                               metadata=_doc("sampling times: linear (every) or log (first, per_decade)"))
    first: float = attrs.field(default=1e-3, validator=positive,
                               metadata=_doc("first sampling time after t = 0 (spacing = log)", "s"))
    per_decade: int = attrs.field(default=10, validator=_integer_at_least(1),
                                  metadata=_doc("sampling times per factor 10 in time (spacing = log)", "1"))
    checkpoint_every_events: int = attrs.field(default=5_000_000, validator=_integer_at_least(1),
                                               metadata=_doc("events between checkpoints", "1"))
    max_bytes: float = attrs.field(default=4e9, validator=positive,
                                   metadata=_doc("largest output a run may write (run file and checkpoint)", "B"))
    what: tuple[str, ...] = attrs.field(default=OUTPUT_FIELDS, converter=tuple, validator=_subset_of(OUTPUT_FIELDS),
                                        metadata=_doc("trajectory fields: position, velocity, spin, phase"))

    def __attrs_post_init__(self):
        if self.observables_every is not None and self.spacing == "log":
            raise ValueError("OutputConfig.observables_every is not allowed with spacing = 'log': frames and "
                             "observables share the log-spaced times")
        if self.observables_every is not None and self.observables_every > self.every:
            raise ValueError(f"OutputConfig.observables_every = {self.observables_every!r} is out of range: allowed "
                             f"0 < observables_every ≤ every = {self.every!r} s (readers index observables by frame)")

    @property
    def sample_every(self) -> float:
        """Interval between observable samples with linear spacing, s."""
        return self.every if self.observables_every is None else self.observables_every


def _paper_walls():
    """The paper's container: inelastic walls (α = 0.9, β = −0.85) around the paper start's box."""
    return Walls(PAPER_START_DEFAULTS["size"], alpha=0.9, beta=-0.85)


@attrs.frozen
class RunConfig:
    """A complete run: seed, particles, the three strategies, run control and output."""

    seed: int = attrs.field(default=1, validator=_integer_in(0, SEED_LIMIT, "2**64"),
                            metadata=_doc("random seed of the initial condition (0 ≤ seed < 2**64)"))
    particles: ParticlesConfig = attrs.field(factory=ParticlesConfig, metadata=_doc("the spheres"))
    collision: CollisionRule = attrs.field(factory=VelocityDependentRestitution,
                                           metadata=_doc("particle-particle collision rule (registry name in type)"))
    substrate: SubstrateModel = attrs.field(factory=RollingKineticFriction,
                                            metadata=_doc("substrate model (registry name in type)"))
    boundary: Boundary = attrs.field(factory=_paper_walls, metadata=_doc("container (registry name in type)"))
    run: RunControl = attrs.field(factory=lambda: RunControl(until_rest=True), metadata=_doc("run control"))
    output: OutputConfig = attrs.field(factory=OutputConfig, metadata=_doc("output"))


#: the schema tables in the order of the reference page: (TOML table, class)
TABLES = (("top level", RunConfig), ("[particles]", ParticlesConfig), ("[particles.initial]", InitialConfig),
          ("[run]", RunControl), ("[output]", OutputConfig))
