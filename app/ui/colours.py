"""Colours of the scene: LED colours as viser wants them, zone and puck
palettes, and a colour map for floor heatmaps."""

from __future__ import annotations

import numpy as np

LED_OFF = np.array([70, 70, 78], dtype=np.uint8)  # a robot whose LEDs are off is dark grey, not invisible
DEAD = np.array([15, 15, 15], dtype=np.uint8)

ZONE_COLOURS = {
    "nest": (250, 210, 90),
    "dump": (150, 110, 70),
    "dirt": (120, 90, 60),
    "dock": (90, 170, 250),
    "sticky": (200, 120, 200),
    "light": (255, 250, 180),
    "stick": (120, 70, 30),
    "work": (240, 140, 60),
}

DOCK_SLOT = np.array((30, 80, 160), dtype=np.uint8)  # a charging slot: darker than its dock

PUCK_COLOURS = np.array([
    (230, 60, 50), (40, 120, 230), (60, 180, 75), (250, 190, 30), (145, 30, 180), (70, 240, 240),
    (240, 50, 230), (210, 245, 60), (250, 190, 212), (0, 128, 128), (220, 190, 255), (170, 110, 40),
    (255, 250, 200), (128, 0, 0), (170, 255, 195), (128, 128, 0),
], dtype=np.uint8)


def linear(rgb: np.ndarray) -> np.ndarray:
    """viser takes per-instance colours as linear RGB: send ``255 (c / 255) ** 2.2``
    so that the colour on screen is the sRGB colour meant."""
    return (255.0 * (np.asarray(rgb, dtype=np.float32) / 255.0) ** 2.2).astype(np.uint8)


def robot_colours(led: np.ndarray, alive: np.ndarray) -> np.ndarray:
    rgb = np.where((led.max(axis=1, keepdims=True) == 0), LED_OFF, led)
    rgb = np.where(alive[:, None], rgb, DEAD)
    return linear(rgb)


# A perceptual map from dark blue through teal to yellow (viridis, 9 stops).
_STOPS = np.array([
    (68, 1, 84), (71, 44, 122), (59, 81, 139), (44, 113, 142), (33, 144, 141),
    (39, 173, 129), (92, 200, 99), (170, 220, 50), (253, 231, 37),
], dtype=float)


def heatmap(grid: np.ndarray, alpha: float = 0.75) -> np.ndarray:
    """RGBA image (ny, nx, 4) uint8 of ``grid`` scaled to its own range, rows as in the grid:
    viser lays an image's first row along the plane's -y edge, which is the arena's lowest y
    (checked on a screenshot against a field whose peak is at a known zone)."""
    g = np.asarray(grid, dtype=float)
    finite = np.isfinite(g)
    lo = g[finite].min() if finite.any() else 0.0
    hi = g[finite].max() if finite.any() else 1.0
    t = np.zeros_like(g) if hi <= lo else (np.where(finite, g, lo) - lo) / (hi - lo)
    x = t * (len(_STOPS) - 1)
    k = np.clip(x.astype(int), 0, len(_STOPS) - 2)
    f = (x - k)[..., None]
    rgb = _STOPS[k] * (1 - f) + _STOPS[k + 1] * f
    a = np.full((*g.shape, 1), 255 * alpha)
    return np.concatenate([rgb, a], axis=-1).astype(np.uint8)
