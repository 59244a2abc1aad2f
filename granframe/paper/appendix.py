"""The paper's Appendix: energy lost in the slip that follows a collision (Tables I and II).

For spheres that roll before the impact, the collision (the projected Appendix rule) leaves them
slipping; kinetic friction then removes ``m |u'|² / (2 (1 + m a²/I))`` per sphere (``m |u'|²/7``
for a solid sphere) until they roll again. The quantity of the tables is

    ⟨ΔE/E⟩ = ⟨ (energy lost in that slip) / (kinetic energy just after the collision) ⟩,

averaged over the impact geometry. It is dimensionless and independent of speed, μ_k, a and g.

Geometry (the Appendix's own variables):

* wall — θ ∈ (0, π/2] is the angle between the incoming velocity and the wall. ``normal``: head-on,
  θ = π/2; ``general``: θ uniform on (0, π/2]; ``equal_spin``: |a ω·n| = |a ω·t̂|, i.e. θ = π/4.
* pair — b ∈ [0, 2a] is the impact parameter (b/2a = v_t/|v_i − v_j|) and γ ∈ (π/2, π] the angle
  between n and the contact velocity v_c (which is three-dimensional: for rolling spheres its
  vertical part is (v_i + v_j)·n). (A7)–(A9) describe the rolling pair with (v_i + v_j)·t̂ = 0, for
  which cos²γ + (b/2a)² ≤ 1 (the vertical part of v_c cannot be imaginary). ``normal``: b = 0,
  γ uniform; ``general``: (b, γ) uniform on that physical domain (its area in (b/2a, γ) is 1);
  ``equal_spin``: the same domain with |(v_i + v_j)·t̂| = |(v_i + v_j)·n|, i.e. equal normal and
  tangential components of a(ω_i + ω_j), the case of Table I.

Two independent evaluations: ``method="closed_form"`` integrates (A7)–(A12) with scipy, and
``method="simulation"`` builds the rolling spheres, applies the engine's own collision kernels
(:func:`~granframe.physics.impulse.pair_impulse`, :func:`~granframe.physics.impulse.wall_impulse`)
and runs the slip with the engine's substrate kernels on Gauss–Legendre nodes. (A7)–(A9) agree
with the model only with ``c = (1 + β)/(1 + q)``; the printed ``c = (1 + β)/(2(1 + q))`` is
available as ``printed_c=True`` for comparison.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

from ..core import layout as L
from ..physics.impulse import pair_impulse, wall_impulse
from ..physics.substrate import RollingKineticFriction, rolling_kinetic_begin, rolling_kinetic_end
from ..core.state import SOLID_SPHERE, State

KINDS = ("wall", "pair")
CASES = ("normal", "general", "equal_spin")
METHODS = ("closed_form", "simulation")
Q = SOLID_SPHERE  #: I = q m a², solid sphere

#: the paper's printed values: Table I (pairs) and Table II (wall), keyed by (case, alpha, beta)
PAPER_TABLE_I = {
    ("normal", 0.0, 0.0): 0.271, ("normal", 1.0, -1.0): 0.326, ("normal", 1.0, 1.0): 0.680,
    ("equal_spin", 0.0, 0.0): 0.288, ("equal_spin", 1.0, -1.0): 0.270, ("equal_spin", 1.0, 1.0): 0.469,
}
PAPER_TABLE_I_SIMULATION = {(0.0, 1.0): 0.050, (1.0, -1.0): 0.231}  #: "200-particle simulation" rows
PAPER_TABLE_II = {
    ("normal", 0.0, 0.0): 0.714, ("normal", 1.0, -1.0): 0.816, ("normal", 1.0, 1.0): 0.087,
    ("general", 0.0, 0.0): 0.135, ("general", 1.0, -1.0): 0.408, ("general", 1.0, 1.0): 0.118,
}


def _check(kind, case, alpha, beta):
    if kind not in KINDS:
        raise ValueError(f"kind = {kind!r} is not allowed: choose one of {', '.join(KINDS)}")
    if case not in CASES:
        raise ValueError(f"case = {case!r} is not allowed: choose one of {', '.join(CASES)}")
    if not 0.0 <= alpha <= 1.0:
        raise ValueError(f"alpha = {alpha!r} is out of range: allowed 0 ≤ alpha ≤ 1")
    if not -1.0 <= beta <= 1.0:
        raise ValueError(f"beta = {beta!r} is out of range: allowed -1 ≤ beta ≤ 1")


# ----------------------------------------------------------------------------- closed forms


def wall_ratio(theta, alpha, beta):
    """(A10)–(A12): ΔE/E for a rolling sphere hitting a wall at angle θ (rad) to the wall."""
    c1 = 1.0 + alpha
    c2 = Q * (1.0 + beta) / (1.0 + Q)
    c3 = (1.0 + beta) / (1.0 + Q)
    s2 = np.sin(theta) ** 2
    k2 = np.cos(theta) ** 2
    p = 14.0 / 49.0 * ((c3 - c1) ** 2 * s2 + c2**2 * k2)
    q = ((1.0 - c1) ** 2 + Q * (1.0 - c3) ** 2) * s2 + ((1.0 - c2) ** 2 + Q) * k2
    return p / q


def pair_ratio(b_over_2a, gamma, alpha, beta, *, equal_spin=False, printed_c=False):
    """(A7)–(A9): ΔE/E for a rolling pair with impact parameter b (given as b/2a) and angle γ (rad).

    ``equal_spin`` adds the energy of the equal normal spin component, (1+q)/2 (1 − B² − cos²γ),
    to G (the slip does not change it). ``printed_c`` uses the paper's printed c = (1+β)/(2(1+q))
    instead of the value (1+β)/(1+q) for which the formula describes the model. Only the physical
    domain cos²γ + (b/2a)² ≤ 1 is allowed.
    """
    bb = np.asarray(b_over_2a, dtype=float) ** 2
    cc = np.cos(np.asarray(gamma, dtype=float)) ** 2
    if np.any(cc + bb > 1.0 + 1e-12):
        raise ValueError("cos²γ + (b/2a)² must be ≤ 1 (a rolling pair has a real vertical contact velocity)")
    c1 = 1.0 + alpha
    c2 = Q * (1.0 + beta) / (1.0 + Q)
    c = (1.0 + beta) / ((2.0 if printed_c else 1.0) * (1.0 + Q))
    f = ((c1**2 - c**2) * cc + (c2**2 - c1**2) * cc * bb - c**2 * bb + c**2) / 7.0
    g = (
        ((1.0 + Q) / 2.0 + Q * (c**2 / 2.0 - c)) * (1.0 - bb)
        + ((c1**2 / 2.0 - c1) - Q * (c**2 / 2.0 - c)) * cc
        + (-(c1**2 / 2.0 - c1) + (c2**2 / 2.0 - c2)) * cc * bb
    )
    if equal_spin:
        g = g + (1.0 + Q) / 2.0 * np.clip(1.0 - bb - cc, 0.0, None)
    return f / g


# ----------------------------------------------------------------------------- rolling states


def wall_state(theta, speed=1.0, radius=0.0025, normal_angle=0.3):
    """One rolling sphere (speed m/s, radius m) touching a wall whose normal makes ``normal_angle`` (rad)
    with x, moving at angle θ (rad) to the wall, towards it. Returns (State, (nx, ny))."""
    n = np.array([math.cos(normal_angle), math.sin(normal_angle)])
    t = np.array([-n[1], n[0]])
    v = speed * (-math.sin(theta) * n + math.cos(theta) * t)
    s = State(radius * n[None, :], v[None, :], radius=radius)
    s.set_rolling()
    return s, (float(n[0]), float(n[1]))


def pair_state(b_over_2a, gamma, *, equal_spin=False, speed=1.0, radius=0.0025, normal_angle=0.3):
    """Two rolling spheres in contact along n (at ``normal_angle`` rad to x) with impact parameter
    b/2a and contact-velocity angle γ (rad); |v_c| = ``speed`` (m/s). Returns (State, (nx, ny)) with
    n pointing from sphere 1 to sphere 0."""
    bb = float(b_over_2a)
    cg = math.cos(gamma)
    s2 = 1.0 - bb * bb - cg * cg
    if s2 < -1e-12 or not (0.0 <= bb <= 1.0) or not (math.pi / 2 < gamma <= math.pi):
        raise ValueError("need 0 ≤ b/2a ≤ 1, π/2 < γ ≤ π and cos²γ + (b/2a)² ≤ 1")
    root = math.sqrt(max(0.0, 1.0 - bb * bb))
    scale = speed / root if root > 0 else 0.0
    vn = cg * root * scale  # (v_i − v_j)·n < 0
    vt = abs(cg) * bb * scale  # (v_i − v_j)·t̂ ≥ 0 (b ≥ 0)
    sn = math.sqrt(max(0.0, s2)) * scale  # (v_i + v_j)·n: the vertical part of v_c
    st = sn if equal_spin else 0.0  # (v_i + v_j)·t̂ = −a(ω_i + ω_j)·n
    n = np.array([math.cos(normal_angle), math.sin(normal_angle)])
    t = np.array([-n[1], n[0]])
    rel = vn * n + vt * t
    tot = sn * n + st * t
    pos = np.array([2.0 * radius * n, [0.0, 0.0]])
    s = State(pos, np.array([(tot + rel) / 2.0, (tot - rel) / 2.0]), radius=radius)
    s.set_rolling()
    return s, (float(n[0]), float(n[1]))


def contact_geometry(state):
    """(b/2a, γ) of a touching pair (rows 0, 1): impact parameter over 2a and the angle (rad) between
    n = (r_0 − r_1)/|r_0 − r_1| and the three-dimensional contact velocity v_c."""
    r = state.positions[0] - state.positions[1]
    n = r / np.linalg.norm(r)
    dv = state.velocities[0] - state.velocities[1]
    w = state.radius[0] * state.spins[0] + state.radius[1] * state.spins[1]
    vc = np.array([dv[0], dv[1], -(w[0] * n[1] - w[1] * n[0])])  # v_c = dv − (aω_i + aω_j) × n
    b = abs(r[0] * dv[1] - r[1] * dv[0]) / np.linalg.norm(dv) / np.linalg.norm(r)
    return float(b), float(math.acos(np.clip(vc[:2] @ n / np.linalg.norm(vc), -1.0, 1.0)))


# ----------------------------------------------------------------------------- direct simulation


def slip_to_rolling(table, rows, mu_k=0.232, g=9.80665):
    """Run the slip of each row with the engine's kinetic-friction kernels until it rolls; in place."""
    params = RollingKineticFriction(mu_r=0.0, mu_k=mu_k, g=g).params()
    for i in rows:
        phase, _, duration = rolling_kinetic_begin(table, i, params)
        if phase == L.SLIP:
            table[i, L.VX : L.VY + 1] += duration * table[i, L.AX : L.AY + 1]
            table[i, L.WX : L.WY + 1] += duration * table[i, L.BX : L.BY + 1]
            rolling_kinetic_end(table, i, phase, params)


