"""The compiled scheduler: cell lists, one prediction per sphere, a tournament tree, numba loop."""

from __future__ import annotations

import math

import numpy as np

from ..core import layout as L
from .scheduler import Scheduler
from . import status as S
from .codegen import loop_module

#: per-sphere arrays (one row per sphere; permuted together when rows are re-sorted)
ROW_ARRAYS = ("P", "pint", "tlast", "evf", "evi", "ids")
#: arrays that make up the scheduler's complete state (saved in checkpoints)
STATE_ARRAYS = ROW_ARRAYS + ("links", "head", "key", "bmin", "barg", "tree_key", "tree_idx", "ledger", "counts",
                             "nphase")


def wall_rule_of(collision, boundary):
    """The rule for wall collisions: the boundary's own, else the particle rule."""
    return boundary.wall_rule or collision


def kernel_map(collision, substrate, boundary) -> dict:
    """The loop's kernel names bound to the strategies' kernels."""
    ck = collision.kernels()
    wall_rule = wall_rule_of(collision, boundary)
    sk = substrate.kernels()
    bk = boundary.kernels()
    return {
        "collision_pair": ck["pair"],
        "wallrule_wall": wall_rule.kernels()["wall"],
        "substrate_begin": sk["begin"],
        "substrate_end": sk["end"],
        "boundary_wall_time": bk["wall_time"],
        "boundary_wall_normal": bk["wall_normal"],
        "boundary_image": bk["image"],
    }


def cell_grid(size, max_radius, periodic, cell_factor=1.0):
    """(ncx, ncy, width_x, width_y): the finest grid whose cells are ≥ ``cell_factor`` diameters wide."""
    out = []
    for axis, length in zip("xy", size):
        nc = max(1, int(math.floor(length / (2.0 * max_radius * cell_factor))))
        if periodic and nc < 3:
            raise ValueError(
                f"periodic box: L{axis} = {length} m must be at least 3 diameters ({6 * max_radius} m) for minimum images"
            )
        out.append(nc)
    ncx, ncy = out
    return ncx, ncy, size[0] / ncx, size[1] / ncy


