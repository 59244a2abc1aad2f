"""Independent energy checks of many-sphere runs: friction, walls, unequal radii and masses (SI units).

The ledger closes by construction (each channel books energy before − after), so it cannot catch
wrong physics by itself. Here a *shadow* model, written from the physics alone and sharing no
code with granframe's kernels, follows a run stepped one event at a time
(``sim.run(until=..., max_events=1)``) and predicts every channel:

* **between events** every sphere moves on its own closed-form segment — slipping
  (dv/dt = −μ_k g û, dω/dt = (a m μ_k g/I) ẑ × û, û fixed), rolling (deceleration d along −v̂ with
  a ω = ẑ × v) or resting — started from the state the sphere had when its segment began. Every
  sphere not involved in an event must be where the shadow put it;
* **kinetic friction**: a slip segment of duration τ from slip velocity u0 loses
  μ_k m g (|u0| τ − ½ k τ²) with k = μ_k g (1 + m a²/I) (the power F·u integrated while |u| falls
  linearly); a full slip lasts |u0|/k and loses m|u0|²/(2(1 + m a²/I)) (= m|u0|²/7 for solid spheres);
  **rolling friction**: ½ (m + I/a²)(|v0|² − (|v0| − d τ)²) (d = μ_r g, or μ_r g/(1 + 2/5) for the
  "force" law), a stop after |v0|/d. Summed over all closed segments and the open ones up to the
  current time, these must equal ``sim.ledger["kinetic_friction"]`` / ``["rolling_friction"]``;
* **pair and wall collisions**: from the shadow's pre-collision state of the two spheres (or the
  sphere), the post-collision state of the Appendix rule is solved as a full 3-D rigid-body impulse
  problem (a 3 × 3 linear system for the impulse J at the contact point, J applied to linear and
  angular momenta with r_c = ∓a n), Coulomb-capped by |J_t| ≤ μ |J_n| for Walton's rule. Its
  energy loss is checked against the closed form ½ μ*(1 − α²) v_n² + (1 − β²)|v_c,t|²/(2K); the
  in-plane model then drops the vertical velocity and vertical spin, and the energy so dropped is
  booked separately. The projected state must equal the engine's state after the event and the
  projected loss (3-D loss + dropped energy) must equal the ledger increment of that event.
  Sustained contacts (a pressed pair that would bounce back within t_contact, a pressed or
  dissipative pair whose spheres both collided less than t_contact ago) are followed with their
  own rule, re-implemented from its documentation: a common velocity and a common a ω (weights m
  and I/a²) for the pair and every sphere that joins its contact cluster (touching a member and
  approaching it, pressed against it or moving as one with it; round after round), a wall
  collision of a sphere with the spheres moving as one with it as one body, a sphere stopped at a
  wall or sliding along it (the wall takes v·n and the spin about ẑ × n);
* **invariants** at every event: kinetic energy never rises, each channel increment is ≥ 0, no
  pair overlaps by more than the documented overlap budget (1e-10 σ) and no sphere crosses a wall.

Tolerances are round-off: 1e-9 of the energies involved (measured residuals are ≲ 1e-13 of E0).
Cost: ~20 s in total after the compiled loops are cached (~15 000 stepped events).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst

import granframe as gf

from conftest import A, full_or, random_state

REL = 1e-9  #: round-off tolerance, relative to the energy (or speed) scale involved
OVERLAP_BUDGET = 1e-10  #: documented largest press-in of a touching pair, in units of σ (docs/engine.md)
REST, ROLL, SLIP = 0, 1, 2
Z = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------- 3-D impulse (the Appendix rule)


def _cross(a, b):
    return np.cross(a, b)


def impulse_3d(bodies, n, alpha, beta, mu=None):
    """Post-collision 3-D velocities and spins of one sphere at a wall or two spheres (Appendix rule).

    ``bodies`` — [(m, I, a, v3, w3)] for sphere i (and j); n — unit normal from the contact point
    towards i's centre (pair: (r_i − r_j)/|r_i − r_j|). Imposes v_c'·n = −α v_c·n and
    v_c',t = −β v_c,t on the contact-point velocity, with the tangential impulse capped at μ |J_n|
    if ``mu`` is given. Returns ([(v3', w3')], J, v_c).
    """
    arms = [-b[2] * n for b in bodies]  # contact point relative to each centre
    if len(bodies) == 2:
        arms[1] = bodies[1][2] * n
    signs = [1.0, -1.0][: len(bodies)]

    def contact_velocity(vw):
        vc = np.zeros(3)
        for s, (v, w), r in zip(signs, vw, arms):
            vc += s * (v + _cross(w, r))
        return vc

    vc = contact_velocity([(b[3], b[4]) for b in bodies])
    # Δv_c = M J: each body adds (1/m) J + (r × J) × r / I … built column by column
    M = np.zeros((3, 3))
    for e in range(3):
        J = np.eye(3)[e]
        col = np.zeros(3)
        for s, (m, inertia, a, v, w), r in zip(signs, bodies, arms):
            dv = s * J / m
            dw = _cross(r, s * J) / inertia
            col += s * (dv + _cross(dw, r))
        M[:, e] = col
    vcn = vc @ n
    vct = vc - vcn * n
    J = np.linalg.solve(M, -(1 + alpha) * vcn * n - (1 + beta) * vct)
    if mu is not None:
        jn = J @ n
        jt = J - jn * n
        if np.linalg.norm(jt) > mu * abs(jn):
            J = jn * n + jt * (mu * abs(jn) / np.linalg.norm(jt))
    out = []
    for s, (m, inertia, a, v, w), r in zip(signs, bodies, arms):
        out.append((v + s * J / m, w + _cross(r, s * J) / inertia))
    return out, J, vc


def energy_3d(bodies_vw, masses, inertias):
    return sum(0.5 * m * v @ v + 0.5 * inertia * w @ w for (v, w), m, inertia in zip(bodies_vw, masses, inertias))


# ----------------------------------------------------------------------------- the shadow model


class Shadow:
    """Follows a Simulation event by event with closed forms; see the module docstring."""

    def __init__(self, sim: gf.Simulation):
        self.sim = sim
        sub, col, bnd = sim.substrate, sim.collision, sim.boundary
        self.kind = type(sub).__name__
        self.g = getattr(sub, "g", 9.80665)
        mu_r = getattr(sub, "mu_r", 0.0)
        law = getattr(sub, "rolling_law", "deceleration")
        self.decel = mu_r * self.g if law == "deceleration" else mu_r * self.g / 1.4
        self.fk = getattr(sub, "mu_k", 0.0) * self.g
        self.v_rest = getattr(sub, "v_rest", 0.0)
        self.pair_rule = col
        self.wall_rule = None if bnd.periodic else bnd.rule
        self.periodic = bnd.periodic
        self.size = np.asarray(bnd.size, dtype=float)
        st = sim.state
        n = st.n
        self.m, self.I, self.a = st.mass.copy(), st.inertia.copy(), st.radius.copy()
        self.t0 = np.full(n, sim.time)
        self.p0 = st.positions.copy()
        self.v0 = np.zeros((n, 2))
        self.w0 = np.zeros((n, 2))
        self.A = np.zeros((n, 2))
        self.B = np.zeros((n, 2))
        self.phase = np.zeros(n, dtype=int)
        self.tend = np.full(n, math.inf)
        self.tlast = np.full(n, -math.inf)
        self.closed = {"kinetic_friction": 0.0, "rolling_friction": 0.0}
        self.dropped = 0.0  # energy the in-plane projection dropped (vertical velocity and spin), J
        self.loss_3d = 0.0
        self.collisions = {"pair": 0, "wall": 0, "merged": 0, "stopped_at_wall": 0, "cluster": 0, "wall_cluster": 0}
        self.stale_events = 0  # events at an unchanged time, replayed on the shadow's own states
        self.worst = {}  # largest residual of each comparison, relative to its scale (for reports)
        self.e0 = st.kinetic_energy()
        for k in range(n):
            self.start(k, st, sim.time)

    # -- segments
    def start(self, k, st, t):
        """Begin sphere k's segment at time t from the engine's state (read, not computed by it)."""
        self.start_from(k, t, st.positions[k].copy(), st.velocities[k].copy(), st.spins[k].copy())

    def start_predicted(self, k, t, p, v, w):
        """Begin sphere k's segment from the shadow's own post-event state, classified as documented:
        slower than v_rest (|v| and a|ω|) is at rest; |u| ≤ 1e-10 (|v| + a|ω|) is snapped onto rolling."""
        a = self.a[k]
        v, w = np.array(v, dtype=float), np.array(w, dtype=float)
        sv, sw = np.hypot(*v), a * np.hypot(*w)
        su = math.hypot(v[0] - a * w[1], v[1] + a * w[0])
        if self.kind == "RollingKineticFriction" and sv <= self.v_rest and sw <= self.v_rest:
            v[:] = 0.0
            w[:] = 0.0
        elif self.kind == "RollingFriction" and sv <= self.v_rest:
            v[:] = 0.0
        elif self.kind != "NoSubstrate" and su <= 1e-10 * (sv + sw):
            w = np.array([-v[1], v[0]]) / a
        self.start_from(k, t, np.array(p, dtype=float), v, w)

    def start_from(self, k, t, p, v, w):
        a = self.a[k]
        u = np.array([v[0] - a * w[1], v[1] + a * w[0]])
        sv, sw, su = np.hypot(*v), a * np.hypot(*w), np.hypot(*u)
        self.t0[k], self.p0[k], self.v0[k], self.w0[k] = t, p, v, w
        self.A[k] = 0.0
        self.B[k] = 0.0
        self.tend[k] = math.inf
        if self.kind == "NoSubstrate":
            self.phase[k] = REST if sv == 0 else (ROLL if su <= 1e-9 * (sv + sw) else SLIP)
            return
        if sv == 0.0 and (sw == 0.0 or self.kind == "RollingFriction"):
            self.phase[k] = REST
            return
        if su <= 1e-9 * (sv + sw) or (self.kind == "RollingKineticFriction" and self.fk == 0.0):
            self.phase[k] = ROLL
            if self.decel > 0:
                self.A[k] = -self.decel * v / sv
                self.B[k] = np.array([-self.A[k][1], self.A[k][0]]) / a  # a dω/dt = ẑ × dv/dt
                self.tend[k] = t + sv / self.decel
            return
        self.phase[k] = SLIP
        if self.kind == "RollingFriction":  # rolling resistance along −v̂, spin untouched
            if self.decel > 0:
                self.A[k] = -self.decel * v / sv
                self.tend[k] = t + sv / self.decel
            return
        uh = u / su
        self.A[k] = -self.fk * uh
        self.B[k] = (a * self.m[k] * self.fk / self.I[k]) * np.array([-uh[1], uh[0]])
        self.tend[k] = t + su / (self.fk * (1 + self.m[k] * a * a / self.I[k]))

    def start_scale(self, k):
        """(energy J, speed |v| + a|ω| m/s) of sphere k when its segment began: the round-off scale of
        anything propagated along the segment (a decelerated sphere's velocity is a difference)."""
        v, w, a = self.v0[k], self.w0[k], self.a[k]
        return 0.5 * self.m[k] * v @ v + 0.5 * self.I[k] * w @ w, math.hypot(*v) + a * math.hypot(*w)

    def at(self, t):
        """(positions, velocities, spins) of every sphere at time t on its current segment."""
        s = (t - self.t0)[:, None]
        p = self.p0 + self.v0 * s + 0.5 * self.A * s * s
        if self.periodic:
            p = p % self.size
        return p, self.v0 + self.A * s, self.w0 + self.B * s

    def segment_loss(self, k, t):
        """Energy sphere k's segment has removed by time t (J) and its ledger channel."""
        tau = t - self.t0[k]
        m, a, inertia = self.m[k], self.a[k], self.I[k]
        if self.phase[k] == REST or tau <= 0 or self.kind == "NoSubstrate":
            return 0.0, "rolling_friction"
        if self.phase[k] == SLIP and self.kind == "RollingKineticFriction":
            u0 = math.hypot(self.v0[k, 0] - a * self.w0[k, 1], self.v0[k, 1] + a * self.w0[k, 0])
            k_rate = self.fk * (1 + m * a * a / inertia)
            tau = min(tau, u0 / k_rate)
            return m * self.fk * (u0 * tau - 0.5 * k_rate * tau * tau), "kinetic_friction"
        s0 = math.hypot(*self.v0[k])
        s1 = max(s0 - self.decel * tau, 0.0)
        eff = m + inertia / (a * a) if self.phase[k] == ROLL else m
        return 0.5 * eff * (s0 * s0 - s1 * s1), "rolling_friction"

    def close(self, k, t):
        loss, chan = self.segment_loss(k, t)
        self.closed[chan] += loss

    def note(self, what, diff, scale):
        """Record |diff|/scale as a residual of comparison ``what``; returns diff (for the assertion)."""
        self.worst[what] = max(self.worst.get(what, 0.0), abs(diff) / scale if scale > 0 else abs(diff))
        return diff

    def predicted_ledger(self, t):
        out = dict(self.closed)
        for k in range(len(self.m)):
            loss, chan = self.segment_loss(k, t)
            out[chan] += loss
        return out

    # -- collisions
    def _alpha_beta_mu(self, rule, vn):
        if isinstance(rule, gf.VelocityDependentRestitution):
            e = rule.e0 if abs(vn) >= rule.v0 else 1 - (1 - rule.e0) * (abs(vn) / rule.v0) ** 0.75
            return e, rule.beta0, rule.mu
        return rule.alpha, rule.beta, None

    def _energy(self, k, vw):
        v, w = vw
        return 0.5 * self.m[k] * v @ v + 0.5 * self.I[k] * w @ w

    def _start_state(self, k, t, p, v, w):
        """Start sphere k's segment at t from (v, ω) as documented; its (v, ω) after the classification."""
        self.start_predicted(k, t, p, v, w)
        return self.v0[k].copy(), self.w0[k].copy()

    def _merged(self, state):
        """One velocity (mass-weighted mean) and one a ω (mean weighted by I/a²) for the spheres of ``state``."""
        ks = list(state)
        m = self.m[ks]
        kw = self.I[ks] / self.a[ks] ** 2
        vel = np.array([state[k][0] for k in ks])
        aw = np.array([self.a[k] * state[k][1] for k in ks])
        return (m[:, None] * vel).sum(0) / m.sum(), (kw[:, None] * aw).sum(0) / kw.sum()

    def _joins(self, m, k, p, vw_m, vw_k, rigid_only):
        """The documented contact-cluster criterion: k touches member m (gap ≤ 1e-9 σ) and approaches it,
        is pressed against it at zero approach speed, or moves as one with it (round-off: 1e-12); with
        ``rigid_only`` only the last."""
        d = p[k] - p[m]
        if self.periodic:
            d -= self.size * np.rint(d / self.size)
        r = np.hypot(*d)
        if r > (self.a[m] + self.a[k]) * (1 + 1e-9):
            return False
        dv = vw_k[0] - vw_m[0]
        dw = self.a[k] * vw_k[1] - self.a[m] * vw_m[1]
        da = self.A[k] - self.A[m]
        floor_v = max(1e-12 * (np.abs(vw_k[0]).sum() + np.abs(vw_m[0]).sum()), 1e-12)
        floor_a = 1e-12 * (np.abs(self.A[k]).sum() + np.abs(self.A[m]).sum())
        rigid = np.abs(dv).sum() + np.abs(dw).sum() <= floor_v and np.abs(da).sum() <= floor_a
        if rigid_only:
            return rigid
        wn, bn = dv @ d / r, da @ d / r
        if abs(wn) > floor_v:
            return wn < 0
        if abs(bn) > floor_a:
            return bn < 0
        return rigid

    def cluster(self, state, t, pre, rigid_only=False):
        """Grow the contact cluster ``state`` = {sphere: (v, ω)} (moving as one, segments started at t)
        by every sphere that joins a member, merging and restarting all after each round, until none
        joins; returns the members' (v, ω). Every member's segment is closed at t."""
        p, v, w = pre
        while True:
            new = [k for k in range(len(self.m)) if k not in state
                   and any(self._joins(q, k, p, state[q], (v[k], w[k]), rigid_only) for q in state)]
            if not new:
                return state
            for k in new:
                self.close(k, t)
                state[k] = (v[k], w[k])
            vm, aw = self._merged(state)
            for k in state:
                state[k] = self._start_state(k, t, p[k], vm, aw / self.a[k])

    def pair(self, i, j, t, pre):
        """Predicted in-plane post-collision (v, ω) of the spheres the event moves (i, j and their cluster
        if the contact is sustained) and the energy it removes, J: {sphere: (v, ω)}, {channel: loss}, scale."""
        p, v, w = pre
        d = p[i] - p[j]
        if self.periodic:
            d -= self.size * np.rint(d / self.size)
        n2 = d / np.hypot(*d)
        n = np.array([n2[0], n2[1], 0.0])
        bodies = [(self.m[k], self.I[k], self.a[k], np.append(v[k], 0.0), np.append(w[k], 0.0)) for k in (i, j)]
        vc_n = (v[i] - v[j]) @ n2
        alpha, beta, mu = self._alpha_beta_mu(self.pair_rule, vc_n)
        tc = self.pair_rule.t_contact
        an = (self.A[i] - self.A[j]) @ n2
        recent = t - self.tlast[i] < tc and t - self.tlast[j] < tc
        pressed = an < 0 and (recent or 2 * (-alpha * vc_n) < -an * tc)
        multi_body = recent and -alpha * vc_n < -vc_n
        for k in (i, j):
            self.close(k, t)
        if tc > 0 and (pressed or multi_body):
            self.collisions["merged"] += 1
            vm, aw = self._merged({i: (v[i], w[i]), j: (v[j], w[j])})
            post = self.cluster({k: self._start_state(k, t, p[k], vm, aw / self.a[k]) for k in (i, j)}, t, pre)
            self.collisions["cluster"] += len(post) > 2
        else:
            self.collisions["pair"] += 1
            out, J, vc = impulse_3d(bodies, n, alpha, beta, mu)
            self._book_3d(bodies, out, n, vc, alpha, J, pair=True)
            post = {k: (o[0][:2], o[1][:2]) for k, o in zip((i, j), out)}
        e_pre = sum(self._energy(k, (v[k], w[k])) for k in post)
        for k in post:
            self.tlast[k] = t
        return post, {"pair_collisions": e_pre - sum(self._energy(k, post[k]) for k in post)}, e_pre

    def wall(self, i, t, pre, wall):
        """As :meth:`pair` for a collision of sphere i with wall ``wall`` (0 x = 0, 1 x = Lx, 2 y = 0, 3 y = Ly):
        the sphere meets the wall together with the spheres moving as one with it (a rigid cluster)."""
        p, v, w = pre
        gap = [p[i, 0], self.size[0] - p[i, 0], p[i, 1], self.size[1] - p[i, 1]][wall] - self.a[i]
        assert abs(gap) <= 1e-9 * self.a[i]
        n2 = np.array([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)][wall])
        n = np.append(n2, 0.0)
        self.close(i, t)
        state = self.cluster({i: (v[i], w[i])}, t, pre, rigid_only=True)
        e_pre = sum(self._energy(k, (v[k], w[k])) for k in state)
        e_merged = sum(self._energy(k, state[k]) for k in state)
        self.collisions["wall_cluster"] += len(state) > 1
        rule = self.wall_rule
        tc = rule.t_contact
        post = {}
        for k, (vk, wk) in state.items():
            vn = vk @ n2
            alpha, beta, mu = self._alpha_beta_mu(rule, vn)
            an = self.A[k] @ n2
            if tc > 0 and an < 0 and 2 * (-alpha * vn) < -an * tc:
                self.collisions["stopped_at_wall"] += 1
                if rule.sustained_wall == "slide":  # the wall takes v·n and the spin about t̂ = ẑ × n
                    tt = np.array([-n2[1], n2[0]])
                    post[k] = (vk - (vk @ n2) * n2, wk - (wk @ tt) * tt)
                else:
                    post[k] = (np.zeros(2), np.zeros(2))
            else:
                self.collisions["wall"] += 1
                body = [(self.m[k], self.I[k], self.a[k], np.append(vk, 0.0), np.append(wk, 0.0))]
                out, J, vc = impulse_3d(body, n, alpha, beta, mu)
                self._book_3d(body, out, n, vc, alpha, J, pair=False)
                post[k] = (out[0][0][:2], out[0][1][:2])
            self.tlast[k] = t
        e_post = sum(self._energy(k, post[k]) for k in post)
        return post, {"pair_collisions": e_pre - e_merged, "wall_collisions": e_merged - e_post}, e_pre

    def _book_3d(self, bodies, out, n, vc, alpha, J, pair):
        """Check the 3-D solution against the closed-form 3-D loss; book the 3-D loss and the dropped energy."""
        masses = [b[0] for b in bodies]
        inertias = [b[1] for b in bodies]
        e_pre = energy_3d([(b[3], b[4]) for b in bodies], masses, inertias)
        e_post = energy_3d(out, masses, inertias)
        inv_mu = sum(1 / m for m in masses)
        K = inv_mu + sum(b[2] ** 2 / b[1] for b in bodies)
        vcn = vc @ n
        vct = vc - vcn * n
        # the tangential impulse actually applied: J_t = −(1 + β_eff) v_c,t / K (β_eff = β unless capped)
        jt = J - (J @ n) * n
        one_plus_beta = np.linalg.norm(jt) * K / np.linalg.norm(vct) if np.linalg.norm(vct) > 0 else 0.0
        closed = 0.5 / inv_mu * (1 - alpha**2) * vcn**2 + (1 - (one_plus_beta - 1) ** 2) * (vct @ vct) / (2 * K)
        assert abs(self.note("3d_closed_form", e_pre - e_post - closed, e_pre)) <= REL * e_pre
        dropped = sum(0.5 * b[0] * o[0][2] ** 2 + 0.5 * b[1] * o[1][2] ** 2 for b, o in zip(bodies, out))
        self.loss_3d += e_pre - e_post
        self.dropped += dropped


