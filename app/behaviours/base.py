"""The behaviour interface (see ``app.sim.interface``) with the defaults a
behaviour file does not need to repeat, and shared helpers."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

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


def random_turns(turn_left: np.ndarray, turn_dir: np.ndarray, p_turn: float, max_turn_steps: int,
                 rng: np.random.Generator, mask: np.ndarray | None = None) -> np.ndarray:
    """The random walk's turns, shared by every behaviour that wanders: a robot
    not turning starts a turn with probability ``p_turn`` per step, for 1 to
    ``max_turn_steps`` steps, left or right at random. Counts the turns down
    in place and returns the robots turning this step (only those in ``mask``).
    """
    n = len(turn_left)
    start = (turn_left == 0) & (rng.random(n) < p_turn)
    if mask is not None:
        start &= mask
    k = int(start.sum())
    turn_left[start] = rng.integers(1, max_turn_steps + 1, k)
    turn_dir[start] = np.where(rng.random(k) < 0.5, -1.0, 1.0)
    turning = turn_left > 0 if mask is None else mask & (turn_left > 0)
    turn_left[turning] -= 1
    return turning


def led_by_state(state: np.ndarray, colours: tuple[tuple[int, int, int], ...]) -> np.ndarray:
    return np.asarray(colours, dtype=np.uint8)[state]


# -- puck clustering and sorting (000): shared params and metrics --------------
PUCK_METRICS = ("completion_pct", "time_to_threshold_s", "clusters", "clusters_t0", "clusters_t1", "clusters_t2",
                "largest_cluster", "same_type_neighbours", "pucks_carried")
MAX_REPORTED_TYPES = 3  # clusters_t0..t2


class PuckMetricParams(BehaviourParams):
    """Measurement settings shared by the puck behaviours (they change no behaviour)."""

    cluster_distance: Annotated[float, Field(gt=0, le=1, description=(
        "Centre distance (m) below which two pucks of one type are in one cluster (global map)"))] = 0.06
    completion_threshold: Annotated[float, Field(gt=0, le=100, description=(
        "Percentage completion (%) whose first crossing time_to_threshold_s reports"))] = 50.0


def puck_metrics(sim: Simulation, mem: Any, params: PuckMetricParams) -> dict[str, float]:
    """Percentage completion, clusters per type, the first time PC reached
    the threshold (s, at the metric sampling resolution; -1 not yet; kept in
    ``mem.reached_at``), the segregation measure and pucks carried."""
    from app.sim import puck_metrics as pm

    pk = sim.pucks
    idx, pos, types = pk.floor()
    n_types = pk.n_types
    counts = np.bincount(pk.types, minlength=n_types)
    sizes = pm.clusters_by_type(pos, types, params.cluster_distance, n_types)
    pc = pm.percentage_completion(pos, types, params.cluster_distance, counts)
    if pc >= params.completion_threshold and mem.reached_at < 0:
        mem.reached_at = sim.time
    out = {
        "completion_pct": pc,
        "time_to_threshold_s": float(mem.reached_at),
        "clusters": float(sum(len(s) for s in sizes)),
        "largest_cluster": float(max((s.max() for s in sizes if len(s)), default=0)),
        "same_type_neighbours": pm.same_type_neighbour_fraction(pos, types),
        "pucks_carried": float(pk.count - len(idx)),
    }
    for t in range(MAX_REPORTED_TYPES):
        out[f"clusters_t{t}"] = float(len(sizes[t])) if t < n_types else 0.0
    return out
