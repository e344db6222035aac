"""What the run loop gives a behaviour and takes back from it.

The simulation core defines the contract; ``app.behaviours`` implements it.
A behaviour declares the sensors it reads (``SENSORS``) so the loop computes
just those, once per step, before calling ``step``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np
from pydantic import BaseModel

from app.sim.camera import CameraView
from app.sim.models import RobotModel
from app.sim.range_bearing import Emitters, Messages
from app.sim.sensors import Pairs

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

SENSOR_NAMES = frozenset({"ir", "ir_robot", "sound", "neighbours", "ground", "messages",
                          "puck_contact", "carrying", "scoop", "camera",
                          "box_light", "goal_light", "touch", "idle_wheel", "red_camera"})
PUCK_SENSORS = frozenset({"puck_contact", "carrying", "scoop", "camera"})


@dataclass
class Observation:
    """One step's readings for every robot (rows as in ``Swarm``)."""

    step: int
    time: float
    dt: float
    model: RobotModel
    pos: np.ndarray  # (N, 2) world frame, used by world rules and metrics only
    heading: np.ndarray  # (N,) compass heading
    alive: np.ndarray  # (N,) bool
    ir: np.ndarray | None = None  # (N, S) proximity in [0, 1], everything
    ir_robot: np.ndarray | None = None  # (N, S) proximity of alive robots only
    # app/sim/light.py (box pushing, cooperative transport):
    box_light: np.ndarray | None = None  # (N, 2) left, right box photocells (ambient units)
    goal_light: np.ndarray | None = None  # (N, 4) upward photocells FL, RL, RR, FR (ambient units)
    touch: np.ndarray | None = None  # (N,) bool forward push switch
    idle_wheel: np.ndarray | None = None  # (N,) ground speed along the heading (m/s)
    red_camera: np.ndarray | None = None  # (N, 2) bearing (rad), distance (m, inf none) of the nearest red light
    sound: np.ndarray | None = None  # (N, 4) microphone readings
    neighbours: Pairs | None = None  # directed pairs with line of sight
    ground: np.ndarray | None = None  # (N,) zone index under the robot, -1 none
    messages: Messages | None = None  # broadcasts heard, ranges from ``Behaviour.emitters``
    puck_contact: np.ndarray | None = None  # (N,) floor puck in the carry gripper's zone, -1 none
    puck_contact_type: np.ndarray | None = None  # (N,) its type, -1 none
    carrying: np.ndarray | None = None  # (N,) type of the puck carried, -1 none
    scoop: np.ndarray | None = None  # (N,) microswitch: mean force of pucks on the scoop last step (N)
    scoop_pucks: np.ndarray | None = None  # (N,) pucks touching the scoop last step
    camera: CameraView | None = None  # floor pucks in each robot's view cone

    @property
    def n(self) -> int:
        return len(self.pos)


@dataclass
class Command:
    """Wheel speeds (m/s) for every robot, and optionally LED colours (N, 3) uint8.
    The loop clamps speeds to the model's limits and stops dead robots.
    ``pick`` / ``drop`` (N,) bool work a carry gripper after the physics step."""

    left: np.ndarray
    right: np.ndarray
    led: np.ndarray | None = None
    pick: np.ndarray | None = None
    drop: np.ndarray | None = None

    @classmethod
    def from_forward_turn(cls, forward: np.ndarray, turn: np.ndarray, model: RobotModel,
                          led: np.ndarray | None = None) -> Command:
        half = turn * model.wheel_base / 2.0
        return cls(left=forward - half, right=forward + half, led=led)


class BehaviourMemory:
    """Base for a behaviour's per-robot state: a dataclass whose array fields
    have one row per robot. Rows for added robots are appended generically."""

    def extend(self, other: BehaviourMemory, n_before: int) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            mine = getattr(self, f.name)
            if isinstance(mine, np.ndarray) and mine.ndim >= 1 and mine.shape[0] == n_before:
                setattr(self, f.name, np.concatenate([mine, getattr(other, f.name)]))

    def keep(self, rows: np.ndarray, n_before: int) -> None:
        """Keep only ``rows`` (robots removed from the arena drop their state)."""
        for f in fields(self):  # type: ignore[arg-type]
            mine = getattr(self, f.name)
            if isinstance(mine, np.ndarray) and mine.ndim >= 1 and mine.shape[0] == n_before:
                setattr(self, f.name, mine[rows])


class Behaviour(Protocol):
    NAME: ClassVar[str]
    Params: ClassVar[type[BaseModel]]
    SENSORS: ClassVar[frozenset[str]]
    METRICS: ClassVar[tuple[str, ...]]

    def init(self, n: int, params: Any, rng: np.random.Generator) -> Any: ...

    def step(self, obs: Observation, mem: Any, params: Any, rng: np.random.Generator) -> Command: ...

    def metrics(self, sim: Simulation, mem: Any, params: Any) -> dict[str, float]: ...

    def neighbour_range(self, params: Any) -> float: ...

    def emitters(self, mem: Any, params: Any) -> Emitters: ...

    def post_step(self, sim: Simulation, obs: Observation, mem: Any, params: Any,
                  rng: np.random.Generator) -> None: ...

    def fields(self, sim: Simulation, mem: Any, params: Any) -> dict[str, np.ndarray]: ...
