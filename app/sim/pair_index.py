"""Close pairs of robots, cached between steps as a Verlet list.

A cKDTree query at ``radius + skin`` gives candidate pairs; each step only
their distances are re-checked. The tree is rebuilt once some robot has
moved more than ``skin / 2`` since the last build, so no pair within
``radius`` is ever missed (two robots closing in have each moved at most
half the skin). The result is exactly what a fresh query would return,
minus the cost of building a tree every step.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class PairIndex:
    def __init__(self, skin: float = 0.03) -> None:
        self.skin = skin
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.rebuilds = 0

    def _candidates(self, pos: np.ndarray, radius: float) -> np.ndarray:
        entry = self._cache.get(radius)
        if entry is not None and entry[0].shape == pos.shape:
            moved = pos - entry[0]
            if np.einsum("ij,ij->i", moved, moved).max(initial=0.0) <= (self.skin / 2) ** 2:
                return entry[1]
        tree = cKDTree(pos, balanced_tree=False, compact_nodes=False)
        cand = tree.query_pairs(radius + self.skin, output_type="ndarray")
        self._cache[radius] = (pos.copy(), cand)
        self.rebuilds += 1
        return cand

    def pairs(self, pos: np.ndarray, radius: float, mask: np.ndarray | None = None) -> np.ndarray:
        """Unordered pairs (P, 2) of rows closer than ``radius``, both in ``mask``."""
        if len(pos) < 2 or radius <= 0:
            return np.zeros((0, 2), dtype=np.intp)
        cand = self._candidates(pos, radius)
        delta = pos[cand[:, 1]] - pos[cand[:, 0]]
        pairs = cand[np.einsum("ij,ij->i", delta, delta) <= radius * radius]
        if mask is not None and not mask.all():
            pairs = pairs[mask[pairs[:, 0]] & mask[pairs[:, 1]]]
        return pairs
