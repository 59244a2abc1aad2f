"""Contact clusters: sustained contacts that take the touching spheres along, and what they cure.

References, none taken from the engine:

* the rigid merge against closed forms: one velocity V = Σ m v / Σ m and one a ω,
  W = Σ (I/a²) a ω / Σ (I/a²); Σ m v and Σ (I/a) ω kept; energy removed exactly
  Σ ½ m |v − V|² + Σ ½ (I/a²) |a ω − W|² (the decomposition of the kinetic energy about the
  means), never negative;
* the documented join criterion on hand-made cases (approach, press, rigid, recede, pull);
* physics runs from the soak (benchmarks/soak.py) that failed before contact clusters: dense
  packings with sustained contacts and no substrate that ended in an inelastic collapse, dense pressed
  packings that drifted into overlaps of 7–8e-9 of the contact distance (so that the engine refused its
  own final state as a start), and runs in which merging pairs only (without clusters) gave event
  storms of 10⁵ events or a collapse at t = 1e-12 s. Each must now run 1 s with no collapse, overlaps
  below 1e-9 σ, a monotone ledger and a few thousand events, and end in a state the engine accepts;
  likewise a touching row of nearly perfectly inelastic, rough spheres, which ground to a collapse;
* the reference scheduler, which finds the clusters by looking at every sphere, on one of them;
* elastic collisions are never merged: an elastic gas runs bit-identically with t_contact on or off.

Cost: ~40 s (a few event loops, shared with other tests; the runs take milliseconds).
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import granframe as gf
from granframe.core import layout as L
from granframe.engine.clusters import joins_cluster, merge_rigid

from conftest import energy

SOAK = Path(__file__).resolve().parents[1] / "benchmarks" / "soak.py"


def _soak():
    spec = importlib.util.spec_from_file_location("granframe_soak_clusters", SOAK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ----------------------------------------------------------------------------- the rigid merge


@st.composite
def bodies(draw):
    n = draw(st.integers(2, 7))
    f = st.floats(-1.0, 1.0)
    radius = np.array([draw(st.floats(1e-3, 5e-3)) for _ in range(n)])
    mass = np.array([draw(st.floats(1e-4, 1e-2)) for _ in range(n)])
    v = np.array([[draw(f), draw(f)] for _ in range(n)])
    aw = np.array([[draw(f), draw(f)] for _ in range(n)])
    P = gf.State(np.arange(2 * n, dtype=float).reshape(n, 2), v, aw / radius[:, None], radius=radius,
                 mass=mass).table.copy()
    P[:, L.INERTIA] *= np.array([draw(st.floats(0.5, 1.5)) for _ in range(n)])  # any I, not only 2/5 m a²
    order = np.array(draw(st.permutations(range(n))), dtype=np.int64)
    return P, order[: draw(st.integers(2, n))]


@given(bodies())
def test_merge_rigid_closed_forms(case):
    P, members = case
    m, a, inertia = P[members, L.MASS], P[members, L.RADIUS], P[members, L.INERTIA]
    v, aw = P[members, L.VX:L.VY + 1], a[:, None] * P[members, L.WX:L.WY + 1]
    k = inertia / a**2
    V = (m[:, None] * v).sum(0) / m.sum()
    W = (k[:, None] * aw).sum(0) / k.sum()
    removed = 0.5 * (m * ((v - V) ** 2).sum(1)).sum() + 0.5 * (k * ((aw - W) ** 2).sum(1)).sum()
    P2 = P.copy()
    merge_rigid(P2, np.ascontiguousarray(members[:, None]), 0, len(members))
    scale = np.abs(v).sum() + np.abs(aw).sum()
    np.testing.assert_allclose(P2[members, L.VX:L.VY + 1], np.broadcast_to(V, v.shape), rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(a[:, None] * P2[members, L.WX:L.WY + 1], np.broadcast_to(W, v.shape), rtol=0,
                               atol=1e-14 * scale)
    p_scale = (m[:, None] * np.abs(v)).sum()
    np.testing.assert_allclose((m[:, None] * P2[members, L.VX:L.VY + 1]).sum(0), (m[:, None] * v).sum(0), rtol=0,
                               atol=1e-14 * p_scale)
    l_scale = (inertia[:, None] / a[:, None] * np.abs(P[members, L.WX:L.WY + 1])).sum()
    np.testing.assert_allclose((inertia[:, None] / a[:, None] * P2[members, L.WX:L.WY + 1]).sum(0),
                               (inertia[:, None] / a[:, None] * P[members, L.WX:L.WY + 1]).sum(0), rtol=0,
                               atol=1e-14 * l_scale)
    assert energy(P) - energy(P2) == pytest.approx(removed, rel=1e-9, abs=1e-14 * energy(P))
    others = np.setdiff1d(np.arange(P.shape[0]), members)
    np.testing.assert_array_equal(P2[others], P[others])
    # spheres already moving as one are left exactly as they are
    P3 = P2.copy()
    merge_rigid(P3, np.ascontiguousarray(members[:, None]), 0, len(members))
    np.testing.assert_allclose(P3, P2, rtol=1e-15, atol=0)


# ----------------------------------------------------------------------------- who joins


def _joins(dv=(0.0, 0.0), da=(0.0, 0.0), dw=(0.0, 0.0), rigid_only=False):
    """The sphere sits at +x of the member (d = (σ, 0)); dv, da, dw are its motion minus the member's."""
    return joins_cluster(0.005, 0.0, dv[0], dv[1], da[0], da[1], dw[0], dw[1], 0.1, 1.0, rigid_only)


