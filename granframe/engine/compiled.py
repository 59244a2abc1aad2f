"""The compiled scheduler: cell lists, one prediction per sphere, a two-level event queue, a numba loop."""

from __future__ import annotations

import numba
import numpy as np

from ..core import layout as L
from ..core import roots
from ..core.kernel import cached_for_these_sources, disk_cached
from ..core.startup import load_registries
from . import ahead, cells, motion, queue
from . import tables as T
from .codegen import loop_module
from .scheduler import Scheduler

#: the integer type of the tags, predictions and cell lists. int32 halves the bytes the loop reads on every
#: event (against int64: 1.02, 1.08 and 1.07 times the pair collisions per second at N = 4096, 65536 and 10⁶).
#: It bounds the number of spheres; a sphere's trajectory counter wraps after 2³² motion changes, which is
#: harmless: a stale prediction would pass as valid only if its partner changed its motion exactly a multiple
#: of 2³² times between the prediction and its turn in the queue.
INDEX = np.int32
#: most spheres a compiled scheduler takes (rows and partners are INDEX values)
MAX_SPHERES = int(np.iinfo(INDEX).max)

#: spheres from which the loop prefetches the next event's rows by default (``CompiledScheduler(prefetch=None)``):
#: 8192 spheres' tables are 1.8 MB, past the processor's L2. Below it finding the next sphere costs more than the
#: waits it saves (measured per size in benchmarks/performance-notes.md, "The next event's rows, prefetched").
PREFETCH_MIN_SPHERES = 8192
#: spheres from which it also prefetches, before that next event, the rows of the first sphere of each cell the
#: event scans (the candidates of its pair predictions): below it their rows are mostly in the L2 already, and
#: finding them costs more than it saves (benchmarks/performance-notes.md, "The next event's cells, prefetched")
PREFETCH_CELLS_MIN_SPHERES = 16384

#: loops (module names) this process has looked for in the disk cache, and prepared for if cold
#: (:meth:`CompiledScheduler.compile_ahead`): the cache's index is read once per loop, not once per simulation
_LOOPS_CHECKED: set[str] = set()

#: per-sphere arrays (one row per sphere; permuted together when rows are re-sorted)
ROW_ARRAYS = ("P", "tags", "tlast", "pred_t", "pred_i", "ids")
#: the arrays of INDEX values
INDEX_ARRAYS = ("tags", "pred_i", "cell_links", "cell_head")
#: the scheduler's complete dynamic state (saved in checkpoints)
STATE_ARRAYS = ROW_ARRAYS + ("cell_links", "cell_head", "key", "block_min", "block_arg", "tree_key", "tree_block",
                             "ledger", "event_counts", "nphase")


def wall_rule_of(collision, boundary):
    """The rule for wall collisions: the boundary's own, else the particle rule."""
    return boundary.wall_rule or collision


def kernel_map(collision, substrate, boundary) -> dict:
    """The loop's kernel names bound to the strategies' kernels."""
    ck = collision.kernels()
    sk = substrate.kernels()
    bk = boundary.kernels()
    return {
        "collision_pair": ck["pair"],
        "wallrule_wall": wall_rule_of(collision, boundary).kernels()["wall"],
        "substrate_begin": sk["begin"],
        "substrate_end": sk["end"],
        "boundary_wall_time": bk["wall_time"],
        "boundary_wall_normal": bk["wall_normal"],
        "boundary_image": bk["image"],
    }


def aligned_copy(array: np.ndarray, align: int = 64) -> np.ndarray:
    """A C-contiguous copy of ``array`` whose data start on an ``align``-byte boundary (a cache line)."""
    buf = np.empty(array.nbytes + align, dtype=np.uint8)
    offset = (-buf.ctypes.data) % align
    out = buf[offset:offset + array.nbytes].view(array.dtype).reshape(array.shape)
    out[...] = array
    return out


def morton_order(cells: np.ndarray, ncx: int) -> np.ndarray:
    """Permutation that sorts spheres by the Morton (Z-order) index of their cells (cx, cy).

    Along a Z curve, cells that are close in the plane are mostly close in memory too, so the
    rows a prediction reads (its 3 × 3 cells) share cache lines and pages.
    """
    def spread(v):  # the bits of v (< 2**21) moved to the even bit positions
        v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
        for shift, mask in ((16, 0x0000FFFF0000FFFF), (8, 0x00FF00FF00FF00FF), (4, 0x0F0F0F0F0F0F0F0F),
                            (2, 0x3333333333333333), (1, 0x5555555555555555)):
            v = (v | (v << np.uint64(shift))) & np.uint64(mask)
        return v

    cx, cy = cells % ncx, cells // ncx
    return np.argsort(spread(cx) | (spread(cy) << np.uint64(1)), kind="stable")


