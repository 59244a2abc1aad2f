"""The identity of a run: a digest of its resolved configuration, and the keys two configs differ in.

Sweeps and resume key their runs by :func:`config_digest`, never by file names: a run file whose
stored digest differs from the config at hand holds another run. Keys that change what is
computed or written count; ``output.max_bytes`` and ``output.checkpoint_every_events`` do not
(they change neither the trajectory nor the file's samples), nor do keys of another kind of start than the
config's (``ONLY_FOR_KIND``).
"""

from __future__ import annotations

import hashlib
import json

from .schema import RunConfig
from .toml import to_dict

#: dotted keys left out of the digest (they change neither the trajectory nor what the run file holds)
NOT_IN_DIGEST = ("output.max_bytes", "output.checkpoint_every_events")


def flat(table: dict, prefix: str = "") -> dict:
    """Nested tables as one dict with dotted keys (``{"collision.alpha": 0.9, ...}``)."""
    out = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(flat(value, path))
        else:
            out[path] = value
    return out


#: keys that count only for one kind of start (``particles.initial.kind``): added after run files of the other kinds
#: were written, whose digests stay valid without them
ONLY_FOR_KIND = {"particles.initial.relax_collisions": "direct"}


def _identity(cfg: RunConfig) -> dict:
    kind = cfg.particles.initial.kind
    return {k: v for k, v in flat(to_dict(cfg)).items()
            if k not in NOT_IN_DIGEST and ONLY_FOR_KIND.get(k, kind) == kind}


def config_digest(cfg: RunConfig) -> str:
    """SHA-256 (hex) of the resolved configuration, keys sorted, floats as their shortest repr."""
    text = json.dumps(_identity(cfg), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def changed_keys(old: RunConfig, new: RunConfig) -> list[str]:
    """The dotted keys whose resolved values differ between two configs (those in the digest)."""
    a, b = _identity(old), _identity(new)
    return sorted(k for k in set(a) | set(b) if a.get(k, None) != b.get(k, None))


def describe_changes(old: RunConfig, new: RunConfig, most: int = 4) -> str:
    """``"collision.e0 0.8 → 0.85, seed 1 → 2"`` (the first ``most`` changed keys)."""
    a, b = _identity(old), _identity(new)
    keys = changed_keys(old, new)
    text = ", ".join(f"{k} {a.get(k, '(unset)')!r} → {b.get(k, '(unset)')!r}" for k in keys[:most])
    return text + (f" and {len(keys) - most} more" if len(keys) > most else "")