def test_join_criterion():
    assert _joins(dv=(-1e-3, 0.0))  # approaches the member
    assert not _joins(dv=(1e-3, 0.0))  # recedes
    assert _joins(dv=(0.0, 0.05), da=(-0.5, 0.0))  # pressed against it at zero approach speed
    assert not _joins(dv=(0.0, 0.05), da=(0.5, 0.0))  # pulled away
    assert not _joins(dv=(0.0, 0.05))  # merely touching, sliding past
    assert _joins()  # moves as one with it
    assert not _joins(dw=(1e-3, 0.0))  # same velocity, other spin: not one body
    assert _joins(dv=(-1e-15, 0.0))  # round-off (< 1e-12 of the speeds) counts as no approach
    # at walls only the rigid body a sphere belongs to comes along
    assert _joins(rigid_only=True)
    assert not _joins(dv=(-1e-3, 0.0), rigid_only=True)
    assert not _joins(dv=(0.0, 0.0), da=(-0.5, 0.0), rigid_only=True)


# ----------------------------------------------------------------------------- what clusters cure

CURED = {
    # sustained contacts, no substrate, dense: an inelastic collapse at t = 0.069 s (soak 1:29) and 0.135 s (2:70)
    "collapse_no_substrate": {
        "collision": {"type": "constant", "t_contact": 1e-05, "alpha": 0.0034694993186785705,
                      "beta": -0.2656653412324992}, "substrate": {"type": "none"}, "periodic": False,
        "walls": {"type": "walls", "alpha": 0.8022557423616987, "beta": 0.13746108979198413},
        "sides": 8.46611645196618, "radius": 0.0025, "unequal": True, "layout": "dense", "n": 56,
        "state_seed": 2629394933, "speed": 0.3344607536899421},
    "collapse_no_substrate_rough": {
        "collision": {"type": "constant", "t_contact": 1e-05, "alpha": 0.034446757360526936,
                      "beta": 0.7030695804547127}, "substrate": {"type": "none"}, "periodic": False,
        "walls": {"type": "walls", "alpha": 0.2601407429163948, "beta": 0.789146776561521},
        "sides": 11.959884445088685, "radius": 0.0025, "unequal": True, "layout": "dense", "n": 49,
        "state_seed": 374284337, "speed": 0.24585416812842154},
    # dense pressed packings: overlaps of 6.5e-9 (1:10) and 8.2e-9 (2:82) of the contact distance
    "overlap_pressed_unequal": {
        "collision": {"type": "constant", "t_contact": 1e-05, "alpha": 0.18387744182574384,
                      "beta": -0.32949752763169515},
        "substrate": {"type": "rolling_kinetic", "mu_r": 0.0017956069053230808, "mu_k": 0.1486214498558569},
        "periodic": False, "walls": {"type": "walls", "alpha": 0.7453787578815888, "beta": 0.14151050329940174},
        "sides": 11.315394362746456, "radius": 0.0025, "unequal": True, "layout": "dense", "n": 24,
        "state_seed": 257426259, "speed": 0.3343686092243555},
    "overlap_pressed_fast": {
        "collision": {"type": "constant", "t_contact": 1e-05, "alpha": 0.2519786744615925,
                      "beta": 0.20666738041874422},
        "substrate": {"type": "rolling_kinetic", "mu_r": 0.006263608709406593, "mu_k": 0.17881000565191912},
        "periodic": False, "walls": {"type": "walls", "alpha": 0.6659913026996852, "beta": -0.5054296561931337},
        "sides": 10.438572576410953, "radius": 0.0025, "unequal": False, "layout": "dense", "n": 33,
        "state_seed": 4129610972, "speed": 0.9097231883599471},
    # merging pairs only: a collapse at t = 1e-12 s in a touching row (1:14), 1.7e5 events in a dense box (1:8)
    "pairwise_collapse_row": {
        "collision": {"type": "velocity_dependent", "t_contact": 1e-05, "e0": 0.7680034620677773,
                      "beta0": 0.01104809709114174, "mu": 0.8132535502236622},
        "substrate": {"type": "rolling", "mu_r": 0.0011118867011866698}, "periodic": False,
        "walls": {"type": "walls", "alpha": 0.9783536859576396, "beta": 0.960868001813},
        "sides": 10.797314429334865, "radius": 0.0025, "unequal": True, "layout": "row", "n": 49,
        "state_seed": 455195743, "speed": 0.01824067010258826},
    "pairwise_storm_dense": {
        "collision": {"type": "constant", "t_contact": 1e-05, "alpha": 0.9343959488359153,
                      "beta": 0.3574570757173352}, "substrate": {"type": "rolling", "mu_r": 0.006124189859435347},
        "periodic": False, "walls": {"type": "walls", "alpha": 0.08960365361652822, "beta": 0.09959260838792261},
        "sides": 9.591469499849335, "radius": 0.0025, "unequal": False, "layout": "dense", "n": 54,
        "state_seed": 3740912481, "speed": 1.813963226302376},
}


