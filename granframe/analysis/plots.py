"""Plot helpers: particle snapshots, quiver plots of velocity fields, mean ± spread bands (matplotlib)."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import EllipseCollection

from ..core.layout import REST, ROLL, SLIP

PHASE_COLOURS = {REST: "0.55", ROLL: "tab:blue", SLIP: "tab:red"}
PHASE_LABELS = {REST: "rest", ROLL: "roll", SLIP: "slip"}


def plot_snapshot(ax, positions, radius, size, phase=None, title=None) -> None:
    """Spheres drawn to scale (m) in the box ``size``; coloured by phase if given."""
    p = np.asarray(positions, dtype=float)
    d = 2.0 * np.broadcast_to(np.asarray(radius, dtype=float), (p.shape[0],))
    ph = np.full(p.shape[0], ROLL) if phase is None else np.asarray(phase)
    colours = [PHASE_COLOURS.get(int(k), "k") for k in ph]
    ax.add_collection(EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=p,
                                        offset_transform=ax.transData, facecolors=colours, edgecolors="none"))
    if phase is not None:
        for k in (SLIP, ROLL, REST):
            n = int(np.count_nonzero(ph == k))
            ax.plot([], [], "o", color=PHASE_COLOURS[k], label=f"{PHASE_LABELS[k]} ({n})")
        ax.legend(loc="upper right", fontsize=6, framealpha=0.8)
    ax.set_xlim(0, size[0])
    ax.set_ylim(0, size[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if title:
        ax.set_title(title, fontsize=9)


def plot_quiver(ax, field, size, title=None) -> float:
    """Arrows of a :func:`~granframe.analysis.fields.velocity_field`; the longest is one cell long.
    Returns the largest local speed (m/s), which is also written in the title."""
    vx, vy = field["vx"], field["vy"]
    speed = np.hypot(vx, vy)
    vmax = float(np.nanmax(speed)) if np.any(np.isfinite(speed)) else 0.0
    xx, yy = np.meshgrid(field["x"], field["y"], indexing="ij")
    cell = field["x"][1] - field["x"][0] if field["x"].size > 1 else size[0]
    if vmax > 0:
        ax.quiver(xx, yy, np.nan_to_num(vx), np.nan_to_num(vy), angles="xy", scale_units="xy",
                  scale=vmax / cell, width=0.004)
    ax.set_xlim(0, size[0])
    ax.set_ylim(0, size[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{title + ': ' if title else ''}longest arrow {vmax:.3g} m/s", fontsize=9)
    return vmax


def plot_band(ax, t, stats, label, colour=None, spread="minmax") -> None:
    """Mean over seeds as a line and the spread (``"minmax"`` or ``"std"``) as a shaded band."""
    mean = stats["mean"]
    lo, hi = (stats["min"], stats["max"]) if spread == "minmax" else (mean - stats["std"], mean + stats["std"])
    (line,) = ax.plot(t, mean, label=label, color=colour, lw=1.2)
    ax.fill_between(t, lo, hi, color=line.get_color(), alpha=0.25, lw=0)