# ----------------------------------------------------------------------------- stepping a run


EVENT_KINDS = ("pair", "wall", "slip_end", "stop", "cell", "stale")


def step_and_check(sim: gf.Simulation, until: float, max_steps: int):
    """Step ``sim`` one event at a time, checking each against the shadow model; returns the shadow.

    Events at the same instant as the previous one are replayed on the shadow's own post-event
    states and checked together at the next reading: ``sim.state`` and ``sim.ledger`` are cached per
    time and are stale after a second event at an unchanged time (reported to the lead; see
    :func:`test_state_is_fresh_after_an_event_at_the_same_time`).
    """
    sh = Shadow(sim)
    scale_v = max(1e-3, float(np.max(np.hypot(*sim.state.velocities.T))))
    e_prev = sim.ledger["kinetic"]
    led_prev = sim.ledger
    pending = {"pair_collisions": [0.0, 0.0], "wall_collisions": [0.0, 0.0]}  # [loss, energy scale] since last reading
    t_prev = sim.time
    channels = ("pair_collisions", "wall_collisions", "kinetic_friction", "rolling_friction", "other")
    steps = 0
    while sim.time < until and steps < max_steps:
        counts = sim.event_counts
        sim.run(until=until, max_events=1)
        steps += 1
        t = sim.time
        new = sim.event_counts
        kinds = [k for k in EVENT_KINDS if new[k] > counts[k]]
        assert len(kinds) <= 1
        kind = kinds[0] if kinds else None
        pre = sh.at(t)
        involved = ()
        if kind in ("pair", "wall", "slip_end", "stop"):
            ev = sim.last_event
            assert ev[0] == kind
            involved = (ev[1], ev[2]) if kind == "pair" else (ev[1],)
        fresh = t != t_prev
        t_prev = t
        post = {}
        if kind in ("pair", "wall"):  # the shadow's prediction of every sphere the collision moves
            post, losses, e_pre = sh.pair(*involved, t, pre) if kind == "pair" else sh.wall(ev[1], t, pre, ev[2])
            for chan, loss in losses.items():
                pending[chan][0] += loss
                pending[chan][1] += max(e_pre, sum(sh.start_scale(k)[0] for k in post))
        moved = tuple(post) if post else involved
        if not fresh:  # the snapshot still shows the first event at this time: replay on the shadow
            sh.stale_events += 1
            for k in post:
                sh.start_predicted(k, t, pre[0][k], *post[k])
            if kind in ("slip_end", "stop"):
                (k,) = involved
                sh.close(k, t)
                v, w = pre[1][k], pre[2][k]
                if kind == "stop":
                    v, w = np.zeros(2), (w if sh.kind == "RollingFriction" and sh.phase[k] == SLIP else np.zeros(2))
                else:
                    w = np.array([-v[1], v[0]]) / sh.a[k]
                sh.start_predicted(k, t, pre[0][k], v, w)
            continue
        st = sim.state
        led = sim.ledger
        others = np.setdiff1d(np.arange(st.n), moved)
        # every other sphere is exactly where its closed-form segment puts it
        dp = st.positions[others] - pre[0][others]
        if sh.periodic:
            dp -= sh.size * np.rint(dp / sh.size)
        assert sh.note("positions_m", np.max(np.abs(dp), initial=0.0), 1.0) <= 1e-12, (t, kind)
        dv = np.max(np.abs(st.velocities[others] - pre[1][others]), initial=0.0)
        assert sh.note("velocities", dv, scale_v) <= 1e-9 * scale_v, (t, kind)
        aw = sh.a[others, None] * (st.spins[others] - pre[2][others])
        assert sh.note("spins", np.max(np.abs(aw), initial=0.0), scale_v) <= 1e-9 * scale_v, (t, kind)
        for k in post:
            v_ref, w_ref = post[k]
            speed = max(np.hypot(*pre[1][k]) + sh.a[k] * np.hypot(*pre[2][k]), sh.start_scale(k)[1])
            tol = REL * speed + 2 * sh.v_rest
            scale = tol / REL
            assert sh.note("post_velocity", np.max(np.abs(st.velocities[k] - v_ref)), scale) <= tol, (t, kind, k)
            # the new segment may snap the spin onto rolling (|u| ≤ 1e-10 (|v| + a|ω|)): round-off
            assert sh.note("post_spin", sh.a[k] * np.max(np.abs(st.spins[k] - w_ref)), scale) <= tol, (t, kind, k)
        if kind in ("slip_end", "stop"):
            (k,) = involved
            assert abs(sh.note(kind + "_time", t - sh.tend[k], t)) <= 1e-9 * t + 1e-12, (kind, k)
            assert np.max(np.abs(st.velocities[k] - pre[1][k])) <= 1e-9 * scale_v + 2 * sh.v_rest
            if kind == "stop":
                assert np.all(st.velocities[k] == 0.0)
            sh.close(k, t)
        for chan, (loss, e_scale) in pending.items():
            diff = sh.note(chan, led[chan] - led_prev[chan] - loss, max(e_scale, 1e-300))
            assert abs(diff) <= REL * e_scale + 1e-15 * sh.e0, (t, kind, chan, diff, e_scale)
            pending[chan] = [0.0, 0.0]
        for k in moved:  # segments were closed at t by the shadow's collision or end above
            sh.start(k, st, t)
        # friction channels against the closed forms, the run so far
        pred = sh.predicted_ledger(t)
        for chan in ("kinetic_friction", "rolling_friction"):
            diff = sh.note(chan, led[chan] - pred[chan], sh.e0)
            assert abs(diff) <= REL * sh.e0, (t, chan, diff)
        # invariants: energy never rises, no channel decreases, no overlap, nobody leaves the box
        assert led["kinetic"] <= e_prev + 1e-12 * sh.e0, (t, kind)
        for chan in channels:
            assert led[chan] >= led_prev[chan] - 1e-15 * sh.e0, (t, chan)
        check_no_overlap(st, sh)
        e_prev, led_prev = led["kinetic"], led
    return sh


