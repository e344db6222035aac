"""Sensors, computed once per step for all robots, vectorised.

Local interaction goes through sparse pair arrays from one cKDTree query;
reductions over pairs use ``np.bincount`` / ``np.maximum.at``, never a loop
over robots. Angles in a robot's frame are measured from its heading,
counter-clockwise positive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from app.sim.geometry import StaticGeometry, segments_cross, zone_contains
from app.sim.models import RobotModel
from app.sim.pair_index import PairIndex
from app.sim.spec import Zone


def norm(v: np.ndarray) -> np.ndarray:
    """Row lengths of (N, 2) vectors; several times faster than np.hypot."""
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class Pairs:
    """Directed pairs: robot ``i`` perceives robot ``j`` at distance ``d``
    and bearing ``bearing`` (world frame). Each unordered pair appears twice."""

    i: np.ndarray
    j: np.ndarray
    d: np.ndarray
    bearing: np.ndarray

    @property
    def count(self) -> int:
        return len(self.i)

    def within(self, r: float) -> Pairs:
        """The pairs at most ``r`` apart (a shorter range than the sensor's)."""
        keep = self.d <= r
        return Pairs(i=self.i[keep], j=self.j[keep], d=self.d[keep], bearing=self.bearing[keep])

    def per_robot(self, n: int) -> np.ndarray:
        """Number of robots each robot perceives."""
        return np.bincount(self.i, minlength=n)


def _directed(pos: np.ndarray, pairs: np.ndarray) -> Pairs:
    i = pairs.T.ravel()  # (a, b) then (b, a)
    j = pairs[:, ::-1].T.ravel()
    delta = pos[j] - pos[i]
    d = norm(delta)
    return Pairs(i=i, j=j, d=d, bearing=np.arctan2(delta[:, 1], delta[:, 0]))


def close_pairs(pos: np.ndarray, mask: np.ndarray, radius: float, index: PairIndex | None = None) -> np.ndarray:
    """Unordered pairs (P, 2) of row indices among ``mask`` within ``radius``
    (from the run's cached ``index`` when given, else a fresh tree)."""
    return (index or PairIndex(skin=0.0)).pairs(pos, radius, mask)


def neighbour_pairs(pos: np.ndarray, mask: np.ndarray, radius: float,
                    occluders: np.ndarray | None = None, index: PairIndex | None = None) -> Pairs:
    """Robots within ``radius`` of each other with a clear line of sight
    (walls, obstacles and barriers in ``occluders`` block it)."""
    pairs = close_pairs(pos, mask, radius, index)
    if occluders is not None and len(occluders) and len(pairs):
        blocked = segments_cross(pos[pairs[:, 0]], pos[pairs[:, 1]], occluders)
        pairs = pairs[~blocked]
    return _directed(pos, pairs)


def response(gap: np.ndarray, model: RobotModel) -> np.ndarray:
    """IR reading of a surface ``gap`` metres beyond the body (0 when out of range)."""
    x = np.clip(1.0 - np.asarray(gap) / model.ir_range, 0.0, 1.0)
    return np.power(x, model.ir_exponent)


_BINS = 720
_MAX_SPREAD = np.arcsin(1.0 / 1.9)  # angular radius of a body at the closest a contact allows


@lru_cache(maxsize=32)
def _sensor_candidates(model: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each of ``_BINS`` bearings, the few sensors that can possibly see a
    body there (a lookup table, so each pair is tested against ~4 sensors,
    not all of them), and those sensors' unit vectors (x and y tables)."""
    angles = np.asarray(model.ir_angles)
    centres = -np.pi + (np.arange(_BINS) + 0.5) * 2 * np.pi / _BINS
    off = np.abs(wrap(centres[:, None] - angles[None, :]))
    reach = model.ir_aperture / 2.0 + _MAX_SPREAD + np.pi / _BINS
    k = max(1, int((off <= reach).sum(axis=1).max()))
    table = np.argsort(off, axis=1, kind="stable")[:, :k]
    dirs = model.ir_directions
    return table, dirs[table, 0], dirs[table, 1]


def _circle_readings(ii: np.ndarray, delta: np.ndarray, target_r: np.ndarray | float, cos_h: np.ndarray,
                     sin_h: np.ndarray, model: RobotModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Readings of round bodies at ``delta`` (world frame) from robots ``ii``.

    A sensor sees a body within its half-opening plus the body's angular
    radius; off its axis the reading falls with a cosine lobe to 0 at that
    edge. Returns (pair index into ``ii``, sensor index, value) for every
    non-zero reading.
    """
    table, table_x, table_y = _sensor_candidates(model)
    d = np.maximum(norm(delta), 1e-9)
    c, s = cos_h[ii], sin_h[ii]
    ux = (delta[:, 0] * c + delta[:, 1] * s) / d  # unit vector to the body, robot frame
    uy = (delta[:, 1] * c - delta[:, 0] * s) / d
    b = ((np.arctan2(uy, ux) + np.pi) * (_BINS / (2 * np.pi))).astype(np.intp) % _BINS
    cos_off = ux[:, None] * table_x[b] + uy[:, None] * table_y[b]  # (P, K), row gathers only
    # cos(half + asin(x)) with x = r / d, the body's angular radius, without trig
    x = np.minimum(1.0, target_r / d)
    half = model.ir_aperture / 2.0
    cos_edge = math.cos(half) * np.sqrt(1.0 - x * x) - math.sin(half) * x
    cos_off -= cos_edge[:, None]
    pi, pk = np.nonzero(cos_off > 0)
    gap = d - model.radius - target_r
    value = response(np.broadcast_to(gap, d.shape)[pi], model) * cos_off[pi, pk] / (1.0 - cos_edge[pi])
    return pi, table[b[pi], pk], value


def ir_proximity(pos: np.ndarray, heading: np.ndarray, sensing: np.ndarray, model: RobotModel,
                 geometry: StaticGeometry, rng: np.random.Generator,
                 extra_circles: tuple[np.ndarray, np.ndarray] | None = None,
                 robot_channel: bool = True, index: PairIndex | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """IR proximity sectors, each in [0, 1]: 1 touching, falling as
    (1 - gap / ir_range) ** ir_exponent to 0 at ``ir_range`` beyond the body
    surface; the maximum over what the sector sees, plus white noise of
    ``ir_noise`` of the range, clipped. A round body seen off a sensor's axis
    reads less (see ``_circle_readings``); walls and obstacles are found by one ray per sensor.

    Returns (all, robots): readings (N, S) of everything, and of robots only
    (alive robots' modulated IR, the "robot close" feature extractor of 002
    Sec. 3; demodulation rejects the white noise, so this channel has none).
    Robots that do not sense (powered down) read zeros. With
    ``robot_channel`` False the second array is not computed (None).
    """
    n, s = len(pos), len(model.ir_angles)
    r = model.radius
    total = np.zeros((n, s))
    robots = np.zeros((n, s)) if robot_channel else None
    if n == 0:
        return total, robots
    cos_h, sin_h = np.cos(heading), np.sin(heading)

    # Robots (alive or not: a powered-down robot is still a body).
    pairs = close_pairs(pos, np.ones(n, bool), 2 * r + model.ir_range, index)
    if len(pairs):
        ii = pairs.T.ravel()  # both directions: (a, b) then (b, a)
        jj = pairs[:, ::-1].T.ravel()
        delta = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        k, sensor, value = _circle_readings(ii, np.concatenate([delta, -delta]), r, cos_h, sin_h, model)
        cell = ii[k] * s + sensor  # flat indices: ufunc.at is ~10x faster on 1-D
        np.maximum.at(total.reshape(-1), cell, value)
        if robots is not None:
            emitting = sensing[jj[k]]
            np.maximum.at(robots.reshape(-1), cell[emitting], value[emitting])

    # Other circles (movable pucks), seen like robots but never as robots.
    if extra_circles is not None and len(extra_circles[0]):
        cpos, crad = extra_circles
        near = cKDTree(cpos).query_ball_point(pos, r + model.ir_range + float(crad.max()), return_sorted=False)
        ii = np.repeat(np.arange(n), [len(x) for x in near])
        if len(ii):
            jj = np.concatenate([np.asarray(x, dtype=np.intp) for x in near])
            k, sensor, value = _circle_readings(ii, cpos[jj] - pos[ii], crad[jj], cos_h, sin_h, model)
            np.maximum.at(total.reshape(-1), ii[k] * s + sensor, value)

    # Static surfaces: one ray per sensor, only for robots near a surface.
    near = np.flatnonzero(geometry.near_surface(pos, r + model.ir_range))
    if len(near):
        a = (heading[near, None] + np.asarray(model.ir_angles)[None, :]).ravel()
        dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
        origins = np.repeat(pos[near], s, axis=0)
        t = geometry.cast(origins, dirs, r + model.ir_range).reshape(len(near), s)
        total[near] = np.maximum(total[near], response(t - r, model))

    total += rng.uniform(-model.ir_noise, model.ir_noise, size=(n, s))
    np.clip(total, 0.0, 1.0, out=total)
    if not sensing.all():
        total[~sensing] = 0.0
        if robots is not None:
            robots[~sensing] = 0.0
    return total, robots


def sound(pos: np.ndarray, heading: np.ndarray, alive: np.ndarray, model: RobotModel,
          index: PairIndex | None = None) -> np.ndarray:
    """Readings (N, 4) of the directional microphones.

    Every alive robot emits omnidirectionally, always on; intensity falls
    linearly from 1 at the source to 0 at ``sound_range``. Sources sum and
    cannot be told apart (the perceptual aliasing of 002, Fig. 4.2).
    Microphone k reads sum_j max(0, cos(phi_kj)) * (1 - d_j / range).
    """
    n = len(pos)
    mics = np.asarray(model.mic_angles)
    out = np.zeros((n, len(mics)))
    pairs = neighbour_pairs(pos, alive, model.sound_range, index=index)
    if pairs.count == 0:
        return out
    intensity = np.clip(1.0 - pairs.d / model.sound_range, 0.0, 1.0)
    rel = pairs.bearing - heading[pairs.i]
    for k, m in enumerate(mics):
        gain = np.maximum(0.0, np.cos(rel - m))
        out[:, k] = np.bincount(pairs.i, weights=intensity * gain, minlength=n)
    out[~alive] = 0.0
    return out


def ground(pos: np.ndarray, zones: list[Zone]) -> np.ndarray:
    """Index of the zone under each robot (the first that contains it), -1 if none."""
    out = np.full(len(pos), -1, dtype=np.int64)
    for k in range(len(zones) - 1, -1, -1):
        out[zone_contains(zones[k], pos)] = k
    return out


def vector_sum(readings: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Sum over sensors of reading x the sensor's unit vector, in the robot frame (N, 2)."""
    return np.stack([readings @ np.cos(angles), readings @ np.sin(angles)], axis=1)
