"""granframe against soft-sphere DEM (LAMMPS GRANULAR): two-sphere impacts and a small cooling run.

Writes ``docs/cross-validation.md`` and its figures (``docs/cross-validation/*.png``) with the
commit it ran at; prints every figure it writes. Run from a checkout with the ``lammps`` extra::

    python benchmarks/lammps_cooling.py                 # ~10 min on 2 shared cores
    python benchmarks/lammps_cooling.py --quick         # two DEM resolutions, shorter run (~3 min)

Cooling run: N spheres (d = 5 mm, steel) at area fraction ≈ 0.16 in a square box with walls,
random non-overlapping positions, Gaussian velocities (zero total momentum, rms ``--rms`` m/s),
all rolling; smooth sphere–sphere and sphere–wall contacts (restitution 0.9 requested); kinetic
friction μ_k = 0.232 with the floor; rolling resistance as a torque μ_roll m g a in the DEM (SDS
rolling model at its Coulomb limit), i.e. granframe's ``rolling_law = "force"`` with μ_r = μ_roll.
granframe is given the DEM's measured restitution at each (E, dt) (a separate single impact), so
the two differ only by what the models themselves do differently. The DEM is run at several
stiffnesses E and time steps dt (contact time t_c ∝ E^(-2/5), dt ≈ t_c/60) to show convergence.
The system is chaotic: single trajectories separate after a few collisions whatever the model, so
the comparison is of E(t), n_slip(t) and the time to rest, set beside the spread of granframe runs
whose start velocities are perturbed by 1e-4 of themselves — the size of the DEM–model difference
of one collision (the two-sphere cases).

Observables (both models, same definitions): E(t) = in-plane kinetic energy (translation +
horizontal spin; the DEM's vertical parts are listed apart), n_slip(t) = spheres whose floor
contact slips faster than 1 mm/s, t_rest(ε) = first sampling time with E/E0 < ε.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import granframe as gf

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lammps_dem as dem  # noqa: E402

RADIUS = 0.0025  #: m
MU_K = 0.232
U_SLIP = 1e-3  #: m/s: a floor contact slipping faster than this counts as slipping
E_REQ = 0.9  #: restitution requested from LAMMPS
SAMPLE = 0.02  #: s between samples
EPS_REST = (1e-3, 1e-6)
PERTURB = 1e-4  #: relative velocity perturbation of the granframe ensemble that measures the chaotic spread


def start_state(n, size, rms, seed):
    """Random non-overlapping positions (m), Gaussian velocities of rms ``rms`` (m/s), rolling spins."""
    rng = np.random.default_rng(seed)
    pos = []
    while len(pos) < n:
        p = rng.uniform(RADIUS + 1e-4, size - RADIUS - 1e-4, 2)
        if all(math.hypot(*(p - q)) > 2 * RADIUS + 1e-4 for q in pos):
            pos.append(p)
    vel = rng.normal(0.0, 1.0, (n, 2))
    vel -= vel.mean(axis=0)
    vel *= rms / math.sqrt(np.mean(np.sum(vel**2, axis=1)))
    spins = np.column_stack((-vel[:, 1], vel[:, 0])) / RADIUS  # a ω = ẑ × v
    return np.array(pos), vel, spins


def slip_count(v, w):
    u = np.hypot(v[:, 0] - RADIUS * w[:, 1], v[:, 1] + RADIUS * w[:, 0])
    return int(np.sum(u > U_SLIP))


def rest_times(times, energy):
    e = np.asarray(energy) / energy[0]
    out = {}
    for eps in EPS_REST:
        below = np.flatnonzero(e < eps)
        out[eps] = float(times[below[0]]) if len(below) else math.nan
    return out


def table_row(name, res, t_end, rests):
    """One Markdown row of the cooling table; appends the run's t_rest(1e-6) to ``rests``."""
    tr = rest_times(res["t"], res["E"])
    rests.append(tr[EPS_REST[-1]])
    k = int(round(t_end / 3 / SAMPLE))
    peak = int(np.argmax(res["nslip"]))
    return (f"| {name} | {res['E'][k] / res['E'][0]:.3e} | {int(res['nslip'][peak])} | {float(res['t'][peak]):.2f} | "
            f"{tr[EPS_REST[0]]:.2f} | {tr[EPS_REST[1]]:.2f} | {res.get('t_all_rest', math.nan):.3f} | "
            f"{res['wall_s']:.1f} |")


