"""Export a run to an H5MD file that MDAnalysis opens with no keyword: ``mda.Universe("RUN.h5md")``.

MDAnalysis' H5MD reader accepts the time unit ``s`` and the velocity unit ``m s-1`` but no length
in metres, so this file stores lengths in nanometres (1 m = 1e9 nm, float64) and everything else
in SI. MDAnalysis then converts to its own units: positions and box in Å, time in ps, velocities
in Å/ps. Layout (H5MD 1.1)::

    particles/trajectory/  box/ (dimension 3, boundary), edges/{step,time,value} [Lx, Ly, d] nm
                           position (T, N, 3) nm, z = 0; velocity (T, N, 3) m s-1
                           spin (T, N, 3) rad s-1, phase (T, N) (0 rest, 1 roll, 2 slip)
                           radius (N,) nm, mass (N,) kg
    observables/           one sample per frame (MDAnalysis puts them in ts.data):
                           kinetic_energy, translational_energy, rotational_energy (J),
                           n_rest, n_roll, n_slip, ledger/<channel> (J removed so far)

The run file itself stays in SI; see docs/user-guide/output-format.md for opening it directly.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from .frame_quantities import frame_quantities
from .h5md import write_h5md_header

NM_PER_M = 1e9
_UNITS = {"position": "nm", "velocity": "m s-1", "spin": "rad s-1", "phase": ""}
_SCALE = {"position": NM_PER_M, "velocity": 1.0, "spin": 1.0}


def _series(group, name, values, unit, step, time):
    elem = group.create_group(name)
    elem["step"], elem["time"] = step, time
    dset = elem.create_dataset("value", data=values)
    if unit:
        dset.attrs["unit"] = unit
    return dset


def write_h5md_mdanalysis(frames, obs, out, picks, progress=None) -> Path:
    """Write the frames ``picks`` (indices) to ``out`` with lengths in nm (see the module doc).

    ``frames`` and ``obs`` are as :func:`~granframe.io.h5md.read_frames` and
    :func:`~granframe.io.h5md.read_observables` return them.
    """
    picks = list(picks)
    out = Path(out)
    with h5py.File(out, "w") as f:
        write_h5md_header(f)
        f.attrs["units"] = "length nm (1e-9 m), time s, velocity m s-1, spin rad s-1, mass kg, energy J"
        traj = f.create_group("particles/trajectory")
        step = traj.create_dataset("box/edges/step", data=np.asarray(frames["step"][picks], dtype=np.int64))
        time = traj.create_dataset("box/edges/time", data=np.asarray(frames["time"][picks], dtype=np.float64))
        time.attrs["unit"] = "s"
        box = traj["box"]
        box.attrs["dimension"] = 3
        box.attrs["boundary"] = np.array(frames["boundary"], dtype=h5py.string_dtype())
        edges = traj["box/edges"].create_dataset("value", data=frames["box"][picks] * NM_PER_M)
        edges.attrs["unit"] = "nm"
        for name, unit in _UNITS.items():
            if name in frames:
                values = frames[name][picks]
                _series(traj, name, values * _SCALE[name] if name in _SCALE else values, unit, step, time)
        traj.create_dataset("radius", data=frames["radius"] * NM_PER_M).attrs["unit"] = "nm"
        traj.create_dataset("mass", data=frames["mass"]).attrs["unit"] = "kg"
        rows = []
        for j, k in enumerate(picks):
            rows.append(frame_quantities(frames, obs, k))
            if progress is not None:
                progress(j + 1)
        observables = f.create_group("observables")
        for name in rows[0] if rows else ():
            values = np.array([row[name] for row in rows])
            _series(observables, name, values, "J" if values.dtype.kind == "f" else "", step, time)
    return out
