"""Fluctuation-speed distributions P(v), v = |v − v_cm|, and the paper's fitted forms.

Models (v in m/s, P in s/m):

* ``maxwell_boltzmann`` — the 2-D Maxwell–Boltzmann speed distribution (v/σ²) exp(−v²/2σ²), σ fitted;
* ``shifted_gaussian`` — A3 v exp(−A0 (v − A1)²);
* ``exponential`` — A0 v exp(−A3 v);
* ``power_law`` — A0 v^α.

Fits are weighted least squares on a normalised histogram with Poisson errors (scipy
``curve_fit``); quality is χ²/dof, its p-value, R² and the AIC. For the Maxwell–Boltzmann form a
Kolmogorov–Smirnov test on the unbinned speeds is also available (σ² = ⟨v²⟩/2, the maximum-
likelihood value; estimating σ from the same data makes the p-value conservative), and one of the
shape of several samples pooled, each in units of its own rms speed.
"""

from __future__ import annotations

import math
import warnings

import attrs
import numpy as np
from scipy import optimize, stats


def fluctuation_speeds(velocities, mass=None, mask=None) -> np.ndarray:
    """|v − v_cm| (m/s) with v_cm the global centre-of-mass velocity (all spheres); ``mask`` selects
    which speeds are returned (e.g. the moving spheres)."""
    v = np.asarray(velocities, dtype=float)
    m = np.ones(v.shape[0]) if mass is None else np.asarray(mass, dtype=float)
    vcm = (m[:, None] * v).sum(axis=0) / m.sum()
    s = np.linalg.norm(v - vcm, axis=1)
    return s if mask is None else s[np.asarray(mask, dtype=bool)]


def speed_histogram(speeds, bins=20, vmax=None) -> dict:
    """Normalised histogram: {"v" bin centres m/s, "p" density s/m, "err" Poisson error, "count", "width"}."""
    s = np.asarray(speeds, dtype=float)
    if s.size == 0:
        raise ValueError("speed_histogram() needs at least one speed")
    top = float(s.max()) if vmax is None else float(vmax)
    if not top > 0:
        raise ValueError("speeds must not all be zero")
    count, edges = np.histogram(s, bins=bins, range=(0.0, top))
    width = np.diff(edges)
    norm = s.size * width
    return {"v": 0.5 * (edges[1:] + edges[:-1]), "p": count / norm, "err": np.sqrt(np.maximum(count, 1)) / norm,
            "count": count, "width": width}


def _mb(v, sigma):
    return v / sigma**2 * np.exp(-(v**2) / (2 * sigma**2))


def _shifted_gaussian(v, a0, a1, a3):
    return a3 * v * np.exp(-a0 * (v - a1) ** 2)


def _exponential(v, a0, a3):
    return a0 * v * np.exp(-a3 * v)


def _power_law(v, a0, alpha):
    return a0 * np.power(v, alpha)


#: model name → (function, parameter names)
MODELS = {
    "maxwell_boltzmann": (_mb, ("sigma",)),
    "shifted_gaussian": (_shifted_gaussian, ("A0", "A1", "A3")),
    "exponential": (_exponential, ("A0", "A3")),
    "power_law": (_power_law, ("A0", "alpha")),
}


def _guess(model, speeds):
    mean = float(np.mean(speeds))
    var = float(np.var(speeds)) or mean**2
    sigma = math.sqrt(float(np.mean(speeds**2)) / 2.0)
    if model == "maxwell_boltzmann":
        return [sigma]
    if model == "shifted_gaussian":
        return [1.0 / (2.0 * var), mean, 1.0 / (mean * math.sqrt(2 * math.pi * var))]
    if model == "exponential":
        lam = 2.0 / mean
        return [lam * lam, lam]
    return [1.0 / mean, 1.0]


@attrs.frozen
class FitResult:
    """A fitted model: parameters (SI units implied by the model), χ², dof, χ²/dof, p-value, R², AIC."""

    model: str
    params: dict
    chi2: float
    dof: int
    chi2_red: float
    p_value: float
    r2: float
    aic: float


def fit_speed_distribution(speeds, model, bins=20, tail=False) -> FitResult:
    """Fit ``model`` (a key of :data:`MODELS`) to the normalised histogram of ``speeds`` (m/s).

    ``tail=True`` fits only the bins from the histogram maximum on (where P decreases), the range in
    which a power law A0 v^α can describe a distribution that vanishes at v = 0.
    """
    if model not in MODELS:
        raise ValueError(f"model = {model!r} is not allowed: choose one of {', '.join(MODELS)}")
    s = np.asarray(speeds, dtype=float)
    s = s[s > 0]
    if s.size < 5:
        raise ValueError(f"need at least 5 non-zero speeds to fit, got {s.size}")
    func, names = MODELS[model]
    h = speed_histogram(s, bins=bins)
    keep = np.arange(h["v"].size) >= (int(np.argmax(h["p"])) if tail else 0)
    v, p, err = h["v"][keep], h["p"][keep], h["err"][keep]
    lower = [-np.inf if name in ("A1", "alpha") else 0.0 for name in names]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            popt, _ = optimize.curve_fit(func, v, p, p0=_guess(model, s), sigma=err, absolute_sigma=True,
                                         bounds=(lower, np.inf), maxfev=20000)
        except (RuntimeError, ValueError):
            popt = np.full(len(names), np.nan)
        pred = func(v, *popt)
    resid = (p - pred) / err
    chi2 = float(np.sum(resid**2)) if np.all(np.isfinite(pred)) else float("inf")
    dof = max(1, v.size - len(names))
    ss_tot = float(np.sum((p - p.mean()) ** 2))
    r2 = 1.0 - float(np.sum((p - pred) ** 2)) / ss_tot if ss_tot > 0 and np.isfinite(chi2) else float("nan")
    return FitResult(model, dict(zip(names, map(float, popt))), chi2, dof, chi2 / dof,
                     float(stats.chi2.sf(chi2, dof)), r2, chi2 + 2 * len(names))


def maxwell_boltzmann_test(speeds) -> tuple[float, float]:
    """Kolmogorov–Smirnov test of the speeds against the 2-D Maxwell–Boltzmann (Rayleigh) law with
    σ² = ⟨v²⟩/2: returns (KS statistic, p-value)."""
    s = np.asarray(speeds, dtype=float)
    if s.size < 5:
        raise ValueError(f"need at least 5 speeds, got {s.size}")
    sigma = math.sqrt(float(np.mean(s**2)) / 2.0)
    res = stats.kstest(s, "rayleigh", args=(0.0, sigma))
    return float(res.statistic), float(res.pvalue)


def maxwell_boltzmann_shape_test(samples) -> tuple[float, float, int]:
    """Kolmogorov–Smirnov test of the shape of several samples of speeds against the 2-D Maxwell–Boltzmann law.

    Each sample (e.g. the run of one seed) is put in units of its own rms speed before they are pooled,
    so that samples of different temperatures do not make a mixture that departs from the law when each
    of them follows it; the pooled sample is then tested as :func:`maxwell_boltzmann_test` does.
    Samples of fewer than 5 speeds, or all zero, are left out. Returns (KS statistic, p-value, count).
    """
    scaled = []
    for sample in samples:
        s = np.asarray(sample, dtype=float)
        rms = math.sqrt(float(np.mean(s**2))) if s.size else 0.0
        if s.size >= 5 and rms > 0:
            scaled.append(s / rms)
    if not scaled:
        raise ValueError("need at least one sample of 5 or more speeds, not all zero")
    pooled = np.concatenate(scaled)
    return (*maxwell_boltzmann_test(pooled), int(pooled.size))