def simulated_ratio(state, normal, alpha, beta, mu_k=0.232):
    """ΔE/E by direct simulation: one collision (a wall if the state has one sphere, else the pair
    0–1) with the engine's impulse kernels, then the slip. Returns (ΔE/E, E after collision in J)."""
    table = np.ascontiguousarray(state.table.copy())
    nx, ny = normal
    if state.n == 1:
        wall_impulse(table, 0, nx, ny, float(alpha), float(beta))
    else:
        pair_impulse(table, 0, 1, nx, ny, float(alpha), float(beta))
    after = State.from_table(table).kinetic_energy()
    slip_to_rolling(table, range(state.n), mu_k=mu_k)
    final = State.from_table(table).kinetic_energy()
    return (after - final) / after, after


# ----------------------------------------------------------------------------- averages


def _gauss(nodes, lo, hi):
    x, w = np.polynomial.legendre.leggauss(nodes)
    return lo + (hi - lo) * (x + 1) / 2, w * (hi - lo) / 2


def _average_closed(kind, case, alpha, beta, printed_c):
    if kind == "wall":
        if case == "normal":
            return float(wall_ratio(math.pi / 2, alpha, beta))
        if case == "equal_spin":
            return float(wall_ratio(math.pi / 4, alpha, beta))
        return integrate.quad(lambda th: wall_ratio(th, alpha, beta), 0.0, math.pi / 2)[0] / (math.pi / 2)
    spin = case == "equal_spin"
    if case == "normal":
        val = integrate.quad(lambda ga: pair_ratio(0.0, ga, alpha, beta, printed_c=printed_c), math.pi / 2, math.pi)
        return val[0] / (math.pi / 2)

    def inner(ga, bb):
        return pair_ratio(bb, ga, alpha, beta, equal_spin=spin, printed_c=printed_c)

    # domain: 0 ≤ b/2a ≤ 1, π/2 < γ ≤ π − arcsin(b/2a); its area is exactly 1
    val = integrate.dblquad(inner, 0.0, 1.0, math.pi / 2, lambda bb: math.pi - math.asin(min(1.0, bb)),
                            epsabs=1e-10, epsrel=1e-10)
    return val[0]


