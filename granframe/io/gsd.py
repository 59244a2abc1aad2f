"""Export a run to GSD, the HOOMD-blue schema that HOOMD, OVITO and freud read natively (SI units).

One GSD frame per exported trajectory frame, in double precision:

* ``configuration``: ``dimensions`` 2, ``box`` = [Lx, Ly, 0, 0, 0, 0] m (single precision in
  the schema; ``log/granframe/box`` holds [Lx, Ly] exactly), ``step`` = the frame's sampling
  index. HOOMD boxes are periodic by definition and have no boundary flags: the flags of
  the run are logged (``log/granframe/periodic`` = [px, py, 0], 1 = periodic); in a walled box
  the spheres never cross the cell, so no periodic image is ever used.
* ``particles``: ``position`` in HOOMD's centred cell [−L/2, L/2) (x − Lx/2, y − Ly/2, 0) m,
  ``velocity`` m/s, ``diameter`` 2a m, ``mass`` kg, ``moment_inertia`` (I, I, I) kg m² with
  I = 2/5 m a², ``typeid`` 0 of ``types`` ["sphere"], ``image`` (periodic crossings since the
  first exported frame, see :func:`unwrap_images`), ``angmom``: HOOMD's angular-momentum
  quaternion P = 2 q ⊗ (0, I ω) with the orientation q left at the identity (granframe does not
  track orientations), so P = (0, 2 I ωx, 2 I ωy, 2 I ωz) kg m²/s.
* ``log/`` (OVITO loads ``log/*`` as global attributes and ``log/particles/*`` as particle
  properties): ``granframe/time`` s; ``granframe/kinetic_energy``, ``translational_energy``,
  ``rotational_energy`` J of the frame; ``granframe/n_rest``, ``n_roll``, ``n_slip``;
  ``granframe/ledger/<channel>`` J (the cumulative energy removed by each mechanism, from the
  observable sample at the frame's time, NaN if there is none); ``granframe/images_exact``;
  ``particles/phase`` (0 rest, 1 roll, 2 slip) and ``particles/spin`` rad/s.

The file's application string names granframe and the SI units.
"""

from __future__ import annotations

from pathlib import Path

import gsd.fl
import gsd.hoomd
import numpy as np

from .. import __version__
from .frame_quantities import energies, frame_quantities, moments_of_inertia

APPLICATION = f"granframe {__version__} (SI: m, s, kg)"


def unwrap_images(position, box, periodic, speed_bound, times) -> tuple[np.ndarray, np.ndarray]:
    """Periodic images (T, N, 3) int32 of wrapped positions (T, N, 2) m, counted from frame 0.

    Between consecutive frames each sphere is assumed to have moved by less than half a box, so
    the shortest displacement is the true one. That is certain when the fastest possible motion,
    ``speed_bound`` (T,) m/s at each frame, times the interval stays below L/2: in a dissipative
    system no sphere can ever move faster than sqrt(2 E_kin / m) of the frame before. Returns the
    images and, per frame, whether that holds for every interval up to it (1) or not (0).
    """
    t_count, n = position.shape[:2]
    images = np.zeros((t_count, n, 3), dtype=np.int32)
    exact = np.ones(t_count, dtype=np.int8)
    for axis in (0, 1):
        if not periodic[axis]:
            continue
        length = box[:, axis]
        step = np.diff(position[:, :, axis], axis=0)
        jumps = -np.rint(step / length[1:, None]).astype(np.int32)
        images[1:, :, axis] = np.cumsum(jumps, axis=0)
        reach = speed_bound[:-1] * np.diff(times)
        exact[1:] &= np.cumprod(reach < 0.5 * length[1:]).astype(np.int8)
    return images, exact


def _speed_bound(frames):
    """(T,) largest speed any sphere can reach after each frame, m/s (inf if the frame has no velocities)."""
    count = len(frames["time"])
    if "velocity" not in frames:
        return np.full(count, np.inf)
    kinetic = np.array([energies(frames, k)[0] for k in range(count)])
    if np.isnan(kinetic).any():  # no spins stored: bound by translation only would not be safe
        return np.full(count, np.inf)
    return np.sqrt(2.0 * kinetic / float(frames["mass"].min()))


def write_gsd(frames, obs, out, picks, progress=None) -> Path:
    """Write the frames ``picks`` (indices) to the GSD file ``out``.

    ``frames`` and ``obs`` are a run file's trajectory and observables as
    :func:`~granframe.io.h5md.read_frames` and :func:`~granframe.io.h5md.read_observables` return
    them; ``progress``, if given, is called with the number of frames written after each frame.
    """
    picks = list(picks)
    radius, mass = frames["radius"], frames["mass"]
    n = radius.shape[0]
    inertia = moments_of_inertia(frames)
    periodic = [b == "periodic" for b in frames["boundary"][:2]]
    sel = {key: frames[key][picks] for key in ("time", "step", "box", "position")}
    images, exact = unwrap_images(sel["position"][:, :, :2], sel["box"], periodic,
                                  _speed_bound(frames)[picks], sel["time"])
    out = Path(out)
    handle = gsd.fl.open(name=str(out), mode="w", application=APPLICATION, schema="hoomd", schema_version=[2, 0])
    with gsd.hoomd.HOOMDTrajectory(handle, precision="double") as traj:
        for j, k in enumerate(picks):
            frame = gsd.hoomd.Frame()
            lx, ly = (float(v) for v in frames["box"][k][:2])
            frame.configuration.step = int(frames["step"][k])
            frame.configuration.dimensions = 2
            frame.configuration.box = [lx, ly, 0.0, 0.0, 0.0, 0.0]
            p = frame.particles
            p.N = n
            p.types = ["sphere"]
            p.typeid = np.zeros(n, dtype=np.uint32)
            pos = np.zeros((n, 3))
            pos[:, 0] = frames["position"][k][:, 0] - lx / 2
            pos[:, 1] = frames["position"][k][:, 1] - ly / 2
            p.position = pos
            p.image = images[j]
            p.diameter = 2.0 * radius
            p.mass = mass
            p.moment_inertia = np.repeat(inertia[:, None], 3, axis=1)
            if "velocity" in frames:
                p.velocity = frames["velocity"][k]
            if "spin" in frames:
                angmom = np.zeros((n, 4))
                angmom[:, 1:] = 2.0 * inertia[:, None] * frames["spin"][k]
                p.angmom = angmom
                frame.log["particles/spin"] = frames["spin"][k]
            frame.log.update(_frame_log(frames, obs, k, periodic, exact[j]))
            traj.append(frame)
            if progress is not None:
                progress(j + 1)
    return out


def _frame_log(frames, obs, k, periodic, exact) -> dict:
    log = {"granframe/time": np.array([float(frames["time"][k])]),
           "granframe/box": np.asarray(frames["box"][k][:2], dtype=float),
           "granframe/periodic": np.array([*map(int, periodic), 0], dtype=np.int64),
           "granframe/images_exact": np.array([exact], dtype=np.int64)}
    for name, value in frame_quantities(frames, obs, k).items():
        log[f"granframe/{name}"] = np.array([value], dtype=np.int64 if isinstance(value, int) else float)
    if "phase" in frames:
        log["particles/phase"] = frames["phase"][k].astype(np.int32)
    return log
