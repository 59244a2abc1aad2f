"""Figures of a run file: energy curves, energy ledger, phase counts, snapshots, animations."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from ..core import layout as L
from .h5md import read_frames, read_observables

PHASE_COLOURS = ("#7f7f7f", "#1f77b4", "#d62728")  # rest, roll, slip


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path):
    """Lay out, write (PNG, 120 dpi) and close a figure; returns its path."""
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path


def _draw_spheres(ax, positions, radius, phase, box, periodic):
    from matplotlib.collections import EllipseCollection

    colours = [PHASE_COLOURS[int(p)] for p in phase] if phase is not None else PHASE_COLOURS[1]
    coll = EllipseCollection(2 * radius, 2 * radius, np.zeros_like(radius), units="xy", offsets=positions[:, :2],
                             offset_transform=ax.transData, facecolors=colours, edgecolors="k", linewidths=0.3)
    ax.add_collection(coll)
    ax.set_xlim(0, box[0])
    ax.set_ylim(0, box[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if not periodic:
        ax.add_patch(__import__("matplotlib.patches", fromlist=["Rectangle"]).Rectangle(
            (0, 0), box[0], box[1], fill=False, lw=1.5, ec="k"))
    return coll


def plot_run(path, out) -> list[Path]:
    """Write energy.png, ledger.png, phases.png and snapshots.png for run file ``path`` into ``out``."""
    plt = _pyplot()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    obs = read_observables(path)
    t = obs["time"]
    if len(t) == 0:
        raise ValueError(f"{str(path)!r} holds no observable samples yet")
    written = []

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    e0 = {k: obs[f"energy/{k}"][0] for k in ("kinetic", "translational", "rotational")}
    for key, label in (("kinetic", "total"), ("translational", "translational"), ("rotational", "rotational")):
        if e0[key] > 0:
            y = obs[f"energy/{key}"] / e0[key]
            ax.plot(t[y > 0], y[y > 0], label=label)
    ax.set_yscale("log")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("E(t) / E(0)")
    ax.set_title("kinetic energy")
    ax.legend()
    written.append(_save(fig, out / "energy.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name in L.LEDGER_NAMES:
        y = obs[f"energy/{name}"]
        if np.any(y != 0):
            ax.plot(t, y, label=name.replace("_", " "))
    ax.plot(t, obs["energy/kinetic"], "k--", label="kinetic")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("energy (J)")
    ax.set_title("energy removed per channel (cumulative)")
    ax.legend(fontsize=8)
    written.append(_save(fig, out / "ledger.png"))

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for name, colour in zip(L.PHASE_NAMES, PHASE_COLOURS):
        ax.plot(t, obs[f"phase/{name}"], color=colour, label=f"n_{name}")
    ax.set_xscale("symlog", linthresh=max(t[1] if len(t) > 1 else 1e-3, 1e-6))
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("number of spheres")
    ax.set_title("motion phases")
    ax.legend()
    written.append(_save(fig, out / "phases.png"))

    frames = read_frames(path)
    if "position" in frames and len(frames["time"]):
        picks = sorted({0, len(frames["time"]) // 2, len(frames["time"]) - 1})
        fig, axes = plt.subplots(1, len(picks), figsize=(4.2 * len(picks), 4.4), squeeze=False)
        for ax, k in zip(axes[0], picks):
            _draw_spheres(ax, frames["position"][k], frames["radius"], frames.get("phase", [None] * (k + 1))[k],
                          frames["box"][k], frames["boundary"][0] == "periodic")
            ax.set_title(f"t = {frames['time'][k]:.4g} s")
        fig.suptitle("grey: rest, blue: roll, red: slip")
        written.append(_save(fig, out / "snapshots.png"))
    return written


def animate_run(path, out, fps: int = 20, stride: int = 1) -> Path:
    """An animation of the trajectory (GIF with Pillow, or MP4 where ffmpeg is installed)."""
    if not (isinstance(stride, int) and stride >= 1):
        raise ValueError(f"stride = {stride!r} is out of range: allowed integer ≥ 1")
    if not (isinstance(fps, int) and fps >= 1):
        raise ValueError(f"fps = {fps!r} is out of range: allowed integer ≥ 1")
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation file {str(out)!r} must end in .gif or .mp4")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError("writing .mp4 needs ffmpeg, which is not installed: write a .gif instead")
    plt = _pyplot()
    from matplotlib import animation

    frames = read_frames(path)
    if "position" not in frames or not len(frames["time"]):
        raise ValueError(f"{str(path)!r} holds no position frames to animate")
    picks = list(range(0, len(frames["time"]), stride))
    fig, ax = plt.subplots(figsize=(5, 5))
    phase = frames.get("phase")
    coll = _draw_spheres(ax, frames["position"][0], frames["radius"], None if phase is None else phase[0],
                         frames["box"][0], frames["boundary"][0] == "periodic")
    title = ax.set_title("")

    def update(k):
        coll.set_offsets(frames["position"][k][:, :2])
        if phase is not None:
            coll.set_facecolors([PHASE_COLOURS[int(p)] for p in phase[k]])
        title.set_text(f"t = {frames['time'][k]:.4f} s")
        return coll, title

    anim = animation.FuncAnimation(fig, update, frames=picks, blit=False)
    writer = animation.PillowWriter(fps=fps) if suffix == ".gif" else animation.FFMpegWriter(fps=fps)
    anim.save(out, writer=writer, dpi=80)
    plt.close(fig)
    return out
