"""Swarm-level geometric measures shared by behaviours: clusters as connected
components of the "closer than a threshold" graph, and pairwise distances."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.distance import cdist, pdist

_CHUNK = 2048


def cluster_sizes(pos: np.ndarray, threshold: float) -> np.ndarray:
    """Sizes of the connected components of robots closer than ``threshold``."""
    n = len(pos)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(pos).query_pairs(threshold, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return np.bincount(labels)


def expected_cluster_size(pos: np.ndarray, threshold: float) -> float:
    """ECS = (1/n) sum_i Size(cluster of i) = sum_c |c|^2 / n (002, Sec. 5.1)."""
    sizes = cluster_sizes(pos, threshold)
    return float((sizes.astype(float) ** 2).sum() / len(pos)) if len(pos) else 0.0


def largest_cluster_fraction(pos: np.ndarray, threshold: float) -> float:
    sizes = cluster_sizes(pos, threshold)
    return float(sizes.max() / len(pos)) if len(pos) else 0.0


def total_pairwise_distance(pos: np.ndarray) -> float:
    """sum_{i<j} |p_i - p_j|, in chunks so memory stays bounded for big swarms."""
    n = len(pos)
    if n <= _CHUNK:
        return float(pdist(pos).sum())
    total = 0.0
    for a in range(0, n, _CHUNK):
        block = pos[a:a + _CHUNK]
        total += float(pdist(block).sum())
        if a + _CHUNK < n:
            total += float(cdist(block, pos[a + _CHUNK:]).sum())
    return total