def run_granframe(pos, vel, spins, size, mu_roll, e_pair, e_wall, t_end):
    """Sampled E(t), n_slip(t) of granframe; also its exact time to rest (s) and the wall time."""
    state = gf.State(pos, vel, spins, radius=RADIUS)
    sim = gf.Simulation(state, gf.ConstantRestitution(e_pair, -1.0),
                        gf.RollingKineticFriction(mu_r=mu_roll, mu_k=MU_K, rolling_law="force"),
                        gf.Walls((size, size), rule=gf.ConstantRestitution(e_wall, -1.0)))
    times, energy, nslip = [], [], []

    def sample(s):
        st = s.state
        times.append(s.time)
        energy.append(s.ledger["kinetic"])
        nslip.append(slip_count(st.velocities, st.spins))

    sim.add_observer(sample, every=SAMPLE)
    t0 = time.perf_counter()
    sim.run(until=t_end)
    wall = time.perf_counter() - t0
    rest = math.nan
    sim2 = gf.Simulation(state, sim.collision, sim.substrate, sim.boundary)
    if sim2.run(until_rest=True, until=10 * t_end) in ("all_rest", "energy"):
        rest = sim2.time
    return {"t": np.array(times), "E": np.array(energy), "nslip": np.array(nslip), "t_all_rest": rest,
            "wall_s": wall, "events": sim.event_counts}


def run_dem(pos, vel, spins, size, mu_roll, e_mod, dt, t_end):
    d = dem.DEM(pos, RADIUS, e_mod=e_mod, dt=dt, e_pair=E_REQ, mu_pair=0.0, e_wall=E_REQ, mu_wall=0.0,
                mu_floor=MU_K, mu_roll=mu_roll, k_roll=1e5, walls=(size, size))
    d.set_motion(vel, spins)
    times, energy, nslip, vertical = [], [], [], []
    t0 = time.perf_counter()
    steps = int(round(t_end / SAMPLE))
    for k in range(steps + 1):
        if k:
            d.run(SAMPLE)
        _, v, w = d.state()
        en = d.energies()
        times.append(k * SAMPLE)
        energy.append(en["in_plane"])
        vertical.append(en["vertical"] + en["spin_z"])
        nslip.append(slip_count(v, w))
    wall = time.perf_counter() - t0
    d.close()
    return {"t": np.array(times), "E": np.array(energy), "nslip": np.array(nslip), "vertical": np.array(vertical),
            "wall_s": wall}


def expected_residuals(lines, resolutions, speed):
    """What separates the DEM from the hard-sphere model, with the time scales of these runs."""
    m = dem.STEEL_DENSITY * 4 / 3 * math.pi * RADIUS**3
    t_slip = 2 * speed / (7 * MU_K * dem.G)
    scales = ", ".join(f"E = {e:.0e} Pa: t_c = {dem.hertz_contact_time(m / 2, RADIUS / 2, speed, e):.1e} s "
                       f"(t_c/t_s = {dem.hertz_contact_time(m / 2, RADIUS / 2, speed, e) / t_slip:.1e})"
                       for e in sorted({e for e, _ in resolutions} | {dem.STEEL_E}))
    lines += ["## What to expect", "",
              "The hard-sphere model is the limit of instantaneous contacts. Pair contacts last t_c (Hertz, at "
              f"{speed} m/s impact speed), slips after a collision last t_s = 2|u0|/(7 μ_k g) = {t_slip:.3f} s for "
              f"|u0| = {speed} m/s: {scales}. The DEM therefore differs from the model by O(t_c/t_s) through the "
              "floor friction acting during a contact (seen in the smooth head-on case, where the residual shrinks "
              "with the stiffness), by its own restitution at a finite dt (O((dt/t_c)²); measured and handed to "
              "granframe), and, with sphere–sphere friction, by what no stiffness removes: the DEM's frictional "
              "impulse is not exactly Walton's instantaneous Coulomb impulse (the oblique cases: the residual does "
              "not shrink with E or dt, see the convergence table), and the DEM keeps the vertical spin the "
              "projected model drops.", ""]


