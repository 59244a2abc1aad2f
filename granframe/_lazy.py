"""Names of a package loaded from their modules on first use (PEP 562), for what most imports never need."""

from __future__ import annotations

import importlib


def lazy_names(package: str, homes: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package`` whose names ``homes`` maps to the submodule (relative to the
    package) that defines them; a name that is its own home is that submodule. A name, once loaded, is put in
    the package's namespace, so the next look-up is a plain one."""
    namespace = importlib.import_module(package).__dict__

    def __getattr__(name):
        home = homes.get(name)
        if home is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        module = importlib.import_module(f".{home}", package)
        value = module if name == home else getattr(module, name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(homes))

    return __getattr__, __dir__