def check_no_overlap(st, sh):
    pos, a = st.positions, st.radius
    d = pos[:, None, :] - pos[None, :, :]
    if sh.periodic:
        d -= sh.size * np.rint(d / sh.size)
    sig = a[:, None] + a[None, :]
    gap = (np.hypot(d[..., 0], d[..., 1]) - sig) / sig
    np.fill_diagonal(gap, np.inf)
    sh.note("overlap_sigma", min(gap.min(), 0.0), 1.0)
    assert gap.min() >= -OVERLAP_BUDGET * (1 + 1e-3), gap.min()
    if not sh.periodic:
        x, y = pos.T
        wall = np.minimum.reduce([x - a, sh.size[0] - a - x, y - a, sh.size[1] - a - y]) / a
        assert wall.min() >= -OVERLAP_BUDGET * (1 + 1e-3), wall.min()


# ----------------------------------------------------------------------------- the runs

SIZE = (0.05, 0.05)


def make_sim(collision, substrate, periodic, n, seed, unequal, scheduler="compiled", rolling=False, size=SIZE):
    """``periodic``: True (a periodic box), False (walls at which a pressed sphere stops) or "slide" (walls
    along which a pressed sphere keeps its motion)."""
    sustained_wall = "slide" if periodic == "slide" else "stop"
    periodic = periodic is True
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.6 * A, 1.4 * A, n) if unequal else A
    mass = None
    if unequal:  # unequal masses that do not scale with a³ (a mixture of materials)
        mass = 7850.0 * 4 / 3 * math.pi * radius**3 * rng.uniform(0.5, 2.0, n)
    state = random_state(n, size, rng, radius=radius, mass=mass, speed=0.3, periodic=periodic, rolling=rolling)
    wall_rule = gf.ConstantRestitution(0.9, -0.85, sustained_wall=sustained_wall)
    boundary = gf.Periodic(size) if periodic else gf.Walls(size, rule=wall_rule)
    return gf.Simulation(state, collision, substrate, boundary, scheduler=scheduler)


