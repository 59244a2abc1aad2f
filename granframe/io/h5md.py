"""H5MD 1.1 output (HDF5 through h5py), readable by MDAnalysis' H5MD reader.

Layout of a granframe run file (SI units throughout; see docs/user-guide/output-format.md)::

    h5md/                     version [1, 1]; author/, creator/ (name, version); modules/units (system "SI")
    particles/trajectory/     box/ (dimension 3, boundary, edges/{step,time,value})
                              position, velocity, spin/{step,time,value} (T, N, 3), z padded with 0
                              phase/{step,time,value} (T, N) int8: 0 rest, 1 roll, 2 slip
                              radius (N,), mass (N,)              time-independent
    observables/              energy, phase, events: {step,time,value (T, k)}, column names in value.attrs["names"]
    parameters/               config (the resolved run configuration as TOML text); one subgroup per
                              config table with its keys as attributes

The trajectory's ``step`` is the frame's sampling index and ``time`` its exact time (s).
Units: each dataset has ``si_unit``; datasets whose unit MDAnalysis understands (``s``,
``m s-1``) also carry the H5MD ``unit`` attribute. Lengths do not: MDAnalysis rejects ``"m"``, so
open granframe files with ``convert_units=False``. The file is written in HDF5's single-writer
multiple-reader (SWMR) mode. A chunk that is rewritten as samples are appended (rows smaller than
a page) fits in one 4 KiB page at a page-aligned address, so the kernel writes it whole or not at
all, however a kill interrupts the process; larger rows get one chunk each, written once. Each
sample's values are flushed before its clock (``step``, ``time``), and a sample counts as written
once both clock rows are (unwritten rows read as the fill values −1 and NaN). A killed run thus
leaves a consistent file holding every finished frame, whatever moment the kill came (open such a
file with :func:`open_run`, which falls back to a SWMR read; the one sample in flight, if any, is
not read). Every dataset carries HDF5's fletcher32 checksum and the stored config its SHA-256
(``parameters/config`` attribute ``sha256``); a truncated or damaged file is a one-line
:class:`~granframe.io.integrity.DamagedFileError` within seconds.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..core import layout as L
from .integrity import DamagedFileError, open_readable

TRAJECTORY = "particles/trajectory"
ENERGY_NAMES = ("kinetic", "translational", "rotational", *L.LEDGER_NAMES, "balance")
#: observable elements: (group, column names, dtype, unit)
OBSERVABLES = (("energy", ENERGY_NAMES, np.float64, "J"), ("phase", L.PHASE_NAMES, np.int64, ""),
               ("events", L.EVENT_NAMES, np.int64, ""))
DESCRIPTIONS = {
    "energy": "kinetic = translational (sum 1/2 m v^2) + rotational (sum 1/2 I w^2); the ledger channels are the "
              "cumulative energy removed by each mechanism; balance = initial - kinetic - removed (round-off)",
    "phase": "number of spheres at rest, rolling and slipping",
    "events": "cumulative number of events of each kind",
}
FIELD_UNITS = {"position": "m", "velocity": "m s-1", "spin": "rad s-1", "phase": ""}
_MDA_UNITS = {"s", "m s-1"}  # unit strings that MDAnalysis' H5MD reader accepts
#: run status: running (or killed), stopped (at a time or output limit, resumable), finished, failed
_STATUS = {"running", "stopped", "finished", "failed"}


def _append_row(dset, k: int, value) -> None:
    """Extend ``dset`` to k + 1 rows and write row k (low-level h5py calls: a few µs each)."""
    row = np.ascontiguousarray(value, dtype=dset.dtype)
    shape = dset.shape
    dset.id.set_extent((k + 1, *shape[1:]))
    fspace = dset.id.get_space()
    fspace.select_hyperslab((k, *(0,) * (len(shape) - 1)), (1, *shape[1:]))
    dset.id.write(h5py.h5s.create_simple((1, *shape[1:])), fspace, row.reshape((1, *shape[1:])))


def _set_unit(dset, unit: str) -> None:
    dset.attrs["si_unit"] = unit
    if unit in _MDA_UNITS:
        dset.attrs["unit"] = unit


#: bytes of a page: a chunk rewritten while samples are appended fits in one, at a page-aligned address
PAGE = 4096
#: the fletcher32 checksum HDF5 appends to every chunk (bytes)
CHECKSUM_BYTES = 4


def _chunks(shape, dtype) -> tuple:
    """Chunk shape of an extendable dataset with rows of ``shape``: as many rows as fit a page with
    their checksum, or one row (split along the particles beyond 16384) when a row does not fit."""
    row = int(np.prod(shape, dtype=np.int64)) * np.dtype(dtype).itemsize
    if row + CHECKSUM_BYTES <= PAGE:
        return ((PAGE - CHECKSUM_BYTES) // max(row, 1), *shape)
    return (1, *[min(s, 16384) for s in shape])


def _new_file(path) -> h5py.File:
    """A new run file whose chunks of half a page or more start at page boundaries."""
    return h5py.File(path, "w", libver="latest", alignment_threshold=PAGE // 2, alignment_interval=PAGE)


def _extendable(group, name, shape, dtype, unit=None, fillvalue=None):
    chunks = _chunks(shape, dtype)
    dset = group.create_dataset(name, (0, *shape), maxshape=(None, *shape), dtype=dtype, chunks=chunks,
                                fletcher32=True, fillvalue=fillvalue)
    if unit is not None:
        _set_unit(dset, unit)
    return dset


def _clock(group):
    step = _extendable(group, "step", (), np.int64, fillvalue=-1)  # -1: a sample whose clock is not written
    time = _extendable(group, "time", (), np.float64, "s", fillvalue=np.nan)
    return step, time


def _element(group, name, shape, dtype, unit, clock):
    elem = group.create_group(name)
    elem["step"], elem["time"] = clock
    return _extendable(elem, "value", shape, dtype, unit)


def frame_bytes(n: int, what) -> int:
    """Bytes one trajectory frame of ``n`` spheres with fields ``what`` adds to a run file (data only)."""
    per_sphere = sum(1 if name == "phase" else 3 * 8 for name in what)
    return n * per_sphere + 3 * 8 + 2 * 8  # fields, box edges, step and time


def sample_bytes() -> int:
    """Bytes one observable sample adds to a run file (data only)."""
    return sum(len(names) * 8 for _, names, _, _ in OBSERVABLES) + 2 * 8


def _write_parameters(group, config_text: str, parameters: dict) -> None:
    group.attrs["units"] = "SI: m, s, kg, rad, J"
    config = group.create_dataset("config", data=config_text, dtype=h5py.string_dtype())
    config.attrs["sha256"] = hashlib.sha256(config_text.encode()).hexdigest()

    def attrs_of(g, table):
        for key, value in table.items():
            if isinstance(value, dict):
                attrs_of(g.create_group(key), value)
            else:
                if isinstance(value, list) and value and isinstance(value[0], str):
                    value = np.array(value, dtype=h5py.string_dtype())
                g.attrs[key] = value

    attrs_of(group, parameters)


def write_h5md_header(f) -> h5py.Group:
    """The ``h5md`` group of a new file: version 1.1, author (``$USER``), creator granframe and its version."""
    h5 = f.create_group("h5md")
    h5.attrs["version"] = np.array([1, 1])
    h5.create_group("author").attrs["name"] = os.environ.get("USER", "granframe user")
    creator = h5.create_group("creator")
    creator.attrs["name"] = "granframe"
    creator.attrs["version"] = __version__
    return h5


class H5MDWriter:
    """Writes a run's trajectory and observables; every sample is flushed to disk at once.

    ``what`` — trajectory fields among position, velocity, spin, phase. Use :meth:`create` for a
    new file and :meth:`reopen` to append to an existing one (after :func:`truncate`).
    """

    def __init__(self, path, file, what):
        self.path = Path(path)
        self.file = file
        self.what = tuple(what)
        traj = file[TRAJECTORY]
        self._frame = [traj[f"{name}/value"] for name in self.what] + [traj["box/edges/value"]]
        self._frame_clock = (traj["box/edges/step"], traj["box/edges/time"])
        obs = file["observables"]
        self._obs = [obs[f"{group}/value"] for group, *_ in OBSERVABLES]
        self._obs_clock = (obs["energy/step"], obs["energy/time"])
        self.frames = self._frame_clock[1].shape[0]  #: frames written
        self.samples = self._obs_clock[1].shape[0]  #: observable samples written
        file.swmr_mode = True

    @classmethod
    def create(cls, path, sim, what, config_text: str, parameters: dict, attributes: dict | None = None):
        """A new file for ``sim`` with frame datasets for the fields ``what``.

        ``config_text`` — the resolved run configuration (TOML) stored as ``parameters/config``;
        ``parameters`` — the same as nested tables, stored as attributes of ``parameters/<table>``;
        ``attributes`` — more file attributes (e.g. the config digest). A file that cannot be
        completed is removed, so no half-made file blocks a rerun.
        """
        path = Path(path)
        f = _new_file(path)
        try:
            cls._lay_out(f, sim, what, config_text, parameters, attributes or {})
        except BaseException:
            f.close()
            path.unlink(missing_ok=True)
            raise
        return cls(path, f, what)

    @staticmethod
    def _lay_out(f, sim, what, config_text, parameters, attributes) -> None:
        h5 = write_h5md_header(f)
        units = h5.create_group("modules/units")
        units.attrs["version"] = np.array([1, 0])
        units.attrs["system"] = "SI"
        f.attrs["status"] = "running"
        for key, value in attributes.items():
            f.attrs[key] = value
        f.attrs["units"] = ("SI: length m, time s, velocity m s-1, spin rad s-1, mass kg, energy J. Lengths carry "
                            "si_unit only (MDAnalysis rejects 'm'): open with convert_units=False")
        n = sim.n
        state = sim.state
        traj = f.create_group(TRAJECTORY)
        box = traj.create_group("box")
        box.attrs["dimension"] = 3
        periodic = "periodic" if sim.boundary.periodic else "none"
        box.attrs["boundary"] = np.array([periodic, periodic, "none"], dtype=h5py.string_dtype())
        edges = box.create_group("edges")
        clock = _clock(edges)
        _set_unit(_extendable(edges, "value", (3,), np.float64), "m")
        for name in what:
            shape = (n,) if name == "phase" else (n, 3)
            _element(traj, name, shape, np.int8 if name == "phase" else np.float64, FIELD_UNITS[name], clock)
        _set_unit(traj.create_dataset("radius", data=state.radius, fletcher32=True), "m")
        _set_unit(traj.create_dataset("mass", data=state.mass, fletcher32=True), "kg")
        obs = f.create_group("observables")
        oclock = None
        for group, names, dtype, unit in OBSERVABLES:
            elem = obs.create_group(group)
            if oclock is None:
                oclock = _clock(elem)
            else:
                elem["step"], elem["time"] = oclock
            dset = _extendable(elem, "value", (len(names),), dtype, unit)
            dset.attrs["names"] = np.array(names, dtype=h5py.string_dtype())
            dset.attrs["description"] = DESCRIPTIONS[group]
        _write_parameters(f.create_group("parameters"), config_text, parameters)

    @classmethod
    def reopen(cls, path, config: tuple[str, dict] | None = None, attributes: dict | None = None):
        """Append to an existing, consistent run file.

        ``config`` — (text, tables) replaces the stored configuration (a run continued with a
        change); ``attributes`` — file attributes to set.
        """
        f = h5py.File(path, "a", libver="latest")
        f.attrs["status"] = "running"
        for key, value in (attributes or {}).items():
            f.attrs[key] = value
        if config is not None:
            del f["parameters"]
            _write_parameters(f.create_group("parameters"), *config)
        what = [name for name in FIELD_UNITS if name in f[TRAJECTORY]]
        return cls(path, f, what)

    # ------------------------------------------------------------------ samples
    def _append(self, datasets, clock, k, t, values):
        """Append sample k at time t (s): the values, flushed, then the clock, flushed."""
        for dset, value in zip(datasets, values):
            _append_row(dset, k, value)
        self.file.flush()  # the values are on disk before the clock says the sample exists
        for dset, value in zip(clock, (k, t)):
            _append_row(dset, k, value)
        self.file.flush()

    def write_frame(self, sim) -> None:
        """Append the exact state at ``sim.time`` as the next frame and flush."""
        state = sim.state
        n = state.n
        values = []
        for name in self.what:
            if name == "phase":
                values.append(state.phase)
                continue
            out = np.zeros((n, 3))
            if name == "position":
                out[:, :2] = state.positions
            elif name == "velocity":
                out[:, :2] = state.velocities
            else:
                out[:, :2] = state.spins
                out[:, 2] = state.spin_z
            values.append(out)
        lx, ly = sim.boundary.size
        values.append(np.array([lx, ly, 2.0 * float(state.radius.max())]))
        self._append(self._frame, self._frame_clock, self.frames, sim.time, values)
        self.frames += 1

    def write_observables(self, sim) -> None:
        """Append energies, phase counts and event counts at ``sim.time`` and flush."""
        state = sim.state
        ledger = sim.ledger
        trans = float(state.translational_energy().sum())
        rot = float(state.rotational_energy().sum())
        phases = np.bincount(state.phase.astype(np.int64), minlength=len(L.PHASE_NAMES))
        counts = sim.event_counts
        energy = [ledger["kinetic"], trans, rot, *(ledger[name] for name in L.LEDGER_NAMES), ledger["balance"]]
        events = [counts[name] for name in L.EVENT_NAMES]
        self._append(self._obs, self._obs_clock, self.samples, sim.time, [energy, phases, events])
        self.samples += 1

    def close(self, status: str = "finished", **attributes) -> None:
        """Close the file and record the run's ``status`` and final ``attributes`` (stop reason, ...)."""
        if status not in _STATUS:
            raise ValueError(f"status = {status!r} is not allowed: choose one of {sorted(_STATUS)}")
        self.file.close()
        with h5py.File(self.path, "a", libver="latest") as f:
            f.attrs["status"] = status
            for key, value in attributes.items():
                f.attrs[key] = value


