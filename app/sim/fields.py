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

    def add(self, pos: np.ndarray) -> None:
        hw, hh = self.half_size
        ix = np.clip(((pos[:, 0] + hw) / (2 * hw) * self.nx).astype(np.intp), 0, self.nx - 1)
        iy = np.clip(((pos[:, 1] + hh) / (2 * hh) * self.ny).astype(np.intp), 0, self.ny - 1)
        self.counts += np.bincount(iy * self.nx + ix, minlength=len(self.counts))

    def grid(self) -> np.ndarray:
        """Share of all robot-steps spent in each cell (sums to 1 once any were counted)."""
        total = self.counts.sum()
        g = self.counts.reshape(self.ny, self.nx).astype(float)
        return g / total if total else g