def _average_simulated(kind, case, alpha, beta, nodes):
    ratio = lambda s: simulated_ratio(*s, alpha, beta)[0]  # noqa: E731
    if kind == "wall":
        if case == "normal":
            return ratio(wall_state(math.pi / 2))
        if case == "equal_spin":
            return ratio(wall_state(math.pi / 4))
        th, w = _gauss(nodes, 0.0, math.pi / 2)
        return sum(wk * ratio(wall_state(t)) for t, wk in zip(th, w)) / (math.pi / 2)
    if case == "normal":
        ga, w = _gauss(nodes, math.pi / 2, math.pi)
        return sum(wk * ratio(pair_state(0.0, g)) for g, wk in zip(ga, w)) / (math.pi / 2)
    # b/2a = sin s, γ = π/2 + y (π/2 − s): a smooth map of the unit square onto the domain
    spin = case == "equal_spin"
    ss, ws = _gauss(nodes, 0.0, math.pi / 2)
    ys, wy = _gauss(nodes, 0.0, 1.0)
    total = 0.0
    for s, wsk in zip(ss, ws):
        jac = math.cos(s) * (math.pi / 2 - s)
        for y, wyk in zip(ys, wy):
            g = math.pi / 2 + y * (math.pi / 2 - s)
            total += wsk * wyk * jac * ratio(pair_state(math.sin(s), g, equal_spin=spin))
    return total


