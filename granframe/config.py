"""Run configuration: one TOML file that describes a run completely.

``load_config(path_or_dict)`` parses TOML (``tomllib``) and structures it with cattrs into the
attrs classes below; strategies are named by their registry names (``granframe.physics.registry``) and
take the attrs fields of their classes as parameters. Unknown keys, wrong types and out-of-range
values raise :class:`ConfigError`, a one-line message that names the key path. ``to_toml(cfg)``
writes the complete resolved configuration back; every output file carries it, so an output is a
valid input. All quantities are SI (m, s, kg, rad).
"""

from __future__ import annotations

import inspect
import math
import os
import re
import tomllib
import typing
from pathlib import Path

import attrs
import cattrs
from cattrs.errors import ClassValidationError, ForbiddenExtraKeysError, IterableValidationError

from .physics import registry
from .physics.boundary import Walls
from .physics.collision import VelocityDependentRestitution
from .physics.substrate import RollingKineticFriction
from .simulation import Simulation
from .physics.base import Boundary, CollisionRule, Strategy, SubstrateModel
from .core.validation import in_range, non_negative, one_of, positive


class ConfigError(ValueError):
    """A configuration error; the message is one line that names the key path."""


#: the key that names the registered strategy in every strategy table
STRATEGY_KEY = "type"
#: the keys that named the strategy before version 0.2, per strategy kind (refused with a pointer to ``type``)
OLD_STRATEGY_KEYS = {"collision": "rule", "substrate": "model", "boundary": "kind"}
_BASES = {"collision": CollisionRule, "substrate": SubstrateModel, "boundary": Boundary}
OUTPUT_FIELDS = ("position", "velocity", "spin", "phase")
_SIM_DEFAULTS = {name: p.default for name, p in inspect.signature(Simulation.__init__).parameters.items()}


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


def _subset_of(choices):
    def check(inst, attribute, value):
        for v in value:
            if v not in choices:
                raise ValueError(f"{type(inst).__name__}.{attribute.name} = {list(value)!r} is not allowed: "
                                 f"entries must be among {', '.join(map(repr, choices))}")
        if len(set(value)) != len(value):
            raise ValueError(f"{type(inst).__name__}.{attribute.name} = {list(value)!r} repeats an entry")

    return check


# ----------------------------------------------------------------------------- schema


@attrs.frozen
class InitialConfig:
    """Initial condition.

    ``kind``: ``"paper"`` (lattice, random velocities, ``collisions_per_particle`` elastic frictionless
    collisions per sphere, then spins set to rolling — the paper's protocol), ``"lattice"`` (lattice and
    random velocities, zero spins, no thermalisation) or ``"file"`` (the last frame, or ``frame``, of a
    granframe H5MD file, or an ``.npz`` file with ``positions``, ``velocities``, ``spins``, ``radius``,
    ``mass``). ``rms_speed`` (m/s) sets the root-mean-square speed of the lattice start.
    """

    kind: str = attrs.field(default="paper", validator=one_of("paper", "lattice", "file"),
        metadata={"doc": 'initial condition: paper, lattice or file'})
    rms_speed: float = attrs.field(default=0.4, validator=non_negative,
        metadata={"units": 'm/s', "doc": 'root-mean-square speed of the lattice start'})
    collisions_per_particle: float = attrs.field(default=1000.0, validator=non_negative,
        metadata={"doc": 'elastic frictionless collisions per sphere before the run (kind = paper)'})
    path: typing.Optional[str] = attrs.field(default=None, metadata={"doc": 'H5MD run file or .npz (kind = file); relative to the config file'})
    frame: int = attrs.field(default=-1, metadata={"doc": 'frame of the run file to start from (-1: last)'})

    def __attrs_post_init__(self):
        if self.kind == "file" and not self.path:
            raise ValueError("InitialConfig.path is missing: kind = 'file' needs path = '<file.h5 or file.npz>'")


