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


def graph_components(n: int, i: np.ndarray, j: np.ndarray, members: np.ndarray | None = None) -> np.ndarray:
    """Component label (n,) of each node of the graph with edges ``i -- j``
    (direction ignored: a link either way joins two nodes). Nodes outside
    ``members`` get label -1 and their edges are dropped; labels of members
    are 0..k-1 in order of first appearance."""
    keep = np.ones(n, dtype=bool) if members is None else np.asarray(members, dtype=bool)
    labels = np.full(n, -1, dtype=np.int64)
    rows = np.flatnonzero(keep)
    if len(rows) == 0:
        return labels
    new = np.full(n, -1, dtype=np.int64)
    new[rows] = np.arange(len(rows))
    e = keep[i] & keep[j]
    m = len(rows)
    graph = coo_matrix((np.ones(int(e.sum())), (new[i[e]], new[j[e]])), shape=(m, m))
    _, lab = connected_components(graph, directed=False)
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    rank = np.argsort(np.argsort(first))  # relabel by first appearance: deterministic
    labels[rows] = rank[inv]
    return labels


def polarisation(heading: np.ndarray) -> float:
    """Length of the mean unit heading vector: 1 all aligned, about 1/sqrt(n) random."""
    if len(heading) == 0:
        return 0.0
    return float(np.hypot(np.cos(heading).mean(), np.sin(heading).mean()))


def group_cohesion(pos: np.ndarray, labels: np.ndarray) -> float:
    """Mean distance of each labelled node (label >= 0) to its own group's centroid."""
    ok = labels >= 0
    if not ok.any():
        return 0.0
    lab, p = labels[ok], pos[ok]
    count = np.bincount(lab).astype(float)
    cx = np.bincount(lab, weights=p[:, 0]) / count
    cy = np.bincount(lab, weights=p[:, 1]) / count
    return float(np.hypot(p[:, 0] - cx[lab], p[:, 1] - cy[lab]).mean())
