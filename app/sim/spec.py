"""The declarative world spec a preset describes: arena, obstacles, barriers,
zones, movable objects and the robots' model, count and placement.

Every model forbids unknown keys, so a misspelt key in a preset is an error
that names the field.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

MAX_ROBOTS = 20_000
"""Hard limit on the robots in one world (documented in the README)."""

Vec2 = tuple[float, float]
Metres = Annotated[float, Field(gt=0, le=1000)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Arena(_Strict):
    """A walled rectangle centred on the origin. Give ``width``/``height``, or
    ``coverage`` so that the arena is a square sized for the robots to cover
    that fraction of its floor (it grows with the robot count)."""

    width: Metres | None = None
    height: Metres | None = None
    coverage: Annotated[float, Field(gt=0, lt=0.9)] | None = None
    wall_thickness: Annotated[float, Field(gt=0, le=1)] = 0.01
    corner_radius: Annotated[float, Field(ge=0, le=100)] = 0.0

    @model_validator(mode="after")
    def _size_given(self) -> Arena:
        if self.coverage is None and (self.width is None or self.height is None):
            raise ValueError("arena needs width and height, or coverage")
        if self.coverage is not None and (self.width is not None or self.height is not None):
            raise ValueError("arena takes either width/height or coverage, not both")
        return self

    def size(self, robots: int, robot_radius: float) -> Vec2:
        if self.coverage is not None:
            side = math.sqrt(max(robots, 1) * math.pi * robot_radius**2 / self.coverage)
            return (side, side)
        assert self.width is not None and self.height is not None
        return (self.width, self.height)


class BoxObstacle(_Strict):
    kind: Literal["box"] = "box"
    center: Vec2
    size: tuple[Metres, Metres]
    angle: float = 0.0


class CylinderObstacle(_Strict):
    kind: Literal["cylinder"] = "cylinder"
    center: Vec2
    radius: Metres


class HollowCylinderObstacle(_Strict):
    kind: Literal["hollow_cylinder"] = "hollow_cylinder"
    center: Vec2
    radius: Metres  # outer radius
    wall: Metres  # wall thickness


Obstacle = Annotated[
    BoxObstacle | CylinderObstacle | HollowCylinderObstacle, Field(discriminator="kind")
]


class Barrier(_Strict):
    """A straight wall with an id, removable while the run goes on."""

    id: Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
    start: Vec2
    end: Vec2
    thickness: Annotated[float, Field(gt=0, le=1)] = 0.01


ZoneKind = Literal["nest", "dump", "dirt", "dock", "sticky", "light", "stick",  # stick: a stick in its hole
                   "work"]  # work: a working site that consumes energy (energy_trophallaxis)


class Zone(_Strict):
    """A floor region that is not a body: robots sense it under themselves."""

    id: str | None = None
    kind: ZoneKind
    shape: Literal["circle", "rect"] = "circle"
    center: Vec2
    radius: Metres | None = None
    size: tuple[Metres, Metres] | None = None
    slots: Annotated[int, Field(ge=1, le=100)] | None = None  # dock: charging slots (app/sim/docks.py), default 1

    @model_validator(mode="after")
    def _shape_fields(self) -> Zone:
        if self.shape == "circle" and self.radius is None:
            raise ValueError("a circle zone needs radius")
        if self.shape == "rect" and self.size is None:
            raise ValueError("a rect zone needs size")
        if self.slots is not None and self.kind != "dock":
            raise ValueError("slots: only a zone of kind 'dock' has charging slots")
        return self


class MovableObject(_Strict):
    """Pushable objects (pucks, boxes). Their behaviours arrive in later issues;
    the world already builds them as dynamic bodies with floor friction."""

    kind: Literal["puck", "box"]
    center: Vec2
    radius: Metres | None = None  # pucks
    size: tuple[Metres, Metres] | None = None  # boxes
    mass: Annotated[float, Field(gt=0, le=1000)] = 0.05
    colour: Annotated[int, Field(ge=0, le=15)] = 0

    @property
    def puck_radius(self) -> float:
        return self.radius or 0.02

    @property
    def box_size(self) -> tuple[float, float]:
        return self.size or (0.2, 0.2)

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest circle around the object."""
        return self.puck_radius if self.kind == "puck" else math.hypot(*self.box_size) / 2


