"""A pure-Python reference scheduler: simple, O(N²) per event, for prototyping and cross-checks.

Every sphere is kept synchronised to the current time. At each step all candidate events are
recomputed from scratch — every segment end, every wall contact, every pair — and the earliest is
applied. No cells, no event queue, no invalidation. Kernels may be plain Python functions or numba
functions (called from Python). The compiled scheduler must agree with it, contact clusters
included (a sustained pair contact or a wall collision takes along the spheres that join it; see
:mod:`granframe.engine.loop`), found here by looking at every sphere.
"""

from __future__ import annotations

import math

import numpy as np

from ..core import layout as L
from ..core.roots import first_contact
from .clusters import (
    CLUSTER_TOUCHING,
    joins_cluster,
    merge_rigid,
    moving_as_one,
    unresolved_pair_bounce,
    unresolved_wall_bounce,
)
from ..physics.kernel_source import KernelSource
from .scheduler import Scheduler
from . import scheduler as S
from .compiled import kernel_map, parameter_arrays


class ReferenceScheduler(Scheduler):
    """Readable event loop used to test the compiled one (and to run plain-Python kernels)."""

    def prepare(self, sim) -> None:
        self.P = sim._initial_table.copy()
        self.P[:, L.TLOC] = sim.time
        n = self.P.shape[0]
        self.phase = np.zeros(n, dtype=np.int64)
        self.tend = np.full(n, math.inf)  # absolute end time of each sphere's motion segment, s
        self.chan = np.zeros(n, dtype=np.int64)
        self.tlast = np.full(n, -np.inf)
        self.rapid = np.zeros(n, dtype=np.int64)
        self.ledger = np.zeros(L.NLEDGER)
        self.event_counts = np.zeros(L.NEVENT, dtype=np.int64)
        self.kernels_of(sim)
        self.collapse = np.array([-1, -1])
        self.last = np.array([-1, -1, -1])  # kind (layout.EV_*), i, j
        for i in range(n):
            self._begin(i, sim.time)

    def kernels_of(self, sim):
        def callable_(k):
            return k.build() if isinstance(k, KernelSource) else k

        k = {name: callable_(f) for name, f in kernel_map(sim.collision, sim.substrate, sim.boundary).items()}
        self.pair_rule, self.wall_rule = k["collision_pair"], k["wallrule_wall"]
        self.begin, self.end = k["substrate_begin"], k["substrate_end"]
        self.wall_time, self.wall_normal, self.image = (
            k["boundary_wall_time"], k["boundary_wall_normal"], k["boundary_image"])
        self.params = parameter_arrays(sim.collision, sim.substrate, sim.boundary)
        self.periodic = sim.boundary.periodic
        self.size = sim.boundary.size
        self.collapse_dt = sim.collapse_dt
        self.collapse_count = sim.collapse_count if sim.collapse_possible else math.inf

    # ------------------------------------------------------------------ helpers
    def _energy(self, i):
        return self._energy_of(self.P, i)

    def _move_all(self, t, P=None, ledger=None):
        P = self.P if P is None else P
        ledger = self.ledger if ledger is None else ledger
        for i in range(P.shape[0]):
            s = t - P[i, L.TLOC]
            e0 = self._energy_of(P, i)
            ez0 = 0.5 * P[i, L.INERTIA] * P[i, L.WZ] ** 2
            P[i, L.X] += P[i, L.VX] * s + 0.5 * P[i, L.AX] * s * s
            P[i, L.Y] += P[i, L.VY] * s + 0.5 * P[i, L.AY] * s * s
            for v, a in ((L.VX, L.AX), (L.VY, L.AY), (L.WX, L.BX), (L.WY, L.BY), (L.WZ, L.BZ)):
                P[i, v] += P[i, a] * s
            P[i, L.TLOC] = t
            dez = ez0 - 0.5 * P[i, L.INERTIA] * P[i, L.WZ] ** 2  # vertical spin: its own channel
            ledger[L.LEDGER_OTHER] += dez
            ledger[self.chan[i]] += e0 - self._energy_of(P, i) - dez
        if self.periodic:
            P[:, L.X] %= self.size[0]
            P[:, L.Y] %= self.size[1]

    @staticmethod
    def _energy_of(P, i):
        return 0.5 * (P[i, L.MASS] * (P[i, L.VX] ** 2 + P[i, L.VY] ** 2)
                      + P[i, L.INERTIA] * (P[i, L.WX] ** 2 + P[i, L.WY] ** 2 + P[i, L.WZ] ** 2))

    def _begin(self, i, t):
        e0 = self._energy(i)
        phase, chan, duration = self.begin(self.P, i, self.params[2])
        self.phase[i], self.chan[i] = phase, chan
        self.tend[i] = t + duration
        self.ledger[chan] += e0 - self._energy(i)

    def _cluster(self, members, t, rigid_only):
        """Grow the contact cluster ``members`` (moving as one at time t) until nothing joins; its spheres.

        Each round adds every sphere that touches a member and joins it, then gives all one velocity
        and one a ω (energy removed booked as pair collisions) and starts their segments anew.
        """
        P = self.P
        members = list(members)
        while True:
            new = []
            for m in members:
                for k in range(P.shape[0]):
                    if k in members or k in new:
                        continue
                    d = np.array(self.image(P[k, L.X] - P[m, L.X], P[k, L.Y] - P[m, L.Y], self.params[3]))
                    if np.hypot(*d) > (P[k, L.RADIUS] + P[m, L.RADIUS]) * (1.0 + CLUSTER_TOUCHING):
                        continue
                    aw = P[[k, m], L.RADIUS, None] * P[[k, m], L.WX : L.WY + 1]
                    dv = P[k, L.VX : L.VY + 1] - P[m, L.VX : L.VY + 1]
                    da = P[k, L.AX : L.AY + 1] - P[m, L.AX : L.AY + 1]
                    speed = np.abs(P[[k, m], L.VX : L.VY + 1]).sum()
                    accel = np.abs(P[[k, m], L.AX : L.AY + 1]).sum()
                    if joins_cluster(d[0], d[1], dv[0], dv[1], da[0], da[1], *(aw[0] - aw[1]), speed, accel,
                                     rigid_only):
                        new.append(k)
            if not new:
                return members
            members += new
            e0 = sum(self._energy(k) for k in members)
            merge_rigid(P, np.array(members, dtype=np.int64)[:, None], 0, len(members))
            self.ledger[L.LEDGER_PAIR] += e0 - sum(self._energy(k) for k in members)
            for k in members:
                self._begin(k, t)

    def _pair_time(self, i, j, t):
        """(earliest contact of i and j, both synchronised at t; time up to which that answer holds).

        In a periodic box the images of j one period beyond the nearest are looked at too; that
        covers every contact while the displacement changes by less than half a period, which sets
        the time the answer holds (after it the pair is looked at again).
        """
        P = self.P
        nearest = np.array(self.image(P[i, L.X] - P[j, L.X], P[i, L.Y] - P[j, L.Y], self.params[3]))
        dv = P[i, L.VX : L.VY + 1] - P[j, L.VX : L.VY + 1]
        da = P[i, L.AX : L.AY + 1] - P[j, L.AX : L.AY + 1]
        if not self.periodic:
            return self._contact_time(i, j, t, nearest, dv, da), math.inf
        half = 0.5 * min(self.size)
        # |dv| s + |da| s²/2 = L/2
        a, b = 0.5 * np.hypot(*da), np.hypot(*dv)
        holds = t + (half / b if a == 0.0 else (-b + math.sqrt(b * b + 4 * a * half)) / (2 * a)) if a or b else math.inf
        best = math.inf
        for kx in (-1, 0, 1):
            for ky in (-1, 0, 1):
                dr = nearest + (kx * self.size[0], ky * self.size[1])
                best = min(best, self._contact_time(i, j, t, dr, dv, da))
        return best, holds

    def _contact_time(self, i, j, t, dr, dv, da):
        """Earliest contact of i and j at displacement dr: roots of |dr + dv s + da s²/2|² − σ²."""
        P = self.P
        sigma = P[i, L.RADIUS] + P[j, L.RADIUS]
        # |dr + dv s + da s²/2|² − σ² as a quartic in s
        c1 = 2 * dr @ dv
        speed = np.hypot(*P[i, L.VX : L.VY + 1]) + np.hypot(*P[j, L.VX : L.VY + 1])
        if abs(c1) <= 2 * np.hypot(*dr) * max(1e-12 * speed, L.APPROACH_FLOOR):
            c1 = 0.0  # a round-off approach speed is no approach (same rule as the compiled loop)
        if np.hypot(*da) <= 1e-12 * (np.hypot(*P[i, L.AX : L.AY + 1]) + np.hypot(*P[j, L.AX : L.AY + 1])):
            da = np.zeros(2)  # and a round-off relative acceleration is none
        c = (dr @ dr - sigma**2, c1, dv @ dv + dr @ da, dv @ da, 0.25 * (da @ da))
        hi = min(self.tend[i], self.tend[j]) - t
        if not hi > 0.0:
            return math.inf  # a segment ends now; the sphere is re-predicted after its end event
        overlap = -c[0] / (sigma + np.hypot(*dr)) if c[0] <= 0.0 else 0.0
        if c1 == 0.0 and c[0] <= 0.0 and hi < math.inf and 0.5 * np.hypot(*da) * hi**2 + overlap <= 1e-10 * sigma:
            return math.inf  # touching, not approaching, overlap stays < 1e-10 σ: no event (as compiled)
        if c[3] == 0.0 and c[4] == 0.0 and c[1] >= 0.0:
            return math.inf
        if (c[3] != 0.0 or c[4] != 0.0) and hi == math.inf:
            hi = 1e12
        return t + first_contact(*c, 0.0, hi)

    # ------------------------------------------------------------------ loop
    def advance(self, sim, until, max_events, stop_energy, stop_at_rest=False):
        P = self.P
        n = P.shape[0]
        t = sim.time
        done = 0
        while done < max_events:
            # every candidate event, from scratch; a pair's answer may hold only up to some time
            best, kind, who = math.inf, None, None
            recheck = math.inf
            for i in range(n):
                if self.tend[i] < best:
                    best, kind, who = self.tend[i], "end", (i,)
                tw, wall = self.wall_time(P, i, t, self.tend[i], self.params[3])
                if tw < best:
                    best, kind, who = tw, "wall", (i, wall)
                for j in range(i + 1, n):
                    tp, holds = self._pair_time(i, j, t)
                    recheck = min(recheck, holds)
                    if tp < best:
                        best, kind, who = tp, "pair", (i, j)
            if recheck < best and recheck <= until:
                self._move_all(recheck)  # no event: look at every pair again from there
                t = recheck
                continue
            if best > until or best == math.inf:
                if until < math.inf:
                    self._move_all(until)
                    t = until
                return S.UNTIL, t, done
            t = best
            self._move_all(t)
            done += 1
            if kind == "pair":
                i, j = who
                dx, dy = self.image(P[i, L.X] - P[j, L.X], P[i, L.Y] - P[j, L.Y], self.params[3])
                r = math.hypot(dx, dy)
                e0 = self._energy(i) + self._energy(j)
                self.pair_rule(P, i, j, dx / r, dy / r, t, self.tlast, self.params[0])
                unresolved_pair_bounce(P, i, j, dx / r, dy / r, self.collapse_dt)
                self.ledger[L.LEDGER_PAIR] += e0 - self._energy(i) - self._energy(j)
                self.event_counts[L.EV_PAIR] += 1
                hit = (i, j)
                if moving_as_one(P, i, j):  # a sustained contact: the pair takes its contact cluster along
                    self._begin(i, t)
                    self._begin(j, t)
                    hit = tuple(self._cluster(hit, t, False))
            elif kind == "wall":
                i, wall = who
                nx, ny = self.wall_normal(P, i, wall, self.params[3])
                hit = tuple(self._cluster([i], t, True))  # the sphere meets the wall with its cluster, as one body
                e0 = sum(self._energy(k) for k in hit)
                for k in hit:
                    self.wall_rule(P, k, nx, ny, t, self.tlast, self.params[1])
                    unresolved_wall_bounce(P, k, nx, ny, self.collapse_dt)
                self.ledger[L.LEDGER_WALL] += e0 - sum(self._energy(k) for k in hit)
                self.event_counts[L.EV_WALL] += 1
            else:
                (i,) = who
                e0 = self._energy(i)
                self.end(P, i, self.phase[i], self.params[2])
                self.ledger[self.chan[i]] += e0 - self._energy(i)
                hit = ()
            for k in hit:
                self.rapid[k] = self.rapid[k] + 1 if t - self.tlast[k] < self.collapse_dt else 0
                self.tlast[k] = t
            for k in (hit if kind != "end" else who):
                self._begin(k, t)
            if kind == "end":
                name = L.EV_STOP if self.phase[who[0]] == L.REST else L.EV_SLIP_END
                self.event_counts[name] += 1
                self.last[:] = (name, who[0], -1)
            else:
                self.last[:] = (L.EV_PAIR if kind == "pair" else L.EV_WALL, *who)
            if any(self.rapid[k] > self.collapse_count for k in hit):
                self.collapse[:] = (*hit, -1)[:2]
                return S.COLLAPSE, t, done
            if stop_at_rest and np.all(self.phase == L.REST):
                return S.ALL_REST, t, done
            if stop_energy >= 0 and sim.total_energy - self.ledger.sum() <= stop_energy:
                return S.ENERGY, t, done
        return S.MAX_EVENTS, t, done

    def all_at_rest(self) -> bool:
        return bool(np.all(self.phase == L.REST))

    @property
    def counts(self) -> np.ndarray:
        return self.event_counts

    @property
    def last_event(self):
        kind, i, j = (int(v) for v in self.last)
        return None if kind < 0 else (L.EVENT_NAMES[kind], i, j)

    @property
    def collapse_particles(self):
        return tuple(int(k) for k in self.collapse if k >= 0)

    #: the scheduler's complete dynamic state (saved in checkpoints)
    STATE_ARRAYS = ("P", "phase", "tend", "chan", "tlast", "rapid", "ledger", "event_counts", "collapse", "last")

    def arrays(self) -> dict:
        return {name: getattr(self, name).copy() for name in self.STATE_ARRAYS}

    def load_arrays(self, arrays: dict) -> None:
        missing = [name for name in self.STATE_ARRAYS if name not in arrays]
        if missing:
            raise ValueError(f"not a reference-scheduler state: missing arrays {', '.join(missing)}")
        for name in self.STATE_ARRAYS:
            setattr(self, name, np.array(arrays[name], copy=True))

    def snapshot(self, t):
        P = self.P.copy()
        ledger = self.ledger.copy()
        self._move_all(t, P, ledger)
        return P, self.phase.astype(np.int8), ledger
