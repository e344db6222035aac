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


ZoneKind = Literal["nest", "dump", "dirt", "dock", "sticky", "light", "stick"]  # stick: a stick in its hole


class Zone(_Strict):
    """A floor region that is not a body: robots sense it under themselves."""

    id: str | None = None
    kind: ZoneKind
    shape: Literal["circle", "rect"] = "circle"
    center: Vec2
    radius: Metres | None = None
    size: tuple[Metres, Metres] | None = None

    @model_validator(mode="after")
    def _shape_fields(self) -> Zone:
        if self.shape == "circle" and self.radius is None:
            raise ValueError("a circle zone needs radius")
        if self.shape == "rect" and self.size is None:
            raise ValueError("a rect zone needs size")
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