def parameter_arrays(collision, substrate, boundary) -> tuple[np.ndarray, ...]:
    """The kernels' parameter arrays (collision, wall rule, substrate, boundary), float64."""
    rules = (collision, wall_rule_of(collision, boundary), substrate, boundary)
    return tuple(np.ascontiguousarray(s.params(), dtype=np.float64) for s in rules)


def ahead_plan(mod) -> list:
    """The kernels of loop module ``mod`` that a compile helper takes (:mod:`granframe.engine.ahead`), in its order.

    Pairs of a dispatcher and its argument types, as the loop passes them: the scheduler's arrays
    (C-contiguous), int64 rows and float64 times (s) and directions. First the kernels this process
    reaches only after a long stretch of other work (the contact-time roots, inside the cell scan;
    the next cell crossing; the contact cluster, after the pair rule), then the rest of ``run``'s
    callees from its far end backwards (the order in which this process reaches them, reversed;
    the full prediction once this process has compiled the cell scan it shares with the crossing),
    last the queue build and the snapshot, which Python calls after ``run``. The order comes from
    traces of both processes' compiles (benchmarks/performance-notes.md, "Cold compiles in two
    processes"). ``tests/test_ahead.py`` checks that each is a signature the loop compiles.
    """
    f8, i8 = numba.float64, numba.int64
    F1, F2, I1 = numba.float64[::1], numba.float64[:, ::1], numba.int64[::1]
    X1, X2 = numba.from_dtype(INDEX)[::1], numba.from_dtype(INDEX)[:, ::1]
    # P, tags, cell_head, cell_links, pred_t, pred_i; the queue's key, block_min, block_arg, tree_key, tree_block
    P, tags, head, links, pred_t, pred_i = F2, X2, X1, X2, F2, X2
    queue_args = (F1, F1, I1, F1, I1, pred_t)
    settings, settings_int, params, ledger, nphase, tlast = F1, I1, F1, F1, I1, F1
    return [
        (roots.first_contact, (f8,) * 7),
        (cells.predict_crossing, (P, tags, pred_t, pred_i, settings, settings_int, i8, f8)),
        (mod.grow_cluster, (P, tags, head, links, pred_t, ledger, nphase, settings_int, params, params, i8, f8, i8)),
        (queue.update, (*queue_args, i8)),
        (mod.boundary_wall_time, (P, i8, f8, f8, params)),
        (mod.predict, (P, tags, head, links, pred_t, pred_i, settings, settings_int, params, i8, f8)),
        (mod.substrate_end, (P, i8, i8, params)),
        (mod.unresolved_wall_bounce, (P, i8, f8, f8, f8)),
        (mod.wallrule_wall, (P, i8, f8, f8, f8, tlast, params)),
        (mod.boundary_wall_normal, (P, i8, i8, params)),
        (mod.collided, (tags, tlast, settings, settings_int, i8, f8)),
        (mod.release_cluster, (tags, i8)),
        (mod.moving_as_one, (P, i8, i8)),
        (mod.unresolved_pair_bounce, (P, i8, i8, f8, f8, f8)),
        (mod.collision_pair, (P, i8, i8, f8, f8, f8, tlast, params)),
        (mod.advance, (P, tags, ledger, i8, f8)),
        (queue.build.python_entry, queue_args),
        (motion.snapshot.python_entry, (P, tags, ledger, f8, F2, F1)),
    ]


