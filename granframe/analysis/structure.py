"""Spatial structure of a configuration through freud: clusters, g(r), local area fraction (SI units).

Every function takes centres ``positions`` (N, 2) m in the box ``[0, Lx] × [0, Ly]`` given by
``size`` = (Lx, Ly) m, and ``periodic`` (True for a periodic box, False for walls).

freud's boxes are periodic; a walled box is handed to freud as a box of twice the size in each
direction (2 Lx × 2 Ly) holding the spheres in one quarter, so that no distance up to Lx or Ly is
ever taken through a periodic image: every query radius used here must stay below min(Lx, Ly)
and is checked. freud computes in single precision (relative error ~1e-7, i.e. ~0.02 µm in a
0.25 m box, far below any contact tolerance used here).
"""

from __future__ import annotations

import math

import freud
import numpy as np

from .spatial import wall_distances


def _points(positions, size, periodic):
    """freud box and (N, 3) float32 points, centred on the origin as freud expects."""
    lx, ly = (float(v) for v in size)
    if not (lx > 0 and ly > 0):
        raise ValueError(f"size = {size!r} is out of range: allowed Lx > 0, Ly > 0 (m)")
    p = np.asarray(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got {p.shape}")
    pts = np.zeros((p.shape[0], 3), dtype=np.float32)
    pts[:, 0] = p[:, 0] - lx / 2
    pts[:, 1] = p[:, 1] - ly / 2
    if periodic:
        box = freud.box.Box(lx, ly, is2D=True)
        pts = box.wrap(pts)
    else:
        box = freud.box.Box(2 * lx, 2 * ly, is2D=True)
    return box, pts


def _check_reach(r, size, periodic, name):
    lx, ly = (float(v) for v in size)
    limit = 0.5 * min(lx, ly) if periodic else min(lx, ly)
    if not 0 < r < limit:
        kind = "min(Lx, Ly)/2 in a periodic box" if periodic else "min(Lx, Ly) in a walled box"
        raise ValueError(f"{name} = {r!r} m is out of range: allowed 0 < {name} < {kind} ({limit!r} m)")


def _radii(radius, n):
    r = np.broadcast_to(np.asarray(radius, dtype=float), (n,))
    if n and not np.all(r > 0):
        raise ValueError("radius is out of range: allowed radius > 0 (m) for every sphere")
    return r


def cluster_labels(positions, radius, size, periodic, delta=0.1, mask=None) -> np.ndarray:
    """Cluster index of every sphere (−1 where ``mask`` leaves it out).

    Spheres i and j are bonded when their centres are at most (R_i + R_j)(1 + ``delta``) apart
    (the contact distance, d(1 + δ) for equal diameters d); clusters are the connected groups
    of bonds (freud.cluster.Cluster). ``mask`` (N,) bool selects the spheres taken part (for
    example the resting ones); the others neither join nor bridge clusters. Indices are
    0 … n_clusters − 1 with the largest cluster first.
    """
    if not delta >= 0:
        raise ValueError(f"delta = {delta!r} is out of range: allowed delta ≥ 0")
    p = np.asarray(positions, dtype=float)
    n = p.shape[0] if p.ndim == 2 else 0
    radii = _radii(radius, n)
    keep = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
    if keep.shape != (n,):
        raise ValueError(f"mask must have shape ({n},), got {keep.shape}")
    labels = np.full(n, -1, dtype=np.int64)
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        return labels
    box, pts = _points(p[idx], size, periodic)
    r_sel = radii[idx]
    reach = 2.0 * float(r_sel.max()) * (1.0 + delta)
    _check_reach(reach, size, periodic, "contact distance (R_i + R_j)(1 + delta)")
    query = freud.locality.AABBQuery(box, pts)
    nlist = query.query(pts, {"r_max": reach, "exclude_ii": True}).toNeighborList()
    i, j = nlist.query_point_indices, nlist.point_indices
    nlist.filter(nlist.distances <= (r_sel[i] + r_sel[j]) * (1.0 + delta))
    cl = freud.cluster.Cluster()
    cl.compute((box, pts), neighbors=nlist)
    sizes = np.bincount(cl.cluster_idx)
    rank = np.empty_like(sizes)
    rank[np.argsort(-sizes, kind="stable")] = np.arange(sizes.size)
    labels[idx] = rank[cl.cluster_idx]
    return labels


def cluster_sizes(positions, radius, size, periodic, delta=0.1, mask=None) -> np.ndarray:
    """Sizes (numbers of spheres) of the clusters of :func:`cluster_labels`, largest first.

    A sphere without a bond is a cluster of size 1; the sizes add up to the number of spheres
    selected by ``mask`` (all if None). An empty selection gives an empty array.
    """
    labels = cluster_labels(positions, radius, size, periodic, delta, mask)
    return np.bincount(labels[labels >= 0]).astype(np.int64)


def mean_cluster_size(positions, radius, size, periodic, delta=0.1, mask=None, weighted=True) -> float:
    """Mean cluster size: by default the weight average Σ s² / Σ s, the mean size of the cluster a
    randomly chosen sphere belongs to (singletons weigh little); ``weighted=False`` gives the number
    average (spheres per cluster). NaN for an empty selection."""
    s = cluster_sizes(positions, radius, size, periodic, delta, mask).astype(float)
    if s.size == 0:
        return float("nan")
    return float((s * s).sum() / s.sum()) if weighted else float(s.mean())


def _pair_fraction_walls(r, lx, ly):
    """Fraction of pairs of independent uniform points in an Lx × Ly rectangle closer than r ≤ min(Lx, Ly).

    Integral of the rectangle's distance density (2r / (Lx² Ly²)) (π Lx Ly − 2 r (Lx + Ly) + r²).
    """
    return (math.pi * lx * ly * r**2 - 4.0 / 3.0 * (lx + ly) * r**3 + 0.5 * r**4) / (lx * ly) ** 2


def radial_distribution(positions, size, periodic, r_max, bins=50) -> tuple[np.ndarray, np.ndarray]:
    """Pair correlation g(r): (bin centres m, g) for 0 ≤ r < ``r_max`` (m) in ``bins`` bins.

    g is the number of pairs per bin divided by the number expected for N independent uniform
    points in the same box, so an ideal gas gives g = 1 at every r. Periodic box: freud's RDF with
    its finite-size normalisation (r_max < min(Lx, Ly)/2). Walled box: pair distances from freud's
    neighbour query, normalised by the exact pair-distance distribution of a uniform rectangle,
    which carries the missing neighbours beyond the walls (r_max < min(Lx, Ly)).
    """
    if not (isinstance(bins, (int, np.integer)) and bins >= 1):
        raise ValueError(f"bins = {bins!r} is out of range: allowed integer ≥ 1")
    _check_reach(r_max, size, periodic, "r_max")
    box, pts = _points(positions, size, periodic)
    n = pts.shape[0]
    if n < 2:
        raise ValueError(f"radial_distribution needs at least 2 spheres, got {n}")
    if periodic:
        rdf = freud.density.RDF(bins=bins, r_max=r_max, normalization_mode="finite_size")
        rdf.compute((box, pts), reset=True)
        return np.asarray(rdf.bin_centers, dtype=float), np.asarray(rdf.rdf, dtype=float)
    lx, ly = (float(v) for v in size)
    nlist = freud.locality.AABBQuery(box, pts).query(pts, {"r_max": r_max, "exclude_ii": True}).toNeighborList()
    edges = np.linspace(0.0, r_max, bins + 1)
    counts, _ = np.histogram(nlist.distances, bins=edges)  # every pair twice
    expected = n * (n - 1) * np.diff([_pair_fraction_walls(r, lx, ly) for r in edges])
    return 0.5 * (edges[1:] + edges[:-1]), counts / expected


def local_area_fraction(positions, radius, size, periodic, r_max) -> np.ndarray:
    """(N,) fraction of the disk of radius ``r_max`` (m) around each centre covered by spheres.

    freud.density.LocalDensity counts the neighbours whose centres lie within r_max, a neighbour
    straddling the circle weighing linearly from 1 (centre at r_max − R) to 0 (at r_max + R);
    the sphere itself counts 1. φ_i = (1 + n_i) R² / r_max². Equal radii R only; r_max must exceed
    R. In a walled box the counting disk (radius r_max + R) of a sphere closer than r_max + R to a wall
    leaves the box: NaN there.
    """
    r = np.unique(np.asarray(radius, dtype=float))
    if r.size != 1 or not r[0] > 0:
        raise ValueError("local_area_fraction needs one common radius > 0 (m) for all spheres")
    rad = float(r[0])
    _check_reach(r_max + rad, size, periodic, "r_max + radius")
    if not r_max > rad:
        raise ValueError(f"r_max = {r_max!r} m is out of range: allowed r_max > radius ({rad!r} m)")
    box, pts = _points(positions, size, periodic)
    ld = freud.density.LocalDensity(r_max=r_max, diameter=2.0 * rad)
    ld.compute((box, pts))
    phi = (1.0 + np.asarray(ld.num_neighbors, dtype=float)) * rad**2 / r_max**2
    if not periodic:
        phi[wall_distances(positions, size) < r_max + rad] = np.nan
    return phi
