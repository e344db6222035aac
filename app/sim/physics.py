"""The pymunk world: walls, obstacles, barriers, movable objects and robots.

Each robot is a dynamic disc driven through a kinematic control body (the
tank idiom of pymunk's examples): a PivotJoint carries the commanded linear
velocity and a GearJoint the turn rate, both with a force limit, so motors
push, block and get blocked like real ones. Movable objects get top-down
floor friction from joints to the static body.

All bodies are read and written at once through ``pymunk.batch``; this module
is the only place that knows the batch layout.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pymunk
import pymunk.batch as batch

from app.sim.geometry import circle_outline, rounded_rect
from app.sim.models import RobotModel
from app.sim.spec import (
    BoxObstacle,
    CylinderObstacle,
    HollowCylinderObstacle,
    MovableObject,
    WorldSpec,
)

GRAVITY = 9.81
COLLISION_SLOP = 0.0005  # pymunk's default (0.1) is meant for pixels
FLOOR_FRICTION = 0.5  # friction coefficient of movable objects on the floor
_FIELDS = (
    batch.BodyFields.ANGLE
    | batch.BodyFields.POSITION
    | batch.BodyFields.VELOCITY
    | batch.BodyFields.ANGULAR_VELOCITY
)
_STRIDE = 6  # angle, x, y, vx, vy, w


class PhysicsWorld:
    def __init__(self, spec: WorldSpec, half_size: tuple[float, float], model: RobotModel,
                 dt: float, substeps: int) -> None:
        self.model = model
        self.dt = dt
        self.substeps = substeps
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.collision_slop = COLLISION_SLOP
        self.space.iterations = 10
        self._build_static(spec, half_size)
        self._robot_bodies: list[pymunk.Body] = []
        self._control_bodies: list[pymunk.Body] = []
        self._object_bodies: list[pymunk.Body] = []
        self.object_radii: list[float] = []  # bounding radius of each movable object, in object order
        self.robot_hooks: list[Callable[[list[pymunk.Body]], None]] = []  # called with each batch of new robot bodies
        for obj in spec.objects:
            self._add_object(obj)
        self._get = batch.Buffer()
        self._set = batch.Buffer()
        self._state = np.zeros((0, _STRIDE))
        self._layout_dirty = True

    # -- building -------------------------------------------------------
    def _static_segment(self, a: tuple[float, float], b: tuple[float, float], radius: float) -> pymunk.Segment:
        seg = pymunk.Segment(self.space.static_body, a, b, radius)
        seg.friction = 0.3
        seg.elasticity = 0.0
        return seg

    def _build_static(self, spec: WorldSpec, half_size: tuple[float, float]) -> None:
        hw, hh = half_size
        t = spec.arena.wall_thickness
        r = spec.arena.corner_radius
        # Wall segments sit outside the inner outline so that their inner
        # surface is exactly the arena edge the sensors see.
        outline = rounded_rect(hw + t / 2, hh + t / 2, r + t / 2 if r > 0 else 0.0)
        shapes: list[pymunk.Shape] = [
            self._static_segment(tuple(outline[k]), tuple(outline[(k + 1) % len(outline)]), t / 2)
            for k in range(len(outline))
        ]
        for ob in spec.obstacles:
            if isinstance(ob, BoxObstacle):
                w, h = ob.size
                poly = pymunk.Poly(
                    self.space.static_body,
                    [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2)],
                    transform=pymunk.Transform.translation(*ob.center).rotated(ob.angle),
                )
                poly.friction = 0.3
                shapes.append(poly)
            elif isinstance(ob, CylinderObstacle):
                circ = pymunk.Circle(self.space.static_body, ob.radius, ob.center)
                circ.friction = 0.3
                shapes.append(circ)
            elif isinstance(ob, HollowCylinderObstacle):
                mid = circle_outline(*ob.center, ob.radius - ob.wall / 2, sides=32)
                shapes += [
                    self._static_segment(tuple(mid[k]), tuple(mid[(k + 1) % len(mid)]), ob.wall / 2)
                    for k in range(len(mid))
                ]
        self.barrier_shapes: dict[str, pymunk.Shape] = {}
        for b in spec.barriers:
            seg = self._static_segment(b.start, b.end, b.thickness / 2)
            self.barrier_shapes[b.id] = seg
            shapes.append(seg)
        self.space.add(*shapes)

    def _floor_friction(self, body: pymunk.Body, mass: float, lever: float) -> None:
        pivot = pymunk.PivotJoint(self.space.static_body, body, (0, 0), (0, 0))
        pivot.max_bias = 0.0
        pivot.max_force = FLOOR_FRICTION * mass * GRAVITY
        gear = pymunk.GearJoint(self.space.static_body, body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = FLOOR_FRICTION * mass * GRAVITY * lever
        self.space.add(pivot, gear)

    def _add_object(self, obj: MovableObject) -> None:
        if obj.kind == "puck":
            radius = obj.puck_radius
            body = pymunk.Body(obj.mass, pymunk.moment_for_circle(obj.mass, 0, radius))
            shape: pymunk.Shape = pymunk.Circle(body, radius)
            lever = radius / 2
        else:
            w, h = obj.box_size
            body = pymunk.Body(obj.mass, pymunk.moment_for_box(obj.mass, (w, h)))
            shape = pymunk.Poly.create_box(body, (w, h))
            lever = math.hypot(w, h) / 4
        body.position = obj.center
        shape.friction = 0.5
        self.space.add(body, shape)
        self._floor_friction(body, obj.mass, lever)
        self._object_bodies.append(body)
        self.object_radii.append(obj.bounding_radius)
        self._layout_dirty = True

    def add_robots(self, positions: np.ndarray, headings: np.ndarray) -> None:
        m = self.model
        new: list[pymunk.Body] = []
        moment = pymunk.moment_for_circle(m.mass, 0, m.radius)
        for (x, y), a in zip(positions.tolist(), headings.tolist(), strict=True):
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = (x, y)
            control.angle = a
            body = pymunk.Body(m.mass, moment)
            body.position = (x, y)
            body.angle = a
            shape = pymunk.Circle(body, m.radius)
            shape.friction = 0.3
            shape.elasticity = 0.0
            pivot = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
            pivot.max_bias = 0.0  # velocity control only, no position correction
            pivot.max_force = m.motor_force
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.error_bias = 0.0
            gear.max_bias = 1.0
            gear.max_force = m.motor_torque
            self.space.add(control, body, shape, pivot, gear)
            self._control_bodies.append(control)
            self._robot_bodies.append(body)
            new.append(body)
        for hook in self.robot_hooks:
            hook(new)
        self._layout_dirty = True

    def remove_robots(self, rows: np.ndarray) -> None:
        """Take the robots at ``rows`` out of the space, with their control bodies and joints."""
        drop = set(np.asarray(rows).tolist())
        items: set[pymunk.Body | pymunk.Shape | pymunk.Constraint] = set()
        live = set(self.space.constraints)  # a body still lists joints a world rule already took out (grips)
        for r in drop:
            for b in (self._robot_bodies[r], self._control_bodies[r]):
                items.update(b.shapes, (c for c in b.constraints if c in live), (b,))
        self.space.remove(*items)
        self._robot_bodies = [b for k, b in enumerate(self._robot_bodies) if k not in drop]
        self._control_bodies = [b for k, b in enumerate(self._control_bodies) if k not in drop]
        self._layout_dirty = True

    def attach(self, robot: int, *, to_robot: int | None = None, to_object: int | None = None,
               max_force: float = 50.0) -> pymunk.Constraint:
        """Grip: pin robot row ``robot``'s centre to another robot or a movable
        object where it is now; the robot can still turn on the spot (a
        gripper on a turret, as the s-bot's). Returns the joint, for ``detach``."""
        body = self._robot_bodies[robot]
        other = self._robot_bodies[to_robot] if to_robot is not None else self._object_bodies[int(to_object or 0)]
        joint = pymunk.PivotJoint(body, other, body.position)
        joint.max_force = max_force
        self.space.add(joint)
        return joint

    def detach(self, joint: pymunk.Constraint) -> None:
        """Release a grip (a no-op if the joint went with a removed robot)."""
        if joint in self.space.constraints:
            self.space.remove(joint)

    def place_object(self, k: int, position: tuple[float, float]) -> None:
        """Put movable object ``k`` at ``position``, at rest (a world rule's respawn)."""
        body = self._object_bodies[k]
        body.position = position
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        if not self._layout_dirty:
            self._read()

    def remove_barrier(self, barrier_id: str) -> None:
        shape = self.barrier_shapes.pop(barrier_id)
        self.space.remove(shape)

    # -- batch I/O ------------------------------------------------------
    def _refresh_layout(self) -> None:
        """Map each of our bodies to its row in the batch's iteration order,
        which pymunk reshuffles whenever bodies are added or removed."""
        buf = batch.Buffer()
        batch.get_space_bodies(self.space, batch.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        row_of = {int(i): r for r, i in enumerate(ids)}
        self._robot_rows = np.array([row_of[b.id] for b in self._robot_bodies], dtype=np.intp)
        self._control_rows = np.array([row_of[b.id] for b in self._control_bodies], dtype=np.intp)
        self._object_rows = np.array([row_of[b.id] for b in self._object_bodies], dtype=np.intp)
        self._layout_dirty = False
        self._read()

    def _read(self) -> None:
        self._get.clear()
        batch.get_space_bodies(self.space, _FIELDS, self._get)
        self._state = np.frombuffer(self._get.float_buf(), dtype=np.float64).reshape(-1, _STRIDE).copy()

    def robot_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 2) and headings (N,) of the robots, as copies."""
        if self._layout_dirty:
            self._refresh_layout()
        rows = self._state[self._robot_rows]
        return rows[:, 1:3].copy(), rows[:, 0].copy()

    def robot_velocity(self) -> np.ndarray:
        """Linear velocities (N, 2) of the robot bodies, as a copy (what an idle wheel senses)."""
        if self._layout_dirty:
            self._refresh_layout()
        return self._state[self._robot_rows, 3:5].copy()

    def object_state(self) -> tuple[np.ndarray, np.ndarray]:
        if self._layout_dirty:
            self._refresh_layout()
        rows = self._state[self._object_rows]
        return rows[:, 1:3].copy(), rows[:, 0].copy()

    def add_object(self, obj: MovableObject) -> None:
        """Add a movable object after construction (random puck sets)."""
        self._add_object(obj)

    @property
    def robot_bodies(self) -> list[pymunk.Body]:
        """The robots' dynamic bodies, in swarm row order."""
        return self._robot_bodies

    def object_body(self, k: int) -> pymunk.Body:
        """The body of movable object ``k`` (object order)."""
        return self._object_bodies[k]

    def place_objects(self, idx: np.ndarray, pos: np.ndarray) -> None:
        """Teleport movable objects ``idx`` to ``pos`` (K, 2) at rest; takes
        effect in the state read now and in the next ``step``."""
        if self._layout_dirty:
            self._refresh_layout()
        rows = self._object_rows[idx]
        self._state[rows, 1:3] = pos
        self._state[rows, 3:6] = 0.0

    def step(self, forward: np.ndarray, turn: np.ndarray) -> None:
        """Drive every robot at ``forward`` (m/s) and ``turn`` (rad/s) for one
        control step of ``dt``, split into the physics substeps."""
        if self._layout_dirty:
            self._refresh_layout()
        s = self._state
        body = s[self._robot_rows]
        ctrl = np.empty_like(body)
        ctrl[:, 0] = body[:, 0]  # the control body follows the real heading: no wind-up
        ctrl[:, 1:3] = body[:, 1:3]
        ctrl[:, 3] = forward * np.cos(body[:, 0])
        ctrl[:, 4] = forward * np.sin(body[:, 0])
        ctrl[:, 5] = turn
        s[self._control_rows] = ctrl
        self._set.set_float_buf(s)
        batch.set_space_bodies(self.space, _FIELDS, self._set)
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            self.space.step(h)
        self._read()
