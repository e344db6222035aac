"""Vectorised 2D geometry: outlines of the static world as segments, ray
casts, line-of-sight tests and zone containment. Pure numpy, no physics."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from app.sim.spec import (
    BoxObstacle,
    CylinderObstacle,
    HollowCylinderObstacle,
    WorldSpec,
    Zone,
)

CIRCLE_SIDES = 24


def rounded_rect(hw: float, hh: float, r: float, arc_sides: int = 6) -> np.ndarray:
    """Closed outline (K, 2) of a rectangle of half extents hw, hh with corner radius r."""
    if r <= 0:
        return np.array([[hw, hh], [-hw, hh], [-hw, -hh], [hw, -hh]], dtype=float)
    r = min(r, hw, hh)
    pts = []
    for cx, cy, a0 in ((hw - r, hh - r, 0.0), (-hw + r, hh - r, 0.5 * math.pi),
                       (-hw + r, -hh + r, math.pi), (hw - r, -hh + r, 1.5 * math.pi)):
        for k in range(arc_sides + 1):
            a = a0 + 0.5 * math.pi * k / arc_sides
            pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.array(pts, dtype=float)


def circle_outline(cx: float, cy: float, r: float, sides: int = CIRCLE_SIDES) -> np.ndarray:
    """Circumscribed polygon so that nothing inside the circle is seen as free."""
    a = 2.0 * math.pi * np.arange(sides) / sides
    rr = r / math.cos(math.pi / sides)
    return np.stack([cx + rr * np.cos(a), cy + rr * np.sin(a)], axis=1)


def box_outline(cx: float, cy: float, w: float, h: float, angle: float = 0.0) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    local = np.array([[w, h], [-w, h], [-w, -h], [w, -h]]) / 2.0
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def barrier_outline(start: tuple[float, float], end: tuple[float, float], thickness: float) -> np.ndarray:
    p, q = np.asarray(start, float), np.asarray(end, float)
    d = q - p
    length = float(np.hypot(*d))
    angle = math.atan2(d[1], d[0]) if length > 0 else 0.0
    mid = (p + q) / 2.0
    return box_outline(mid[0], mid[1], max(length, 1e-6) + thickness, thickness, angle)


def closed_segments(outline: np.ndarray) -> np.ndarray:
    """Segments (K, 4) x1, y1, x2, y2 joining consecutive outline points."""
    return np.concatenate([outline, np.roll(outline, -1, axis=0)], axis=1)


@dataclass
class StaticGeometry:
    """The surfaces robots sense: arena walls, obstacles and barriers as
    segments, each tagged with its owner so a barrier can be taken out."""

    segments: np.ndarray  # (M, 4)
    owner: np.ndarray  # (M,) int: -1 arena wall, 0 obstacle, k + 1 barrier k
    barrier_ids: list[str]
    solids: list[np.ndarray]  # outlines of solid obstacles (robots cannot be inside)
    half_size: tuple[float, float]
    active: np.ndarray  # (M,) bool
    corner_radius: float = 0.0

    @property
    def sensed(self) -> np.ndarray:
        """Active segments, for IR ray casts."""
        return self.segments[self.active]

    @property
    def occluders(self) -> np.ndarray:
        """Active segments that can block line of sight inside the arena.
        The arena is convex, so its own walls never stand between two robots."""
        return self.segments[self.active & (self.owner >= 0)]

    def cast(self, origins: np.ndarray, dirs: np.ndarray, max_len: float) -> np.ndarray:
        """Distance along each ray to the nearest active surface (``inf`` beyond
        ``max_len``). A square-cornered arena is a box: its walls are hit
        analytically, and only obstacles and barriers are ray-cast."""
        if self.corner_radius > 0:
            return ray_cast(origins, dirs, self.sensed, max_len)
        hw, hh = self.half_size
        with np.errstate(divide="ignore"):
            tx = (np.copysign(hw, dirs[:, 0]) - origins[:, 0]) / dirs[:, 0]
            ty = (np.copysign(hh, dirs[:, 1]) - origins[:, 1]) / dirs[:, 1]
        t = np.minimum(np.abs(tx), np.abs(ty))  # inside the box both are >= 0 (-0 for a zero component)
        t[t > max_len] = np.inf
        inner = self.occluders
        return np.minimum(t, ray_cast(origins, dirs, inner, max_len)) if len(inner) else t

    def near_surface(self, pos: np.ndarray, reach: float) -> np.ndarray:
        """Robots (N,) bool that may be within ``reach`` of an active surface:
        a cheap box test for the arena walls, bounding boxes then exact
        distances for the segments inside."""
        hw, hh = self.half_size
        margin = reach + self.corner_radius
        near = (np.abs(pos[:, 0]) > hw - margin) | (np.abs(pos[:, 1]) > hh - margin)
        inner = self.segments[self.active & (self.owner >= 0)]
        if len(inner):
            lo = np.minimum(inner[:, 0:2], inner[:, 2:4]).min(axis=0) - reach
            hi = np.maximum(inner[:, 0:2], inner[:, 2:4]).max(axis=0) + reach
            cand = np.flatnonzero(np.all((pos >= lo) & (pos <= hi), axis=1) & ~near)
            if len(cand):
                near[cand] = point_segment_distance(pos[cand], inner).min(axis=1) < reach
        return near

    def remove_barrier(self, barrier_id: str) -> None:
        k = self.barrier_ids.index(barrier_id)
        self.active &= self.owner != k + 1


def build_static_geometry(spec: WorldSpec, half_size: tuple[float, float]) -> StaticGeometry:
    hw, hh = half_size
    parts = [closed_segments(rounded_rect(hw, hh, spec.arena.corner_radius))]
    owners = [np.full(len(parts[0]), -1)]
    solids: list[np.ndarray] = []
    for ob in spec.obstacles:
        if isinstance(ob, BoxObstacle):
            outline = box_outline(*ob.center, *ob.size, ob.angle)
            solids.append(outline)
            segs = closed_segments(outline)
        elif isinstance(ob, CylinderObstacle):
            outline = circle_outline(*ob.center, ob.radius)
            solids.append(outline)
            segs = closed_segments(outline)
        elif isinstance(ob, HollowCylinderObstacle):
            outer = closed_segments(circle_outline(*ob.center, ob.radius))
            # inscribed inner polygon keeps the ring's hole conservative
            inner_r = (ob.radius - ob.wall) * math.cos(math.pi / CIRCLE_SIDES) ** 2
            inner = closed_segments(circle_outline(*ob.center, inner_r))
            segs = np.concatenate([outer, inner])
        else:  # pragma: no cover - the spec's union is exhaustive
            raise TypeError(ob)
        parts.append(segs)
        owners.append(np.zeros(len(segs), dtype=int))
    for k, b in enumerate(spec.barriers):
        segs = closed_segments(barrier_outline(b.start, b.end, b.thickness))
        parts.append(segs)
        owners.append(np.full(len(segs), k + 1))
    segments = np.concatenate(parts)
    owner = np.concatenate(owners).astype(int)
    return StaticGeometry(
        segments=segments,
        owner=owner,
        barrier_ids=[b.id for b in spec.barriers],
        solids=solids,
        half_size=half_size,
        active=np.ones(len(segments), dtype=bool),
        corner_radius=spec.arena.corner_radius,
    )


def _cross(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    return ax * by - ay * bx


def _crossings(p: np.ndarray, r: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where segments p[k] + t r[k], t in [0, 1], cross ``segments`` (M, 4):
    t (K, M) and whether they cross at all (K, M)."""
    px, py = p[:, 0:1], p[:, 1:2]
    rx, ry = r[:, 0:1], r[:, 1:2]
    ax, ay = segments[None, :, 0], segments[None, :, 1]
    ex, ey = segments[None, :, 2] - ax, segments[None, :, 3] - ay
    denom = _cross(rx, ry, ex, ey)
    parallel = np.abs(denom) <= 1e-12
    inv = 1.0 / np.where(parallel, 1.0, denom)  # no divide-by-zero; parallel pairs never cross
    wx, wy = ax - px, ay - py
    t = _cross(wx, wy, ex, ey) * inv
    u = _cross(wx, wy, rx, ry) * inv
    return t, ~parallel & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)


