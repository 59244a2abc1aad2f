"""The generated part of the config reference page: one Markdown table per config table and strategy.

Every row shows the key, its type, default, SI units and meaning. Config tables take units and
meaning from their attrs fields' ``metadata``; built-in strategies from
:func:`granframe.physics.registry.describe` (the fields' ``units`` and ``doc`` metadata, else the
sentence of the class docstring that names the field).
"""

from __future__ import annotations

import re
import typing
from pathlib import Path

import attrs

from ..physics import registry
from .schema import STRATEGY_BASES, TABLES
from .toml import STRATEGY_KEY, field_types, plain, strategy_kind, toml_value

MARKERS = ("<!-- reference:start -->\n", "<!-- reference:end -->")


def _type_name(tp) -> str:
    if tp is None:
        return "any"
    kind = strategy_kind(tp) if isinstance(tp, type) else None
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


def _default(field) -> str:
    if field.default is attrs.NOTHING:
        return "required"
    if isinstance(field.default, attrs.Factory):
        return "see below" if not field.default.takes_self else "computed"
    if field.default is None:
        return "—"
    return f"`{toml_value(plain(field.default))}`"


_ROLE = re.compile(r":\w+:`(~?)([\w.]+)`")


def _role_as_code(match) -> str:
    """``:class:`~a.b.C``` → `C`; ``:func:`a.b``` → `a.b` (the reST roles of docstrings)."""
    name = match.group(2)
    return f"`{name.rsplit('.', 1)[-1]}`" if match.group(1) else f"`{name}`"


def _cell(text) -> str:
    """One table cell: docstring reST (double backticks, roles) as Markdown, on one line."""
    if not text:
        return "—"
    text = _ROLE.sub(_role_as_code, text).replace("``", "`")
    return " ".join(text.split()).replace("|", "\\|")


def _table(title: str, cls, described: dict, extra: str = "") -> list[str]:
    """Rows for the init fields of ``cls``; ``described`` maps a field name to its units and doc."""
    types = field_types(cls)
    rows = [f"### `{title}`", ""]
    if extra:
        rows += [extra, ""]
    rows += ["| key | type | default | units | meaning |", "| --- | --- | --- | --- | --- |"]
    for f in attrs.fields(cls):
        if f.init:
            units, doc = described[f.name]
            rows.append(f"| `{f.name}` | {_type_name(types.get(f.name))} | {_default(f)} | {_cell(units)} | "
                        f"{_cell(doc)} |")
    return rows + [""]


def reference_markdown() -> str:
    """Markdown tables of every config key and built-in strategy (the generated part of the reference page).

    Plug-ins (strategies from other distributions) are listed by ``granframe plugins`` instead, so
    the page does not depend on what else is installed.
    """
    out = []
    for title, cls in TABLES:
        described = {f.name: (f.metadata.get("units"), f.metadata.get("doc")) for f in attrs.fields(cls)}
        out += _table(title, cls, described)
    for kind in STRATEGY_BASES:
        for name in registry.names(kind):
            cls = registry.lookup(kind, name)
            if not cls.__module__.startswith("granframe."):
                continue
            described = {p["name"]: (p["units"], p["doc"]) for p in registry.describe(kind, name)["parameters"]}
            out += _table(f"[{kind}] {STRATEGY_KEY} = \"{name}\"", cls, described,
                          f"`{cls.__module__}.{cls.__name__}`")
    return "\n".join(out)


def write_reference(path) -> None:
    """Regenerate the block between the markers of the config reference page at ``path``."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    start, end = MARKERS
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    path.write_text(head + start + reference_markdown() + "\n" + end + tail, encoding="utf-8")