@attrs.frozen
class ParticlesConfig:
    """The spheres: count ``n``, ``diameter`` (m), and ``density`` (kg/m³) or ``mass`` (kg) —
    at most one of the two; neither means steel, 7850 kg/m³."""

    n: int = attrs.field(default=500, validator=_integer_at_least(1),
        metadata={"doc": 'number of spheres'})
    diameter: float = attrs.field(default=0.005, validator=positive,
        metadata={"units": 'm', "doc": 'sphere diameter'})
    density: typing.Optional[float] = attrs.field(default=None, validator=_optional(positive),
        metadata={"units": 'kg/m³', "doc": 'material density (default steel, 7850)'})
    mass: typing.Optional[float] = attrs.field(default=None, validator=_optional(positive),
        metadata={"units": 'kg', "doc": 'mass of one sphere (instead of density)'})
    initial: InitialConfig = attrs.field(factory=InitialConfig,
        metadata={"doc": 'initial condition table'})

    def __attrs_post_init__(self):
        if self.density is not None and self.mass is not None:
            raise ValueError("ParticlesConfig.mass: give density (kg/m³) or mass (kg), not both")

    @property
    def particle_mass(self) -> float:
        """Mass of one sphere, kg."""
        if self.mass is not None:
            return self.mass
        rho = 7850.0 if self.density is None else self.density
        return rho * 4.0 / 3.0 * math.pi * (self.diameter / 2) ** 3


@attrs.frozen
class RunControl:
    """When the run stops: at time ``until`` (s), at rest (``until_rest``: every sphere at rest, or
    E/E0 < ``stop_ratio``), or after ``max_events`` events — whichever comes first.
    ``collapse_dt`` (s) and ``collapse_count`` tune inelastic-collapse detection (see Simulation)."""

    until: typing.Optional[float] = attrs.field(default=None, validator=_optional(non_negative),
        metadata={"units": 's', "doc": 'stop at this time'})
    until_rest: bool = attrs.field(default=False, metadata={"doc": 'stop when every sphere rests or E/E0 < stop_ratio'})
    stop_ratio: float = attrs.field(default=1e-10, validator=in_range(0.0, 1.0, hi_open=True),
        metadata={"doc": 'kinetic-energy ratio E/E0 that counts as rest'})
    max_events: typing.Optional[int] = attrs.field(default=None, validator=_optional(_integer_at_least(1)),
        metadata={"doc": 'stop after this many events (all kinds, since t = 0)'})
    collapse_dt: float = attrs.field(default=_SIM_DEFAULTS["collapse_dt"], validator=non_negative,
        metadata={"units": 's', "doc": 'collision interval below which repeated collisions count towards inelastic collapse'})
    collapse_count: int = attrs.field(default=_SIM_DEFAULTS["collapse_count"], validator=_integer_at_least(1),
        metadata={"doc": 'that many rapid collisions in a row signal inelastic collapse'})

    def __attrs_post_init__(self):
        if self.until is None and not self.until_rest:
            raise ValueError("RunControl.until is missing: set until (s) or until_rest = true (max_events alone "
                             "would never end once every sphere rests)")


@attrs.frozen
class OutputConfig:
    """What is written and how often: trajectory frames every ``every`` s (fields ``what``),
    observables (energies, phase counts, event counts) every ``observables_every`` s (default:
    ``every``; at most ``every``), a checkpoint every ``checkpoint_every_events`` events."""

    every: float = attrs.field(default=0.01, validator=positive,
        metadata={"units": 's', "doc": 'interval between trajectory frames'})
    observables_every: typing.Optional[float] = attrs.field(default=None, validator=_optional(positive),
        metadata={"units": 's', "doc": 'interval between observable samples (default: every; at most every)'})
    checkpoint_every_events: int = attrs.field(default=5_000_000, validator=_integer_at_least(1),
        metadata={"doc": 'events between checkpoints'})
    what: tuple[str, ...] = attrs.field(default=OUTPUT_FIELDS, converter=tuple, validator=_subset_of(OUTPUT_FIELDS),
        metadata={"doc": 'trajectory fields: position, velocity, spin, phase'})

    def __attrs_post_init__(self):
        if self.observables_every is not None and self.observables_every > self.every:
            raise ValueError(f"OutputConfig.observables_every = {self.observables_every!r} is out of range: allowed "
                             f"0 < observables_every ≤ every = {self.every!r} s (readers index observables by frame)")

    @property
    def sample_every(self) -> float:
        """Interval between observable samples, s."""
        return self.every if self.observables_every is None else self.observables_every