def ray_cast(origins: np.ndarray, dirs: np.ndarray, segments: np.ndarray, max_len: float) -> np.ndarray:
    """Distance along each ray (R,) to the nearest segment, ``inf`` if none
    within ``max_len``. ``dirs`` are unit vectors."""
    if len(origins) == 0 or len(segments) == 0:
        return np.full(len(origins), np.inf)
    t, hit = _crossings(origins, dirs * max_len, segments)
    return np.where(hit, t, np.inf).min(axis=1) * max_len


def segments_cross(p: np.ndarray, q: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """For each segment p[k]-q[k] (P, 2), whether it crosses any of ``segments``."""
    if len(p) == 0 or len(segments) == 0:
        return np.zeros(len(p), dtype=bool)
    return np.any(_crossings(p, q - p, segments)[1], axis=1)


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distances (N, M) from points to segments."""
    a = segments[None, :, 0:2]
    e = segments[None, :, 2:4] - a
    w = points[:, None, :] - a
    ee = np.maximum((e * e).sum(-1), 1e-18)
    t = np.clip((w * e).sum(-1) / ee, 0.0, 1.0)
    d = w - t[..., None] * e
    return np.sqrt((d * d).sum(-1))


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd rule containment of points (N, 2) in a closed polygon (K, 2)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = poly[None, :, 0], poly[None, :, 1]
    x2, y2 = np.roll(poly, -1, axis=0)[None, :, 0], np.roll(poly, -1, axis=0)[None, :, 1]
    straddle = (y1 > y) != (y2 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
    return (straddle & (x < xc)).sum(axis=1) % 2 == 1


def zone_contains(zone: Zone, points: np.ndarray) -> np.ndarray:
    c = np.asarray(zone.center, float)
    d = points - c
    if zone.shape == "circle":
        assert zone.radius is not None
        return (d * d).sum(axis=1) <= zone.radius**2
    assert zone.size is not None
    return (np.abs(d[:, 0]) <= zone.size[0] / 2) & (np.abs(d[:, 1]) <= zone.size[1] / 2)


def zones_of_kind(zones: Iterable[Zone], kind: str) -> list[Zone]:
    return [z for z in zones if z.kind == kind]


def in_any_zone(zones: Iterable[Zone], points: np.ndarray) -> np.ndarray:
    """Per point: inside at least one of ``zones``."""
    out = np.zeros(len(points), bool)
    for z in zones:
        out |= zone_contains(z, points)
    return out