PAPER = gf.RollingKineticFriction(mu_r=0.0025, mu_k=0.232)
COMBOS = {
    "constant-paper-walls-unequal": (gf.ConstantRestitution(0.9, -0.85), PAPER, False, True),
    "rough-paper-walls": (gf.ConstantRestitution(0.8, 0.5), PAPER, False, False),
    "velocity_dependent-paper-walls-unequal": (gf.VelocityDependentRestitution(), PAPER, False, True),
    "velocity_dependent-paper-periodic": (gf.VelocityDependentRestitution(mu=0.3), PAPER, True, False),
    "constant-force_law-periodic-unequal": (
        gf.ConstantRestitution(0.95, -0.5), gf.RollingKineticFriction(mu_r=0.01, mu_k=0.2, rolling_law="force"),
        True, True),
    "constant-rolling_only-walls": (gf.ConstantRestitution(0.9, 0.2), gf.RollingFriction(mu_r=0.01), False, False),
    "constant-paper-sliding_walls": (gf.ConstantRestitution(0.5, -0.85), PAPER, "slide", False),
}


@pytest.mark.parametrize("combo", list(COMBOS))
def test_stepped_run_matches_independent_shadow(combo):
    collision, substrate, periodic, unequal = COMBOS[combo]
    sim = make_sim(collision, substrate, periodic, n=24, seed=len(combo), unequal=unequal)
    periodic = periodic is True
    sh = step_and_check(sim, until=0.4, max_steps=2500)
    led = sim.ledger
    # the run exercised what it is meant to check
    assert sh.collisions["pair"] >= 20 and led["pair_collisions"] > 0
    if not periodic:
        assert sh.collisions["wall"] >= 5 and led["wall_collisions"] > 0
    assert led["rolling_friction"] > 0
    if isinstance(substrate, gf.RollingKineticFriction):
        assert led["kinetic_friction"] > 0.05 * sh.e0
        assert sim.event_counts["slip_end"] >= 10
    # the projection drops energy whenever the tangential impulse is non-zero (β > −1)
    assert sh.dropped > 0


