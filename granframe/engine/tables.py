"""Column layouts of the compiled scheduler's arrays, and the codes its loop returns.

Per-sphere arrays (one row per sphere, permuted together when rows are re-sorted):

* ``P`` — the particle table (float64, :mod:`granframe.core.layout`);
* ``tags`` — int32 columns below (``granframe.engine.compiled.INDEX``): motion phase, ledger
  channel of the current segment, trajectory counter (raised whenever the sphere's motion changes,
  so predictions made against an older trajectory can be recognised as stale), rapid-collision
  count, cell, and the scratch space of a contact cluster (:mod:`granframe.engine.loop`): 1 while
  the sphere is a member, and in row q the cluster's q-th sphere (both meaningless, and the mark 0,
  between events);
* ``pred_t`` / ``pred_i`` — the sphere's earliest predicted interaction (pair, wall or segment
  end), its next cell crossing and the end of its motion segment: times (float64), and what
  they are (int32).
"""

# ``tags`` columns
PHASE, CHAN, COUNT, RAPID, CELL, IN_CLUSTER, CLUSTER = range(7)
NTAGS = 7

# ``pred_t`` columns: time of the earliest interaction, of the next cell crossing, and the absolute
# time at which the current motion segment ends (s; inf if never)
EVENT_TIME, CROSSING_TIME, END_TIME = range(3)
NPRED_T = 3
# ``pred_i`` columns: kind of interaction, partner (sphere or wall id), the partner's trajectory
# counter when predicted, the side through which the sphere leaves its cell (0 +x, 1 −x, 2 +y, 3 −y)
KIND, PARTNER, PARTNER_COUNT, SIDE = range(4)
# interaction kinds
NOTHING, PAIR, WALL, SEGMENT_END = range(4)

# ``settings`` (float64): stop time (s), stop energy (J), total energy (J), collapse interval (s),
# cell widths (m), box size (m)
STOP_TIME, STOP_ENERGY, TOTAL_ENERGY, COLLAPSE_DT, CELL_WX, CELL_WY, LX, LY = range(8)
NSETTINGS = 8
# ``settings_int`` (int64): event budget, stop when all rest (0/1), collapse count, cells per axis,
# periodic box (0/1), per axis the images of a sphere to look at beyond the nearest (1 where a
# periodic axis has only 3 cells, so that two images of one sphere lie in neighbouring cells; else 0),
# whether the loop is to predict every sphere and return instead (1: the set-up's predictions), and
# what it prefetches while an event is handled (0 nothing; 1 the rows of the next event's sphere, where the tables
# outgrow the caches; 2 also the rows of the first sphere of each cell that event scans, in larger systems)
EVENT_BUDGET, STOP_AT_REST, COLLAPSE_COUNT, NCX, NCY, PERIODIC, IMAGES_X, IMAGES_Y, PREDICT_ALL, PREFETCH = range(10)
NSETTINGS_INT = 10

# ``result`` (float64): the time at which the loop stopped (s)
TIME = 0
# ``result_int`` (int64): status code, the spheres of a collapse, events processed, and the last
# physical event (kind as granframe.core.layout.EV_*, its sphere, its partner: sphere, wall or −1)
STATUS, COLLAPSE_I, COLLAPSE_J, EVENTS, LAST_KIND, LAST_I, LAST_J = range(7)
NRESULT_INT = 7

