"""The Appendix collision rule as an impulse, projected onto the paper's in-plane model.

For spheres i and j (radii a, masses m, moments of inertia I) touching along the unit vector
n = (r_i − r_j)/|r_i − r_j|, the contact-point velocity is
``v_c = v_i − v_j − (a_i ω_i + a_j ω_j) × n``. The rule imposes ``v_c'·n = −α v_c·n`` and
``v_c',t = −β v_c,t`` (β = −1 smooth, β = +1 perfectly rough). The impulse J on i (−J on j) is

    J_n = −μ (1 + α) v_c·n,    J_t = −(1 + β) v_c,t / K,
    1/μ = 1/m_i + 1/m_j,      K = 1/m_i + 1/m_j + a_i²/I_i + a_j²/I_j,

with ``Δv_i = J/m_i``, ``Δω_i = −a_i n × J / I_i`` (and the mirror for j). For equal masses this
is exactly the Appendix's printed rule; for a wall 1/m_j = 0 and the wall does not rotate.

The paper's model keeps only the in-plane velocity and the horizontal spin. With in-plane n and
horizontal ω, the spin term ``v_r = −(a_i ω_i + a_j ω_j) × n`` is vertical, so the vertical part of
J changes the horizontal spin along t̂ = ẑ × n, and the in-plane tangential part of J would
change the vertical spin ω_z, which the paper drops. These kernels implement that projection:
in-plane momentum is conserved and energy never increases, but it is conserved only for
α = 1, β = −1 (the dropped components carry energy away otherwise). ``P[:, WZ]`` is not touched.
"""

import math

from ..core.kernel import kernel

from ..core.layout import AX, AY, INERTIA, MASS, RADIUS, VX, VY, WX, WY


@kernel
def pair_contact_velocity(P, i, j, nx, ny):
    """Contact velocity components for a pair: (normal v_c·n, in-plane tangential, vertical), m/s."""
    tx = -ny
    ty = nx
    dvx = P[i, VX] - P[j, VX]
    dvy = P[i, VY] - P[j, VY]
    wx = P[i, RADIUS] * P[i, WX] + P[j, RADIUS] * P[j, WX]
    wy = P[i, RADIUS] * P[i, WY] + P[j, RADIUS] * P[j, WY]
    vn = dvx * nx + dvy * ny
    vt = dvx * tx + dvy * ty
    # v_r = −(W × n), vertical component: −(W_x n_y − W_y n_x) = W·t̂
    vz = wx * tx + wy * ty
    return vn, vt, vz


@kernel
def wall_contact_velocity(P, i, nx, ny):
    """Contact velocity components at a wall: (normal, in-plane tangential, vertical), m/s."""
    tx = -ny
    ty = nx
    a = P[i, RADIUS]
    vn = P[i, VX] * nx + P[i, VY] * ny
    vt = P[i, VX] * tx + P[i, VY] * ty
    vz = a * (P[i, WX] * tx + P[i, WY] * ty)
    return vn, vt, vz


@kernel
def pair_impulse(P, i, j, nx, ny, alpha, beta):
    """Apply the projected Appendix rule to spheres i, j with restitutions alpha, beta."""
    vn, vt, vz = pair_contact_velocity(P, i, j, nx, ny)
    if vn >= 0.0:
        return
    mi = P[i, MASS]
    mj = P[j, MASS]
    ai = P[i, RADIUS]
    aj = P[j, RADIUS]
    inv_mu = 1.0 / mi + 1.0 / mj
    k = inv_mu + ai * ai / P[i, INERTIA] + aj * aj / P[j, INERTIA]
    jn = -(1.0 + alpha) * vn / inv_mu
    jt = -(1.0 + beta) * vt / k
    jz = -(1.0 + beta) * vz / k
    tx = -ny
    ty = nx
    jx = jn * nx + jt * tx
    jy = jn * ny + jt * ty
    P[i, VX] += jx / mi
    P[i, VY] += jy / mi
    P[j, VX] -= jx / mj
    P[j, VY] -= jy / mj
    # horizontal spin change from the vertical impulse: Δω = (a jz / I) t̂ for both spheres
    si = ai * jz / P[i, INERTIA]
    sj = aj * jz / P[j, INERTIA]
    P[i, WX] += si * tx
    P[i, WY] += si * ty
    P[j, WX] += sj * tx
    P[j, WY] += sj * ty