def _default_boundary():
    return Walls((0.25, 0.25), alpha=0.9, beta=-0.85)


@attrs.frozen
class RunConfig:
    """A complete run: seed, particles, the three strategies, run control and output."""

    seed: int = attrs.field(default=1, validator=_integer_at_least(0),
        metadata={"doc": 'random seed of the initial condition'})
    particles: ParticlesConfig = attrs.field(factory=ParticlesConfig,
        metadata={"doc": 'the spheres'})
    collision: CollisionRule = attrs.field(factory=VelocityDependentRestitution,
        metadata={"doc": 'particle-particle collision rule (registry name in type)'})
    substrate: SubstrateModel = attrs.field(factory=RollingKineticFriction,
        metadata={"doc": 'substrate model (registry name in type)'})
    boundary: Boundary = attrs.field(factory=_default_boundary,
        metadata={"doc": 'container (registry name in type)'})
    run: RunControl = attrs.field(factory=lambda: RunControl(until_rest=True),
        metadata={"doc": 'run control'})
    output: OutputConfig = attrs.field(factory=OutputConfig,
        metadata={"doc": 'output'})

    def build_simulation(self, state=None):
        """The :class:`~granframe.Simulation` this config describes (``state`` overrides the initial state)."""
        return simulation_from_config(self, state)

    def to_dict(self) -> dict:
        """The resolved configuration as plain TOML-able data."""
        return _unstructure(self)

    def to_toml(self) -> str:
        return to_toml(self)


# ----------------------------------------------------------------------------- structuring


class _Located(Exception):
    """An error at a key path relative to the value being structured."""

    def __init__(self, path: str, error: Exception):
        super().__init__(path, error)
        self.path = path
        self.error = error


def _describe(value):
    return f"{value!r}" if not isinstance(value, dict) else "a table"


def _strict(kind):
    def number(value, _type):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"= {_describe(value)} is not a number")
        return float(value)

    def integer(value, _type):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"= {_describe(value)} is not an integer")
        return value

    def boolean(value, _type):
        if not isinstance(value, bool):
            raise TypeError(f"= {_describe(value)} is not true or false")
        return value

    def string(value, _type):
        if not isinstance(value, str):
            raise TypeError(f"= {_describe(value)} is not a string")
        return value

    return {float: number, int: integer, bool: boolean, str: string}[kind]


def _strategy_kind(tp) -> str | None:
    for kind, base in _BASES.items():
        if isinstance(tp, type) and issubclass(tp, base):
            return kind
    return None


def _field_types(cls) -> dict:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a plug-in whose annotations cannot be resolved: no type checks
        return {}


def _structure_value(value, tp):
    """Strictly structure a strategy parameter whose annotation is ``tp`` (or leave it as is)."""
    kind = _strategy_kind(tp)
    if kind is not None:
        return _structure_strategy(kind, value)
    if tp in (float, int, bool, str):
        return _strict(tp)(value, tp)
    if tp is tuple or typing.get_origin(tp) is tuple:
        if not isinstance(value, list):
            raise TypeError(f"= {_describe(value)} is not a list")
        args = typing.get_args(tp)
        inner = args[0] if args else None
        if inner in (float, int, bool, str):
            return tuple(_strict(inner)(v, inner) for v in value)
        if inner is None:
            return tuple(_strict(float)(v, float) if not isinstance(v, str) else v for v in value)
        return tuple(value)
    return value


