"""Cross-validation of granframe against soft-sphere DEM (LAMMPS, GRANULAR package), two-sphere cases.

The DEM (benchmarks/lammps_dem.py) is a different model of the same experiment: 3-D steel spheres
(E = 200 GPa, ν = 0.3) on a floor under gravity, Hertz contacts whose damping gives restitution
e, Mindlin tangential elasticity with Coulomb limits (floor μ_k = 0.232, sphere–sphere μ), no
rolling or twisting resistance. Contacts last t_c ≈ 2e-5 s ≪ the slip time 2|u0|/(7 μ_k g) ≈
0.06 s, so the hard-sphere limit applies up to O(t_c/t_s) ≈ 4e-4.

The DEM's own restitution at the time step used is measured first (a frictionless head-on impact,
not fitted to the result): 0.90034 at dt = 2e-7 s for the requested 0.9 (it converges to 0.9 as
dt², 0.90001 at 5e-8 s); granframe is given that value.

(a) A sphere rolling at v0 hits a resting one head-on, smooth contact: once both roll again the
X
    E = 200 GPa (1.4e-4 v0 at 20 GPa: the residual scales with t_c, the floor friction acting
    during the contact); asserted ≤ 1e-4 v0.
(b) Oblique impacts (impact parameter b = 0.5σ, 0.8σ) with sphere–sphere friction μ = 0.1, in the
    Coulomb (sliding) regime, against granframe's Walton-capped rule with the same μ: final
    velocities and spins after both roll again agree to ≤ 1.7e-3 v0 (measured 0.9–1.7e-3 v0 for
    b = 0 … 0.9σ, unchanged from E = 20 GPa to 2 TPa and under dt/2, so a model difference, not a
    numerical one: with friction the DEM's normal impulse comes out 0.2 % larger, read off the
    angular momenta about the floor contacts; asserted ≤ 3e-3 v0). The in-plane tangential impulse
    spins both spheres about the vertical axis; the DEM keeps that spin (no twisting resistance),
    the projected model drops it. The DEM's vertical-spin energy equals the one the 3-D Appendix
    impulse gives to within 2 %, and the model's in-plane energy equals the DEM's in-plane energy to
    ≤ 1e-3 E0 (measured 5–8e-4 E0, the energy side of the 1e-3 v0 residual), so the model's loss
    exceeds the DEM's by the vertical-spin energy the DEM keeps (0.6–0.7 % of E0 here).

Cost: ~5 s (four DEM runs of ≤ 4e5 steps, two spheres). Skipped where the optional ``lammps``
extra is not installed (``pip install -e .[lammps]``; requirements-dev.txt installs it).
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

import granframe as gf

from test_energy_independent import impulse_3d

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "benchmarks"))
import lammps_dem  # noqa: E402

pytestmark = pytest.mark.skipif(lammps_dem.load_lammps() is None,
                                reason="LAMMPS (PyPI 'lammps' with 'mpich', extra granframe[lammps]) is not installed")

A = 0.0025  #: sphere radius, m
V0 = 0.5  #: speed of the incoming rolling sphere, m/s
MU_K = 0.232  #: floor (substrate) kinetic friction
DT = 2e-7  #: DEM time step, s (t_c/100)
RUN = 0.08  #: s: the collision at ~2 ms, both spheres roll again after ≤ 0.065 s


@pytest.fixture(scope="module")
def dem_restitution():
    """The DEM's normal restitution at time step DT (frictionless head-on impact at V0)."""
    e = lammps_dem.measured_restitution(dt=DT, speed=V0)
    assert 0.9 < e < 0.901  # LAMMPS's coeff_restitution, up to the O(dt²) integration error
    return e


def two_spheres(b, mu, e):
    r = lammps_dem.two_sphere_impact(b, mu, e, speed=V0, dt=DT, duration=RUN, radius=A, mu_k=MU_K)
    assert r["events"]["pair"] == 1 and r["events"]["slip_end"] == 2
    return r


def test_head_on_smooth_rolling_impact(dem_restitution):
    e = dem_restitution
    r = two_spheres(0.0, 0.0, e)
    closed = np.array([(9 - 5 * e) / 14, 5 / 14 * (1 + e)]) * V0
    assert np.all(r["slip"] < 1e-6 * V0), "DEM spheres not rolling at the end"
    np.testing.assert_allclose(r["model"].velocities[:, 0], closed, rtol=1e-12)  # granframe = its closed form
    np.testing.assert_allclose(r["v"][:, 0], closed, atol=1e-4 * V0)  # DEM = closed form (measured 3.1e-5 V0)
    assert np.max(np.abs(r["v"][:, 1:])) < 1e-9
    np.testing.assert_allclose(A * r["w"][:, 1], closed, atol=1e-4 * V0)  # rolling: a ω_y = v_x


@pytest.mark.parametrize("b_over_sigma", [0.5, 0.8])
def test_oblique_frictional_impact(dem_restitution, b_over_sigma):
    e = dem_restitution
    b = b_over_sigma * 2 * A
    mu = 0.1
    r = two_spheres(b, mu, e)
    model = r["model"]
    assert np.all(r["slip"] < 1e-6 * V0), "DEM spheres not rolling at the end"
    np.testing.assert_allclose(r["v"][:, :2], model.velocities, atol=3e-3 * V0)
    np.testing.assert_allclose(A * r["w"][:, :2], A * model.spins, atol=3e-3 * V0)
    # the vertical spin the DEM keeps is the one the 3-D Appendix impulse gives (Coulomb-capped),
    # computed for the rolling pre-collision state at contact
    x2 = np.sqrt((2 * A) ** 2 - b**2)
    n = -np.array([x2, b, 0.0]) / (2 * A)  # from sphere 2 to the incoming sphere 1, at contact
    m = gf.State([(0.0, 0.0)], radius=A).mass[0]
    inertia = 0.4 * m * A * A
    bodies = [(m, inertia, A, np.array([V0, 0.0, 0.0]), np.array([0.0, V0 / A, 0.0])),
              (m, inertia, A, np.zeros(3), np.zeros(3))]
    out, _, _ = impulse_3d(bodies, n, e, 1.0, mu)
    spin_z_3d = sum(0.5 * inertia * o[1][2] ** 2 for o in out)
    np.testing.assert_allclose(r["w"][:, 2], [o[1][2] for o in out], rtol=0.02)
    assert r["energies"]["spin_z"] == pytest.approx(spin_z_3d, rel=0.04)
    # in-plane energies agree; so the model's loss exceeds the DEM's by the DEM's vertical-spin energy
    assert abs(r["energies"]["in_plane"] - r["model_energy"]) <= 1e-3 * r["e0"]  # measured 3–8e-4
    loss_model = r["e0"] - r["model_energy"]
    loss_dem = r["e0"] - r["energies"]["in_plane"] - r["energies"]["spin_z"] - r["energies"]["vertical"]
    excess = loss_model - loss_dem
    assert excess == pytest.approx(r["energies"]["spin_z"], abs=1e-3 * r["e0"])
    assert r["energies"]["spin_z"] > 4e-3 * r["e0"]  # and that energy is well above the residual
