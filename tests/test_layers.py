"""The import graph of granframe: layers import downward only, no circle, at most 2 upward imports.

Layers, lowest first: core → physics → engine → simulation/initial/direct_start/plugin → config → workflow/io →
paper → cli (the ``granframe`` package facade sits on top with cli). analysis sits beside the
layers and imports core only. Every import is counted, also those inside functions; importing a
parent package (``from .. import __version__``) is not an edge (the parent is imported first anyway).
Cost: static parsing of ~50 files, well under a second.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "granframe"
LAYERS = [
    ("core", "_lazy"),  # _lazy: the lazy-name helper of package facades; imports nothing of granframe
    ("physics",),
    ("engine",),
    ("simulation", "initial", "direct_start", "plugin"),
    ("config",),
    ("workflow", "io"),
    ("paper", "reproduce", "appendix"),  # reproduce/appendix until they move into paper/
    ("cli", ""),  # "" is the granframe package facade (__init__)
]
MAX_UPWARD = 2


def modules() -> dict:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        parts = f.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def import_graph() -> dict:
    """module → set of granframe modules it imports (anywhere in its code)."""
    mods = modules()
    edges = {m: set() for m in mods}
    for m, f in mods.items():
        package = m.split(".") if f.name == "__init__.py" else m.split(".")[:-1]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = package[: len(package) - node.level + 1] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            for t in targets:
                while t and t not in mods:
                    t = t.rpartition(".")[0]
                if t and t != m and not m.startswith(t + "."):
                    edges[m].add(t)
    return edges


def top_name(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def layer(module: str) -> int | None:
    """Index of the layer of ``module``; None for analysis (beside the layers)."""
    name = top_name(module)
    if name == "analysis":
        return None
    for i, names in enumerate(LAYERS):
        if name in names:
            return i
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS in tests/test_layers.py")


def upward_imports(edges) -> list:
    out = []
    for m, targets in edges.items():
        for t in targets:
            lm, lt = layer(m), layer(t)
            if lm is not None and lt is not None and lt > lm:
                out.append((m, t))
    return sorted(out)


def cycles(edges) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    return out


def test_graph_sees_the_package():
    edges = import_graph()
    assert "granframe.simulation" in edges and "granframe.core.state" in edges["granframe.simulation"]


def test_at_most_two_upward_imports():
    up = upward_imports(import_graph())
    assert len(up) <= MAX_UPWARD, "upward imports: " + "; ".join(f"{m} → {t}" for m, t in up)


def test_no_import_circle_besides_the_allowed_upward_imports():
    """Without the (at most two) named upward imports, the graph has no circle at all."""
    edges = import_graph()
    up = upward_imports(edges)
    if len(up) > MAX_UPWARD:
        pytest.fail("more upward imports than allowed: see test_at_most_two_upward_imports")
    for m, t in up:
        edges[m].discard(t)
    assert cycles(edges) == []


def test_analysis_imports_core_only():
    bad = [(m, t) for m, targets in import_graph().items() if top_name(m) == "analysis"
           for t in targets if top_name(t) not in ("core", "analysis")]
    assert bad == []


def test_io_never_imports_config_or_workflow():
    bad = [(m, t) for m, targets in import_graph().items() if top_name(m) == "io"
           for t in targets if top_name(t) in ("config", "workflow")]
    assert bad == []
