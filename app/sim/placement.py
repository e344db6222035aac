"""Random free places for robots: inside the arena, clear of obstacles,
barriers and each other."""

from __future__ import annotations

import numpy as np

from app.sim.geometry import StaticGeometry, point_segment_distance, points_in_polygon

GAP = 0.002  # clearance kept between bodies at placement (m)
MAX_TRIES = 200


def free_positions(n: int, rng: np.random.Generator, geometry: StaticGeometry, radius: float,
                   occupied: np.ndarray, occupied_radius: np.ndarray | None = None,
                   region: tuple[float, float, float, float] | None = None) -> np.ndarray:
    """``n`` positions (n, 2) drawn uniformly from the free floor of ``region``.

    Raises ValueError when the floor is too crowded to place them.
    """
    hw, hh = geometry.half_size
    lo = np.array([-hw + radius + GAP, -hh + radius + GAP])
    hi = np.array([hw - radius - GAP, hh - radius - GAP])
    if region is not None:
        lo = np.maximum(lo, [region[0] + radius, region[1] + radius])
        hi = np.minimum(hi, [region[2] - radius, region[3] - radius])
    if np.any(hi <= lo):
        raise ValueError("placement region is smaller than a robot")
    cell = 2 * radius + GAP
    grid: dict[tuple[int, int], list[int]] = {}
    placed: list[tuple[float, float]] = []
    others = [tuple(p) for p in occupied]
    other_r = list(occupied_radius) if occupied_radius is not None else [radius] * len(others)
    big = max([radius, *other_r]) if other_r else radius
    reach = int(np.ceil((radius + big + GAP) / cell))

    def add(idx: int, p: tuple[float, float]) -> None:
        grid.setdefault((int(p[0] // cell), int(p[1] // cell)), []).append(idx)

    everyone: list[tuple[float, float]] = list(others)
    radii: list[float] = list(other_r)
    for k, p in enumerate(everyone):
        add(k, p)
    segs = geometry.sensed
    tries = 0
    while len(placed) < n:
        tries += 1
        if tries > MAX_TRIES:
            raise ValueError(f"could not find free places for {n} robots (placed {len(placed)})")
        batch = rng.uniform(lo, hi, size=(max(64, 2 * (n - len(placed))), 2))
        ok = np.ones(len(batch), dtype=bool)
        if len(segs):
            ok &= point_segment_distance(batch, segs).min(axis=1) > radius + GAP
        for poly in geometry.solids:
            ok &= ~points_in_polygon(batch, poly)
        for x, y in batch[ok].tolist():
            cx, cy = int(x // cell), int(y // cell)
            clear = True
            for gx in range(cx - reach, cx + reach + 1):
                for gy in range(cy - reach, cy + reach + 1):
                    for q in grid.get((gx, gy), ()):
                        qx, qy = everyone[q]
                        if (qx - x) ** 2 + (qy - y) ** 2 < (radius + radii[q] + GAP) ** 2:
                            clear = False
                            break
                    if not clear:
                        break
                if not clear:
                    break
            if clear:
                everyone.append((x, y))
                radii.append(radius)
                add(len(everyone) - 1, (x, y))
                placed.append((x, y))
                if len(placed) == n:
                    break
    return np.array(placed, dtype=float).reshape(-1, 2)
