"""Memory layout of the particle table used by every compiled kernel.

All per-particle floating-point data live in one C-contiguous ``float64`` array ``P`` of shape
``(N, NCOL)``, one row per sphere: 16 columns, 128 bytes, two cache lines (the compiled scheduler
aligns rows to them). The first line holds what every prediction of a contact reads (position,
velocity, acceleration, local time, radius); the second what only collisions and segment changes
need (spins, angular accelerations, mass, moment of inertia). Kernels index the table with the
column constants below (numba folds them to literals).

Units are SI: m, m/s, rad/s, s, m/s², rad/s², kg, kg m².
"""

# first cache line: read by every contact prediction
X, Y = 0, 1  #: centre position at the sphere's local time, m
VX, VY = 2, 3  #: centre velocity, m/s
AX, AY = 4, 5  #: constant linear acceleration of the current motion segment, m/s²
TLOC = 6  #: local time at which the row is valid, s
RADIUS = 7  #: radius a, m
# second cache line
WX, WY = 8, 9  #: horizontal (in-plane) angular velocity, rad/s
WZ = 10  #: vertical angular velocity, rad/s (always 0 in the paper's projected model)
BX, BY, BZ = 11, 12, 13  #: constant angular acceleration of the current segment, rad/s²
MASS = 14  #: mass m, kg
INERTIA = 15  #: moment of inertia I about a diameter, kg m²
NCOL = 16

#: Approach speeds (m/s) below this, or below 1e-12 of the speeds involved, count as no approach
#: when deciding whether touching objects collide: motion at round-off level must not produce
#: endless collisions. 1e-12 m/s is 10 000 years per millimetre.
APPROACH_FLOOR = 1e-12

# Motion phases (int8 array ``phase``).
REST = 0  #: not moving (v = 0; the spin may be non-zero only where the substrate leaves it alone)
ROLL = 1  #: rolling without slipping, a ω = ẑ × v
SLIP = 2  #: contact point slips on the substrate, u = v − a ω × ẑ ≠ 0
PHASE_NAMES = ("rest", "roll", "slip")

# Energy ledger channels (float64 array ``ledger``): energy removed, J.
LEDGER_PAIR = 0  #: particle–particle collisions
LEDGER_WALL = 1  #: particle–wall collisions
LEDGER_KINETIC = 2  #: kinetic (sliding) friction with the substrate
LEDGER_ROLLING = 3  #: rolling friction with the substrate
LEDGER_OTHER = 4  #: any other substrate channel a plug-in defines (e.g. spinning friction)
LEDGER_NAMES = ("pair_collisions", "wall_collisions", "kinetic_friction", "rolling_friction", "other")
NLEDGER = 5

# Event kinds (index into the int64 array ``counts``).
EV_PAIR = 0
EV_WALL = 1
EV_SLIP_END = 2  #: slip → roll (or any substrate segment end that leaves the sphere moving)
EV_STOP = 3  #: the sphere comes to rest
EV_CELL = 4  #: cell crossing (bookkeeping)
EV_STALE = 5  #: invalidated prediction popped and discarded (bookkeeping)
EVENT_NAMES = ("pair", "wall", "slip_end", "stop", "cell", "stale")
NEVENT = 6
