"""Scalar quantities of one trajectory frame of a run file, for the exports (SI units).

Energies and phase counts are computed from the frame's own arrays; the ledger (energy removed
so far by each mechanism) comes from the observable sample taken at the frame's time.
"""

from __future__ import annotations

import numpy as np

from ..core import layout as L
from ..core.state import SOLID_SPHERE

ENERGIES = ("kinetic_energy", "translational_energy", "rotational_energy")  #: J
COUNTS = tuple(f"n_{name}" for name in L.PHASE_NAMES)  #: numbers of spheres at rest, rolling, slipping
LEDGER = tuple(f"ledger/{name}" for name in L.LEDGER_NAMES)  #: J removed by each channel since t = 0


def moments_of_inertia(frames) -> np.ndarray:
    """(N,) I = 2/5 m a² (kg m²): runs built from a config are solid spheres."""
    return SOLID_SPHERE * frames["mass"] * frames["radius"] ** 2


def energies(frames, k) -> tuple[float, float, float]:
    """(kinetic, translational, rotational) J of frame k; NaN for what the frame does not hold."""
    m = frames["mass"]
    tr = 0.5 * float(np.sum(m * np.sum(frames["velocity"][k] ** 2, axis=1))) if "velocity" in frames else np.nan
    if "spin" in frames:
        rot = 0.5 * float(np.sum(moments_of_inertia(frames) * np.sum(frames["spin"][k] ** 2, axis=1)))
    else:
        rot = np.nan
    return tr + rot, tr, rot


def frame_quantities(frames, obs, k) -> dict:
    """{name: value} of :data:`ENERGIES`, :data:`COUNTS` and :data:`LEDGER` for frame k.

    ``frames`` and ``obs`` are as :func:`~granframe.io.h5md.read_frames` and
    :func:`~granframe.io.h5md.read_observables` return them. The observable sample used is the one
    within 1e-9 s (relative, for t > 1 s) of the frame's time; without one the ledger is NaN and,
    if the frame holds no phases, the counts are −1.
    """
    t = float(frames["time"][k])
    match = np.flatnonzero(np.abs(obs["time"] - t) <= 1e-9 * max(1.0, abs(t)))
    i = int(match[0]) if match.size else None
    out = dict(zip(ENERGIES, energies(frames, k)))
    if "phase" in frames:
        counts = np.bincount(frames["phase"][k].astype(np.int64), minlength=len(L.PHASE_NAMES))
    else:
        counts = [obs[f"phase/{name}"][i] if i is not None else -1 for name in L.PHASE_NAMES]
    out.update({name: int(c) for name, c in zip(COUNTS, counts)})
    for name, channel in zip(LEDGER, L.LEDGER_NAMES):
        out[name] = float(obs[f"energy/{channel}"][i]) if i is not None else float("nan")
    return out
