"""The 3D scene of one session: the static world (floor, walls, obstacles,
barriers, zones), built once per generation, and the moving parts (robots,
objects, the floor heatmap), updated every frame."""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from app.live.session import Snapshot
from app.sim.docks import dock_slots
from app.sim.geometry import box_outline, circle_outline, closed_segments, rounded_rect
from app.sim.simulation import Simulation
from app.sim.spec import BoxObstacle, HollowCylinderObstacle
from app.ui import meshes
from app.ui.colours import DOCK_SLOT, PUCK_COLOURS, ZONE_COLOURS, heatmap, linear, robot_colours
from app.ui.stream import StreamPlan

FLOOR = (232, 232, 226)
WALL = (120, 124, 135)
OBSTACLE = (150, 150, 160)
BARRIER = (235, 120, 40)
BOX = (190, 150, 90)


class SessionScene:
    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self.barriers: dict[str, Any] = {}
        self.robots: Any = None
        self.robot_mode: str | None = None
        self.robot_count = -1
        self.pucks: Any = None
        self.boxes: Any = None
        self.heat: Any = None
        self.dock_slots = np.zeros((0, 2))  # the charging slots drawn (m)
        self.half_size = (1.0, 1.0)
        self.radius = 0.03
        self.height = 0.04
        self._last_colours: np.ndarray | None = None

    # -- static ---------------------------------------------------------
    def build(self, sim: Simulation) -> None:
        """Everything that does not move, for this simulation (after reset or preset load)."""
        sc = self.scene
        sc.reset()
        self.barriers.clear()
        self.robots = self.pucks = self.boxes = self.heat = None
        self.robot_mode, self.robot_count, self._last_colours = None, -1, None
        world, geo, model = sim.world, sim.geometry, sim.model
        hw, hh = sim.half_size
        self.half_size = (hw, hh)
        self.radius = model.radius
        self.height = max(0.02, 1.2 * model.radius)
        wall_h = 1.6 * self.height
        t = world.arena.wall_thickness
        sc.set_up_direction("+z")
        floor = rounded_rect(hw + t, hh + t, world.arena.corner_radius + t if world.arena.corner_radius else 0.0)
        v, f = meshes.prism(floor if _signed_area(floor) > 0 else floor[::-1], -0.01, 0.0)
        sc.add_mesh_simple("/world/floor", v, f, color=FLOOR, receive_shadow=True, cast_shadow=False)
        walls = geo.segments[geo.owner == -1]
        # the sensed segments are the inner surface: shift each slab out by half the wall thickness
        mid = (walls[:, 0:2] + walls[:, 2:4]) / 2
        d = walls[:, 2:4] - walls[:, 0:2]
        normal = np.column_stack([d[:, 1], -d[:, 0]]) / np.maximum(1e-12, np.linalg.norm(d, axis=1))[:, None]
        outward = np.sign(np.einsum("ij,ij->i", normal, mid))[:, None] * normal * t / 2
        v, f = meshes.slabs(np.hstack([walls[:, 0:2] + outward, walls[:, 2:4] + outward]), t, wall_h)
        sc.add_mesh_simple("/world/walls", v, f, color=WALL, side="double", flat_shading=True)
        for k, ob in enumerate(world.obstacles):
            if isinstance(ob, HollowCylinderObstacle):  # a ring wall, slab by slab
                ring = closed_segments(circle_outline(*ob.center, ob.radius - ob.wall / 2))
                v, f = meshes.slabs(ring, ob.wall, wall_h)
            else:
                outline = (box_outline(*ob.center, *ob.size, ob.angle) if isinstance(ob, BoxObstacle)
                           else circle_outline(*ob.center, ob.radius))
                v, f = meshes.prism(outline if _signed_area(outline) > 0 else outline[::-1], 0.0, wall_h)
            sc.add_mesh_simple(f"/world/obstacles/{k}", v, f, color=OBSTACLE, side="double", flat_shading=True)
        for k, b in enumerate(world.barriers):
            if b.id not in sim.barriers:
                continue
            seg = np.array([[*b.start, *b.end]])
            v, f = meshes.slabs(seg, b.thickness, wall_h)
            self.barriers[b.id] = sc.add_mesh_simple(f"/world/barriers/{k}", v, f, color=BARRIER, side="double")
            sc.add_label(f"/world/barrier_labels/{k}", b.id, position=((b.start[0] + b.end[0]) / 2,
                                                                        (b.start[1] + b.end[1]) / 2, wall_h * 1.5))
        for k, z in enumerate(world.zones):
            colour = ZONE_COLOURS.get(z.kind, (200, 200, 200))
            if z.shape == "circle":
                assert z.radius is not None
                v, f = meshes.disc(z.radius, 0.0005, 0.0015, 48)
            else:
                assert z.size is not None
                v, f = meshes.unit_box()
                v = v * np.array([z.size[0], z.size[1], 0.001], dtype=np.float32) + np.array([0, 0, 0.0005],
                                                                                          dtype=np.float32)
            sc.add_mesh_simple(f"/world/zones/{k}", v, f, color=colour, opacity=0.8,
                               position=(z.center[0], z.center[1], 0.0))
        # a dock that declares its slots shows where each robot charges
        slots = dock_slots([z for z in world.zones if z.kind == "dock" and z.slots])
        self.dock_slots = slots.pos
        if slots.count:
            v, f = meshes.disc(1.15 * self.radius, 0.0015, 0.0025, 24)
            sc.add_batched_meshes_simple(
                "/world/dock_slots", v, f, batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (slots.count, 1)),
                batched_positions=_xyz(slots.pos), batched_colors=np.tile(DOCK_SLOT, (slots.count, 1)), lod="off")
        self._build_objects(sim)
        self.heat = None

    def _build_objects(self, sim: Simulation) -> None:
        objs = sim.world.objects
        boxes = [o for o in objs if o.kind == "box"]
        # pucks: the world's own and those of its random puck sets, in the physics object rows
        self._puck_rows = np.asarray(sim.pucks.rows, dtype=np.intp)
        self._box_rows = np.array([k for k, o in enumerate(objs) if o.kind == "box"], dtype=np.intp)
        pos, angle = sim.physics.object_state()
        if len(self._puck_rows):
            v, f = meshes.disc(1.0, 0.0, 1.0, 16)
            radii = np.asarray(sim.pucks.radii, dtype=np.float32)
            scales = np.column_stack([radii, radii, np.full(len(radii), 0.6 * self.height, np.float32)])
            colours = linear(PUCK_COLOURS[np.asarray(sim.pucks.types) % len(PUCK_COLOURS)])
            self.pucks = self.scene.add_batched_meshes_simple(
                "/world/pucks", v, f, batched_wxyzs=meshes.heading_quaternions(angle[self._puck_rows]),
                batched_positions=_xyz(pos[self._puck_rows]), batched_scales=scales, batched_colors=colours,
                lod="off")
        if boxes:
            v, f = meshes.unit_box()
            scales = np.array([[*o.box_size, 2.0 * self.height] for o in boxes], dtype=np.float32)
            self.boxes = self.scene.add_batched_meshes_simple(
                "/world/boxes", v, f, batched_wxyzs=meshes.heading_quaternions(angle[self._box_rows]),
                batched_positions=_xyz(pos[self._box_rows]), batched_scales=scales,
                batched_colors=np.tile(np.array(BOX, dtype=np.uint8), (len(boxes), 1)), lod="off")

    def frame_camera(self, camera: Any) -> None:
        hw, hh = self.half_size
        span = max(hw, hh)
        camera.position = (0.0, -1.3 * span, 1.7 * span)
        camera.look_at = (0.0, -0.08 * span, 0.0)

    # -- moving ---------------------------------------------------------
    def update(self, snap: Snapshot, stream: StreamPlan) -> None:
        n = len(snap.ids)
        colours = robot_colours(snap.led, snap.alive)
        if self.robots is None or self.robot_count != n or self.robot_mode != stream.mode:
            self._make_robots(snap, colours, stream.mode)
        elif stream.mode == "mesh":
            self.robots.batched_positions = _xyz(snap.pos)
            self.robots.batched_wxyzs = meshes.heading_quaternions(snap.heading)
            if self._last_colours is None or not np.array_equal(colours, self._last_colours):
                self.robots.batched_colors = colours
        else:
            self.robots.points = _xyz(snap.pos, self.height / 2)
            if self._last_colours is None or not np.array_equal(colours, self._last_colours):
                self.robots.colors = colours
        self._last_colours = colours
        if self.pucks is not None and len(self._puck_rows):
            puck_pos = _xyz(snap.object_pos[self._puck_rows])
            puck_pos[~snap.object_on_floor[self._puck_rows], 2] = self.height  # carried: up in the gripper
            hw, hh = self.half_size
            out = (np.abs(puck_pos[:, 0]) > hw) | (np.abs(puck_pos[:, 1]) > hh)
            puck_pos[out] = (0.0, 0.0, -1.0)  # out of play (foraging's store of eaten food): under the floor
            self.pucks.batched_positions = puck_pos
            self.pucks.batched_wxyzs = meshes.heading_quaternions(snap.object_angle[self._puck_rows])
        if self.boxes is not None and len(self._box_rows):
            self.boxes.batched_positions = _xyz(snap.object_pos[self._box_rows])
            self.boxes.batched_wxyzs = meshes.heading_quaternions(snap.object_angle[self._box_rows])
        for bid in [b for b in self.barriers if b not in snap.barriers]:
            self.barriers.pop(bid).remove()

    def _make_robots(self, snap: Snapshot, colours: np.ndarray, mode: str) -> None:
        if self.robots is not None:
            self.robots.remove()
        if mode == "mesh":
            v, f = meshes.robot(self.radius, self.height)
            self.robots = self.scene.add_batched_meshes_simple(
                "/world/robots", v, f, batched_wxyzs=meshes.heading_quaternions(snap.heading),
                batched_positions=_xyz(snap.pos), batched_colors=colours, lod="off", flat_shading=True)
        else:
            self.robots = self.scene.add_point_cloud(
                "/world/robots", points=_xyz(snap.pos, self.height / 2), colors=colours,
                point_size=2.2 * self.radius, point_shape="circle", precision="float16")
        self.robot_mode, self.robot_count = mode, len(snap.ids)

    def show_field(self, grid: np.ndarray | None) -> None:
        if grid is None:
            if self.heat is not None:
                self.heat.visible = False
            return
        hw, hh = self.half_size
        image = heatmap(grid)
        if self.heat is None:
            self.heat = self.scene.add_image("/world/heatmap", image, 2 * hw, 2 * hh, format="png",
                                             position=(0.0, 0.0, 0.0025), cast_shadow=False, receive_shadow=False)
        else:
            self.heat.image = image
            self.heat.visible = True

    def floor_point(self, origin: tuple[float, float, float], direction: tuple[float, float, float],
                    z: float = 0.0) -> tuple[float, float] | None:
        """Where a click's ray meets the plane at height ``z`` (None if it misses the arena)."""
        o, d = np.asarray(origin), np.asarray(direction)
        if abs(d[2]) < 1e-9:
            return None
        s = (z - o[2]) / d[2]
        if s <= 0:
            return None
        x, y = o[0] + s * d[0], o[1] + s * d[1]
        hw, hh = self.half_size
        return (float(x), float(y)) if abs(x) <= hw and abs(y) <= hh else None


def _xyz(pos: np.ndarray, z: float = 0.0) -> np.ndarray:
    out = np.empty((len(pos), 3), dtype=np.float32)
    out[:, :2] = pos
    out[:, 2] = z
    return out


def _signed_area(outline: np.ndarray) -> float:
    x, y = outline[:, 0], outline[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

