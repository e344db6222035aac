"""Fields: 2D grids over the arena that the viewer draws as floor heatmaps
and the API exports. Every grid is indexed ``[iy, ix]`` with row 0 at the
arena's lowest y, and covers the arena's inner rectangle exactly."""

from __future__ import annotations

import numpy as np

DENSITY_CELL = 0.05  # m: a robot-sized cell for the occupancy field


class DensityGrid:
    """Cumulative robot occupancy: how many robot-steps each cell has held."""

    def __init__(self, half_size: tuple[float, float], cell: float = DENSITY_CELL, max_cells: int = 256) -> None:
        hw, hh = half_size
        self.half_size = half_size
        self.nx = int(min(max_cells, max(1, round(2 * hw / cell))))
        self.ny = int(min(max_cells, max(1, round(2 * hh / cell))))
        self.counts = np.zeros(self.nx * self.ny, dtype=np.int64)
        self._sx, self._sy = self.nx / (2 * hw), self.ny / (2 * hh)

    def add(self, pos: np.ndarray) -> None:
        """Count each robot in its cell. Called every step: in-place 1D index arithmetic and
        ``np.add.at`` on flat indices (1.1-1.7x faster than a bincount over every cell)."""
        hw, hh = self.half_size
        ix = ((pos[:, 0] + hw) * self._sx).astype(np.intp)
        np.clip(ix, 0, self.nx - 1, out=ix)
        iy = ((pos[:, 1] + hh) * self._sy).astype(np.intp)
        np.clip(iy, 0, self.ny - 1, out=iy)
        iy *= self.nx
        iy += ix
        np.add.at(self.counts, iy, 1)

    def grid(self) -> np.ndarray:
        """Share of all robot-steps spent in each cell (sums to 1 once any were counted)."""
        total = self.counts.sum()
        g = self.counts.reshape(self.ny, self.nx).astype(float)
        return g / total if total else g
