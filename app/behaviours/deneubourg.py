"""Deneubourg et al. (1990): clustering and sorting by ant-like agents with
a short-term memory (000, "Deneubourg et al (1990)"; digest A1).

Agents walk at random (straight runs, random turns, IR avoidance of walls
and robots) with a perceptual radius of zero: an object is "met" when it is
in the carry gripper's zone (``puck_contact``). Each robot remembers, for
the last ``memory_steps`` steps, the type of object met in each (if any);
f_t is the fraction of those steps in which an object of type t was met.

    UNLADEN, on an object of type t:  pick it up with p_pick = (k1 / (k1 + f_t))^2
    LADEN with type t (every step):   drop it with     p_drop = (f_t / (k2 + f_t))^2

The equations and k1 = 0.1, k2 = 0.3 are from the original paper [O: digest
A1, not in the notes]; with one type this clusters, with several it sorts
(each type's f counts only that type). The memory length is not given.
Robots pass over pucks (``gripper.robots_push_pucks = false``): only the
gripper moves them, as the agents of the model walk over the items.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import (
    GREEN,
    PUCK_METRICS,
    RED,
    YELLOW,
    BaseBehaviour,
    PuckMetricParams,
    puck_metrics,
    random_turns,
    steer,
)
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation


class DeneubourgParams(PuckMetricParams):
    k1: Annotated[float, Field(gt=0, le=10, description="Pick-up constant k1 of p_pick = (k1 / (k1 + f))^2")] = 0.1
    k2: Annotated[float, Field(gt=0, le=10, description="Drop constant k2 of p_drop = (f / (k2 + f))^2")] = 0.3
    memory_steps: Annotated[int, Field(ge=1, le=10000, description=(
        "Length of the short-term memory (steps) over which f is the fraction of steps an object was met"))] = 50
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed as a fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description="Probability per step of starting a random turn")] = 0.05
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="Longest random turn (steps)")] = 10
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which the robot avoids walls and robots (fraction of the IR range)"))] = 0.2


@dataclass
class DeneubourgMemory(BehaviourMemory):
    met: np.ndarray  # (N, memory_steps) type met in each remembered step, -1 none
    turn_left: np.ndarray
    turn_dir: np.ndarray
    cursor: int = 0
    picks: int = 0
    drops: int = 0
    reached_at: float = -1.0


def fraction_met(met: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) f: fraction of remembered steps in which each robot met an object of its type ``t``."""
    return (met == t[:, None]).mean(axis=1)


class Deneubourg(BaseBehaviour):
    NAME = "deneubourg"
    Params = DeneubourgParams
    SENSORS = frozenset({"ir", "puck_contact", "carrying"})
    METRICS = (*PUCK_METRICS, "picks", "drops")
    DESCRIPTION = "Deneubourg et al. 1990: random walk, pick up (k1/(k1+f))^2, drop (f/(k2+f))^2 (000)"

    def init(self, n: int, params: DeneubourgParams, rng: np.random.Generator) -> DeneubourgMemory:
        return DeneubourgMemory(met=np.full((n, params.memory_steps), -1, dtype=np.int8),
                                turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n))

    def step(self, obs: Observation, mem: DeneubourgMemory, params: DeneubourgParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.puck_contact_type is not None and obs.carrying is not None
        m = obs.model
        n = obs.n
        if mem.met.shape[1] != params.memory_steps:  # a live change of the memory length starts it afresh
            mem.met = np.full((n, params.memory_steps), -1, dtype=np.int8)
            mem.cursor = 0
        mem.met[:, mem.cursor % params.memory_steps] = obs.puck_contact_type
        mem.cursor += 1

        laden = obs.carrying >= 0
        on_item = ~laden & (obs.puck_contact_type >= 0)
        u = rng.random(n)
        f_item = fraction_met(mem.met, obs.puck_contact_type)
        pick = on_item & (u < (params.k1 / (params.k1 + f_item)) ** 2) & obs.alive
        f_load = fraction_met(mem.met, obs.carrying)
        drop = laden & (u < (f_load / (params.k2 + f_load)) ** 2) & obs.alive
        mem.picks += int(pick.sum())
        mem.drops += int(drop.sum())

        # random walk with avoidance of walls and robots
        v = params.speed * m.max_speed
        turning = random_turns(mem.turn_left, mem.turn_dir, params.p_turn, params.max_turn_steps, rng)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)
        avoid = obs.ir.max(axis=1, initial=0.0) > params.avoid_threshold
        if avoid.any():
            al, ar = steer(-vector_sum(obs.ir[avoid], np.asarray(m.ir_angles)), v)
            left[avoid], right[avoid] = al, ar
        led = np.where(laden[:, None], np.asarray(RED, np.uint8), np.asarray(GREEN, np.uint8))
        led[avoid] = YELLOW
        return Command(left=left, right=right, led=led, pick=pick, drop=drop)

    def metrics(self, sim: Simulation, mem: DeneubourgMemory, params: DeneubourgParams) -> dict[str, float]:
        return {**puck_metrics(sim, mem, params), "picks": float(mem.picks), "drops": float(mem.drops)}


register(Deneubourg)
