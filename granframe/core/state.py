"""The state of the spheres: positions, velocities, spins, sizes and masses (SI units)."""

from __future__ import annotations

import numpy as np

from . import layout as L

STEEL_DENSITY = 7850.0  #: kg/m³, used when no mass is given
SOLID_SPHERE = 0.4  #: I = q m a² with q = 2/5
#: speeds (|v| and a|ω|) must stay below the speed of light, m/s: anything faster is a unit mistake
MAX_SPEED = 299_792_458.0


def _per_particle(name, value, n):
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name} must be a scalar or an array of shape ({n},), got shape {arr.shape}")
    return arr


def _vectors(name, value, n):
    if value is None:
        return np.zeros((n, 2))
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n, 2):
        raise ValueError(f"{name} must have shape ({n}, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        k = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        raise ValueError(f"{name}[{k}] = {arr[k].tolist()} is not finite")
    return arr


class State:
    """N equal or unequal spheres on a plane.

    Parameters
    ----------
    positions : (N, 2) array, m — centres in the plane.
    velocities : (N, 2) array, m/s — centre velocities (default 0).
    spins : (N, 2) array, rad/s — horizontal angular velocity ω (default 0).
    radius : float or (N,) array, m — sphere radius a (default 2.5 mm, the paper's d = 5 mm).
    mass : float or (N,) array, kg — default: steel spheres, 7850 kg/m³ × 4/3 π a³.
    spin_z : (N,) array, rad/s — vertical spin (kept at 0 by the paper's model; plug-ins may use it).
    inertia_factor : float or (N,) array — q in I = q m a² (default 2/5, solid sphere).
    """

    def __init__(self, positions, velocities=None, spins=None, radius=0.0025, mass=None, spin_z=None,
                 inertia_factor=SOLID_SPHERE):
        pos = np.asarray(positions, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != 2 or pos.shape[0] < 1:
            raise ValueError(f"positions must have shape (N, 2) with N ≥ 1, got {pos.shape}")
        n = pos.shape[0]
        pos = _vectors("positions", pos, n)
        a = _per_particle("radius", radius, n)
        if np.any(~(a > 0)) or not np.all(np.isfinite(a)):
            raise ValueError("radius must be > 0 and finite (m)")
        # a * a * a, not a**3: numpy's power takes a different SIMD loop on other CPUs (AVX-512), and the
        # masses, hence the trajectories, must be the same bits on every machine
        m = _per_particle("mass", STEEL_DENSITY * 4.0 / 3.0 * np.pi * (a * a * a) if mass is None else mass, n)
        if np.any(~(m > 0)) or not np.all(np.isfinite(m)):
            raise ValueError("mass must be > 0 and finite (kg)")
        q = _per_particle("inertia_factor", inertia_factor, n)
        if np.any(~((q > 0) & (q <= 1))):
            raise ValueError("inertia_factor must satisfy 0 < q ≤ 1 (I = q m a²)")
        self.table = np.zeros((n, L.NCOL))
        self.table[:, L.X : L.Y + 1] = pos
        self.table[:, L.VX : L.VY + 1] = _vectors("velocities", velocities, n)
        self.table[:, L.WX : L.WY + 1] = _vectors("spins", spins, n)
        if spin_z is not None:
            wz = _per_particle("spin_z", spin_z, n)
            if not np.all(np.isfinite(wz)):
                k = int(np.flatnonzero(~np.isfinite(wz))[0])
                raise ValueError(f"spin_z[{k}] = {wz[k]!r} is not finite (rad/s)")
            self.table[:, L.WZ] = wz
        for name, speed in (("velocities", np.hypot(*self.table[:, L.VX:L.VY + 1].T)),
                            ("spins", a * np.hypot(*self.table[:, L.WX:L.WY + 1].T)),
                            ("spin_z", a * np.abs(self.table[:, L.WZ]))):
            if np.any(speed >= MAX_SPEED):
                k = int(np.flatnonzero(speed >= MAX_SPEED)[0])
                raise ValueError(f"{name}[{k}]: a speed of {speed[k]:.3g} m/s is out of range: allowed below "
                                 f"{MAX_SPEED:.6g} m/s (|v|, and a|ω| for spins; check the units: m/s, rad/s)")
        self.table[:, L.RADIUS] = a
        self.table[:, L.MASS] = m
        self.table[:, L.INERTIA] = q * m * a * a
        self.phase = np.zeros(n, dtype=np.int8)

    @classmethod
    def from_table(cls, table: np.ndarray, phase: np.ndarray | None = None) -> "State":
        """Wrap an existing particle table (see :mod:`granframe.core.layout`) without copying."""
        self = cls.__new__(cls)
        self.table = table
        self.phase = np.zeros(table.shape[0], dtype=np.int8) if phase is None else phase
        return self

    def copy(self) -> "State":
        return State.from_table(self.table.copy(), self.phase.copy())

    def __len__(self):
        return self.table.shape[0]

    @property
    def n(self) -> int:
        """Number of spheres."""
        return self.table.shape[0]

    positions = property(lambda s: s.table[:, L.X : L.Y + 1], doc="(N, 2) centre positions, m")
    velocities = property(lambda s: s.table[:, L.VX : L.VY + 1], doc="(N, 2) velocities, m/s")
    spins = property(lambda s: s.table[:, L.WX : L.WY + 1], doc="(N, 2) horizontal angular velocities, rad/s")
    spin_z = property(lambda s: s.table[:, L.WZ], doc="(N,) vertical angular velocity, rad/s")
    radius = property(lambda s: s.table[:, L.RADIUS], doc="(N,) radii, m")
    mass = property(lambda s: s.table[:, L.MASS], doc="(N,) masses, kg")
    inertia = property(lambda s: s.table[:, L.INERTIA], doc="(N,) moments of inertia, kg m²")

    def slip_velocities(self) -> np.ndarray:
        """(N, 2) slip velocity of the contact point, u = v − a ω × ẑ, m/s."""
        a = self.radius
        return np.column_stack((self.table[:, L.VX] - a * self.table[:, L.WY],
                                self.table[:, L.VY] + a * self.table[:, L.WX]))

    def translational_energy(self) -> np.ndarray:
        """(N,) ½ m |v|², J."""
        return 0.5 * self.mass * np.einsum("ij,ij->i", self.velocities, self.velocities)

    def rotational_energy(self) -> np.ndarray:
        """(N,) ½ I (|ω|² + ω_z²), J."""
        w2 = np.einsum("ij,ij->i", self.spins, self.spins) + self.spin_z**2
        return 0.5 * self.inertia * w2

    def kinetic_energy(self) -> float:
        """Total kinetic energy, J."""
        return float(self.translational_energy().sum() + self.rotational_energy().sum())

    def momentum(self) -> np.ndarray:
        """Total in-plane momentum, kg m/s."""
        return (self.mass[:, None] * self.velocities).sum(axis=0)

    def set_rolling(self) -> None:
        """Set every spin to the rolling value a ω = ẑ × v."""
        a = self.radius
        self.table[:, L.WX] = -self.table[:, L.VY] / a
        self.table[:, L.WY] = self.table[:, L.VX] / a