class PuckSet(_Strict):
    """``count`` pucks of one type, placed uniformly at random on free floor
    (clear of walls, obstacles, other objects and each other) before the
    robots are placed. The type is ``colour`` (an int, 0-15), as on
    ``MovableObject``; a world may hold several sets of the same colour."""

    count: Annotated[int, Field(ge=1, le=5000)]
    colour: Annotated[int, Field(ge=0, le=15)] = 0
    radius: Annotated[float, Field(gt=0, le=0.5)] = 0.02
    mass: Annotated[float, Field(gt=0, le=1000)] = 0.05
    region: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax


class Gripper(_Strict):
    """A gripper on every robot's front.

    ``scoop``: the passive C-shaped gripper of Beckers, Holland & Deneubourg
    (1994): two arms of ``depth`` reaching forward from the body at
    ``width`` apart, each with an inward ``lip`` at its tip, as real pymunk
    segments on the robot's body. It pushes pucks physically; its
    microswitch reads the force the pucks exert on it.

    ``carry``: a one-puck gripper (the camera robots of Vardy et al. 2014):
    a pick takes a floor puck whose edge is within ``reach`` of the body's
    front (within ``half_angle`` of the heading) off the floor; a drop puts
    it back just in front of the body.

    ``robots_push_pucks`` false lets robot bodies pass over pucks (the
    agents of Deneubourg et al. 1990 walk over the items they sort; only
    the gripper interacts with them).
    """

    kind: Literal["scoop", "carry"]
    width: Annotated[float, Field(gt=0, le=1)] = 0.10
    depth: Annotated[float, Field(gt=0, le=1)] = 0.05
    lip: Annotated[float, Field(ge=0, le=0.5)] = 0.012
    thickness: Annotated[float, Field(gt=0, le=0.05)] = 0.004
    reach: Annotated[float, Field(ge=0, le=0.5)] = 0.02
    half_angle: Annotated[float, Field(gt=0, le=math.pi)] = math.radians(35.0)
    robots_push_pucks: bool = True


class Camera(_Strict):
    """A forward camera on every robot (the SRV-1's fisheye of Vardy et al.
    2014): it sees floor pucks whose centre is within ``range`` and within
    ``fov`` / 2 of the heading, with a clear line of sight past walls,
    obstacles and barriers. Pixels are not rendered: each visible puck is one
    blob, reported with its type, distance and bearing."""

    fov: Annotated[float, Field(gt=0, le=2 * math.pi)] = math.radians(120.0)
    range: Annotated[float, Field(gt=0, le=10)] = 0.6


class Placement(_Strict):
    """How robots are placed at the start: uniformly at random free places in
    ``region`` (default: the whole arena), or at the given ``positions``."""

    mode: Literal["random", "positions"] = "random"
    positions: list[Vec2] = []
    headings: list[float] = []
    region: tuple[float, float, float, float] | None = None  # xmin, ymin, xmax, ymax

    @model_validator(mode="after")
    def _positions(self) -> Placement:
        if self.mode == "positions" and not self.positions:
            raise ValueError("placement mode 'positions' needs positions")
        return self


class WorldSpec(_Strict):
    arena: Arena
    robot_model: str = "sbot"
    robots: Annotated[int, Field(ge=0, le=MAX_ROBOTS)] = 20
    placement: Placement = Placement()
    obstacles: list[Obstacle] = []
    barriers: list[Barrier] = []
    zones: list[Zone] = []
    objects: list[MovableObject] = []
    puck_sets: list[PuckSet] = []
    gripper: Gripper | None = None
    camera: Camera | None = None
    ir_sees_pucks: bool = True  # false: pucks are too low for the IR sensors (walls and robots only)

    @model_validator(mode="after")
    def _check(self) -> WorldSpec:
        from app.sim.models import MODELS

        if self.robot_model not in MODELS:
            raise ValueError(f"robot_model: unknown model {self.robot_model!r}")
        ids = [b.id for b in self.barriers]
        if len(ids) != len(set(ids)):
            raise ValueError("barriers: ids must be unique")
        if self.placement.mode == "positions" and len(self.placement.positions) < self.robots:
            raise ValueError("placement: fewer positions than robots")
        return self
