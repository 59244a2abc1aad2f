"""Export a run file to the formats other tools read: extended XYZ, GSD and H5MD for MDAnalysis.

* ``xyz`` — extended XYZ (one block per frame), which OVITO and ASE read. Columns: ``species``
  (S), ``pos`` (3 × m, z = 0), ``velo`` (3 × m/s), ``spin`` (3 × rad/s), ``radius`` (m), ``mass``
  (kg), ``phase`` (0 rest, 1 roll, 2 slip). The comment line holds the box (``Lattice``, m),
  ``pbc``, the frame ``Time`` (s) and the units. OVITO maps ``radius`` to the particle radius, so
  spheres show at their true size.
* ``gsd`` — the HOOMD-blue schema (:mod:`granframe.io.gsd`), which HOOMD, OVITO and freud read.
* ``h5md`` — H5MD with lengths in nm (:mod:`granframe.io.h5md_mdanalysis`), which MDAnalysis opens
  as ``mda.Universe("RUN.h5md")`` with correct units (it accepts no length in metres).

XYZ and GSD are in SI units.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .h5md import read_frames, read_observables

FORMATS = ("xyz", "gsd", "h5md")
_SUFFIXES = {".xyz": "xyz", ".extxyz": "xyz", ".gsd": "gsd", ".h5md": "h5md"}


def frame_picks(count: int, stride: int = 1, frames=None) -> list[int]:
    """Indices of the frames to export: every ``stride``-th, or the (possibly negative) indices ``frames``."""
    if not (isinstance(stride, (int, np.integer)) and stride >= 1):
        raise ValueError(f"stride = {stride!r} is out of range: allowed integer ≥ 1")
    if frames is None:
        return list(range(0, count, stride))
    out = []
    for k in frames:
        if not -count <= k < count:
            raise ValueError(f"frame {k} is out of range: the run file has {count} frames")
        out.append(range(count)[k])
    return out


def format_of(out, fmt=None) -> str:
    """The export format: ``fmt`` if given, else from the suffix of ``out`` (.xyz, .extxyz, .gsd, .h5md)."""
    if fmt is None:
        fmt = _SUFFIXES.get(Path(out).suffix.lower())
        if fmt is None:
            raise ValueError(f"format cannot be told from {str(out)!r}: give --format, one of {', '.join(FORMATS)}")
    if fmt not in FORMATS:
        raise ValueError(f"format = {fmt!r} is not allowed: choose one of {', '.join(FORMATS)}")
    return fmt


def export(path, out, fmt=None, stride: int = 1, frames=None, quiet: bool = True) -> Path:
    """Write frames of run file ``path`` to ``out`` in format ``fmt`` (default: from the suffix).

    A progress bar over the frames is shown unless ``quiet`` or standard error is not a terminal.
    """
    fmt = format_of(out, fmt)
    if Path(out).resolve() == Path(path).resolve():
        raise ValueError(f"--out {str(out)!r} is the run file itself: give another output file")
    data = read_frames(path)
    if "position" not in data:
        raise ValueError(f"{str(path)!r} holds no positions to export")
    picks = frame_picks(len(data["time"]), stride, frames)
    show = not quiet and sys.stderr.isatty()
    with tqdm(total=len(picks), desc=f"export {fmt}", unit="frame", disable=not show, leave=False,
              file=sys.stderr) as bar:
        def progress(done):
            bar.update(done - bar.n)

        if fmt == "gsd":
            from .gsd import write_gsd

            return write_gsd(data, read_observables(path), out, picks, progress)
        if fmt == "h5md":
            from .h5md_mdanalysis import write_h5md_mdanalysis

            return write_h5md_mdanalysis(data, read_observables(path), out, picks, progress)
        return _write_extxyz(data, out, picks, progress)


def write_extxyz(path, out, stride: int = 1, frames=None) -> Path:
    """Write frames of run file ``path`` (every ``stride``-th, or the indices ``frames``) to ``out``."""
    return export(path, out, "xyz", stride, frames)


def _write_extxyz(data, out, picks, progress) -> Path:
    n = data["radius"].shape[0]
    pbc = " ".join("T" if b == "periodic" else "F" for b in data["boundary"])
    cols = ["species:S:1", "pos:R:3"]
    if "velocity" in data:
        cols.append("velo:R:3")
    if "spin" in data:
        cols.append("spin:R:3")
    cols += ["radius:R:1", "mass:R:1"]
    if "phase" in data:
        cols.append("phase:I:1")
    out = Path(out)
    with out.open("w", encoding="ascii") as fh:
        for j, k in enumerate(picks):
            lx, ly, lz = (float(v) for v in data["box"][k])
            fh.write(f"{n}\n")
            fh.write(f'Lattice="{lx!r} 0 0 0 {ly!r} 0 0 0 {lz!r}" Properties={":".join(cols)} '
                     f'Time={float(data["time"][k])!r} pbc="{pbc}" units="m s kg rad"\n')
            parts = [data["position"][k]]
            for name in ("velocity", "spin"):
                if name in data:
                    parts.append(data[name][k])
            parts += [data["radius"][:, None], data["mass"][:, None]]
            table = np.hstack(parts)
            phase = data["phase"][k] if "phase" in data else None
            for i in range(n):
                line = "S " + " ".join(repr(float(v)) for v in table[i])
                fh.write(line + (f" {int(phase[i])}\n" if phase is not None else "\n"))
            progress(j + 1)
    return out
