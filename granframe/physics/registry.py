"""Discovery of strategies (built-in and plug-ins) through ``importlib.metadata`` entry points.

Groups: ``granframe.collision_rules``, ``granframe.substrates``, ``granframe.boundaries``. A
distribution registers a strategy class under a short name, e.g. in its pyproject.toml::

    [project.entry-points."granframe.collision_rules"]
    tc = "granframe_tc:TCModel"

Entry points are read once, lazily, and a class is imported only when its name is looked up (or
when :func:`describe_all` lists everything). Parameter documentation comes from each attrs field's
``metadata`` (keys ``doc`` and ``units``) when the author gave it, else from the sentence of the
class docstring that names the field as ````name````.
"""

from __future__ import annotations

import functools
import inspect
import re
from importlib.metadata import entry_points

import attrs

GROUPS = {
    "collision": "granframe.collision_rules",
    "substrate": "granframe.substrates",
    "boundary": "granframe.boundaries",
}


@functools.cache
def _entry_points(kind: str) -> dict:
    if kind not in GROUPS:
        raise ValueError(f"unknown strategy kind {kind!r}: choose one of {', '.join(GROUPS)}")
    return {ep.name: ep for ep in entry_points(group=GROUPS[kind])}


def names(kind: str) -> list[str]:
    """Registered names of strategies of ``kind`` ("collision", "substrate" or "boundary")."""
    return sorted(_entry_points(kind))


@functools.cache
def lookup(kind: str, name: str):
    """The strategy class registered as ``name`` for ``kind``; a clear error lists the choices."""
    eps = _entry_points(kind)
    if name not in eps:
        raise ValueError(f"{kind} = {name!r} is not a registered {kind} strategy: "
                         f"choose one of {', '.join(sorted(eps))}")
    return eps[name].load()


def describe(kind: str, name: str) -> dict:
    """What :func:`describe_all` says about one registered strategy."""
    ep = _entry_points(kind).get(name)
    if ep is None:
        lookup(kind, name)  # raises the error that lists the choices
    return _describe(kind, ep)


def describe_all() -> list[dict]:
    """Every registered strategy, sorted by kind and name, as plain dicts.

    Each dict has ``kind``, ``name``, ``class`` ("module:QualName"), ``distribution`` (the
    installed distribution that registered it, or ``None``), ``doc`` (the class docstring),
    ``summary`` (its first line) and ``parameters``: one dict per attrs field with ``name``,
    ``default`` (plain value; ``None`` if the default is computed or required), ``required``,
    ``units`` (or ``None``) and ``doc``. A plug-in that fails to import is listed with an
    ``error`` message instead of parameters, so that one broken plug-in hides no other.
    """
    out = []
    for kind in GROUPS:
        for name in names(kind):
            out.append(_describe(kind, _entry_points(kind)[name]))
    return out


def _describe(kind: str, ep) -> dict:
    dist = getattr(ep, "dist", None)
    entry = {
        "kind": kind,
        "name": ep.name,
        "class": ep.value.replace(" ", ""),
        "distribution": None if dist is None else dist.metadata["Name"],
    }
    try:
        cls = lookup(kind, ep.name)
    except Exception as exc:  # a broken plug-in must not hide the others
        return {**entry, "doc": "", "summary": "", "parameters": [], "error": f"{type(exc).__name__}: {exc}"}
    doc = inspect.getdoc(cls) or ""
    entry["doc"] = doc
    entry["summary"] = doc.split("\n", 1)[0]
    entry["parameters"] = _parameters(cls, doc) if attrs.has(cls) else []
    return entry


def _parameters(cls, doc: str) -> list[dict]:
    params = []
    for field in attrs.fields(cls):
        if not field.init:
            continue
        default, required = _default(field)
        params.append({
            "name": field.name,
            "default": default,
            "required": required,
            "units": field.metadata.get("units"),
            "doc": field.metadata.get("doc") or _doc_sentence(doc, field.name),
        })
    return params


def _default(field):
    d = field.default
    if d is attrs.NOTHING:
        return None, True
    if isinstance(d, attrs.Factory):
        if d.takes_self:
            return None, False
        d = d.factory()
    return _plain(d), False


def _plain(value):
    if hasattr(value, "describe") and callable(value.describe):
        return value.describe()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _doc_sentence(doc: str, name: str) -> str:
    """The docstring clause that documents ````name````, else "".

    Prefers a clause that starts with the name (``"``mu_r`` — rolling friction coefficient;"``),
    else the whole sentence that mentions it.
    """
    text = " ".join(doc.split())
    key = f"``{name}``"
    hits = [m.start() for m in re.finditer(re.escape(key), text)]
    if not hits:
        return ""
    boundary = re.compile(r"(?:[.;:])\s+(?=[A-Z`(])")
    for at in hits:
        if at == 0 or boundary.search(text[max(0, at - 3):at + 1]) or text[:at].rstrip().endswith((";", ".", ":")):
            end = re.search(r"[.;](?:\s+(?=[A-Z`(])|$)", text[at:])
            return text[at:at + end.end() if end else len(text)].strip()
    at = hits[0]
    starts = [m.end() for m in boundary.finditer(text[:at])]
    start = starts[-1] if starts else 0
    end = re.search(r"\.(?:\s+(?=[A-Z`(])|$)", text[at:])
    return text[start:at + end.end() if end else len(text)].strip()


def refresh() -> None:
    """Forget cached entry points (after installing a plug-in in a running process)."""
    _entry_points.cache_clear()
    lookup.cache_clear()
