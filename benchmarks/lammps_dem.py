"""Soft-sphere DEM of spheres on a substrate with LAMMPS (GRANULAR package): the independent model
that granframe's hard-sphere, in-plane dynamics is cross-validated against (SI units throughout).

Spheres (atom style ``sphere``, steel density) lie on a floor ``z = 0`` under gravity g. Every
contact — sphere–sphere, sphere–floor and sphere–side-wall — is Hertzian (``hertz/material`` with
Young's modulus E and Poisson ratio ν) with the damping that gives a coefficient of restitution
(``damping coeff_restitution``), Mindlin tangential elasticity with a Coulomb limit μ (static =
kinetic), and optionally an SDS rolling resistance at the floor whose limiting torque is
μ_roll F_n a. There is no twisting resistance anywhere, so a spin about the vertical axis, once
given by a collision, is kept: the projected hard-sphere model drops it.

A rolling sphere with a resisting torque μ_roll m g a decelerates at μ_roll g /(1 + I/(m a²)) =
(5/7) μ_roll g: granframe's ``rolling_law = "force"`` with μ_r = μ_roll.

Used by tests/test_lammps_crossval.py and benchmarks/lammps_cooling.py. ``load_lammps()`` returns
None where the PyPI ``lammps`` package (extra ``lammps`` of granframe) is not installed.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

G = 9.80665  #: gravity, m/s²
STEEL_DENSITY = 7850.0  #: kg/m³ (granframe's default)
STEEL_E = 2.0e11  #: Young's modulus of steel, Pa
STEEL_NU = 0.3  #: Poisson ratio of steel


def load_lammps():
    """The ``lammps`` module, with the MPICH runtime of the ``mpich`` wheel loaded first; None if absent.

    The PyPI wheel links ``libmpi.so.12`` but does not put the ``mpich`` wheel's library directory
    on the loader path; loading it globally beforehand resolves the link.
    """
    try:
        from importlib import metadata

        libs = [f for f in metadata.files("mpich") or () if str(f).endswith("libmpi.so.12")]
        if libs:
            ctypes.CDLL(str(libs[0].locate()), mode=ctypes.RTLD_GLOBAL)
        import lammps

        lammps.lammps(cmdargs=["-nocite", "-log", "none", "-screen", "none"]).close()
    except (ImportError, OSError, metadata.PackageNotFoundError):
        return None
    return lammps


def hertz_contact_time(m_eff, r_eff, speed, e_mod=STEEL_E, nu=STEEL_NU):
    """Duration (s) of an elastic Hertz impact at normal speed ``speed`` (m/s), same material on both sides."""
    e_star = e_mod / (2.0 * (1.0 - nu * nu))
    return 2.868 * (m_eff**2 / (r_eff * e_star**2 * speed)) ** 0.2


class DEM:
    """N spheres on a floor, optionally inside side walls ``[0, Lx] × [0, Ly]``.

    Parameters: ``positions`` (N, 2) m, ``radius`` (N,) m; ``e_mod`` Pa, ``nu``; ``e_pair``,
    ``mu_pair`` (sphere–sphere restitution and friction), ``e_floor``, ``mu_floor``, ``mu_roll``
    (floor), ``e_wall``, ``mu_wall`` (side walls; ``walls`` = (Lx, Ly) or None for none); ``dt`` s.
    The spheres start resting at their equilibrium depth in the floor (settled for ``settle`` s).
    Without walls the floor extends ``margin`` (m) beyond the start positions.
    """

    def __init__(self, positions, radius, *, e_mod=STEEL_E, nu=STEEL_NU, e_pair=0.9, mu_pair=0.0, e_floor=0.5,
                 mu_floor=0.232, mu_roll=0.0, k_roll=None, e_wall=0.9, mu_wall=0.0, walls=None, dt=2e-7,
                 settle=2e-3, margin=0.3, tangential="mindlin"):
        lammps = load_lammps()
        if lammps is None:
            raise RuntimeError("the lammps package is not installed (pip install granframe[lammps])")
        pos = np.asarray(positions, dtype=float)
        self.n = len(pos)
        self.radius = np.broadcast_to(np.asarray(radius, dtype=float), (self.n,)).copy()
        self.mass = STEEL_DENSITY * 4.0 / 3.0 * math.pi * self.radius**3
        self.inertia = 0.4 * self.mass * self.radius**2
        self.dt = dt
        self.lmp = lammps.lammps(cmdargs=["-nocite", "-log", "none", "-screen", "none"])
        if walls is not None:
            lx, ly = walls
        else:
            lo, hi = pos.min(axis=0) - margin, pos.max(axis=0) + margin
            pos = pos - lo
            self.offset = lo
            lx, ly = hi - lo
        self.offset = np.zeros(2) if walls is not None else self.offset
        amax = float(self.radius.max())
        tang = {"mindlin": "mindlin NULL 1.0", "coulomb": "linear_nohistory 1000.0"}[tangential]
        coeff = f"hertz/material {e_mod} {{e}} {nu} damping coeff_restitution tangential {tang} {{mu}}"
        k_roll = 1e3 if k_roll is None else k_roll
        rolling = f" rolling sds {k_roll} 0.0 {mu_roll}" if mu_roll > 0 else ""
        cmds = [
            "units si", "atom_style sphere", "dimension 3", "boundary f f f", "newton off", "comm_modify vel yes",
            f"region box block {-amax} {float(lx) + amax} {-amax} {float(ly) + amax} {-amax} {max(0.05, 20 * amax)}",
            "create_box 1 box",
        ]
        for k, (x, y) in enumerate(pos):
            cmds.append(f"create_atoms 1 single {float(x)!r} {float(y)!r} {float(self.radius[k])!r}")
        for k in range(self.n):
            cmds.append(f"set atom {k + 1} diameter {float(2 * self.radius[k])!r} density {STEEL_DENSITY}")
        cmds += [
            "pair_style granular",
            "pair_coeff * * " + coeff.format(e=e_pair, mu=mu_pair) + " rolling none twisting none",
            "fix floor all wall/gran granular " + coeff.format(e=e_floor, mu=mu_floor) + rolling + " zplane 0.0 NULL",
        ]
        if walls is not None:
            side = "wall/gran granular " + coeff.format(e=e_wall, mu=mu_wall)
            cmds += [f"fix xwalls all {side} xplane 0.0 {lx}", f"fix ywalls all {side} yplane 0.0 {ly}"]
        cmds += [
            f"fix grav all gravity {G} vector 0 0 -1",
            "fix integrate all nve/sphere",
            f"neighbor {0.3 * amax} bin",
            "neigh_modify delay 0 every 1 check yes",
            f"timestep {dt}",
        ]
        for c in cmds:
            self.lmp.command(c)
        self.time = 0.0
        if settle > 0:  # sink into the floor to the static Hertz depth; floor damping removes the bounce
            self.run(settle)
            self.time = 0.0

    # -- state
    def _atoms(self):
        """Per-atom arrays in creation order (LAMMPS may reorder atoms in memory)."""
        ids = self.lmp.numpy.extract_atom("id")[: self.n]
        order = np.argsort(ids)
        x = self.lmp.numpy.extract_atom("x")[: self.n][order]
        v = self.lmp.numpy.extract_atom("v")[: self.n][order]
        w = self.lmp.numpy.extract_atom("omega")[: self.n][order]
        return x.copy(), v.copy(), w.copy()

    def set_motion(self, velocities, spins, spin_z=None):
        """Give every sphere an in-plane velocity (m/s) and horizontal spin (rad/s); vertical parts 0."""
        vel = np.asarray(velocities, dtype=float)
        w = np.asarray(spins, dtype=float)
        wz = np.zeros(self.n) if spin_z is None else np.asarray(spin_z, dtype=float)
        for k in range(self.n):
            self.lmp.command(f"set atom {k + 1} vx {float(vel[k, 0])!r} vy {float(vel[k, 1])!r} vz 0.0 "
                             f"omega {float(w[k, 0])!r} {float(w[k, 1])!r} {float(wz[k])!r}")

    def state(self):
        """(positions (N, 3) m, velocities (N, 3) m/s, spins (N, 3) rad/s) at :attr:`time`."""
        x, v, w = self._atoms()
        x[:, :2] += self.offset
        return x, v, w

    def run(self, duration):
        steps = int(round(duration / self.dt))
        if steps > 0:
            self.lmp.command(f"run {steps} pre no post no")
            self.time += steps * self.dt

    def energies(self):
        """Kinetic energies (J): in-plane translation + horizontal spin (the model's energy), vertical
        translation, and vertical spin (the part the projected model drops)."""
        _, v, w = self._atoms()
        plane = 0.5 * self.mass @ (v[:, 0] ** 2 + v[:, 1] ** 2) + 0.5 * self.inertia @ (w[:, 0] ** 2 + w[:, 1] ** 2)
        return {"in_plane": float(plane), "vertical": float(0.5 * self.mass @ v[:, 2] ** 2),
                "spin_z": float(0.5 * self.inertia @ w[:, 2] ** 2)}

    def slip_speeds(self):
        """(N,) slip speed of each sphere's floor contact point, |v − a ω × ẑ| in the plane, m/s."""
        _, v, w = self._atoms()
        a = self.radius
        return np.hypot(v[:, 0] - a * w[:, 1], v[:, 1] + a * w[:, 0])

    def close(self):
        self.lmp.close()


def two_sphere_impact(b, mu, e, *, speed=0.5, dt=2e-7, duration=0.08, radius=0.0025, mu_k=0.232, e_mod=STEEL_E):
    """A sphere rolling at ``speed`` along x hits a resting one whose centre is offset by ``b`` (m), in the
    DEM and in granframe (restitution ``e``, sphere friction ``mu``: smooth ``ConstantRestitution`` for
    μ = 0, else Walton's Coulomb-capped rule with the same μ), both on a floor with kinetic friction
    ``mu_k`` and no rolling resistance. Returns the DEM's final (v, ω) (N, 3), its energies and slip
    speeds, granframe's final state, its start and final energy and event counts, ``duration`` s later.
    """
    import granframe as gf

    a = radius
    x2 = math.sqrt((2 * a) ** 2 - b**2) + 1e-3  # 1 mm before contact
    d = DEM([(0.0, 0.0), (x2, b)], a, e_mod=e_mod, dt=dt, e_pair=0.9, mu_pair=mu, mu_floor=mu_k)
    d.set_motion([(speed, 0.0), (0.0, 0.0)], [(0.0, speed / a), (0.0, 0.0)])
    d.run(duration)
    _, v, w = d.state()
    out = {"v": v, "w": w, "energies": d.energies(), "slip": d.slip_speeds()}
    d.close()
    start = gf.State([(0.5, 0.5), (0.5 + x2, 0.5 + b)], [(speed, 0.0), (0.0, 0.0)],
                     [(0.0, speed / a), (0.0, 0.0)], radius=a)
    rule = (gf.ConstantRestitution(e, -1.0) if mu == 0 else
            gf.VelocityDependentRestitution(e0=e, v0=1e-9, beta0=1.0, mu=mu))  # α = e at every impact speed
    sim = gf.Simulation(start, rule, gf.RollingKineticFriction(mu_r=0.0, mu_k=mu_k), gf.Walls((1.0, 1.0)))
    out["e0"] = sim.ledger["kinetic"]
    sim.run(until=duration)
    out.update(model=sim.state, model_energy=sim.ledger["kinetic"], events=sim.event_counts)
    return out


def measured_restitution(e_mod=STEEL_E, dt=2e-7, speed=0.5, wall=False, e=0.9, radius=0.0025):
    """The DEM's actual normal restitution at this stiffness and time step (requested ``e``).

    A non-spinning sphere slides on a frictionless floor head-on into a resting sphere (or a wall)
    at ``speed`` m/s; the ratio of separation to approach speed. LAMMPS's ``coeff_restitution``
    damping gives ``e`` for Hertz contacts up to the O((dt/t_c)²) integration error.
    """
    a = radius
    if wall:
        d = DEM([(a + 1e-4, 0.05)], a, e_mod=e_mod, dt=dt, mu_floor=0.0, e_wall=e, walls=(0.1, 0.1))
        d.set_motion([(-speed, 0.0)], [(0.0, 0.0)])
    else:
        d = DEM([(0.0, 0.0), (2 * a + 1e-4, 0.0)], a, e_mod=e_mod, dt=dt, e_pair=e, mu_floor=0.0)
        d.set_motion([(speed, 0.0), (0.0, 0.0)], [(0.0, 0.0), (0.0, 0.0)])
    d.run(1e-4 / speed + 20 * hertz_contact_time(STEEL_DENSITY * 4 / 3 * math.pi * a**3 / (1 if wall else 2),
                                                  a / (1 if wall else 2), speed, e_mod))
    _, v, _ = d.state()
    d.close()
    return float(v[0, 0] / speed) if wall else float((v[1, 0] - v[0, 0]) / speed)
