"""Counts of spheres by motion phase (granframe.core.layout: REST, ROLL, SLIP)."""

from __future__ import annotations

import numpy as np

from ..core.layout import REST, ROLL, SLIP


def phase_counts(phase) -> dict:
    """{"slip": n_slip, "roll": n_roll, "move": n_slip + n_roll, "rest": n_rest} from a phase array."""
    ph = np.asarray(phase)
    n_slip = int(np.count_nonzero(ph == SLIP))
    n_roll = int(np.count_nonzero(ph == ROLL))
    return {"slip": n_slip, "roll": n_roll, "move": n_slip + n_roll, "rest": int(np.count_nonzero(ph == REST))}
