"""The paper's claims as data: what the paper says, its number and the tolerance, and the criterion.

Each :class:`Claim` names the measurement (:mod:`granframe.paper.measures`) that decides it. A claim
with a number is *reproduced* when the measured value lies within the stated tolerance of the
paper's, *qualitative* when it does not but the claim's qualitative criterion (sign, ordering or
shape) holds, and *not reproduced* otherwise. A claim without a number (a statement) is reproduced
when its criterion holds. Nothing decided by the start conditions counts as a claim: such items
(:data:`START`) and the consistency checks of the model against itself (:data:`CHECKS`) are listed
apart. A claim needing runs the plan does not have (quick mode) is *not decided*.
"""

from __future__ import annotations

import math
from typing import Callable

import attrs

from . import appendix as A
from . import measures as M
from .runs import FIG6_TIMES, SPEED_TIMES

REPRODUCED, QUALITATIVE, NOT_REPRODUCED, NOT_DECIDED = "reproduced", "qualitative", "not reproduced", "not decided"
PASS, FAIL = "pass", "fail"


@attrs.frozen
class Tolerance:
    """Allowed deviation from the paper's value: the largest of ``relative`` × |paper|, ``absolute`` (the
    claim's unit) and ``seeds`` × the seed standard deviation (the paper shows one run); or, with
    ``factor``, a ratio measured/paper within [1/factor, factor] (times read from logarithmic axes)."""

    relative: float = 0.0
    absolute: float = 0.0
    seeds: float = 2.0
    factor: float | None = None
    why: str = ""

    def width(self, paper: float, spread: float) -> float:
        return max(self.relative * abs(paper), self.absolute, self.seeds * spread)

    def allows(self, paper: float, value: float, spread: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.factor is not None:
            return value > 0 and max(value / paper, paper / value) <= self.factor
        return abs(value - paper) <= self.width(paper, spread)

    def describe(self, paper: float, spread: float, unit: str) -> str:
        if self.factor is not None:
            return f"× / ÷ {self.factor:.3g}"
        parts = [f"{self.relative:.0%}" if self.relative else "", "absolute" if self.absolute else "",
                 f"{self.seeds:g} σ_seeds" if self.seeds and spread > 0 else ""]
        return f"± {self.width(paper, spread):.3g} {unit}".rstrip() + " (" + " or ".join(p for p in parts if p) + ")"


@attrs.frozen
class Claim:
    """One claim of the paper. ``statement`` may hold ``{paper}`` and ``{unit}``; ``criterion`` is the
    statement's criterion, or the qualitative criterion of a number; ``needs`` — (sizes with walls,
    periodic sizes) the plan must contain for the claim to be decided. For a table the number compared is
    the largest deviation from the printed values (paper: 0)."""

    id: str
    figure: str
    statement: str
    measure: Callable
    criterion: str
    paper: float | None = None
    unit: str = ""
    tolerance: Tolerance | None = None
    needs: tuple = ((), ())
    paper_label: str = ""  #: shown instead of the number (e.g. when the number is a deviation from a table)

    @property
    def text(self) -> str:
        return self.statement.format(paper=self.paper, unit=self.unit)

    def decidable(self, plan) -> bool:
        walls = set(plan.sizes) | {500, plan.big}
        periodic = set(plan.periodic_sizes) | {plan.big}
        return set(self.needs[0]) <= walls and set(self.needs[1]) <= periodic


#: a time printed as "≈ t" or "at t" in the text: 25 % (or two seed standard deviations)
TEXT_TIME = Tolerance(relative=0.25, why="a time the text gives as ≈ t")
#: a number printed from one run of the paper: 10 % (or two seed standard deviations)
PRINTED = Tolerance(relative=0.10, why="a number the paper prints for its single run")
#: the longest arrow of a coarse-grained field is a maximum over noisy cells: 20 % (or 2 σ_seeds)
ARROW = Tolerance(relative=0.20, why="the largest of 100 noisy cell means")
#: "~10^k s" read from a logarithmic axis: half a decade
LOG_AXIS = Tolerance(factor=10**0.5, seeds=0.0, why="'~10^k s' on a logarithmic axis")
#: two times that "coincide" on a logarithmic axis: one interval of the rate grid (10 per decade)
COINCIDE = Tolerance(factor=10**0.1, seeds=0.0, why="one interval of the rate grid")
#: values printed to three decimals
THREE_DECIMALS = Tolerance(absolute=0.0015, seeds=0.0, why="printed to three decimals")
#: a mean over collisions in the paper's 200-sphere runs
RUN_AVERAGE = Tolerance(absolute=0.02, why="a run average printed to three decimals")

CLAIMS = (
    Claim("C1", "5, 3, 12, 13", "With friction and walls the spheres accumulate at walls and corners: 6 d_average/L "
          "ends well below 1 and below the frictionless run; without friction it stays near 1.", M.wall_accumulation,
          f"friction final 6d/L < {M.C1_LIMIT:g} and < the frictionless final; frictionless within 1 ± 0.1 at all "
          "times"),
    Claim("C2", "8, 10", "n_slip is largest at t ≈ {paper} {unit}.", M.slip_peak_time, "within a factor 2",
          0.06, "s", TEXT_TIME),
    Claim("C3", "11, 8", "The maximum of −dE/dt coincides with the maximum of n_slip (ratio of the two times "
          "{paper}).", M.rate_peak_at_slip_peak, "at the n_slip peak −dE/dt is within 20 % of its maximum",
          1.0, "", COINCIDE),
    Claim("C4", "8, 10", "The slip-dominated window n_slip > n_roll lasts up to t = {paper} {unit}; later almost all "
          "moving spheres roll.", M.slip_window_end, "a window n_slip > n_roll in every seed, and n_roll/n_move ≥ 0.9 "
          "at 1 s", 0.29, "s", TEXT_TIME),
    Claim("C5", "10", "Translational, rotational and total energy curves coincide except while n_slip > n_roll; the "
          "disparity is largest at t ≈ {paper} {unit}.", M.energy_disparity,
          "the disparity inside the window exceeds twice its 90th percentile outside", 0.06, "s", TEXT_TIME),
    Claim("C6", "9", "Slipping spheres are on average closer to the walls than rolling ones.", M.slip_near_walls,
          "time-averaged 6d/L(slip) − 6d/L(roll) < 0 in the seed mean and in a majority of seeds"),
    Claim("C7", "7", "Once the flow to the walls sets in, T_g near the walls (within 3 d) falls below T_g away from "
          "them.", M.temperature_near_walls, "⟨ln(T_near/T_away)⟩ < 0 after the flow onset (seed mean)"),
    Claim("C8", "19", "P(v) is Maxwell–Boltzmann for t ≤ 0.06 s, departs from it for t ≥ 0.07 s and ends "
          "exponential or a power law.", M.speed_distribution, f"over the N = 500 runs of every seed: median KS p of "
          f"the runs > 0.05 at {SPEED_TIMES[1]:g} s (as one run shows it), KS p of the pooled shape < 0.01 at "
          f"{SPEED_TIMES[2]:g} s, best AIC at {SPEED_TIMES[-1]:g} s exponential or power law"),
    Claim("C9", "Appendix", "Particle–wall collisions dissipate more per collision than particle–particle ones.",
          M.wall_dissipates_more, "wall > pair for the slip fraction and for the total fraction"),
    Claim("C10a", "3", "N = 500 with walls comes to rest at t = {paper} {unit}.", M.rest_time(500),
          "the larger system stops sooner", 8.64, "s", PRINTED),
    Claim("C10b", "4", "N = 1600 with walls comes to rest at t = {paper} {unit}.", M.rest_time(1600),
          "the larger system stops sooner", 2.79, "s", PRINTED, ((1600,), ())),
    Claim("C10c", "17", "N = 1600 in the periodic box comes to rest at t = {paper} {unit}.", M.periodic_rest_time,
          "later than with walls, as in the paper", 3.49, "s", PRINTED, ((1600,), (1600,))),
    Claim("C11a", "16, 17, S2", "Periodic box: clustering appears as the system cools.",
          M.periodic_clustering_appears, "dispersion index and mean cluster size at rest above their start values "
          "for every N"),
    Claim("C11b", "16, 17, S2", "Periodic box: clustering becomes more pronounced with increasing N.",
          M.periodic_clustering_grows, "the weight-average cluster size at rest relative to the homogeneous start of "
          "the same N (seed mean) increases monotonically with N; the start's own cluster size rises with N, against "
          "the criterion", needs=((), (200, 500, 1000, 1600))),
    Claim("C12", "18", "Without walls the kinetic energy and the numbers of slipping, rolling and moving spheres "
          "barely change.", M.walls_barely_matter, "max |ΔE/E0| ≤ 0.1 and max |Δn|/N ≤ 0.1 (periodic − walls)",
          needs=((1600,), (1600,))),
    Claim("C13", "4, S1", "Accumulation at the walls is seen for every system size (50–1600).",
          M.accumulation_all_sizes, f"final 6d/L more than {M.C13_STANDARD_ERRORS:g} standard errors below 1 "
          "(a uniform spread) for every N",
          needs=((50, 100, 200, 500, 1000, 1600), ())),
    Claim("C14a", "6", f"The longest arrow of the coarse-grained velocity field at {FIG6_TIMES[1]:g} s is "
          "{paper} {unit}.", M.field_arrow(FIG6_TIMES[1]), "within a factor 2", 0.082, "m/s", ARROW),
    Claim("C14b", "6", f"The longest arrow of the coarse-grained velocity field at {FIG6_TIMES[2]:g} s is "
          "{paper} {unit}.", M.field_arrow(FIG6_TIMES[2]), "within a factor 2", 0.02, "m/s", ARROW),
    Claim("C15", "8", "Near ~{paper} {unit} the number of rolling spheres is minimal.", M.rolling_minimum,
          "within a decade", 0.1, "s", LOG_AXIS),
    Claim("C16", "14, 15", "With constant restitution and no friction the spheres tend to flow to the corners and "
          "walls, for elastic and inelastic walls.", M.constant_restitution_walls,
          "both final 6d/L below the velocity-dependent frictionless value and below 0.9"),
    Claim("C17", "5, 6", "The flow to the walls sets in at t ≈ {paper} {unit} (no distinct flow until then).",
          M.flow_onset, "within a factor 3", 0.6, "s", TEXT_TIME),
    Claim("T1", "Table I", "Table I, analytic rows: ⟨ΔE/E⟩ for normal impact and equal spins: "
          + ", ".join(f"{v:g}" for v in A.PAPER_TABLE_I.values()) + ".", M.table1_printed, "—", 0.0, "",
          THREE_DECIMALS, paper_label="printed values"),
    Claim("T1b", "Table I", "Table I, '200-particle simulation' rows: "
          + ", ".join(f"{v:g} for (α, β) = ({a:g}, {b:g})" for (a, b), v in A.PAPER_TABLE_I_SIMULATION.items())
          + ".", M.table1_runs, "the rows ordered as printed", 0.0, "", RUN_AVERAGE, paper_label="printed values"),
    Claim("T2", "Table II", "Table II (wall): ⟨ΔE/E⟩ for normal impact and the general case: "
          + ", ".join(f"{v:g}" for v in A.PAPER_TABLE_II.values()) + ".", M.table2_printed, "—", 0.0, "",
          THREE_DECIMALS, paper_label="printed values"),
)


@attrs.frozen
class Check:
    """An item listed apart from the claims: a consistency check of the model against itself, or a
    property of the start that the start conditions settle."""

    id: str
    what: str
    measure: Callable


START = (
    Check("S1", "Fig. 6: the longest arrow of the field at t = 0 (the start is calibrated on it)", M.start_arrow),
    Check("S2", "Fig. 8: almost all spheres roll up to ~1e-3 s (every sphere rolls at t = 0, by the start)",
          M.rolling_at_start),
    Check("S3", "Fig. 19: P(v) is Maxwell–Boltzmann at t = 0 (the thermalised start)", M.maxwell_at_start),
)

CHECKS = (
    Check("K1", "Table II: closed form (A10)–(A12) = direct simulation with the engine's kernels (1e-9) = exact "
          "fractions (1e-12)", M.table2_closed_form_is_the_simulation),
    Check("K2", "Table I: closed form (A7)–(A9) with c = (1+β)/(1+q) = direct simulation with the engine's kernels "
          "(1e-6)", M.table1_closed_form_is_the_simulation),
    Check("K3", "Energy ledger: initial = kinetic + Σ channels in every run (1e-9 E0; holds by construction)",
          M.ledger_balance),
)


def verdict(claim: Claim, measured: M.Measured) -> str:
    """reproduced / qualitative / not reproduced (see the module docstring)."""
    if claim.paper is None:
        return REPRODUCED if measured.holds else NOT_REPRODUCED
    if claim.tolerance.allows(claim.paper, measured.value, measured.spread):
        return REPRODUCED
    return QUALITATIVE if measured.holds else NOT_REPRODUCED


def evaluate(plan, results, rows1, rows2) -> dict:
    """{"claims": [...], "start": [...], "checks": [...]}: one row (dict) per claim and per listed item."""
    ctx = M.Context(plan, results, rows1, rows2)
    rows = []
    for c in CLAIMS:
        row = {"id": c.id, "figure": c.figure, "statement": c.text, "criterion": c.criterion,
               "paper": c.paper_label or ("" if c.paper is None else c.paper), "unit": c.unit}
        if not c.decidable(plan):
            rows.append({**row, "measured": "(needs runs of the full plan)", "value": "", "spread": "",
                         "tolerance": "", "verdict": NOT_DECIDED})
            continue
        m = c.measure(ctx, c)
        tol = "—" if c.tolerance is None else c.tolerance.describe(c.paper, m.spread, c.unit)
        rows.append({**row, "measured": m.text, "value": "" if m.value is None else m.value, "spread": m.spread,
                     "tolerance": tol, "verdict": verdict(c, m)})
    listed = {}
    for key, items in (("start", START), ("checks", CHECKS)):
        listed[key] = []
        for item in items:
            m = item.measure(ctx, item)
            listed[key].append({"id": item.id, "statement": item.what, "measured": m.text,
                                "verdict": PASS if m.holds else FAIL})
    return {"claims": rows, **listed}