# ----------------------------------------------------------------------------- reading


def open_run(path) -> h5py.File:
    """Open a run file for reading; a file left by a killed run is opened as a SWMR reader.

    A missing, truncated or damaged file is a one-line error at once (never a reader that retries).
    """
    try:
        f = open_readable(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"no such run file: {str(path)!r}") from None
    if TRAJECTORY not in f or "observables" not in f or "parameters/config" not in f:
        f.close()
        raise DamagedFileError(f"{str(path)!r} is not a granframe run file (it lacks {TRAJECTORY}, observables "
                               f"or parameters/config)")
    return f


@contextlib.contextmanager
def reading(path):
    """``with reading(path) as f``: :func:`open_run`, and a read that fails (a damaged chunk, found by
    its fletcher32 checksum) is a one-line :class:`~granframe.io.integrity.DamagedFileError` naming the file."""
    with open_run(path) as f:
        try:
            yield f
        except DamagedFileError:
            raise
        except OSError as exc:
            text = str(exc).strip().splitlines()
            raise DamagedFileError(f"{str(path)!r} is damaged: {text[0] if text else type(exc).__name__}") from None


def _complete(f, group: str) -> int:
    """Number of complete samples in a group.

    The shortest extendable dataset bounds it. In a file whose writer never closed it (status
    ``running``: a running or killed run) the last of those samples counts only if its clock reads
    back as written (``step`` equal to its index, ``time`` not the fill value NaN): a run killed
    while writing its clock leaves that one sample unfinished. Damage is left to the read, which
    reports it.
    """
    lengths = []
    clocks = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
            lengths.append(obj.shape[0])
            if name.rsplit("/", 1)[-1] in ("step", "time"):
                clocks.append(obj)

    f[group].visititems(visit)
    k = min(lengths) if lengths else 0
    if k > 0 and f.attrs.get("status") == "running":
        last = [c[k - 1] for c in clocks]
        written = all(int(v) == k - 1 if c.name.endswith("/step") else not np.isnan(v) for c, v in zip(clocks, last))
        if not written:
            k -= 1
    return k


