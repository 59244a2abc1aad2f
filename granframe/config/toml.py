"""TOML in and out: parse, structure into the schema, write the resolved config back, overrides.

``load_config(path_or_dict)`` parses TOML (``tomllib``) and structures it with cattrs into the
tables of :mod:`granframe.config.schema`; a strategy table names its registered strategy with
``type`` and takes the attrs fields of its class as parameters. Unknown keys, wrong types and
out-of-range values raise :class:`ConfigError`, a one-line message that names the key path.
``to_toml(cfg)`` writes the complete resolved configuration back, so an output is a valid input.
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import tomllib
import typing
from pathlib import Path

import attrs
import cattrs
from cattrs.errors import ClassValidationError, ForbiddenExtraKeysError, IterableValidationError

from ..physics import registry
from ..physics.base import Strategy
from .schema import STRATEGY_BASES, ConfigError, RunConfig

#: the key that names the registered strategy in every strategy table
STRATEGY_KEY = "type"
#: the keys that named the strategy in granframe 0.1, per strategy kind (refused with a pointer to ``type``)
OLD_STRATEGY_KEYS = {"collision": "rule", "substrate": "model", "boundary": "kind"}


# ----------------------------------------------------------------------------- reading


def parse_toml(text: str, where: str = "config") -> dict:
    """``tomllib.loads`` with a one-line :class:`ConfigError` naming ``where`` on a syntax error."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: invalid TOML: {exc}") from None


def load_config(source) -> RunConfig:
    """Read a run configuration from a TOML file path, TOML data as a dict, or a :class:`RunConfig`.

    A relative ``particles.initial.path`` is taken relative to the config file's folder.
    """
    if isinstance(source, RunConfig):
        return source
    if isinstance(source, dict):
        return _structure(source)
    path = Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ConfigError(f"cannot read config file {str(path)!r}: {reason}") from None
    data = parse_toml(text, str(path))
    if not data:
        raise ConfigError(f"config file {str(path)!r} is empty: a run needs at least [run] until (s) or "
                          f"until_rest = true (granframe check prints every default)")
    cfg = _structure(data)
    init = cfg.particles.initial
    if init.kind == "file" and not os.path.isabs(init.path):
        cfg = attrs.evolve(cfg, particles=attrs.evolve(
            cfg.particles, initial=attrs.evolve(init, path=str(path.resolve().parent / init.path))))
    return cfg


class _Located(Exception):
    """An error at a key path relative to the value being structured."""

    def __init__(self, path: str, error: Exception):
        super().__init__(path, error)
        self.path = path
        self.error = error


def _describe(value):
    return f"{value!r}" if not isinstance(value, dict) else "a table"


def _strict(kind):
    """A cattrs structure hook for ``kind`` that refuses other types (no silent conversion)."""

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


def strategy_kind(tp) -> str | None:
    """"collision", "substrate" or "boundary" if ``tp`` is a strategy class of that kind, else None."""
    for kind, base in STRATEGY_BASES.items():
        if isinstance(tp, type) and issubclass(tp, base):
            return kind
    return None


def field_types(cls) -> dict:
    """The resolved annotations of an attrs class (empty for a plug-in whose annotations do not resolve)."""
    try:
        return typing.get_type_hints(cls)
    except Exception:  # a plug-in whose annotations cannot be resolved: no type checks
        return {}


def _structure_value(value, tp):
    """Strictly structure a strategy parameter whose annotation is ``tp`` (or leave it as is)."""
    kind = strategy_kind(tp)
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
                                          f"{', '.join([key, *fields])}"))
    for fname, f in fields.items():
        if f.default is attrs.NOTHING and fname not in data:
            raise _Located(fname, ValueError(f"is missing: a required parameter of {kind} {key} {name!r}"))
    types = field_types(cls)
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
for _kind, _base in STRATEGY_BASES.items():
    _converter.register_structure_hook(_base, lambda d, t, _k=_kind: _structure_strategy(_k, d))


def _errors(exc, path):
    """(path, exception) pairs of a cattrs error tree."""
    if isinstance(exc, (ClassValidationError, IterableValidationError)):
        with_notes, without = exc.group_exceptions()
        for sub, note in with_notes:
            if isinstance(exc, ClassValidationError):
                yield from _errors(sub, f"{path}.{note.name}" if path else note.name)
            else:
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


# ----------------------------------------------------------------------------- writing


def registered_name(kind: str, cls) -> str:
    """The registry name under which ``cls`` is registered for ``kind``."""
    for name in registry.names(kind):
        if registry.lookup(kind, name) is cls:
            return name
    raise ConfigError(f"{kind} strategy {cls.__name__} is not registered: register it as an entry point in group "
                      f"{registry.GROUPS[kind]!r} to use it in a config file")


def plain(value):
    """``value`` as TOML-able data: strategies and tables as dicts, tuples as lists."""
    if isinstance(value, Strategy):
        kind = strategy_kind(type(value))
        out = {STRATEGY_KEY: registered_name(kind, type(value))}
        for f in attrs.fields(type(value)):
            if f.init and getattr(value, f.name) is not None:  # None: not given (e.g. Walls.alpha with a rule)
                out[f.name] = plain(getattr(value, f.name))
        return out
    if attrs.has(type(value)):
        return {f.name: plain(getattr(value, f.name)) for f in attrs.fields(type(value))
                if getattr(value, f.name) is not None}
    if isinstance(value, tuple):
        return [plain(v) for v in value]
    return value


def to_dict(cfg: RunConfig) -> dict:
    """The resolved configuration as plain TOML-able data (None values left out)."""
    return plain(cfg)


def toml_value(value) -> str:
    """One TOML value (scalar or list) as text."""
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
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")


def _toml_lines(table: dict, prefix: str, lines: list) -> None:
    subtables = {k: v for k, v in table.items() if isinstance(v, dict)}
    if prefix:
        lines.append(f"\n[{prefix}]")
    for key, value in table.items():
        if key not in subtables:
            lines.append(f"{key} = {toml_value(value)}")
    for key, value in subtables.items():
        _toml_lines(value, f"{prefix}.{key}" if prefix else key, lines)


def to_toml(cfg: RunConfig) -> str:
    """The complete resolved configuration as TOML text (``load_config`` reads it back unchanged)."""
    lines = ["# granframe run configuration (resolved: every parameter, SI units)"]
    _toml_lines(to_dict(cfg), "", lines)
    return "\n".join(lines) + "\n"


def with_overrides(data: dict, overrides: dict) -> dict:
    """A copy of config data with dotted-path ``overrides`` (e.g. ``{"collision.e0": 0.8}``) applied."""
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
