"""Pucks with a type, and the robots' grippers.

Pucks are movable objects of kind "puck" (``spec.objects``) plus the
``spec.puck_sets`` placed here at random. Their type is the ``colour`` int.
Index ``k`` of every array here is puck ``k``; ``rows[k]`` is its index among
the physics world's movable objects.

Grippers (``spec.gripper``):

* ``scoop``: three segments (two arms with inward lips) added to each robot
  body, a concave compound shape that pushes pucks physically. A pymunk
  post-solve callback on scoop/puck contacts sums the impulses of each step
  (a per-contact callback: contacts are few, and pymunk offers no batch
  read of arbiters); ``scoop_force`` is their mean force over the step (N),
  the microswitch reading. Pushing a chain of pucks at steady speed, it is
  about the pucks' summed floor friction (``mu m g`` each).
* ``carry``: ``pick`` takes the floor puck in the gripper zone off the floor
  (it stops colliding and rides on the robot), ``drop`` puts it back just in
  front. ``Swarm.carrying`` holds the carried puck's index (-1 none).

Everything per step is vectorised over robots; pick/drop touch one pymunk
shape per puck that changes hands (events, not a per-robot loop).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pymunk
from scipy.spatial import cKDTree

from app.sim.geometry import StaticGeometry, point_segment_distance, points_in_polygon, segments_cross
from app.sim.models import RobotModel
from app.sim.placement import free_positions
from app.sim.spec import MovableObject, WorldSpec

if TYPE_CHECKING:
    from app.sim.interface import Command
    from app.sim.physics import PhysicsWorld
    from app.sim.swarm import Swarm

SCOOP_TYPE = 81  # pymunk collision types
PUCK_TYPE = 82
CAT_ROBOT = 0b01  # shape-filter categories
CAT_PUCK = 0b10
CARRIED = pymunk.ShapeFilter(categories=0, mask=0)  # a carried puck collides with nothing
ON_FLOOR = pymunk.ShapeFilter(categories=CAT_PUCK)
DROP_GAP = 0.003  # gap between the body and a dropped puck (m)
DROP_ANGLES = np.array([0.0, 0.5, -0.5, 1.0, -1.0])  # where a drop may go, off the heading (rad), in order


def scoop_segments(robot_radius: float, width: float, depth: float, lip: float) -> list[tuple[tuple[float, float],
                                                                                          tuple[float, float]]]:
    """The scoop's segments in the robot frame (x forward): two arms at
    y = +-width/2 from where they leave the body to ``depth`` beyond its
    front, and a lip at each tip pointing inward."""
    half = width / 2.0
    x0 = math.sqrt(max(robot_radius**2 - half**2, 0.0))
    x1 = robot_radius + depth
    segs = []
    for s in (1.0, -1.0):
        segs.append(((x0, s * half), (x1, s * half)))
        if lip > 0:
            segs.append(((x1, s * half), (x1, s * (half - lip))))
    return segs


class PuckWorld:
    def __init__(self, world: WorldSpec, physics: PhysicsWorld, geometry: StaticGeometry,
                 rng: np.random.Generator, model: RobotModel, dt: float) -> None:
        self.world = world
        self.physics = physics
        self.geometry = geometry
        self.model = model
        self.dt = dt
        self.gripper = world.gripper
        rows = [k for k, o in enumerate(world.objects) if o.kind == "puck"]
        types = [world.objects[k].colour for k in rows]
        radii = [world.objects[k].puck_radius for k in rows]
        for ps in world.puck_sets:
            occ, _ = physics.object_state()
            pos = free_positions(ps.count, rng, geometry, ps.radius, occ.reshape(-1, 2),
                                 np.asarray(physics.object_radii, dtype=float), region=ps.region)
            for x, y in pos.tolist():
                rows.append(len(physics.object_radii))
                physics.add_object(MovableObject(kind="puck", center=(x, y), radius=ps.radius, mass=ps.mass,
                                                 colour=ps.colour))
                types.append(ps.colour)
                radii.append(ps.radius)
        self.rows = np.asarray(rows, dtype=np.intp)
        self.types = np.asarray(types, dtype=np.int64)
        self.radii = np.asarray(radii, dtype=float)
        self.on_floor = np.ones(len(self.rows), dtype=bool)
        self._shapes = [next(iter(physics.object_body(int(r)).shapes)) for r in self.rows]
        for sh in self._shapes:
            sh.collision_type = PUCK_TYPE
            sh.filter = ON_FLOOR
        self.scoop_force = np.zeros(0)  # (N,) mean force on each scoop in the last step (N)
        self.scoop_pucks = np.zeros(0, dtype=np.int64)  # (N,) pucks touching each scoop in the last step
        self._impulse: dict[pymunk.Body, float] = {}
        self._touching: dict[pymunk.Body, set[int]] = {}
        self._row_of: dict[pymunk.Body, int] = {}
        self._bodies_seen: list[pymunk.Body] | None = None
        physics.robot_hooks.append(self._attach)
        if self.gripper is not None and self.gripper.kind == "scoop":
            physics.space.on_collision(SCOOP_TYPE, PUCK_TYPE, post_solve=self._on_scoop)

    @property
    def count(self) -> int:
        return len(self.rows)

    @property
    def n_types(self) -> int:
        return int(self.types.max()) + 1 if self.count else 0

    # -- building -------------------------------------------------------
    def _attach(self, bodies: list[pymunk.Body]) -> None:
        g = self.gripper
        if g is None:
            return
        r = self.model.radius
        for body in bodies:
            if not g.robots_push_pucks:
                for sh in body.shapes:
                    sh.filter = pymunk.ShapeFilter(categories=CAT_ROBOT,
                                                   mask=pymunk.ShapeFilter.ALL_MASKS() ^ CAT_PUCK)
            if g.kind == "scoop":
                for sh in body.shapes:  # the body's front is the back of the C: its push counts too
                    sh.collision_type = SCOOP_TYPE
                segs = []
                for a, b in scoop_segments(r, g.width, g.depth, g.lip):
                    seg = pymunk.Segment(body, a, b, g.thickness / 2.0)
                    seg.friction = 0.3
                    seg.elasticity = 0.0
                    seg.collision_type = SCOOP_TYPE
                    segs.append(seg)
                self.physics.space.add(*segs)
        self._row_of = {}

    def _on_scoop(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        scoop, puck = (a, b) if a.collision_type == SCOOP_TYPE else (b, a)
        body = scoop.body
        assert body is not None
        # the switch feels the push along the robot's heading (the pucks held and what they push)
        self._impulse[body] = self._impulse.get(body, 0.0) + abs(arbiter.total_impulse.dot(body.rotation_vector))
        self._touching.setdefault(body, set()).add(id(puck))

    # -- state ------------------------------------------------------------
    def positions(self) -> np.ndarray:
        """Centres (P, 2) of all pucks; a carried puck rides in its robot's gripper."""
        pos, _ = self.physics.object_state()
        return pos[self.rows] if self.count else np.zeros((0, 2))

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For a viewer: centres (P, 2), types (P,), on the floor (P,) bool."""
        return self.positions(), self.types.copy(), self.on_floor.copy()

    def floor(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Indices, centres and types of the pucks on the floor."""
        idx = np.flatnonzero(self.on_floor)
        return idx, self.positions()[idx], self.types[idx]

    # -- sensors ----------------------------------------------------------
    def contact(self, pos: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """(N,) the floor puck in each robot's carry-gripper zone (-1 none):
        its edge within ``reach`` of the body and its centre within
        ``half_angle`` of the heading, or under the body; the nearest wins."""
        n = len(pos)
        out = np.full(n, -1, dtype=np.int64)
        g = self.gripper
        idx, ppos, _ = self.floor()
        if g is None or n == 0 or len(idx) == 0:
            return out
        r = self.model.radius
        near = cKDTree(ppos).query_ball_point(pos, r + g.reach + float(self.radii.max()), return_sorted=False)
        ii = np.repeat(np.arange(n), [len(x) for x in near])
        if len(ii) == 0:
            return out
        jj = np.concatenate([np.asarray(x, dtype=np.intp) for x in near])
        delta = ppos[jj] - pos[ii]
        d = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        rel = np.arctan2(delta[:, 1], delta[:, 0]) - heading[ii]
        rel = (rel + np.pi) % (2 * np.pi) - np.pi
        ok = (d - r - self.radii[idx[jj]] <= g.reach) & ((np.abs(rel) <= g.half_angle) | (d < r))
        ii, jj, d = ii[ok], jj[ok], d[ok]
        order = np.lexsort((d, ii))
        ii, jj = ii[order], jj[order]
        first = np.ones(len(ii), dtype=bool)
        first[1:] = ii[1:] != ii[:-1]
        out[ii[first]] = idx[jj[first]]
        return out

    def carried_type(self, carrying: np.ndarray) -> np.ndarray:
        """(N,) type of each robot's carried puck, -1 none."""
        return np.where(carrying >= 0, self.types[np.maximum(carrying, 0)] if self.count else -1, -1)

    # -- after physics: grippers ----------------------------------------
    def after_physics(self, cmd: Command, swarm: Swarm) -> None:
        """Read the scoop switches, apply pick and drop commands, park carried pucks."""
        n = swarm.n
        if self.gripper is not None and self.gripper.kind == "scoop":
            self._read_scoops(swarm)
        if self.gripper is None or self.gripper.kind != "carry":
            return
        alive = swarm.alive
        if cmd.drop is not None:
            self._drop(np.asarray(cmd.drop, dtype=bool) & alive & (swarm.carrying >= 0), swarm)
        if cmd.pick is not None:
            self._pick(np.asarray(cmd.pick, dtype=bool) & alive & (swarm.carrying < 0), swarm)
        self._release_orphans(swarm)
        carriers = np.flatnonzero(swarm.carrying >= 0) if n else np.zeros(0, dtype=np.intp)
        if len(carriers):
            k = swarm.carrying[carriers]
            ahead = self.model.radius + self.radii[k]
            h = swarm.heading[carriers]
            spot = swarm.pos[carriers] + ahead[:, None] * np.stack([np.cos(h), np.sin(h)], axis=1)
            self.physics.place_objects(self.rows[k], spot)

    def _release_orphans(self, swarm: Swarm) -> None:
        """A puck off the floor that no robot carries (its robot was removed
        from the arena) goes back on the floor where it last rode."""
        carried = swarm.carrying[swarm.carrying >= 0]
        if int((~self.on_floor).sum()) == len(carried):
            return
        orphan = ~self.on_floor
        orphan[carried] = False
        idx = np.flatnonzero(orphan)
        for j in idx.tolist():  # rare: only after robots are removed
            self._shapes[j].filter = ON_FLOOR
        self.on_floor |= orphan
        # it rode ahead of its robot, perhaps over a wall: keep it inside the arena's rectangle
        lim = np.asarray(self.geometry.half_size)[None, :] - self.radii[idx][:, None]
        pos = self.positions()[idx]
        self.physics.place_objects(self.rows[idx], np.clip(pos, -lim, lim))

    def _read_scoops(self, swarm: Swarm) -> None:
        n = swarm.n
        bodies = self.physics.robot_bodies
        if len(self._row_of) != len(bodies) or bodies is not self._bodies_seen:
            self._row_of = {b: k for k, b in enumerate(bodies)}  # rebuilt only when robots come or go
            self._bodies_seen = bodies
        force = np.zeros(n)
        count = np.zeros(n, dtype=np.int64)
        for body, imp in self._impulse.items():  # only robots whose scoop touched a puck
            k = self._row_of.get(body)
            if k is not None and k < n:
                force[k] = imp / self.dt
                count[k] = len(self._touching.get(body, ()))
        self._impulse.clear()
        self._touching.clear()
        self.scoop_force, self.scoop_pucks = force, count

    def _pick(self, want: np.ndarray, swarm: Swarm) -> None:
        if not want.any():
            return
        rows = np.flatnonzero(want)
        target = self.contact(swarm.pos[rows], swarm.heading[rows])
        ok = target >= 0
        rows, target = rows[ok], target[ok]
        _, first = np.unique(target, return_index=True)  # two robots on one puck: the lower row wins
        rows, target = rows[first], target[first]
        swarm.carrying[rows] = target
        self.on_floor[target] = False
        for k in target.tolist():  # one shape per puck picked up this step
            self._shapes[k].filter = CARRIED

    def _drop(self, want: np.ndarray, swarm: Swarm) -> None:
        """Drop where the puck fits: the first free spot just in front of the
        body, straight ahead or up to DROP_ANGLES off to either side; no drop
        if none is free (clear of surfaces, floor pucks and other robots)."""
        if not want.any():
            return
        rows = np.flatnonzero(want)
        k = swarm.carrying[rows]
        na = len(DROP_ANGLES)
        rr = np.repeat(rows, na)
        kk = np.repeat(k, na)
        a = swarm.heading[rr] + np.tile(DROP_ANGLES, len(rows))
        ahead = (self.model.radius + self.radii[kk] + DROP_GAP)[:, None]
        spot = swarm.pos[rr] + ahead * np.stack([np.cos(a), np.sin(a)], axis=1)
        ok = np.ones(len(rr), dtype=bool)
        segs = self.geometry.sensed
        if len(segs):  # clear of every surface, and on this side of it (the line from the body crosses none)
            ok &= point_segment_distance(spot, segs).min(axis=1) > self.radii[kk]
            ok &= ~segments_cross(swarm.pos[rr], spot, segs)
        for poly in self.geometry.solids:
            ok &= ~points_in_polygon(spot, poly)
        fidx, fpos, _ = self.floor()
        if len(fidx):
            d, _ = cKDTree(fpos).query(spot, k=1)
            ok &= d > self.radii[kk] + float(self.radii[fidx].max())
        if self.gripper is not None and self.gripper.robots_push_pucks and swarm.n > 1:
            d, j = cKDTree(swarm.pos).query(spot, k=2)
            other = np.where(j[:, 0] == rr, d[:, 1], d[:, 0])
            ok &= other > self.model.radius + self.radii[kk]
        fits = ok.reshape(len(rows), na)
        has = fits.any(axis=1)
        first = np.argmax(fits, axis=1)
        rows, k = rows[has], k[has]
        spot = spot.reshape(len(fits), na, 2)[np.flatnonzero(has), first[has]]
        if len(rows) == 0:
            return
        self.physics.place_objects(self.rows[k], spot)
        swarm.carrying[rows] = -1
        self.on_floor[k] = True
        for j in k.tolist():  # one shape per puck dropped this step
            self._shapes[j].filter = ON_FLOOR