class CompiledScheduler(Scheduler):
    """Event-driven scheduler compiled with numba.

    ``resort_every`` — reorder the particle rows along a Z curve of the cells every this many
    events (default ``20 N``; 0 never), so that neighbours stay close in memory. Rows are re-sorted
    at whole multiples of it in the run's event count, so how a run is split into calls (observers,
    ``run(until=…)`` in steps) does not change where, and the trajectory stays the same.
    ``chunk_events`` — events per call into compiled code (Python regains control in between).
    ``cell_factor`` — minimum cell width in diameters (≥ 1).
    ``prefetch`` — while an event is handled, ask the processor to load the rows of the sphere whose
    event is next and, before that event, those of the first sphere of each cell it scans (True or
    False; None, the default: the first from ``PREFETCH_MIN_SPHERES`` spheres, where the tables no
    longer fit in the caches, the second too from ``PREFETCH_CELLS_MIN_SPHERES``). It changes no
    result, only the speed.
    """

    def __init__(self, resort_every: int | None = None, chunk_events: int = 2_000_000, cell_factor: float = 1.0,
                 prefetch: bool | None = None):
        if not cell_factor >= 1.0:
            raise ValueError(f"cell_factor = {cell_factor!r} is out of range: allowed cell_factor ≥ 1 (diameters)")
        if not (prefetch is None or isinstance(prefetch, bool)):
            raise ValueError(f"prefetch = {prefetch!r} is out of range: allowed True, False or None (automatic)")
        self.resort_every = resort_every
        self.chunk_events = int(chunk_events)
        self.cell_factor = float(cell_factor)
        self.prefetch = prefetch

    def prefetch_level(self, n: int) -> int:
        """What the loop prefetches in a system of n spheres: 0 nothing, 1 the next event's rows, 2 also the rows
        of the first sphere of each cell that event scans (``settings_int[PREFETCH]``)."""
        if self.prefetch is not None:
            return 2 if self.prefetch else 0
        return int(n >= PREFETCH_MIN_SPHERES) + int(n >= PREFETCH_CELLS_MIN_SPHERES)

    # ------------------------------------------------------------------ set-up
    def compile_ahead(self, sim) -> None:
        """Before a cold compile of the loop: load numba's registries (:func:`granframe.core.startup.load_registries`)
        and start a helper process compiling the far end of its kernels (:mod:`granframe.engine.ahead`) while this
        process goes on (and compiles the rest)."""
        mod = self._loop(sim)
        if mod.__name__ in _LOOPS_CHECKED:
            return
        _LOOPS_CHECKED.add(mod.__name__)
        if cached_for_these_sources(mod.run):
            return
        load_registries()
        if disk_cached(mod.run):  # what a helper compiles is kept only in the disk cache
            ahead.start(ahead_plan(mod))

    def _loop(self, sim):
        """The event loop of ``sim``'s composition (:func:`granframe.engine.codegen.loop_module`, generated once)."""
        kernels = kernel_map(sim.collision, sim.substrate, sim.boundary)
        if getattr(self, "_kernels", None) != kernels:
            self.mod = loop_module(kernels)
            self._kernels = kernels
        return self.mod

    def prepare(self, sim) -> None:
        table = sim._initial_table
        n = table.shape[0]
        if n > MAX_SPHERES:
            raise ValueError(f"particles: n = {n} is out of range for the compiled scheduler: "
                             f"allowed n ≤ {MAX_SPHERES}")
        self.n = n
        self._loop(sim)
        self.coll_params, self.wall_params, self.sub_params, self.bnd_params = parameter_arrays(
            sim.collision, sim.substrate, sim.boundary)
        ncx, ncy, cwx, cwy = cells.grid(sim.boundary.size, float(table[:, L.RADIUS].max()), sim.boundary.periodic,
                                        self.cell_factor)
        self.settings = np.zeros(T.NSETTINGS)
        self.settings_int = np.zeros(T.NSETTINGS_INT, dtype=np.int64)
        self.settings[[T.CELL_WX, T.CELL_WY, T.LX, T.LY]] = cwx, cwy, *sim.boundary.size
        self.settings[T.COLLAPSE_DT] = sim.collapse_dt
        collapse_count = sim.collapse_count if sim.collapse_possible else np.iinfo(np.int64).max
        periodic = sim.boundary.periodic
        self.settings_int[[T.COLLAPSE_COUNT, T.NCX, T.NCY, T.PERIODIC, T.IMAGES_X, T.IMAGES_Y]] = (
            collapse_count, ncx, ncy, int(periodic), int(periodic and ncx == 3), int(periodic and ncy == 3))
        self.P = aligned_copy(table)
        self.P[:, L.TLOC] = sim.time
        self.tags = np.zeros((n, T.NTAGS), dtype=INDEX)
        self.tlast = np.full(n, -np.inf)
        self.cell_head = np.full(ncx * ncy, -1, dtype=INDEX)
        self.cell_links = np.full((n, 2), -1, dtype=INDEX)
        self.pred_t = np.full((n, T.NPRED_T), np.inf)
        self.pred_i = np.zeros((n, 4), dtype=INDEX)
        for name, array in queue.allocate(n).items():
            setattr(self, name, array)
        self.ledger = np.zeros(L.NLEDGER)
        self.event_counts = np.zeros(L.NEVENT, dtype=np.int64)
        self.nphase = np.zeros(3, dtype=np.int64)
        self.ids = np.arange(n)
        self.result = np.array([sim.time])
        self.result_int = np.full(T.NRESULT_INT, -1, dtype=np.int64)
        self.mod.prepare(self.P, self.tags, self.cell_head, self.cell_links, self.pred_t, self.ledger, self.nphase,
                         self.settings, self.settings_int, self.sub_params, sim.time)
        self.settings_int[T.PREDICT_ALL] = 1  # the loop predicts every sphere at its one prediction site
        self._run_loop()
        self.settings_int[T.PREDICT_ALL] = 0
        self.settings_int[T.PREFETCH] = self.prefetch_level(n)
        queue.build(self.key, self.block_min, self.block_arg, self.tree_key, self.tree_block, self.pred_t)
        ahead.collect()  # the exit status of a compile helper that has finished (none is waited for)

    # ------------------------------------------------------------------ running
    def advance(self, sim, until, max_events, stop_energy, stop_at_rest=False):
        self.settings[T.STOP_TIME] = until
        self.settings[T.STOP_ENERGY] = stop_energy
        self.settings[T.TOTAL_ENERGY] = sim.total_energy
        self.settings_int[T.STOP_AT_REST] = int(stop_at_rest)
        done = int(self.event_counts.sum())
        every = self.resort_every if self.resort_every is not None else 20 * self.n
        budget = min(int(max_events), self.chunk_events)
        if every:
            budget = min(budget, every - done % every)  # stop at the next resort point
        self.settings_int[T.EVENT_BUDGET] = budget
        self.result[T.TIME] = sim.time
        self._run_loop()
        events = int(self.result_int[T.EVENTS])
        if every and events and (done + events) % every == 0:
            self.resort()
        return int(self.result_int[T.STATUS]), float(self.result[T.TIME]), events

    def _run_loop(self) -> None:
        """Call the compiled loop on this scheduler's arrays (its settings decide what it does)."""
        self.mod.run(self.P, self.tags, self.tlast, self.cell_head, self.cell_links, self.pred_t, self.pred_i,
                     self.key, self.block_min, self.block_arg, self.tree_key, self.tree_block, self.ledger,
                     self.event_counts, self.nphase, self.settings, self.settings_int, self.coll_params,
                     self.wall_params, self.sub_params, self.bnd_params, self.result, self.result_int)

    def all_at_rest(self) -> bool:
        return int(self.nphase[L.REST]) == self.n

    @property
    def counts(self) -> np.ndarray:
        return self.event_counts

    @property
    def last_event(self):
        kind, i, j = (int(self.result_int[k]) for k in (T.LAST_KIND, T.LAST_I, T.LAST_J))
        if kind < 0:
            return None
        if kind == L.EV_PAIR:
            j = int(self.ids[j])
        return L.EVENT_NAMES[kind], int(self.ids[i]), j

    @property
    def collapse_particles(self):
        return tuple(int(self.ids[k]) for k in self.result_int[[T.COLLAPSE_I, T.COLLAPSE_J]] if k >= 0)

    def resort(self) -> None:
        """Reorder rows along a Z curve of the cells (trajectories and predictions only relabelled)."""
        perm = morton_order(self.tags[:, T.CELL], int(self.settings_int[T.NCX]))
        inv = np.empty_like(perm)
        inv[perm] = np.arange(self.n)
        for name in ROW_ARRAYS:
            setattr(self, name, aligned_copy(getattr(self, name)[perm]))
        pair = self.pred_i[:, T.KIND] == T.PAIR
        self.pred_i[pair, T.PARTNER] = inv[self.pred_i[pair, T.PARTNER]]
        # the last event and a collapse name rows: relabel them too (a wall index is not a row)
        rows = [T.LAST_I, T.COLLAPSE_I, T.COLLAPSE_J]
        if self.result_int[T.LAST_KIND] == L.EV_PAIR:
            rows.append(T.LAST_J)
        for k in rows:
            if self.result_int[k] >= 0:
                self.result_int[k] = inv[self.result_int[k]]
        self.cell_links = np.full((self.n, 2), -1, dtype=INDEX)
        cells.rebuild(self.cell_head, self.cell_links, self.tags, self.n)
        queue.build(self.key, self.block_min, self.block_arg, self.tree_key, self.tree_block, self.pred_t)

    # ------------------------------------------------------------------ observation
    def snapshot(self, t):
        out = np.empty_like(self.P)
        ledger = np.empty_like(self.ledger)
        motion.snapshot(self.P, self.tags, self.ledger, t, out, ledger)
        order = np.argsort(self.ids)
        table = out[order]
        table[:, L.TLOC] = t
        return table, self.tags[order, T.PHASE].astype(np.int8), ledger

    def arrays(self) -> dict:
        return {name: getattr(self, name).copy() for name in STATE_ARRAYS}

    def load_arrays(self, arrays: dict) -> None:
        missing = [name for name in STATE_ARRAYS if name not in arrays]
        if missing:
            raise ValueError(f"not a compiled-scheduler state: missing arrays {', '.join(missing)}")
        for name in STATE_ARRAYS:
            array = np.ascontiguousarray(arrays[name])
            if name in INDEX_ARRAYS and array.dtype != INDEX:  # a checkpoint of a version with int64 tables
                info = np.iinfo(INDEX)
                if array.size and not info.min <= array.min() <= array.max() <= info.max:
                    raise ValueError(f"checkpoint: engine array {name!r} holds values outside the {INDEX.__name__} "
                                     f"range [{info.min}, {info.max}]")
                array = array.astype(INDEX)
            setattr(self, name, aligned_copy(array))
        self.n = self.P.shape[0]
