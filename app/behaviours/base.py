"""The behaviour interface (see ``app.sim.interface``) with the defaults a
behaviour file does not need to repeat, and shared helpers."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict

from app.sim.interface import Command, Observation
from app.sim.range_bearing import Emitters

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

OFF = (0, 0, 0)
RED = (255, 0, 0)
GREEN = (0, 200, 0)
BLUE = (0, 80, 255)
YELLOW = (255, 200, 0)


class BehaviourParams(BaseModel):
    """Base for every behaviour's Params: unknown names are errors, values are
    checked on assignment too."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class BaseBehaviour:
    NAME: ClassVar[str]
    Params: ClassVar[type[BaseModel]]
    SENSORS: ClassVar[frozenset[str]] = frozenset()
    METRICS: ClassVar[tuple[str, ...]] = ()
    DESCRIPTION: ClassVar[str] = ""

    def init(self, n: int, params: Any, rng: np.random.Generator) -> Any:
        raise NotImplementedError

    def step(self, obs: Observation, mem: Any, params: Any, rng: np.random.Generator) -> Command:
        raise NotImplementedError

    def metrics(self, sim: Simulation, mem: Any, params: Any) -> dict[str, float]:
        return {}

    def neighbour_range(self, params: Any) -> float:
        return 0.0

    def emitters(self, mem: Any, params: Any) -> Emitters:
        raise NotImplementedError(f"{self.NAME} reads 'messages' but defines no emitters()")

    def post_step(self, sim: Simulation, obs: Observation, mem: Any, params: Any,
                  rng: np.random.Generator) -> None:
        return None

    def fields(self, sim: Simulation, mem: Any, params: Any) -> dict[str, np.ndarray]:
        return {}


def steer(target: np.ndarray, speed: float, turn_in_place: float = math.pi / 3) -> tuple[np.ndarray, np.ndarray]:
    """Wheel speeds (left, right) toward ``target`` vectors in the robot frame.

    Heading error at or above ``turn_in_place``: turn on the spot. Below it:
    drive forward while turning, v_{L,R} = v (1 -/+ alpha / turn_in_place),
    clipped to [-v, v] (002, Sec. 4: the wheel law itself is not given).
    """
    alpha = np.arctan2(target[:, 1], target[:, 0])
    k = np.clip(alpha / turn_in_place, -1.0, 1.0)
    left = speed * (1.0 - k)
    right = speed * (1.0 + k)
    spin = np.abs(alpha) >= turn_in_place
    s = np.sign(alpha[spin])
    left[spin] = -speed * s
    right[spin] = speed * s
    return np.clip(left, -speed, speed), np.clip(right, -speed, speed)


def led_by_state(state: np.ndarray, colours: tuple[tuple[int, int, int], ...]) -> np.ndarray:
    return np.asarray(colours, dtype=np.uint8)[state]