class CompiledScheduler(Scheduler):
    """Event-driven scheduler compiled with numba.

    ``resort_every`` — reorder the particle rows by cell every this many events (default: every
    ``20 N`` events when N ≥ 20 000, else never), so that neighbours stay close in memory.
    ``chunk_events`` — events per call into compiled code (Python regains control in between).
    ``cell_factor`` — minimum cell width in diameters (≥ 1).
    """

    def __init__(self, resort_every: int | None = None, chunk_events: int = 2_000_000, cell_factor: float = 1.0):
        if not cell_factor >= 1.0:
            raise ValueError(f"cell_factor = {cell_factor!r} is out of range: allowed cell_factor ≥ 1 (diameters)")
        self.resort_every = resort_every
        self.chunk_events = int(chunk_events)
        self.cell_factor = float(cell_factor)

    # ------------------------------------------------------------------ set-up
    def prepare(self, sim) -> None:
        table = sim._initial_table
        n = table.shape[0]
        self.n = n
        self.mod = loop_module(kernel_map(sim.collision, sim.substrate, sim.boundary))
        self.coll_params = np.ascontiguousarray(sim.collision.params(), dtype=np.float64)
        wall_rule = wall_rule_of(sim.collision, sim.boundary)
        self.wall_params = np.ascontiguousarray(wall_rule.params(), dtype=np.float64)
        self.sub_params = np.ascontiguousarray(sim.substrate.params(), dtype=np.float64)
        self.bnd_params = np.ascontiguousarray(sim.boundary.params(), dtype=np.float64)
        ncx, ncy, cwx, cwy = cell_grid(sim.boundary.size, float(table[:, L.RADIUS].max()), sim.boundary.periodic,
                                       self.cell_factor)
        self.ctl_f = np.zeros(S.NCTLF)
        self.ctl_i = np.zeros(S.NCTLI, dtype=np.int64)
        self.ctl_f[[S.F_CWX, S.F_CWY, S.F_LX, S.F_LY]] = cwx, cwy, *sim.boundary.size
        self.ctl_f[S.F_COLLAPSE_DT] = sim.collapse_dt
        self.ctl_i[[S.I_COLLAPSE_COUNT, S.I_NCX, S.I_NCY, S.I_PERIODIC]] = (
            sim.collapse_count, ncx, ncy, int(sim.boundary.periodic))
        self.P = np.ascontiguousarray(table.copy())
        self.P[:, L.TLOC] = sim.time
        self.pint = np.zeros((n, S.NPINT), dtype=np.int64)
        self.tlast = np.full(n, -np.inf)
        self.head = np.full(ncx * ncy, -1, dtype=np.int64)
        self.links = np.full((n, 2), -1, dtype=np.int64)
        self.evf = np.full((n, 2), np.inf)
        self.evi = np.zeros((n, 4), dtype=np.int64)
        self._allocate_queue(n)
        self.ledger = np.zeros(L.NLEDGER)
        self.counts = np.zeros(L.NEVENT, dtype=np.int64)
        self.nphase = np.zeros(3, dtype=np.int64)
        self.ids = np.arange(n)
        self.out_f = np.array([sim.time])
        self.out_i = np.full(7, -1, dtype=np.int64)
        self._since_resort = 0
        self.mod.prepare(self.P, self.pint, self.head, self.links, self.evf, self.evi, self.key, self.bmin,
                         self.barg, self.tree_key, self.tree_idx, self.ledger, self.nphase, self.ctl_f, self.ctl_i, self.sub_params,
                         self.bnd_params, sim.time)

    # ------------------------------------------------------------------ running
    def advance(self, sim, until, max_events, stop_energy, stop_at_rest=False):
        self.ctl_f[S.F_UNTIL] = until
        self.ctl_f[S.F_STOP_ENERGY] = stop_energy
        self.ctl_f[S.F_E_TOTAL] = sim.total_energy
        self.ctl_i[S.I_STOP_AT_REST] = int(stop_at_rest)
        self.ctl_i[S.I_MAX_EVENTS] = min(int(max_events), self.chunk_events)
        self.out_f[0] = sim.time
        self.mod.run(self.P, self.pint, self.tlast, self.head, self.links, self.evf, self.evi, self.key, self.bmin,
                     self.barg, self.tree_key, self.tree_idx, self.ledger, self.counts, self.nphase, self.ctl_f, self.ctl_i,
                     self.coll_params, self.wall_params, self.sub_params, self.bnd_params, self.out_f, self.out_i)
        self._since_resort += int(self.out_i[3])
        every = self.resort_every if self.resort_every is not None else (20 * self.n if self.n >= 20_000 else 0)
        if every and self._since_resort >= every:
            self.resort()
        return int(self.out_i[0]), float(self.out_f[0]), int(self.out_i[3])

    def all_at_rest(self) -> bool:
        return int(self.nphase[L.REST]) == self.n

    @property
    def last_event(self):
        """(kind, i, j) of the last physical event (original sphere indices; j a wall id or -1)."""
        kind, i, j = (int(v) for v in self.out_i[4:7])
        if kind < 0:
            return None
        if kind == L.EV_PAIR:
            j = int(self.ids[j])
        return L.EVENT_NAMES[kind], int(self.ids[i]), j

    @property
    def collapse_particles(self):
        return tuple(int(self.ids[k]) for k in self.out_i[1:3] if k >= 0)

    def resort(self) -> None:
        """Reorder rows by cell (trajectories and predictions are untouched, only relabelled)."""
        perm = np.argsort(self.pint[:, S.CELL], kind="stable")
        inv = np.empty_like(perm)
        inv[perm] = np.arange(self.n)
        for name in ROW_ARRAYS:
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[perm]))
        pair = self.evi[:, S.EV_KIND] == S.K_PAIR
        self.evi[pair, S.EV_PARTNER] = inv[self.evi[pair, S.EV_PARTNER]]
        self.links = np.full((self.n, 2), -1, dtype=np.int64)
        self.mod.rebuild_links(self.head, self.links, self.pint, self.n)
        self.mod.queue_build(self.key, self.bmin, self.barg, self.tree_key, self.tree_idx, self.evf)
        self._since_resort = 0

    # ------------------------------------------------------------------ observation
    def snapshot(self, t):
        """(table, phase, ledger) at time t in the original particle order; the engine is untouched."""
        out = np.empty_like(self.P)
        ledger = np.empty_like(self.ledger)
        self.mod.snapshot(self.P, self.pint, self.ledger, t, out, ledger)
        order = np.argsort(self.ids)
        table = out[order]
        table[:, L.TLOC] = t
        return table, self.pint[order, S.PHASE].astype(np.int8), ledger

    def arrays(self) -> dict:
        """The scheduler's complete dynamic state (for checkpoints)."""
        return {name: getattr(self, name).copy() for name in STATE_ARRAYS}

    def load_arrays(self, arrays: dict) -> None:
        """Restore :meth:`arrays` output exactly."""
        for name in STATE_ARRAYS:
            setattr(self, name, np.ascontiguousarray(arrays[name]).copy())
        self.n = self.P.shape[0]

    def _allocate_queue(self, n):
        nblocks = -(-n // self.mod.BLOCK)
        m = 1 << max(0, (nblocks - 1).bit_length())
        self.key = np.full(n, np.inf)
        self.bmin = np.full(nblocks, np.inf)
        self.barg = np.zeros(nblocks, dtype=np.int64)
        self.tree_key = np.full(2 * m, np.inf)
        self.tree_idx = np.zeros(2 * m, dtype=np.int64)