def slip_loss_average(kind, case, alpha, beta, *, method="closed_form", nodes=48, printed_c=False):
    """⟨ΔE/E⟩: slip loss after a collision over the kinetic energy just after it (see module doc).

    kind — ``"wall"`` or ``"pair"``; case — ``"normal"``, ``"general"`` or ``"equal_spin"``;
    alpha ∈ [0, 1], beta ∈ [−1, 1] — normal and tangential restitution; method — ``"closed_form"``
    ((A7)–(A12) integrated with scipy) or ``"simulation"`` (engine kernels on ``nodes`` Gauss–Legendre
    nodes per dimension); ``printed_c`` — pairs only, closed form only: use the printed c.
    """
    alpha = float(alpha)
    beta = float(beta)
    _check(kind, case, alpha, beta)
    if method not in METHODS:
        raise ValueError(f"method = {method!r} is not allowed: choose one of {', '.join(METHODS)}")
    if printed_c and (kind != "pair" or method != "closed_form"):
        raise ValueError("printed_c applies only to kind='pair' with method='closed_form'")
    if not (isinstance(nodes, int) and nodes >= 2):
        raise ValueError(f"nodes = {nodes!r} is out of range: allowed integer ≥ 2")
    if method == "closed_form":
        return float(_average_closed(kind, case, alpha, beta, printed_c))
    return float(_average_simulated(kind, case, alpha, beta, nodes))


# ----------------------------------------------------------------------------- measured in a run