def read_frames(path) -> dict:
    """Trajectory arrays: ``time`` (T,), ``step``, each stored field (T, N, 3) or (T, N), ``radius``, ``mass``,
    ``box``."""
    with reading(path) as f:
        traj = f[TRAJECTORY]
        k = _complete(f, TRAJECTORY)
        out = {"time": traj["box/edges/time"][:k], "step": traj["box/edges/step"][:k],
               "box": traj["box/edges/value"][:k], "radius": traj["radius"][:], "mass": traj["mass"][:],
               "boundary": [b.decode() if isinstance(b, bytes) else b for b in traj["box"].attrs["boundary"]]}
        for name in FIELD_UNITS:
            if name in traj:
                out[name] = traj[f"{name}/value"][:k]
        return out


def read_observables(path) -> dict:
    """Observable time series: ``time`` and ``"<group>/<name>"`` arrays (e.g. ``"energy/kinetic"``)."""
    with reading(path) as f:
        obs = f["observables"]
        k = _complete(f, "observables")
        out = {"time": obs["energy/time"][:k]}
        for group in obs:
            value = obs[f"{group}/value"]
            for i, name in enumerate(value.attrs["names"]):
                out[f"{group}/{name.decode() if isinstance(name, bytes) else name}"] = value[:k, i]
        return out


