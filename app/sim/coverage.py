"""Coverage of the arena by the robots' sensing discs (001 Sec. 12.6.2).

``CoverageGrid`` marks every cell whose centre has been within the sensing
radius R_s of a robot; the covered share of the arena is S_cov / S_sw.
``kinetic_coverage`` is the chapter's estimate, eq. 12.17, for comparison.
"""

from __future__ import annotations

import math

import numpy as np


class CoverageGrid:
    """Cells of side ``cell`` over the arena's inner rectangle, indexed ``[iy, ix]``
    (row 0 at the lowest y, as ``app.sim.fields``); a disc stamp of offsets is
    precomputed, so marking N robots is one flat index assignment."""

    def __init__(self, half_size: tuple[float, float], radius: float, cell: float) -> None:
        hw, hh = half_size
        self.half_size = half_size
        self.radius, self.cell = radius, cell
        self.nx, self.ny = max(1, round(2 * hw / cell)), max(1, round(2 * hh / cell))
        self.seen = np.zeros(self.ny * self.nx, dtype=bool)
        r = math.ceil(radius / cell)
        dx, dy = np.meshgrid(np.arange(-r, r + 1), np.arange(-r, r + 1))
        disc = (dx * cell) ** 2 + (dy * cell) ** 2 <= radius**2  # cells whose centre is within R_s of the robot's
        self._dx, self._dy = dx[disc], dy[disc]
        self._sx, self._sy = self.nx / (2 * hw), self.ny / (2 * hh)

    def add(self, pos: np.ndarray) -> None:
        """Stamp the disc round each robot's cell (exact to half a cell at the disc's edge)."""
        if len(pos) == 0:
            return
        hw, hh = self.half_size
        ix = np.floor((pos[:, 0] + hw) * self._sx).astype(np.intp)[:, None] + self._dx
        iy = np.floor((pos[:, 1] + hh) * self._sy).astype(np.intp)[:, None] + self._dy
        ok = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        self.seen[iy[ok] * self.nx + ix[ok]] = True

    @property
    def fraction(self) -> float:
        return float(self.seen.mean())

    def grid(self) -> np.ndarray:
        return self.seen.reshape(self.ny, self.nx).astype(float)


def kinetic_coverage(n: int, t: np.ndarray | float, v: float, r_s: float, area: float) -> np.ndarray:
    """Eq. 12.17: S_cov = 2 R_s N v t - S_ov1 - S_ov2, as a share of the arena S_sw.

    S_ov1 (eq. 12.15, the overlap with other robots' trails) counts only where
    it is >= 0, as the chapter says; S_ov2 (eq. 12.16, the overlap with a
    robot's own trail after avoidance turns, alpha = 30 deg) is used as printed
    (digest 001 Sec. 15 checks it against the chapter's 1 min and 10 s).
    """
    t = np.maximum(np.asarray(t, dtype=float), 1e-12)
    nvt = n * v * t
    s_l = 2 * r_s * nvt
    s_ov1 = np.maximum((math.pi * r_s**2 * nvt**2 - 4 * r_s**2 * area) / (2 * r_s * nvt), 0.0)
    s_ov2 = 2 * math.sqrt(2) * v * t * r_s**3 * n / (0.268 * area)
    return np.asarray((s_l - s_ov1 - s_ov2) / area)


def kinetic_cover_time(n: int, v: float, r_s: float, area: float, t_max: float = 1e4) -> float:
    """The first t (s) at which eq. 12.17 reaches the whole arena (its maximum if it never does)."""
    t = np.linspace(0.0, t_max / max(n, 1), 200_001)[1:]
    f = kinetic_coverage(n, t, v, r_s, area)
    hit = np.flatnonzero(f >= 1.0)
    return float(t[hit[0]] if len(hit) else t[np.argmax(f)])