def measure_collision_losses(sim, until=None, until_rest=True, max_events=None) -> dict:
    """Step a :class:`~granframe.Simulation` (RollingKineticFriction substrate) collision by collision
    and record every collision.

    For each pair or wall collision: its time (s), kind (0 pair, 1 wall), the kinetic energy of the
    colliding sphere(s) just before and just after it (J), the energy the ensuing slip removes if it
    runs to completion, Σ m|u'|²/(2(1 + m a²/I)) (J), whether all colliders rolled before the impact,
    whether the rule treated it as a sustained contact ("sustained": a pair left with equal v and a ω —
    a rigid doublet —, a sphere left at rest at a wall, or one left moving along the wall with no velocity
    into it — ``sustained_wall = "slide"``; with α_w = 0 every wall collision leaves v·n = 0 and counts
    as one), and whether it was an isolated binary impact
    ("binary": not sustained, no other event at the same instant, and no collider collided less than
    the rule's ``t_contact`` before). Events at the same instant as a collision (the engine resolving a
    multi-body contact) are processed together and not recorded one by one.
    Runs like ``sim.run(until=until, until_rest=until_rest)``, or for about ``max_events`` events; an
    :class:`~granframe.InelasticCollapseError` ends the measurement, noted in the result ("stop").
    Returns {"time", "kind", "e_before", "e_after", "slip_loss", "rolled_before", "sustained", "binary"}
    arrays and "stop" (the stop reason, "max_events" if the budget ran out, or the collapse).
    """
    from ..core.errors import InelasticCollapseError

    if until is None and not until_rest:
        raise ValueError("measure_collision_losses needs until= (s) or until_rest=True")
    t_contact = float(getattr(sim.collision, "t_contact", 0.0))
    phase = sim.state.phase.copy()  # phases change only at events of the sphere concerned
    booked = {"pair": sim.ledger["pair_collisions"], "wall": sim.ledger["wall_collisions"]}
    last_hit = np.full(phase.size, -np.inf)
    rows = []
    stop = "max_events"
    start = sum(sim.event_counts.values())
    while max_events is None or sum(sim.event_counts.values()) - start < max_events:
        before = sim.event_counts
        try:
            reason = sim.run(until=until, until_rest=until_rest, max_events=1)
            after = sim.event_counts
            if after["pair"] + after["wall"] > before["pair"] + before["wall"]:
                kind, i, j = sim.last_event
                spheres = [i, j] if kind == "pair" else [i]
                row = _collision_row(sim, kind, spheres, phase, booked)
                drained = sum(after.values())
                sim.run(until=sim.time)  # the rest of this instant: a multi-body contact, if anything
                simultaneous = sum(sim.event_counts.values()) > drained
                if simultaneous:
                    led = sim.ledger
                    booked.update(pair=led["pair_collisions"], wall=led["wall_collisions"])
                    phase = sim.state.phase.copy()
                recent = bool(np.any(sim.time - last_hit[spheres] < t_contact))
                last_hit[spheres] = sim.time
                rows.append(row + (not (row[-1] or simultaneous or recent),))
            elif after["slip_end"] > before["slip_end"]:
                phase[sim.last_event[1]] = L.ROLL
            elif after["stop"] > before["stop"]:
                phase[sim.last_event[1]] = L.REST
        except InelasticCollapseError as exc:
            stop = f"inelastic collapse at t = {exc.time:.6g} s"
            break
        if reason != "max_events":
            stop = reason
            break
    arr = np.array(rows, dtype=float).reshape(-1, 8)
    return {"time": arr[:, 0], "kind": arr[:, 1].astype(int), "e_before": arr[:, 2], "e_after": arr[:, 3],
            "slip_loss": arr[:, 4], "rolled_before": arr[:, 5].astype(bool), "sustained": arr[:, 6].astype(bool),
            "binary": arr[:, 7].astype(bool), "stop": stop}


def _slides_along_wall(row, size, touching=1e-6):
    """True if the sphere of table row ``row`` touches a wall of the box [0, Lx] × [0, Ly] (gap below
    ``touching`` radii) and has no velocity component normal to it (exactly: the sliding rule removes it)."""
    x, y, a = row[L.X], row[L.Y], row[L.RADIUS]
    lx, ly = size
    gaps = np.array([x - a, lx - x - a, y - a, ly - y - a])
    normal_speed = np.array([row[L.VX], row[L.VX], row[L.VY], row[L.VY]])
    return bool(np.any((gaps <= touching * a) & (normal_speed == 0.0)))


def _collision_row(sim, kind, spheres, phase, booked):
    """(time, kind, E before, E after, slip loss, rolled before, sustained) of the collision that just
    happened; updates ``phase`` and ``booked`` (the collision ledger channels so far, J)."""
    state = sim.state
    ledger = sim.ledger
    P = state.table[spheres]
    sub = State.from_table(P)
    e_after = float(sub.kinetic_energy())
    u2 = np.sum(sub.slip_velocities() ** 2, axis=1)
    m, a, inertia = P[:, L.MASS], P[:, L.RADIUS], P[:, L.INERTIA]
    slip = float(np.sum(m * u2 / (2.0 * (1.0 + m * a * a / inertia))))
    channel = "pair_collisions" if kind == "pair" else "wall_collisions"
    lost = ledger[channel] - booked[kind]
    booked[kind] = ledger[channel]
    if kind == "pair":
        w = P[:, L.RADIUS, None] * P[:, L.WX : L.WY + 1]
        sustained = bool(np.array_equal(P[0, L.VX : L.VY + 1], P[1, L.VX : L.VY + 1]) and np.array_equal(w[0], w[1]))
    else:
        sustained = not np.any(P[0, [L.VX, L.VY, L.WX, L.WY]]) or _slides_along_wall(P[0], sim.boundary.size)
    rolled = bool(np.all(phase[spheres] == L.ROLL))
    phase[spheres] = state.phase[spheres]
    return (sim.time, 0 if kind == "pair" else 1, e_after + lost, e_after, slip, rolled, sustained)
