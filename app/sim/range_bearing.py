"""Broadcast messages with a per-robot emitter range: who hears whom.

Every alive robot carries one emitter/receiver pair on top of its centre
with a 360-degree aperture (003, Sec. 4.1.2, the Webots Emitter and
Receiver nodes). A receiver ``i`` gets the message of sender ``j`` when
``j`` is alive, ``|p_j - p_i| <= range_j`` (the sender's range decides, so
links can be one-way) and, for infra-red, no wall, obstacle or barrier
stands between them (robots do not block: the device sits above the body).
A radio (``through_walls``) passes through everything.

Per message the receiver reads what Webots gives: the signal strength
``1 / r**2``, the emitter direction in its own frame, and the payload, here
the sender's compass heading (Listing 4.10).

Vectorised: one sparse pair query (the run's ``PairIndex``) at the largest
range of any sender, one line-of-sight test per unordered pair (exact only
near an obstacle's bounding box; a loop over obstacles, never over robots),
then a filter by each sender's own range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.sim.geometry import segments_cross
from app.sim.pair_index import PairIndex
from app.sim.sensors import close_pairs, norm, wrap

_MIN_D = 1e-6  # bodies never overlap this much; keeps 1 / r**2 finite


@dataclass(frozen=True)
class Emitters:
    """What a behaviour broadcasts with: each robot's emitter range (N,) in metres,
    and whether the medium passes through walls and obstacles (radio) or not (IR)."""

    range: np.ndarray
    through_walls: bool = False


@dataclass(frozen=True)
class Messages:
    """One step's receptions, one row per (receiver ``i``, sender ``j``) message."""

    i: np.ndarray  # receiver rows
    j: np.ndarray  # sender rows
    distance: np.ndarray  # centre distance (m)
    direction: np.ndarray  # emitter direction in the receiver's frame (rad, CCW from ahead)
    heading: np.ndarray  # payload: the sender's compass heading (rad, world frame)

    @property
    def count(self) -> int:
        return len(self.i)

    @property
    def strength(self) -> np.ndarray:
        """Webots' received signal strength, 1 / r**2 (m^-2)."""
        return 1.0 / np.maximum(self.distance, _MIN_D) ** 2

    def per_robot(self, n: int) -> np.ndarray:
        """Number of robots each robot hears."""
        return np.bincount(self.i, minlength=n)

    def ranked(self, n: int, ranks: int = 2) -> np.ndarray:
        """(ranks, n): for each receiver, the message index of its strongest
        sender (row 0: nearest), second strongest (row 1) ..., -1 when it hears
        fewer. One sort for all ranks."""
        out = np.full((ranks, n), -1, dtype=np.intp)
        if self.count == 0:
            return out
        order = np.lexsort((self.distance, self.i))  # by receiver, nearest first (stable)
        recv = self.i[order]
        first = np.flatnonzero(np.r_[True, recv[1:] != recv[:-1]])
        pos = np.arange(len(order)) - np.repeat(first, np.diff(np.r_[first, len(order)]))
        for k in range(ranks):
            sel = order[pos == k]
            out[k, self.i[sel]] = sel
        return out


def _outlines(segments: np.ndarray) -> list[np.ndarray]:
    """Split segments into runs that join end to start (one closed outline
    each, as ``geometry`` builds them): indices per run."""
    if len(segments) == 0:
        return []
    breaks = np.flatnonzero(np.any(segments[1:, 0:2] != segments[:-1, 2:4], axis=1)) + 1
    return np.split(np.arange(len(segments)), breaks)


def line_of_sight_blocked(p: np.ndarray, q: np.ndarray, occluders: np.ndarray) -> np.ndarray:
    """For each segment p[k]-q[k], whether it crosses any occluder: exact
    crossings only against the outlines whose bounding box the segment's
    bounding box overlaps (most pairs are far from every obstacle)."""
    blocked = np.zeros(len(p), dtype=bool)
    if len(p) == 0 or len(occluders) == 0:
        return blocked
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    for idx in _outlines(occluders):
        seg = occluders[idx]
        s_lo = np.minimum(seg[:, 0:2], seg[:, 2:4]).min(axis=0)
        s_hi = np.maximum(seg[:, 0:2], seg[:, 2:4]).max(axis=0)
        cand = np.flatnonzero(~blocked & np.all(lo <= s_hi, axis=1) & np.all(hi >= s_lo, axis=1))
        if len(cand):
            blocked[cand] = segments_cross(p[cand], q[cand], seg)
    return blocked


def empty_messages() -> Messages:
    z = np.zeros(0)
    zi = np.zeros(0, dtype=np.intp)
    return Messages(i=zi, j=zi, distance=z, direction=z, heading=z)


def receive(pos: np.ndarray, heading: np.ndarray, alive: np.ndarray, emitters: Emitters,
            occluders: np.ndarray | None = None, index: PairIndex | None = None) -> Messages:
    """Messages of every alive sender to every alive receiver it reaches (see the module doc).

    ``occluders`` are the segments that block infra-red; they are ignored when
    ``emitters.through_walls``. A sender's range of 0 (or less) sends nothing.
    """
    n = len(pos)
    reach = np.where(alive, np.asarray(emitters.range, dtype=float), 0.0)
    r_max = float(reach.max(initial=0.0))
    if n < 2 or r_max <= 0.0:
        return empty_messages()
    pairs = close_pairs(pos, alive, r_max, index)
    if len(pairs) == 0:
        return empty_messages()
    a, b = pairs[:, 0], pairs[:, 1]
    delta = pos[b] - pos[a]
    d = norm(delta)
    a_hears_b = d <= reach[b]
    b_hears_a = d <= reach[a]
    any_link = a_hears_b | b_hears_a
    if not emitters.through_walls and occluders is not None and len(occluders):
        k = np.flatnonzero(any_link)
        blocked = line_of_sight_blocked(pos[a[k]], pos[b[k]], occluders)
        any_link[k[blocked]] = False
        a_hears_b &= any_link
        b_hears_a &= any_link
    # directed: (receiver a, sender b) then (receiver b, sender a)
    i = np.concatenate([a[a_hears_b], b[b_hears_a]])
    j = np.concatenate([b[a_hears_b], a[b_hears_a]])
    dist = np.concatenate([d[a_hears_b], d[b_hears_a]])
    dv = np.concatenate([delta[a_hears_b], -delta[b_hears_a]])
    direction = wrap(np.arctan2(dv[:, 1], dv[:, 0]) - heading[i])
    return Messages(i=i, j=j, distance=dist, direction=direction, heading=heading[j].copy())
