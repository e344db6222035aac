"""The forward camera of the sorting robots, and its local map of clusters.

``view`` gives every (robot, floor puck) pair in the robot's view cone
(``spec.Camera``: field of view and range, line of sight past the static
world). ``local_map`` turns each robot's view into clusters as Vardy et al.
(2014) define them (000): pucks of one type closer than a threshold form a
cluster, transitively (single linkage, the "homogeneous" definition); each
robot clusters only the pucks it sees. All robots at once: one graph whose
nodes are the view entries, one connected-components call.

Departure: the camera does not render pixels, so pucks are not occluded by
other pucks or robots; a puck in view is one blob of its colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from app.sim.geometry import segments_cross
from app.sim.spec import Camera


@dataclass(frozen=True)
class CameraView:
    """Entries: robot ``i`` sees puck ``j`` (puck index) of ``type`` at
    distance ``d`` and ``bearing`` (robot frame, rad); ``pos`` is the puck's
    centre (world frame)."""

    i: np.ndarray
    j: np.ndarray
    type: np.ndarray
    d: np.ndarray
    bearing: np.ndarray
    pos: np.ndarray

    @property
    def count(self) -> int:
        return len(self.i)


@dataclass(frozen=True)
class LocalMap:
    """Clusters in each robot's view. ``label`` (E,) maps view entries to
    clusters; per cluster: its robot, type, size, centroid (world), and its
    nearest member (puck index, distance, bearing in the robot frame)."""

    label: np.ndarray
    robot: np.ndarray
    type: np.ndarray
    size: np.ndarray
    centroid: np.ndarray
    nearest: np.ndarray
    nearest_d: np.ndarray
    nearest_bearing: np.ndarray

    @property
    def count(self) -> int:
        return len(self.robot)


def empty_view() -> CameraView:
    z = np.zeros(0)
    zi = np.zeros(0, dtype=np.int64)
    return CameraView(i=zi, j=zi, type=zi, d=z, bearing=z, pos=np.zeros((0, 2)))


def view(pos: np.ndarray, heading: np.ndarray, sensing: np.ndarray, puck_idx: np.ndarray, puck_pos: np.ndarray,
         puck_type: np.ndarray, camera: Camera, occluders: np.ndarray | None = None) -> CameraView:
    """The floor pucks (``puck_idx``, at ``puck_pos``) each sensing robot sees."""
    n = len(pos)
    if n == 0 or len(puck_idx) == 0:
        return empty_view()
    near = cKDTree(puck_pos).query_ball_point(pos, camera.range, return_sorted=False)
    ii = np.repeat(np.arange(n), [len(x) for x in near])
    if len(ii) == 0:
        return empty_view()
    kk = np.concatenate([np.asarray(x, dtype=np.intp) for x in near])
    delta = puck_pos[kk] - pos[ii]
    d = np.sqrt(np.einsum("ij,ij->i", delta, delta))
    rel = (np.arctan2(delta[:, 1], delta[:, 0]) - heading[ii] + np.pi) % (2 * np.pi) - np.pi
    ok = (np.abs(rel) <= camera.fov / 2.0) & sensing[ii]
    if occluders is not None and len(occluders) and ok.any():
        sel = np.flatnonzero(ok)
        ok[sel[segments_cross(pos[ii[sel]], puck_pos[kk[sel]], occluders)]] = False
    ii, kk, d, rel = ii[ok], kk[ok], d[ok], rel[ok]
    order = np.lexsort((d, ii))
    ii, kk, d, rel = ii[order], kk[order], d[order], rel[order]
    return CameraView(i=ii, j=puck_idx[kk], type=puck_type[kk], d=d, bearing=rel, pos=puck_pos[kk])


def local_map(v: CameraView, n: int, n_pucks: int, threshold: float) -> LocalMap:
    """Clusters of each robot's view: same-type pucks with centres closer
    than ``threshold``, transitively."""
    e = v.count
    if e == 0:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return LocalMap(label=zi, robot=zi, type=zi, size=zi, centroid=np.zeros((0, 2)), nearest=zi,
                        nearest_d=z, nearest_bearing=z)
    # pairs of seen pucks closer than the threshold, of one type, seen by one robot
    entry = np.full((n, n_pucks), -1, dtype=np.int64)
    entry[v.i, v.j] = np.arange(e)
    seen = np.unique(v.j)
    seen_pos = np.zeros((n_pucks, 2))
    seen_pos[v.j] = v.pos
    pairs = cKDTree(seen_pos[seen]).query_pairs(threshold, output_type="ndarray")
    rows: list[np.ndarray] = []
    cols: list[np.ndarray] = []
    if len(pairs):
        a, b = seen[pairs[:, 0]], seen[pairs[:, 1]]
        ta = np.zeros(n_pucks, dtype=np.int64)
        ta[v.j] = v.type
        same = ta[a] == ta[b]
        a, b = a[same], b[same]
        ea, eb = entry[:, a], entry[:, b]  # (N, Q): which robots see both ends
        both = (ea >= 0) & (eb >= 0)
        rows.append(ea[both])
        cols.append(eb[both])
    r = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, dtype=np.int64)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(e, e))
    k, label = connected_components(graph, directed=False)
    size = np.bincount(label, minlength=k)
    centroid = np.stack([np.bincount(label, v.pos[:, 0], k), np.bincount(label, v.pos[:, 1], k)], 1) / size[:, None]
    # entries are sorted by robot then distance: the first entry of a label is its nearest member
    first = np.full(k, -1, dtype=np.int64)
    order = np.arange(e)[::-1]
    first[label[order]] = order
    return LocalMap(label=label, robot=v.i[first], type=v.type[first], size=size, centroid=centroid,
                    nearest=v.j[first], nearest_d=v.d[first], nearest_bearing=v.bearing[first])


def pick_per_robot(n: int, robot: np.ndarray, mask: np.ndarray, *keys: np.ndarray) -> np.ndarray:
    """(N,) for each robot the index of the candidate (among ``mask``) that
    sorts first by ``keys`` (the first key is the primary), -1 if none."""
    out = np.full(n, -1, dtype=np.int64)
    cand = np.flatnonzero(mask)
    if len(cand) == 0:
        return out
    order = np.lexsort((*(k[cand] for k in reversed(keys)), robot[cand]))
    cand = cand[order]
    rob = robot[cand]
    first = np.ones(len(cand), dtype=bool)
    first[1:] = rob[1:] != rob[:-1]
    out[rob[first]] = cand[first]
    return out
