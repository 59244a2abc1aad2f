"""Time series of the observables, recorded at exact sampling times, and statistics over seeds."""

from __future__ import annotations

import warnings

import numpy as np

from .energy import energy_components
from .fields import velocity_field
from .phases import phase_counts
from .spatial import dispersion_index, wall_distance_stats
from .temperature import temperature_by_wall_distance
from ..core.layout import ROLL, SLIP

#: scalar series a :class:`Recorder` produces (units: s, J, counts, dimensionless, m²/s², m/s)
SERIES = (
    "t", "E_tr", "E_rot", "E_tot", "n_slip", "n_roll", "n_move",
    "d_all", "var_all", "d_move", "d_slip", "d_roll",
    "T_all", "T_near", "T_away", "n_near", "dispersion", "v_max", "v_local_max",
)


def sampling_times(t_end, n_log=100, n_lin=200, t_min=1e-4) -> np.ndarray:
    """0, ``n_log`` log-spaced times from ``t_min`` to ``t_end`` and ``n_lin`` linear ones (s), sorted."""
    if not (t_end > t_min > 0):
        raise ValueError(f"need t_end > t_min > 0 (s), got t_end = {t_end!r}, t_min = {t_min!r}")
    t = np.concatenate(([0.0], np.geomspace(t_min, t_end, n_log), np.linspace(0.0, t_end, n_lin)))
    return np.unique(t)


class Recorder:
    """Observer callback ``recorder(sim)`` recording every observable of :data:`SERIES`.

    size — box (Lx, Ly), m; diameter — D, m; d_thres — near-wall threshold, m (default 3 D);
    snapshot_times — times (s) at which the full positions, velocities, masses and phases are kept
    (the nearest sampling time at or after each); field_bins — grid for the local velocity maximum;
    dispersion_cells — grid for :func:`~granframe.analysis.spatial.dispersion_index`.
    """

    def __init__(self, size, diameter, d_thres=None, snapshot_times=(), field_bins=10, dispersion_cells=10):
        self.size = tuple(float(v) for v in size)
        self.diameter = float(diameter)
        self.d_thres = 3.0 * self.diameter if d_thres is None else float(d_thres)
        self.snapshot_times = sorted(float(t) for t in snapshot_times)
        self.field_bins = int(field_bins)
        self.dispersion_cells = int(dispersion_cells)
        self.rows: list[tuple] = []
        self.snapshots: dict[float, dict] = {}

    def __call__(self, sim) -> None:
        self.record(sim.time, sim.state)

    def record(self, t, state) -> None:
        """Record the observables of ``state`` at time ``t`` (s)."""
        pos, vel, ph = state.positions, state.velocities, state.phase
        e = energy_components(state)
        c = phase_counts(ph)
        d_all, var_all, _ = wall_distance_stats(pos, self.size, self.diameter)
        moving = ph != 0
        tg = temperature_by_wall_distance(pos, vel, self.size, self.d_thres)
        field = velocity_field(pos, vel, self.size, self.field_bins)
        local = np.hypot(field["vx"], field["vy"])
        self.rows.append((
            float(t), e["translational"], e["rotational"], e["total"], c["slip"], c["roll"], c["move"],
            d_all, var_all,
            wall_distance_stats(pos, self.size, self.diameter, moving)[0],
            wall_distance_stats(pos, self.size, self.diameter, ph == SLIP)[0],
            wall_distance_stats(pos, self.size, self.diameter, ph == ROLL)[0],
            tg["all"], tg["near"], tg["away"], tg["n_near"],
            dispersion_index(pos, self.size, self.dispersion_cells),
            float(np.linalg.norm(vel, axis=1).max()), float(np.nanmax(local)) if np.any(np.isfinite(local)) else 0.0,
        ))
        for ts in self.snapshot_times:
            if ts not in self.snapshots and t >= ts:
                self.snapshots[ts] = {"t": float(t), "positions": pos.copy(), "velocities": vel.copy(),
                                      "mass": state.mass.copy(), "radius": state.radius.copy(), "phase": ph.copy()}

    def pad(self, times, state) -> None:
        """Record a static final ``state`` (all at rest) at every time of ``times`` after the last sample."""
        last = self.rows[-1][0] if self.rows else -np.inf
        for t in times:
            if t > last:
                self.record(t, state)

    def series(self) -> dict:
        """{name: 1-D array} for every name in :data:`SERIES`."""
        arr = np.array(self.rows, dtype=float).reshape(-1, len(SERIES))
        return {name: arr[:, k] for k, name in enumerate(SERIES)}


def seed_statistics(samples) -> dict:
    """Mean, standard deviation, min and max over seeds of equally sampled series (rows = seeds).

    NaN entries (e.g. d_average of an empty group) are ignored; "n" counts the finite values.
    """
    a = np.asarray(samples, dtype=float)
    if a.ndim != 2:
        raise ValueError("samples must be a 2-D array: one row per seed")
    n = np.sum(np.isfinite(a), axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return {"mean": np.nanmean(a, axis=0), "std": np.nanstd(a, axis=0), "min": np.nanmin(a, axis=0),
                "max": np.nanmax(a, axis=0), "n": n}