def two_sphere_section(lines):
    """Head-on smooth and oblique frictional impacts (the CI cases, plus more impact parameters)."""
    lines += ["## Two spheres", "",
              "A sphere rolling at v0 = 0.5 m/s hits a resting one; E = 200 GPa, ν = 0.3, floor μ_k = 0.232, "
              "no rolling resistance. The DEM's restitution is measured first at each time step "
              "(frictionless head-on impact) and given to granframe.", "",
              "| case | E (Pa) | dt (s) | DEM e | DEM v1/v0, v2/v0 | closed form | max abs diff / v0 |",
              "|---|---|---|---|---|---|---|"]
    print("two spheres: head-on, smooth")
    for e_mod, dt in ((2e10, 5e-7), (2e11, 2e-7), (2e11, 1e-7)):
        e = dem.measured_restitution(e_mod, dt, speed=0.5)
        r = dem.two_sphere_impact(0.0, 0.0, e, dt=dt, e_mod=e_mod)
        closed = np.array([(9 - 5 * e) / 14, 5 / 14 * (1 + e)])
        got = r["v"][:, 0] / 0.5
        diff = float(np.max(np.abs(got - closed)))
        lines.append(f"| head-on, smooth | {e_mod:.0e} | {dt:g} | {e:.6f} | {got[0]:.6f}, {got[1]:.6f} | "
                     f"{closed[0]:.6f}, {closed[1]:.6f} | {diff:.1e} |")
        print(lines[-1])
    lines += ["", "Oblique impacts with sphere–sphere friction μ = 0.1 (granframe: Walton's Coulomb-capped rule "
              "with the same μ), dt = 2e-7 s. Energies in units of E0; the DEM keeps the vertical spin "
              "that the in-plane tangential impulse gives, the projected model drops it.", "",
              "| b/σ | max abs diff v / v0 | max abs diff aω / v0 | E_in DEM − E model | DEM vertical-spin energy "
              "| model loss − DEM loss |", "|---|---|---|---|---|---|"]
    e = dem.measured_restitution(dt=2e-7, speed=0.5)
    for bs in (0.0, 0.3, 0.6, 0.9):
        r = dem.two_sphere_impact(bs * 2 * RADIUS, 0.1, e)
        dv = np.max(np.abs(r["v"][:, :2] - r["model"].velocities)) / 0.5
        dw = np.max(np.abs(RADIUS * (r["w"][:, :2] - r["model"].spins))) / 0.5
        en, e0 = r["energies"], r["e0"]
        excess = (e0 - r["model_energy"]) - (e0 - en["in_plane"] - en["spin_z"] - en["vertical"])
        lines.append(f"| {bs} | {dv:.1e} | {dw:.1e} | {(en['in_plane'] - r['model_energy']) / e0:+.1e} | "
                     f"{en['spin_z'] / e0:.2e} | {excess / e0:.2e} |")
        print(lines[-1])
    lines += ["", "Convergence of the oblique case b/σ = 0.6 (μ = 0.1) in stiffness and time step:", "",
              "| E (Pa) | dt (s) | DEM e | max abs diff v / v0 | max abs diff aω / v0 |", "|---|---|---|---|---|"]
    for e_mod, dt in ((2e10, 5e-7), (2e11, 2e-7), (2e11, 1e-7), (2e12, 8e-8)):
        e = dem.measured_restitution(e_mod, dt, speed=0.5)
        r = dem.two_sphere_impact(0.6 * 2 * RADIUS, 0.1, e, dt=dt, e_mod=e_mod)
        dv = np.max(np.abs(r["v"][:, :2] - r["model"].velocities)) / 0.5
        dw = np.max(np.abs(RADIUS * (r["w"][:, :2] - r["model"].spins))) / 0.5
        lines.append(f"| {e_mod:.0e} | {dt:g} | {e:.6f} | {dv:.1e} | {dw:.1e} |")
        print(lines[-1])
    lines.append("")