def _structure_strategy(kind: str, data):
    key = STRATEGY_KEY
    if not isinstance(data, dict):
        raise TypeError(f"= {_describe(data)} is not a table (expected {key} = \"<name>\" and parameters)")
    old = OLD_STRATEGY_KEYS[kind]
    if key not in data and isinstance(data.get(old), str):
        raise _Located(old, ValueError(f"is the old name of the strategy key: write {key} = {data[old]!r}"))
    if key not in data:
        raise _Located(key, ValueError(f"is missing: choose one of {', '.join(registry.names(kind))}"))
    name = data[key]
    try:
        cls = registry.lookup(kind, name)
    except ValueError:
        raise _Located(key, ValueError(f"= {name!r} is not a registered {kind} strategy: "
                                       f"choose one of {', '.join(registry.names(kind))}")) from None
    fields = {f.name: f for f in attrs.fields(cls) if f.init}
    extra = sorted(set(data) - set(fields) - {key})
    if extra:
        raise _Located(extra[0], KeyError(f"is not a parameter of {kind} {key} {name!r}: allowed keys are "
                                          f"{', '.join([key, *fields]) if fields else key}"))
    for fname, f in fields.items():
        if f.default is attrs.NOTHING and fname not in data:
            raise _Located(fname, ValueError(f"is missing: a required parameter of {kind} {key} {name!r}"))
    types = _field_types(cls)
    kwargs = {}
    for fname, value in data.items():
        if fname == key:
            continue
        try:
            kwargs[fname] = _structure_value(value, types.get(fname))
        except _Located as exc:
            raise _Located(f"{fname}.{exc.path}", exc.error) from None
        except (TypeError, ValueError) as exc:
            raise _Located(fname, exc) from None
    return cls(**kwargs)


_converter = cattrs.Converter(forbid_extra_keys=True, detailed_validation=True)
for _t in (float, int, bool, str):
    _converter.register_structure_hook(_t, _strict(_t))
for _kind, _base in _BASES.items():
    _converter.register_structure_hook(_base, lambda d, t, _k=_kind: _structure_strategy(_k, d))


def _errors(exc, path):
    """(path, exception) pairs of a cattrs error tree."""
    if isinstance(exc, ClassValidationError):
        with_notes, without = exc.group_exceptions()
        for sub, note in with_notes:
            yield from _errors(sub, f"{path}.{note.name}" if path else note.name)
        for sub in without:
            yield from _errors(sub, path)
    elif isinstance(exc, IterableValidationError):
        with_notes, without = exc.group_exceptions()
        for sub, note in with_notes:
            yield from _errors(sub, f"{path}[{note.index}]")
        for sub in without:
            yield from _errors(sub, path)
    elif isinstance(exc, _Located):
        yield from _errors(exc.error, f"{path}.{exc.path}" if path else exc.path)
    else:
        yield path, exc


_QUALIFIED = re.compile(r"^[A-Za-z_]\w*\.([A-Za-z_]\w*)\b(.*)$", re.S)


def _message(path: str, exc: Exception) -> str:
    if isinstance(exc, ForbiddenExtraKeysError):
        key = sorted(exc.extra_fields)[0]
        allowed = ", ".join(f.name for f in attrs.fields(exc.cl))
        return f"{path + '.' if path else ''}{key} is not a known key: allowed keys are {allowed}"
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    text = text.splitlines()[0] if text else type(exc).__name__
    m = _QUALIFIED.match(text)
    if m:  # "Class.attribute rest" from an attrs validator: name the key path instead
        return f"{path + '.' if path else ''}{m.group(1)}{m.group(2)}"
    if text.startswith("= ") or text.startswith("is "):
        return f"{path} {text}"
    return f"{path}: {text}" if path else text


def _structure(data: dict) -> RunConfig:
    try:
        return _converter.structure(data, RunConfig)
    except (ClassValidationError, _Located) as exc:
        path, err = next(_errors(exc, ""))
        raise ConfigError(_message(path, err)) from None
    except (TypeError, ValueError) as exc:
        raise ConfigError(_message("", exc)) from None


