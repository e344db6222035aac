"""Random walk with obstacle avoidance: the baseline every study compares
against, and the load of the speed benchmark.

Each robot drives straight at ``speed``; with probability ``p_turn`` per
step it starts turning in place, in a random direction, for a random number
of steps up to ``max_turn_steps``. When an IR reading exceeds
``avoid_threshold`` it turns away from the obstacle vector (subsumption:
avoidance wins).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import GREEN, YELLOW, BaseBehaviour, BehaviourParams, random_turns, steer
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation


class RandomWalkParams(BehaviourParams):
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed as a fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description="Probability per step of starting a random turn")] = 0.02
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="Longest random turn (steps)")] = 20
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which the robot avoids obstacles (fraction of the IR range)"))] = 0.1


@dataclass
class RandomWalkMemory(BehaviourMemory):
    turn_left: np.ndarray  # steps of turning still to do
    turn_dir: np.ndarray  # +1 left, -1 right
    avoiding: np.ndarray  # avoiding an obstacle this step


class RandomWalk(BaseBehaviour):
    NAME = "random_walk"
    Params = RandomWalkParams
    SENSORS = frozenset({"ir"})
    METRICS = ("distance_travelled_m", "mean_speed_m_s", "avoiding_fraction")
    DESCRIPTION = "Straight runs, random turns, IR obstacle avoidance (baseline)"

    def init(self, n: int, params: RandomWalkParams, rng: np.random.Generator) -> RandomWalkMemory:
        return RandomWalkMemory(turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n),
                                avoiding=np.zeros(n, dtype=bool))

    def step(self, obs: Observation, mem: RandomWalkMemory, params: RandomWalkParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None
        m = obs.model
        v = params.speed * m.max_speed
        turning = random_turns(mem.turn_left, mem.turn_dir, params.p_turn, params.max_turn_steps, rng)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)

        avoid = obs.ir.max(axis=1, initial=0.0) > params.avoid_threshold
        mem.avoiding = avoid
        if avoid.any():
            al, ar = steer(-vector_sum(obs.ir[avoid], np.asarray(m.ir_angles)), v)
            left[avoid], right[avoid] = al, ar
        led = np.where(avoid[:, None], np.asarray(YELLOW, np.uint8), np.asarray(GREEN, np.uint8))
        return Command(left=left, right=right, led=led)

    def metrics(self, sim: Simulation, mem: RandomWalkMemory, params: RandomWalkParams) -> dict[str, float]:
        alive = sim.swarm.alive
        travelled = float(sim.swarm.travelled.sum())
        return {
            "distance_travelled_m": travelled,
            "mean_speed_m_s": travelled / max(sim.time, sim.dt) / max(int(alive.sum()), 1),
            "avoiding_fraction": float(mem.avoiding[alive].mean()) if alive.any() else 0.0,
        }


register(RandomWalk)