def plot(results, out_dir):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for key, ylabel, fname, log in (("E", "E(t) / E0 (in-plane kinetic)", "energy.png", True),
                                    ("nslip", "n_slip(t) (|u| > 1 mm/s)", "nslip.png", False)):
        fig, ax = plt.subplots(figsize=(7, 4.2))
        pair_index = 0
        for label, r in results.items():
            y = r[key] / r["E"][0] if key == "E" else r[key]
            y = np.where(y > 0, y, np.nan) if log else y
            if label.startswith("granframe, perturbed"):  # the chaotic spread, one legend entry
                ax.plot(r["t"], y, lw=0.8, color="0.7", label="granframe, perturbed starts" if label.endswith("#1")
                        else None)
                continue
            dem_run = label.startswith("DEM")
            ax.plot(r["t"], y, lw=1.4, ls="-" if dem_run else "--", color=f"C{pair_index}", label=label)
            pair_index += 0 if dem_run else 1
        ax.set_xlabel("t (s)")
        ax.set_ylabel(ylabel)
        if log:
            ax.set_yscale("log")
            ax.set_ylim(1e-9, 1.5)
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out_dir / fname
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
        print("wrote", path)
    return files


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50)
    ap.add_argument("--rms", type=float, default=0.4, help="rms start speed, m/s")
    ap.add_argument("--mu-roll", type=float, default=0.0035,
                    help="rolling resistance coefficient (torque law); 0.0035 gives the paper's 0.0245 m/s²")
    ap.add_argument("--t-end", type=float, default=3.5, help="s")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default="docs", help="directory for cross-validation.md and its figures")
    args = ap.parse_args(argv)
    if dem.load_lammps() is None:
        sys.exit("lammps is not installed: pip install -e .[lammps]")
    size = round(math.sqrt(args.n * math.pi * RADIUS**2 / 0.157), 3)  # area fraction of the paper's N = 500
    t_end = 2.0 if args.quick else args.t_end
    # (E Pa, dt s): t_c(0.2 m/s) ≈ 2.6e-5 s at 200 GPa, ∝ E^(-2/5)
    resolutions = [(2e9, 2.5e-6), (2e10, 1e-6)] if args.quick else [(2e9, 2.5e-6), (2e10, 1e-6), (2e10, 5e-7),
                                                                      (2e11, 4e-7)]
    out_dir = Path(args.out)
    fig_dir = out_dir / "cross-validation"
    fig_dir.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = ["# Cross-validation against soft-sphere DEM (LAMMPS)", "",
             f"Generated by `python benchmarks/lammps_cooling.py{' --quick' if args.quick else ''}` at commit "
             f"`{commit or 'unknown'}` with LAMMPS {dem.load_lammps().__version__} (PyPI `lammps`, GRANULAR package). "
             "The DEM model and its parameters: `benchmarks/lammps_dem.py`; the two-sphere cases also run in CI "
             "(`tests/test_lammps_crossval.py`).", ""]
    expected_residuals(lines, resolutions, args.rms)
    two_sphere_section(lines)

    pos, vel, spins = start_state(args.n, size, args.rms, args.seed)
    results, rows, rests = {}, [], {"DEM": [], "granframe": [], "ensemble": []}
    for e_mod, dt in resolutions:
        e_pair = dem.measured_restitution(e_mod, dt, speed=args.rms)
        e_wall = dem.measured_restitution(e_mod, dt, speed=args.rms, wall=True)
        r = run_dem(pos, vel, spins, size, args.mu_roll, e_mod, dt, t_end)
        g = run_granframe(pos, vel, spins, size, args.mu_roll, e_pair, e_wall, t_end)
        label = f"DEM E={e_mod:.0e} dt={dt:.1e}"
        results[label] = r
        results[f"granframe, e_p={e_pair:.5f} e_w={e_wall:.5f}"] = g
        rows += [table_row(label, r, t_end, rests["DEM"]),
                 table_row(f"granframe, e_p={e_pair:.5f} e_w={e_wall:.5f}", g, t_end, rests["granframe"])]
        print(rows[-2], rows[-1], sep="\n")
    # the chaotic spread: granframe from starts whose velocities are perturbed by PERTURB of themselves (the
    # size of the DEM–model difference per collision), restitution of the stiffest DEM run
    rng = np.random.default_rng(12345)
    for k in range(1, 4 if args.quick else 6):
        dv = vel * rng.normal(0.0, PERTURB, vel.shape)
        g = run_granframe(pos, vel + dv, spins + np.column_stack((-dv[:, 1], dv[:, 0])) / RADIUS, size,
                          args.mu_roll, e_pair, e_wall, t_end)
        results[f"granframe, perturbed #{k}"] = g
        rows.append(table_row(f"granframe, start velocities perturbed by {PERTURB:g}, #{k}", g, t_end,
                              rests["ensemble"]))
        print(rows[-1])
    files = plot(results, fig_dir)
    vert = max(float(np.max(r["vertical"] / r["E"][0])) for r in results.values() if "vertical" in r)
    lines += ["## Cooling run", "",
              f"N = {args.n} spheres (a = {RADIUS} m) in a {size} m × {size} m box with walls (area fraction "
              f"{args.n * math.pi * RADIUS**2 / size**2:.3f}), seed {args.seed}, rms start speed {args.rms} m/s, all "
              f"rolling; smooth contacts (restitution {E_REQ} requested, measured per resolution); "
              f"floor μ_k = {MU_K}, "
              f"rolling torque μ_roll m g a with μ_roll = {args.mu_roll} (granframe: `rolling_law = \"force\"`, "
              f"deceleration {args.mu_roll * dem.G / 1.4:.4f} m/s²). Samples every {SAMPLE} s up to {t_end} s. "
              f"The DEM's vertical kinetic energy (bouncing, vertical spin) stays below {vert:.1e} E0.", "",
              f"| run | E({t_end / 3:.2f} s)/E0 | max n_slip | at t (s) | t_rest(E/E0 < 1e-3) s | t_rest(1e-6) s | "
              "granframe exact t_rest s | wall time s |", "|---|---|---|---|---|---|---|---|", *rows, "",
              *[f"![{f.stem}](cross-validation/{f.name})" for f in files], "",
              "Time to rest (E/E0 < 1e-6), range over the runs of each kind: "
              f"DEM {min(rests['DEM']):.2f}–{max(rests['DEM']):.2f} s ({len(rests['DEM'])} resolutions), granframe "
              f"with each DEM's restitution {min(rests['granframe']):.2f}–{max(rests['granframe']):.2f} s, granframe "
              f"from the {len(rests['ensemble'])} perturbed starts {min(rests['ensemble']):.2f}–"
              f"{max(rests['ensemble']):.2f} s. DEM − granframe at equal resolution: "
              + ", ".join(f"{d - g:+.2f} s" for d, g in zip(rests["DEM"], rests["granframe"])) + ".", ""]
    md = out_dir / "cross-validation.md"
    md.write_text("\n".join(lines) + "\n")
    print("wrote", md)


if __name__ == "__main__":
    main()
