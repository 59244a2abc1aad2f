"""Motion along a segment: every sphere moves with constant accelerations between its events.

A row of the particle table ``P`` is valid at its local time ``P[i, TLOC]``; moving it to a later
time ``t`` is exact (a quadratic in ``t − TLOC``). The energy the motion removes is booked to the
ledger channel of the segment (``tags[i, CHAN]``); that of the vertical spin ω_z to
``LEDGER_OTHER``. SI units: m, s, J.
"""

from granframe.core.kernel import kernel
from granframe.core.layout import AX, AY, BX, BY, BZ, INERTIA, LEDGER_OTHER, MASS, TLOC, VX, VY, WX, WY, WZ, X, Y
from granframe.engine.tables import CHAN


@kernel(inline=True)
def kinetic_energy(P, i):
    """Translational + rotational kinetic energy of sphere i, J."""
    v2 = P[i, VX] * P[i, VX] + P[i, VY] * P[i, VY]
    w2 = P[i, WX] * P[i, WX] + P[i, WY] * P[i, WY] + P[i, WZ] * P[i, WZ]
    return 0.5 * (P[i, MASS] * v2 + P[i, INERTIA] * w2)


@kernel(inline=True)
def advance(P, tags, ledger, i, t):
    """Move sphere i along its segment to time t (s), booking the energy lost to its channel."""
    s = t - P[i, TLOC]
    if s == 0.0:
        return
    ax = P[i, AX]
    ay = P[i, AY]
    P[i, X] += s * (P[i, VX] + 0.5 * s * ax)
    P[i, Y] += s * (P[i, VY] + 0.5 * s * ay)
    P[i, TLOC] = t
    if ax == 0.0 and ay == 0.0 and P[i, BX] == 0.0 and P[i, BY] == 0.0 and P[i, BZ] == 0.0:
        return
    e0 = kinetic_energy(P, i)
    ez0 = 0.5 * P[i, INERTIA] * P[i, WZ] * P[i, WZ]
    P[i, VX] += s * ax
    P[i, VY] += s * ay
    P[i, WX] += s * P[i, BX]
    P[i, WY] += s * P[i, BY]
    P[i, WZ] += s * P[i, BZ]
    dez = ez0 - 0.5 * P[i, INERTIA] * P[i, WZ] * P[i, WZ]
    ledger[LEDGER_OTHER] += dez
    ledger[tags[i, CHAN]] += e0 - kinetic_energy(P, i) - dez


@kernel
def snapshot(P, tags, ledger, t, out_P, out_ledger):
    """Write into ``out_P``/``out_ledger`` the table and ledger with every sphere moved to time t."""
    for k in range(ledger.shape[0]):
        out_ledger[k] = ledger[k]
    for i in range(P.shape[0]):
        for c in range(P.shape[1]):
            out_P[i, c] = P[i, c]
        advance(out_P, tags, out_ledger, i, t)
