"""Docking stations: the charging slots of the world's zones of kind "dock".

A rect dock holds its ``slots`` evenly spaced along its long axis, on the
centre line; a circle dock holds one slot at its centre, or several on a
ring at half its radius. Each slot is a place where one robot charges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.sim.spec import Zone


@dataclass(frozen=True)
class Slots:
    pos: np.ndarray  # (S, 2) slot centres (m)
    dock: np.ndarray  # (S,) index of the slot's dock in ``centres``
    centres: np.ndarray  # (D, 2) dock centres (m)
    inward: np.ndarray  # (S, 2) unit vector from the slot toward the arena centre: where robots come from

    @property
    def count(self) -> int:
        return len(self.pos)


def dock_slots(zones: list[Zone]) -> Slots:
    pos: list[np.ndarray] = []
    dock: list[int] = []
    centres: list[tuple[float, float]] = []
    for z in zones:
        if z.kind != "dock":
            continue
        k = z.slots or 1
        c = np.asarray(z.center, dtype=float)
        if z.shape == "rect":
            assert z.size is not None
            axis = 0 if z.size[0] >= z.size[1] else 1
            length = z.size[axis]
            offs = -length / 2 + (np.arange(k) + 0.5) * length / k
            p = np.tile(c, (k, 1))
            p[:, axis] += offs
        elif k == 1:
            p = c[None, :]
        else:
            assert z.radius is not None
            a = 2 * np.pi * np.arange(k) / k
            p = c + 0.5 * z.radius * np.stack([np.cos(a), np.sin(a)], axis=1)
        pos.append(p)
        dock += [len(centres)] * k
        centres.append((float(c[0]), float(c[1])))
    if not pos:
        return Slots(np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2)))
    cs = np.asarray(centres, dtype=float)
    norm = np.sqrt((cs**2).sum(axis=1))[:, None]
    inward = np.where(norm > 0, -cs / np.maximum(norm, 1e-12), [1.0, 0.0])
    d = np.asarray(dock, dtype=np.int64)
    return Slots(np.vstack(pos), d, cs, inward[d])


def second_line(slots: Slots, offset: float, extend: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The waiting line of each dock (the "second line" of the two-line docking): the segment
    from its first to its last slot, moved ``offset`` toward the arena centre and ``extend``
    longer at both ends. Ends (D, 2), (D, 2)."""
    d = len(slots.centres)
    a, b = np.zeros((d, 2)), np.zeros((d, 2))
    for k in range(d):
        mine = slots.dock == k
        p, inward = slots.pos[mine], slots.inward[mine][0]
        a[k], b[k] = p[0] + offset * inward, p[-1] + offset * inward
        along = b[k] - a[k]
        length = float(np.linalg.norm(along))
        if length > 0:
            a[k] -= extend * along / length
            b[k] += extend * along / length
    return a, b


def nearest_on_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each point: the nearest segment's index, the nearest point on it and its parameter t in [0, 1]."""
    ab = b - a  # (D, 2)
    ll = np.maximum((ab * ab).sum(axis=1), 1e-12)
    t = np.clip(((points[:, None, :] - a[None]) * ab[None]).sum(axis=2) / ll[None], 0.0, 1.0)  # (P, D)
    q = a[None] + t[..., None] * ab[None]
    dist = ((points[:, None, :] - q) ** 2).sum(axis=2)
    k = dist.argmin(axis=1)
    rows = np.arange(len(points))
    return k, q[rows, k], t[rows, k]
