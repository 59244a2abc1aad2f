"""Is an HDF5 file whole? Checks that answer in seconds, before HDF5 is asked to read the file.

* :func:`check_whole` reads the superblock: a file shorter than the end-of-file address HDF5
  stored there is truncated, and a file without the HDF5 signature is none.
* :func:`open_readable` opens a run file for reading. A file left open by its writer (a running
  or killed run) can only be read in single-writer multiple-reader (SWMR) mode, in which HDF5
  retries a damaged metadata block for ever; such a file is first read in a child process with
  a time limit, so a damaged file gives an error instead of a hang.
* :func:`content_digest` is the SHA-256 of named arrays and scalars (the checkpoint's checksum).
Datasets written by granframe carry HDF5's fletcher32 checksum, which HDF5 verifies on every read.
"""

from __future__ import annotations

import hashlib
import os
import struct
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

SIGNATURE = b"\x89HDF\r\n\x1a\n"
#: seconds a child process may take to read the metadata of a file left open by its writer
SWMR_PROBE_SECONDS = 20.0


class DamagedFileError(OSError):
    """A file is truncated, corrupted or not an HDF5 file; the message is one line naming it."""


def check_whole(path) -> None:
    """Raise :class:`DamagedFileError` if ``path`` is no HDF5 file or shorter than HDF5 says it is."""
    path = Path(path)
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            head = fh.read(48)
    except FileNotFoundError:
        raise FileNotFoundError(f"no such file: {str(path)!r}") from None
    if path.is_dir():
        raise IsADirectoryError(f"{str(path)!r} is a folder, not a granframe file")
    if head[:8] != SIGNATURE:
        raise DamagedFileError(f"{str(path)!r} is not an HDF5 file (or its first bytes are damaged)")
    version = head[8]
    if version >= 2:  # superblock 2/3: sizes of offsets and lengths, flags, then four addresses
        offset_size = head[9]
        if offset_size == 8:
            _base, _extension, end_of_file, _root = struct.unpack("<4Q", head[12:44])
            if size < end_of_file:
                raise DamagedFileError(f"{str(path)!r} is truncated: {size} of its {end_of_file} bytes are there")


def _left_open(exc: OSError) -> bool:
    return "already open for write" in str(exc) or "consistency flags" in str(exc)


_PROBE = """
import sys, h5py
def visit(name, obj):
    if isinstance(obj, h5py.Dataset):
        obj.shape, obj.dtype, dict(obj.attrs)
        if obj.chunks is not None and obj.shape and obj.shape[0] > 1:
            obj[obj.shape[0] - 2]  # the last row may be a sample in flight when the writer was killed
with h5py.File(sys.argv[1], "r", libver="latest", swmr=True) as f:
    dict(f.attrs)
    f.visititems(visit)
"""


def open_readable(path) -> h5py.File:
    """Open a granframe HDF5 file for reading, with one-line errors for missing or damaged files."""
    check_whole(path)
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        if not _left_open(exc):
            raise DamagedFileError(f"{str(path)!r} cannot be read: it is damaged ({_first_line(exc)})") from None
    try:  # left open by its writer: probe the SWMR read in a child that cannot hang this process
        probe = subprocess.run([sys.executable, "-c", _PROBE, str(path)], capture_output=True, text=True,
                               timeout=SWMR_PROBE_SECONDS)
    except subprocess.TimeoutExpired:
        raise DamagedFileError(f"{str(path)!r} cannot be read: its metadata is damaged (a reader found no "
                               f"consistent state within {SWMR_PROBE_SECONDS:g} s)") from None
    if probe.returncode != 0:
        lines = [line for line in probe.stderr.strip().splitlines() if line.strip()]
        raise DamagedFileError(f"{str(path)!r} cannot be read: it is damaged ({lines[-1] if lines else 'unknown'})")
    try:
        return h5py.File(path, "r", libver="latest", swmr=True)
    except OSError as exc:
        raise DamagedFileError(f"{str(path)!r} cannot be read: it is damaged ({_first_line(exc)})") from None


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def content_digest(items: dict) -> str:
    """SHA-256 (hex) of named values: arrays by dtype, shape and bytes; scalars and strings by repr."""
    h = hashlib.sha256()
    for name in sorted(items):
        value = items[name]
        h.update(name.encode() + b"\0")
        if isinstance(value, np.ndarray):
            arr = np.ascontiguousarray(value)
            h.update(f"{arr.dtype.str}{arr.shape}".encode())
            h.update(arr.tobytes())
        else:
            h.update(repr(value).encode())
        h.update(b"\1")
    return h.hexdigest()


def fsync_file(path) -> None:
    """Flush ``path`` to the disk (before it is renamed into place)."""
    with open(path, "rb") as fh:
        os.fsync(fh.fileno())