@pytest.mark.parametrize("walls", [False, "slide"], ids=["stopping_walls", "sliding_walls"])
def test_dense_cooling_run_to_rest(walls):
    """25 unequal spheres in a 4 cm box cooled to rest: squeezes against walls (stopping there or sliding along
    them), doublets, contact clusters, same-time events."""
    sim = make_sim(gf.ConstantRestitution(0.9, -0.85), PAPER, walls, n=25, seed=1, unequal=True, size=(0.04, 0.04))
    sh = step_and_check(sim, until=20.0, max_steps=30000)
    st = sim.state
    assert np.all(st.velocities == 0.0) and np.all(st.spins == 0.0), "not at rest after 20 s"
    assert sim.ledger["kinetic"] == 0.0
    assert sim.event_counts["stop"] >= 25 and sim.event_counts["slip_end"] >= 25
    # the sustained-contact rules (doublets, clusters, clusters at walls) and simultaneous events were followed
    assert sh.collisions["merged"] >= 5 and sh.collisions["cluster"] >= 1 and sh.collisions["wall_cluster"] >= 1
    assert sh.stale_events >= 5


def pressed_at_walls(wall_contact, seed):
    """Spheres along the walls of a 4 cm box, each spinning so that kinetic friction drives it into the
    nearest wall and along it (with some in contact with each other), plus a few free ones."""
    rng = np.random.default_rng(seed)
    size, a, n_side = (0.04, 0.04), A, 3
    pos, vel, spins = [], [], []
    for wall, (nx, ny) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        tx, ty = -ny, nx
        for k in range(n_side):
            along = 0.008 + 2.0 * a * (1 + 1e-12) * k  # touching neighbours along the wall
            x = a if nx == 1 else (size[0] - a if nx == -1 else along)
            y = a if ny == 1 else (size[1] - a if ny == -1 else along)
            pos.append((x + 1e-7 * nx, y + 1e-7 * ny))
            vel.append(rng.normal(0.0, 0.05) * np.array([tx, ty]) - 0.01 * np.array([nx, ny]))
            # a ω × ẑ along the inward normal: the slip u = v − a ω × ẑ points away from the wall
            spins.append(rng.uniform(0.1, 0.3) * np.array([-ny, nx]) / a + rng.normal(0, 0.05, 2) / a)
    free = random_state(4, (0.02, 0.02), rng, speed=0.2, rolling=False)
    pos += list(free.positions + 0.01)
    vel += list(free.velocities)
    spins += list(free.spins)
    state = gf.State(np.array(pos), np.array(vel), np.array(spins), radius=a)
    rule = gf.ConstantRestitution(0.3, -0.5, sustained_wall=wall_contact)
    return gf.Simulation(state, gf.ConstantRestitution(0.5, -0.85), PAPER, gf.Walls(size, rule=rule))


