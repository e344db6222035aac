"""Clustering and sorting measures of pucks (000, Vardy et al. 2014):
clusters per type (single linkage, centres closer than a threshold, on the
global map of floor pucks), percentage completion, and a segregation
measure for sorting."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from app.sim.cluster_metrics import cluster_sizes


def clusters_by_type(pos: np.ndarray, types: np.ndarray, threshold: float, n_types: int) -> list[np.ndarray]:
    """Cluster sizes of each type 0..n_types-1 (pucks of one type closer than ``threshold``)."""
    return [cluster_sizes(pos[types == t], threshold) for t in range(n_types)]


def percentage_completion(pos: np.ndarray, types: np.ndarray, threshold: float, counts: np.ndarray) -> float:
    """PC = 100% x mean over types j of size(C_j) / n_j, C_j the largest
    type-j cluster on the floor, n_j all type-j pucks (carried ones count in
    n_j, not in a cluster). With equal counts it equals 100% sum_j size(C_j) / n."""
    present = np.flatnonzero(counts > 0)
    if len(present) == 0:
        return 0.0
    sizes = clusters_by_type(pos, types, threshold, len(counts))
    frac = [float(sizes[t].max()) / counts[t] if len(sizes[t]) else 0.0 for t in present]
    return 100.0 * float(np.mean(frac))


def same_type_neighbour_fraction(pos: np.ndarray, types: np.ndarray, k: int = 3) -> float:
    """Mean over pucks of the fraction of their ``k`` nearest pucks that
    are of their own type: about sum_t (n_t / n)^2 for a random mix (0.5 for
    two equal types), 1 when the types are segregated. 1 with one type."""
    n = len(pos)
    if n < 2:
        return 1.0
    k = min(k, n - 1)
    _, nb = cKDTree(pos).query(pos, k=k + 1)
    nb = np.asarray(nb).reshape(n, k + 1)[:, 1:]
    return float(np.mean(types[nb] == types[:, None]))