@kernel
def wall_impulse(P, i, nx, ny, alpha, beta):
    """Apply the projected Appendix rule for sphere i against an immovable wall (normal into the box)."""
    vn, vt, vz = wall_contact_velocity(P, i, nx, ny)
    if vn >= 0.0:
        return
    m = P[i, MASS]
    a = P[i, RADIUS]
    k = 1.0 / m + a * a / P[i, INERTIA]
    jn = -(1.0 + alpha) * vn * m
    jt = -(1.0 + beta) * vt / k
    jz = -(1.0 + beta) * vz / k
    tx = -ny
    ty = nx
    P[i, VX] += (jn * nx + jt * tx) / m
    P[i, VY] += (jn * ny + jt * ty) / m
    s = a * jz / P[i, INERTIA]
    P[i, WX] += s * tx
    P[i, WY] += s * ty


@kernel
def coulomb_capped_beta(beta0, mu, e, vn, vt, vz, reduced_k):
    """Walton's tangential restitution: min(β0, −1 + μ (1 + e) μ* K |v_n| / |v_c,t|).

    ``reduced_k`` is μ* K (= 1 + 1/q = 7/2 for equal solid spheres and for a sphere at a wall);
    the cap keeps the tangential impulse within the Coulomb cone |J_t| ≤ μ |J_n|.
    """
    vct = math.sqrt(vt * vt + vz * vz)
    if vct == 0.0:
        return beta0
    b = -1.0 + mu * (1.0 + e) * reduced_k * abs(vn) / vct
    return b if b < beta0 else beta0


@kernel
def _pressed(an, vn_after, t_contact):
    """True if a normal relative acceleration ``an`` (< 0: pressing) brings a bounce back within t_contact."""
    return an < 0.0 and 2.0 * vn_after < -an * t_contact


@kernel
def sustained_contact(P, i, j, nx, ny, vn_after, t_contact, t, tlast):
    """Merge a pair in sustained contact into a rigid doublet; True if it did.

    The model's collisions are instantaneous and binary, and each sphere feels its own substrate
    acceleration. A real collision lasts ``t_contact`` (s; ~1e-5 s for steel), so two situations
    are contacts that last, which binary collisions cannot represent and which otherwise give an
    endless cascade of ever smaller bounces (an inelastic collapse):

    * **pressed**: the substrate accelerations press the touching pair together (relative normal
      acceleration A_n < 0) and the rebound ``vn_after`` (m/s) would bring it back within
      ``t_contact`` (2 v_n'/|A_n| < t_contact), or both spheres already collided less than
      ``t_contact`` ago;
    * **multi-body**: both spheres collided less than ``t_contact`` ago and the collision is
      dissipative (v_n' < |v_n|): the collisions overlap in time and form one multi-body contact.
      The sequence of binary collisions of such a contact converges to a common motion of its
      spheres when it does not end by itself (the inelastic collapse); the contact is resolved at
      once as that limit. Elastic collisions (v_n' = |v_n|) are never merged.

    ``t_contact = 0`` disables both; the event loop still ends a pressed cascade whose next bounce
    would come within its time resolution ``collapse_dt``
    (:func:`granframe.engine.clusters.unresolved_pair_bounce`). The pair is given a common velocity
    (mass-weighted mean) and a common a ω (mean weighted by I/a²), so that it moves on as one rigid
    doublet under identical substrate forces (momenta Σ m v and Σ (I/a) ω kept, the energy never
    increased); the event loop then extends that common motion to the spheres pressed against it
    or approaching it (a contact cluster, :mod:`granframe.engine.clusters`). The accelerations used
    are those of the segments that led to the collision.
    """
    if t_contact <= 0.0:
        return False
    vn = (P[i, VX] - P[j, VX]) * nx + (P[i, VY] - P[j, VY]) * ny
    an = (P[i, AX] - P[j, AX]) * nx + (P[i, AY] - P[j, AY]) * ny
    recent = t - tlast[i] < t_contact and t - tlast[j] < t_contact
    pressed = an < 0.0 and (recent or 2.0 * vn_after < -an * t_contact)
    multi_body = recent and vn_after < -vn
    if not (pressed or multi_body):
        return False
    merge_pair(P, i, j)
    return True


