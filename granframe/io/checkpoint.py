"""Checkpoints: everything needed to continue a run exactly, written atomically, verified on read.

A checkpoint (HDF5) holds the run's ``phase`` ("thermalising": the elastic start protocol is
under way; "running": the run itself), the complete dynamic state of that phase's simulation
(``sim.checkpoint_state()``: scheduler arrays, time, energies, initial state), the writers'
sampling indices and sample counts, the resolved config (TOML) and its digest, and the run's
status. The engine draws no random numbers while running (the seed only fixes the initial
state), so there is no generator state to save.

The file is written to a temporary name, synced and renamed over the previous checkpoint
(``os.replace``), so a kill at any moment leaves the old or the new checkpoint, never a partial
one. Every dataset has a fletcher32 checksum and the whole content a SHA-256 (attribute
``sha256``), verified by :func:`load`: a damaged checkpoint is refused before anything is touched.
"""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

from .integrity import DamagedFileError, content_digest, fsync_file, open_readable

FORMAT = 2
PHASES = ("thermalising", "running")
_SCALARS = ("time", "initial_energy", "total_energy")


def checkpoint_path(out) -> Path:
    """The checkpoint file that belongs to the run file ``out`` (``RUN.h5`` → ``RUN.h5.ckpt``)."""
    out = Path(out)
    return out.with_name(out.name + ".ckpt")


def _items(ckpt: dict) -> dict:
    """The checkpoint's content as flat named values (what its SHA-256 covers)."""
    items = {f"attr/{k}": ckpt[k] for k in ("phase", "status", "stop_reason", "config", "config_digest")}
    items.update({f"attr/{k}": float(ckpt["saved"][k]) for k in _SCALARS})
    items["initial_table"] = np.asarray(ckpt["saved"]["initial_table"])
    items.update({f"engine/{k}": np.asarray(v) for k, v in ckpt["saved"]["engine"].items()})
    items.update({f"counters/{k}": int(v) for k, v in ckpt["counters"].items()})
    return items


def save(path, sim, *, phase: str, config_text: str, config_digest: str, counters: dict,
         status: str = "running", stop_reason: str = "") -> None:
    """Write a checkpoint of ``sim`` (the simulation of ``phase``) to ``path`` atomically.

    ``counters`` — integers to restore (writers' sampling indices, sample counts, ...).
    """
    if phase not in PHASES:
        raise ValueError(f"phase = {phase!r} is not allowed: choose one of {PHASES}")
    ckpt = {"phase": phase, "status": status, "stop_reason": stop_reason, "config": config_text,
            "config_digest": config_digest, "saved": sim.checkpoint_state(),
            "counters": {k: int(v) for k, v in counters.items()}}
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    saved = ckpt["saved"]
    with h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        for key in ("phase", "status", "stop_reason", "config_digest"):
            f.attrs[key] = ckpt[key]
        for key in _SCALARS:
            f.attrs[key] = float(saved[key])
        f.create_dataset("config", data=config_text, dtype=h5py.string_dtype())
        f.create_dataset("initial_table", data=saved["initial_table"], fletcher32=True)
        engine = f.create_group("engine")
        for name, arr in saved["engine"].items():
            arr = np.asarray(arr)
            engine.create_dataset(name, data=arr, fletcher32=arr.ndim > 0 and arr.size > 0)
        c = f.create_group("counters")
        for name, value in ckpt["counters"].items():
            c.attrs[name] = value
        f.attrs["sha256"] = content_digest(_items(ckpt))
    fsync_file(tmp)
    os.replace(tmp, path)


def load(path) -> dict:
    """A verified checkpoint: ``phase``, ``status``, ``stop_reason``, ``config`` (TOML),
    ``config_digest``, ``saved`` (for :meth:`Simulation.restore`) and ``counters``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no checkpoint {str(path)!r}: the run cannot be resumed")
    with open_readable(path) as f:
        if f.attrs.get("format") != FORMAT:
            raise DamagedFileError(f"{str(path)!r} is not a granframe checkpoint of format {FORMAT} "
                                   f"(format {f.attrs.get('format')!r})")
        try:
            text = f["config"][()]
            ckpt = {key: str(f.attrs[key]) for key in ("phase", "status", "stop_reason", "config_digest")}
            ckpt["config"] = text.decode() if isinstance(text, bytes) else text
            ckpt["saved"] = {key: float(f.attrs[key]) for key in _SCALARS}
            ckpt["saved"]["initial_table"] = f["initial_table"][()]
            ckpt["saved"]["engine"] = {name: f[f"engine/{name}"][()] for name in f["engine"]}
            ckpt["counters"] = {name: int(v) for name, v in f["counters"].attrs.items()}
            stored = str(f.attrs["sha256"])
        except (KeyError, OSError) as exc:
            raise DamagedFileError(f"{str(path)!r} is a damaged checkpoint ({str(exc).splitlines()[0]})") from None
    if content_digest(_items(ckpt)) != stored:
        raise DamagedFileError(f"{str(path)!r} is a damaged checkpoint: its content does not match its checksum")
    return ckpt


def restore(sim, ckpt: dict) -> None:
    """Put ``sim`` (built from the same config) into the checkpointed state, bit for bit."""
    sim.restore(ckpt["saved"])