def load_config(source) -> RunConfig:
    """Read a run configuration from a TOML file path, TOML text in a dict, or a :class:`RunConfig`.

    A relative ``particles.initial.path`` is taken relative to the config file's folder.
    """
    if isinstance(source, RunConfig):
        return source
    base = None
    if isinstance(source, dict):
        data = source
    else:
        path = Path(source)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read config file {str(path)!r}: {exc.strerror or exc}") from None
        data = parse_toml(text, str(path))
        base = path.resolve().parent
    cfg = _structure(data)
    init = cfg.particles.initial
    if init.kind == "file" and base is not None and not os.path.isabs(init.path):
        cfg = attrs.evolve(cfg, particles=attrs.evolve(
            cfg.particles, initial=attrs.evolve(init, path=str(base / init.path))))
    return cfg


def parse_toml(text: str, where: str = "config") -> dict:
    """``tomllib.loads`` with a one-line :class:`ConfigError` on a syntax error."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: invalid TOML: {exc}") from None


# ----------------------------------------------------------------------------- unstructuring


def registered_name(kind: str, cls) -> str:
    """The registry name under which ``cls`` is registered for ``kind``."""
    for name in registry.names(kind):
        if registry.lookup(kind, name) is cls:
            return name
    raise ConfigError(f"{kind} strategy {cls.__name__} is not registered: register it as an entry point in group "
                      f"{registry.GROUPS[kind]!r} to use it in a config file")


def _strategy_dict(obj: Strategy) -> dict:
    kind = _strategy_kind(type(obj))
    out = {STRATEGY_KEY: registered_name(kind, type(obj))}
    for f in attrs.fields(type(obj)):
        if f.init:
            out[f.name] = _plain(getattr(obj, f.name))
    return out


def _plain(value):
    if isinstance(value, Strategy):
        return _strategy_dict(value)
    if attrs.has(type(value)):
        return _unstructure(value)
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _unstructure(obj) -> dict:
    out = {}
    for f in attrs.fields(type(obj)):
        value = getattr(obj, f.name)
        if value is not None:
            out[f.name] = _plain(value)
    return out


def _toml_scalar(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        import json

        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_scalar(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def _toml_lines(table: dict, prefix: str, lines: list) -> None:
    subtables = {k: v for k, v in table.items() if isinstance(v, dict)}
    if prefix:
        lines.append(f"\n[{prefix}]")
    for key, value in table.items():
        if key not in subtables:
            lines.append(f"{key} = {_toml_scalar(value)}")
    for key, value in subtables.items():
        _toml_lines(value, f"{prefix}.{key}" if prefix else key, lines)


def to_toml(cfg: RunConfig) -> str:
    """The complete resolved configuration as TOML text (``load_config`` reads it back unchanged)."""
    lines = ["# granframe run configuration (resolved: every parameter, SI units)"]
    _toml_lines(_unstructure(cfg), "", lines)
    return "\n".join(lines) + "\n"


def with_overrides(data: dict, overrides: dict) -> dict:
    """A copy of config data with dotted-path ``overrides`` (e.g. ``{"collision.e0": 0.8}``) applied."""
    import copy

    out = copy.deepcopy(data)
    for dotted, value in overrides.items():
        node = out
        keys = dotted.split(".")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
            if not isinstance(node, dict):
                raise ConfigError(f"{dotted}: {k} is not a table")
        node[keys[-1]] = value
    return out


# ----------------------------------------------------------------------------- building


def build_state(cfg: RunConfig):
    """The initial :class:`~granframe.State` of ``cfg`` (thermalised for kind = "paper")."""
    from .initial import lattice_state, thermalize

    p, init = cfg.particles, cfg.particles.initial
    if init.kind == "file":
        from .io.h5md import load_state

        state = load_state(init.path, frame=init.frame)
        if state.n != p.n:
            raise ConfigError(f"particles.n = {p.n} does not match the {state.n} spheres in {init.path!r}")
        return state
    start = lattice_state(p.n, size=cfg.boundary.size, radius=p.diameter / 2, rms_speed=init.rms_speed,
                          seed=cfg.seed, mass=p.particle_mass)
    if init.kind == "lattice":
        return start
    return thermalize(start, cfg.boundary, init.collisions_per_particle)


def simulation_from_config(cfg, state=None):
    """A :class:`~granframe.Simulation` built from a config (path, dict or :class:`RunConfig`)."""
    from .simulation import Simulation

    cfg = load_config(cfg)
    return Simulation(build_state(cfg) if state is None else state, cfg.collision, cfg.substrate, cfg.boundary,
                      collapse_dt=cfg.run.collapse_dt, collapse_count=cfg.run.collapse_count,
                      stop_ratio=cfg.run.stop_ratio)


# ----------------------------------------------------------------------------- running


def run(cfg, out, quiet: bool = False, resume: bool = False, overwrite: bool = False) -> Path:
    """Run ``cfg`` to completion, writing H5MD output to ``out`` and atomic checkpoints beside it.

    ``resume=True`` continues from the checkpoint if there is one (else starts afresh). An existing
    ``out`` is replaced only with ``overwrite=True``. Returns the output path.
    """
    from .writers import RunSession

    return RunSession.start(load_config(cfg), Path(out), quiet=quiet, resume=resume, overwrite=overwrite)


def resume(path, quiet: bool = False) -> Path:
    """Continue the run whose output is ``path`` from its last checkpoint (bit-identical continuation)."""
    from .writers import RunSession

    return RunSession.resume(Path(path), quiet=quiet)


# ----------------------------------------------------------------------------- reference


def _type_name(tp) -> str:
    if tp is None:
        return "any"
    kind = _strategy_kind(tp) if isinstance(tp, type) else None
    if kind:
        return f"{kind} table"
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return _type_name(args[0]) if len(args) == 1 else " or ".join(map(_type_name, args))
    if typing.get_origin(tp) is tuple or tp is tuple:
        return "list"
    if attrs.has(tp):
        return "table"
    return {float: "float", int: "integer", bool: "bool", str: "string"}.get(tp, getattr(tp, "__name__", str(tp)))


def _default(f) -> str:
    if f.default is attrs.NOTHING:
        return "required"
    if isinstance(f.default, attrs.Factory):
        return "see below" if not f.default.takes_self else "from alpha, beta"
    if f.default is None:
        return "—"
    return f"`{_toml_scalar(_plain(f.default))}`"


def _table(title: str, cls, extra: str = "") -> list[str]:
    types = _field_types(cls)
    rows = [f"### `{title}`", ""]
    if extra:
        rows += [extra, ""]
    rows += ["| key | type | default | units | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in attrs.fields(cls):
        if f.init:
            rows.append(f"| `{f.name}` | {_type_name(types.get(f.name))} | {_default(f)} | "
                        f"{f.metadata.get('units') or '—'} | {f.metadata.get('doc') or ''} |")
    return rows + [""]


def reference_markdown() -> str:
    """Markdown tables of every config key and built-in strategy (the generated part of the reference page).

    Plug-ins (strategies from other distributions) are listed by ``granframe plugins`` instead, so
    the page does not depend on what else is installed.
    """
    out = []
    for title, cls in (("top level", RunConfig), ("[particles]", ParticlesConfig),
                       ("[particles.initial]", InitialConfig), ("[run]", RunControl), ("[output]", OutputConfig)):
        out += _table(title, cls)
    for kind in OLD_STRATEGY_KEYS:
        key = STRATEGY_KEY
        for name in registry.names(kind):
            cls = registry.lookup(kind, name)
            if not cls.__module__.startswith("granframe."):
                continue
            out += _table(f"[{kind}] {key} = \"{name}\"", cls, f"`{cls.__module__}.{cls.__name__}`")
    return "\n".join(out)


def write_reference(path) -> None:
    """Regenerate the block between the markers of the config reference page."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    start, end = "<!-- reference:start -->\n", "<!-- reference:end -->"
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + start + reference_markdown() + "\n" + end + tail, encoding="utf-8")