@kernel
def merge_pair(P, i, j):
    """One velocity (mass-weighted mean) and one a ω (mean weighted by I/a²) for spheres i and j, taken
    relative to i (the two-sphere case of :func:`granframe.engine.clusters.merge_rigid`)."""
    mi = P[i, MASS]
    mj = P[j, MASS]
    ki = P[i, INERTIA] / P[i, RADIUS] ** 2
    kj = P[j, INERTIA] / P[j, RADIUS] ** 2
    for c in (VX, VY):
        v = P[i, c] + mj * (P[j, c] - P[i, c]) / (mi + mj)
        P[i, c] = v
        P[j, c] = v
    for c in (WX, WY):
        wi = P[i, RADIUS] * P[i, c]
        w = wi + kj * (P[j, RADIUS] * P[j, c] - wi) / (ki + kj)
        P[i, c] = w / P[i, RADIUS]
        P[j, c] = w / P[j, RADIUS]


@kernel
def sustained_wall(P, i, nx, ny, vn_after, t_contact, slide):
    """A sphere pressed against a wall stops there (``slide`` False) or slides along it (True); True if so.

    The wall analogue of :func:`sustained_contact`. If the substrate acceleration pushes the
    touching sphere into the wall (A·n < 0) so hard that the next bounce would come after
    2 v_n'/|A·n| < ``t_contact`` (s), the contact lasts:

    * ``slide`` False — the sphere joins the immovable wall: v = 0 and ω = 0 (ω_z is left alone);
    * ``slide`` True — a smooth, perfectly inelastic sustained contact: the wall takes the normal
      velocity v·n and the spin about the wall's tangent t̂ = ẑ × n (the spin with which the sphere
      rolls into the wall), so that the slip velocity u = v − a ω × ẑ has no normal part either
      (u·n = v·n − a ω·t̂). The sphere keeps its velocity along the wall (v·t̂, so the momentum
      along the wall is kept) and its spin ω·n; the substrate then accelerates it along the wall
      only (kinetic friction along −û, rolling resistance along −v̂), so it slides and rolls along
      the wall under the substrate law until it stops or meets something. The smooth wall exerts
      no friction and no torque. Energy removed: ½ m (v·n)² + ½ I (ω·t̂)², never negative.

    Returns True if the contact was sustained.
    """
    if t_contact <= 0.0:
        return False
    an = P[i, AX] * nx + P[i, AY] * ny
    if not _pressed(an, vn_after, t_contact):
        return False
    if not slide:
        P[i, VX] = 0.0
        P[i, VY] = 0.0
        P[i, WX] = 0.0
        P[i, WY] = 0.0
        return True
    slide_along_wall(P, i, nx, ny)
    return True


@kernel
def slide_along_wall(P, i, nx, ny):
    """Take from sphere i the normal velocity v·n and the spin ω·t̂ (t̂ = ẑ × n) that rolls it into
    the wall of normal n: the smooth, perfectly inelastic sustained wall contact of
    :func:`sustained_wall`, after which the slip has no normal part either."""
    vn = P[i, VX] * nx + P[i, VY] * ny
    P[i, VX] -= vn * nx
    P[i, VY] -= vn * ny
    wt = P[i, WY] * nx - P[i, WX] * ny  # ω·t̂ with t̂ = ẑ × n = (−n_y, n_x)
    P[i, WX] += wt * ny
    P[i, WY] -= wt * nx


@kernel
def sustained_wall_contact(P, i, nx, ny, vn_after, t_contact):
    """Stop a sphere pressed against a wall: :func:`sustained_wall` with ``slide`` False. True if it did."""
    return sustained_wall(P, i, nx, ny, vn_after, t_contact, False)