@pytest.mark.parametrize("wall_contact", ["stop", "slide"])
def test_spheres_pressed_against_walls_match_shadow(wall_contact):
    """Spheres driven into the walls by their spin: sustained wall contacts (a sphere or its cluster stopped
    at, or sliding along, the wall) and contact clusters along the walls, followed to rest."""
    sim = pressed_at_walls(wall_contact, seed=3)
    sh = step_and_check(sim, until=5.0, max_steps=20000)
    assert sh.collisions["stopped_at_wall"] >= 4
    assert np.all(sim.state.velocities == 0.0), "not at rest after 5 s"
    assert sim.ledger["wall_collisions"] > 0 and sim.ledger["kinetic_friction"] > 0


@settings(max_examples=full_or(4, 30), deadline=None)
@given(seed=hst.integers(0, 2**31 - 1), combo=hst.sampled_from(sorted(COMBOS)), n=hst.integers(2, 20))
def test_random_runs_match_shadow(seed, combo, n):
    collision, substrate, periodic, unequal = COMBOS[combo]
    sim = make_sim(collision, substrate, periodic, n=n, seed=seed, unequal=unequal)
    step_and_check(sim, until=0.2, max_steps=1500)


def test_state_is_fresh_after_an_event_at_the_same_time():
    """Two mirror-image pairs collide at the same instant; after the second event both have exchanged."""
    s = gf.State([(0.02, 0.05), (0.035, 0.05), (0.02, 0.15), (0.035, 0.15)],
                 [(1.0, 0.0), (0.0, 0.0), (1.0, 0.0), (0.0, 0.0)])
    sim = gf.Simulation(s, gf.ConstantRestitution(1.0, -1.0), gf.NoSubstrate(), gf.Walls((0.2, 0.2)))
    while sim.event_counts["pair"] < 2:
        sim.run(until=1.0, max_events=1)
        sim.state  # read after every event, as a stepping user does
    assert sim.time == pytest.approx(0.01)
    np.testing.assert_allclose(sim.state.velocities[:, 0], [0.0, 1.0, 0.0, 1.0], atol=1e-12)


def test_reference_scheduler_matches_shadow():
    collision, substrate, periodic, unequal = COMBOS["constant-paper-walls-unequal"]
    sim = make_sim(collision, substrate, periodic, n=10, seed=5, unequal=unequal, scheduler="reference")
    sh = step_and_check(sim, until=0.3, max_steps=600)
    assert sh.collisions["pair"] >= 3