@pytest.mark.parametrize("case", list(CURED))
def test_sustained_contact_runs_end_cleanly(case):
    soak = _soak()
    p = {"index": 0, "seed": 0, **CURED[case]}
    r = soak.run_checked(p, 1.0)
    r["params"] = p
    assert soak.verdicts(r) == [] and r["error"] == "", (soak.verdicts(r), r["error"])
    assert r["overlap"] <= 1e-9 and r["channel_drop"] == 0.0 and r["energy_rise"] == 0.0
    assert r["events"] < 10_000, r["events"]  # no event storm
    # the engine accepts the state it ends in as a new start
    sim = soak.build(p)
    sim.run(until=1.0)
    again = gf.Simulation(sim.state, sim.collision, sim.substrate, sim.boundary)
    assert again.n == sim.n


@pytest.mark.parametrize("substrate", [{"type": "rolling_kinetic", "mu_r": 0.0025, "mu_k": 0.232}, {"type": "none"}])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_touching_row_of_nearly_perfectly_inelastic_rough_spheres(substrate, seed):
    """11 spheres in a touching row, α = 0.01, β = 0.99: pair by pair they used to collapse at t ≈ 2e-13 s or
    grind through 1.5e5–2.8e5 events in 0.05 s; as a cluster the row moves on as one body."""
    soak = _soak()
    p = {"index": 0, "seed": 0, "collision": {"type": "constant", "t_contact": 1e-5, "alpha": 0.01, "beta": 0.99},
         "substrate": substrate, "periodic": False, "walls": {"type": "walls", "alpha": 0.5, "beta": 0.9},
         "sides": 12.0, "radius": 0.0025, "unequal": False, "layout": "row", "n": 11, "state_seed": seed,
         "speed": 0.3}
    sim = soak.build(p)
    sim.run(until=0.05)
    assert sum(sim.event_counts.values()) < 200
    assert abs(sim.ledger["balance"]) <= 1e-12 * sim.initial_energy


def test_reference_scheduler_finds_the_same_clusters():
    soak = _soak()
    p = {"index": 0, "seed": 0, **CURED["overlap_pressed_unequal"]}
    compiled = soak.build(p)
    start = compiled.state
    reference = gf.Simulation(start, compiled.collision, compiled.substrate, compiled.boundary, scheduler="reference")
    for sim in (compiled, reference):
        sim.run(until=0.3)
    assert compiled.event_counts["pair"] == reference.event_counts["pair"] > 100
    a, b = compiled.state, reference.state
    np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-9 * 0.005)
    np.testing.assert_allclose(b.velocities, a.velocities, rtol=0, atol=1e-9)
    for name in L.LEDGER_NAMES:
        assert reference.ledger[name] == pytest.approx(compiled.ledger[name], rel=1e-9, abs=1e-15)


def test_elastic_collisions_are_never_merged():
    """An elastic gas in a dense box: t_contact on or off gives the same trajectory, bit for bit."""
    rng = np.random.default_rng(4)
    start = gf.lattice_state(120, size=(0.08, 0.08), radius=0.0025, rms_speed=0.5, seed=4)
    state = gf.State(start.positions, start.velocities, rng.normal(size=(120, 2)) * 50.0, radius=0.0025)
    tables = []
    for t_contact in (1e-5, 0.0):
        rule = gf.ConstantRestitution(1.0, -1.0, t_contact=t_contact)
        sim = gf.Simulation(state, rule, gf.NoSubstrate(), gf.Walls((0.08, 0.08), rule=rule))
        sim.run(max_events=20_000)
        tables.append(sim.state.table)
    np.testing.assert_array_equal(tables[0], tables[1])