def read_config_text(path) -> str:
    """The resolved TOML configuration stored in a run file (its SHA-256 verified)."""
    with reading(path) as f:
        dset = f["parameters/config"]
        text = dset[()]
        text = text.decode() if isinstance(text, bytes) else text
        stored = dset.attrs.get("sha256")
    if stored is not None and hashlib.sha256(text.encode()).hexdigest() != stored:
        raise DamagedFileError(f"{str(path)!r} is damaged: its stored config does not match its checksum")
    return text


def run_attributes(path) -> dict:
    """The file attributes of a run file (status, stop_reason, config_digest, …) as plain values."""
    with reading(path) as f:
        return {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}


def complete_samples(path) -> tuple[int, int]:
    """(frames, observable samples) a run file holds completely."""
    with reading(path) as f:
        return _complete(f, TRAJECTORY), _complete(f, "observables")


def run_status(path) -> str | None:
    """``"finished"``, ``"running"`` (or killed), ``"failed"``; None if there is no file.

    A damaged file raises :class:`~granframe.io.integrity.DamagedFileError`.
    """
    if not Path(path).exists():
        return None
    return run_attributes(path).get("status")


def load_state(path, frame: int = -1):
    """A :class:`~granframe.State` from frame ``frame`` of a granframe run file, or from an ``.npz``
    with ``positions``, ``velocities``, ``spins`` (optional), ``radius`` and ``mass`` (SI)."""
    from ..core.state import State

    path = str(path)
    if path.endswith(".npz"):
        with np.load(path) as z:
            missing = [k for k in ("positions", "radius") if k not in z]
            if missing:
                raise ValueError(f"{path!r} lacks the array(s) {', '.join(missing)}")
            get = {k: z[k] for k in z.files}
        return State(get["positions"], get.get("velocities"), get.get("spins"), radius=get["radius"],
                     mass=get.get("mass"))
    frames = read_frames(path)
    if "position" not in frames:
        raise ValueError(f"{path!r} holds no positions")
    count = frames["position"].shape[0]
    if not -count <= frame < count:
        raise ValueError(f"particles.initial.frame = {frame} is out of range: {path!r} has {count} frames")
    pick = lambda name: frames[name][frame][:, :2] if name in frames else None  # noqa: E731
    state = State(pick("position"), pick("velocity"), pick("spin"), radius=frames["radius"], mass=frames["mass"],
                  spin_z=frames["spin"][frame][:, 2] if "spin" in frames else None)
    return state


def truncate(path, frames: int, samples: int) -> None:
    """Rewrite ``path`` keeping the first ``frames`` frames and ``samples`` observable samples.

    Used on resume: the copy is made through a (SWMR) reader, so a file left by a killed run is
    repaired too, and replaces the original atomically.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with reading(path) as src, _new_file(tmp) as dst:
        for key, value in src.attrs.items():
            dst.attrs[key] = value
        for key in src:
            src.copy(src[key], dst, name=key)
        for group, k in ((TRAJECTORY, frames), ("observables", samples)):
            have = _complete(dst, group)
            if have < k:
                raise ValueError(f"{str(path)!r} has {have} complete samples in {group}, the checkpoint needs {k}")

            def cut(name, obj, k=k):
                if isinstance(obj, h5py.Dataset) and obj.maxshape and obj.maxshape[0] is None:
                    obj.resize(k, axis=0)

            dst[group].visititems(cut)
    os.replace(tmp, path)
