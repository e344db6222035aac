"""Beckers, Holland & Deneubourg (1994): puck clustering with no pick-up
or deposit logic (000, "Beckers et al (1994)"; digest A2).

The Deneubourg model with implicit pick-up and deposit: a C-shaped gripper
(``gripper.kind = "scoop"``) collects pucks passively as the robot drives.

    FORWARD:  drive straight.
              IR senses an obstacle (wall, robot)       -> AVOID
              microswitch: pushing three or more pucks   -> BACKUP
    AVOID:    turn away from the obstacle by a random angle -> FORWARD
              (pivoting backward on one wheel: turning on the spot, the
              scoop's arms jam pucks against walls and the robot sticks)
    BACKUP:   reverse for ``backup_steps``; the pucks are left behind (the deposit) -> TURN
    TURN:     turn on the spot in a random direction by a random angle -> FORWARD

Obstacle avoidance has priority over the switch [R]. The IR sensors see
walls and robots, not the low pucks (``ir_sees_pucks = false``). The
switch is the scoop's force reading (``scoop`` sensor: the pucks' push
along the heading); at steady speed each pushed puck adds its floor
friction mu m g (0.245 N for 50 g at mu 0.5), so the default
``switch_force`` of 0.61 N trips with three pucks and not with two [R,
digest A2]. Angles, distances and speed are not given in the notes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import (
    BLUE,
    GREEN,
    PUCK_METRICS,
    RED,
    YELLOW,
    BaseBehaviour,
    PuckMetricParams,
    led_by_state,
    puck_metrics,
)
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

FORWARD, AVOID, BACKUP, TURN = 0, 1, 2, 3
STATE_LEDS = (GREEN, YELLOW, RED, BLUE)


class BHDParams(PuckMetricParams):
    # ge 0.01, not gt 0: a turn lasts angle / (turn rate x dt) steps, and a vanishing speed made that inf
    speed: Annotated[float, Field(ge=0.01, le=1, description=(
        "Wheel speed as a fraction of the model's top speed"))] = 1.0
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which an obstacle is sensed (fraction of the IR range)"))] = 0.2
    switch_force: Annotated[float, Field(gt=0, le=100, description=(
        "Microswitch threshold (N): push of the pucks on the scoop along the heading; 0.61 N trips with "
        "three 50 g pucks at floor friction 0.5, not with two"))] = 0.61
    front_angle: Annotated[float, Field(gt=0, le=3.15, description=(
        "Only IR sensors within this angle (rad) of the heading sense obstacles (those the robot drives into)"))] = 1.2
    backup_steps: Annotated[int, Field(ge=1, le=1000, description="Steps reversing after the switch trips")] = 10
    min_turn: Annotated[float, Field(ge=0, le=3.15, description="Smallest random turn (rad)")] = 0.5
    max_turn: Annotated[float, Field(ge=0, le=6.3, description="Largest random turn (rad)")] = 3.14


@dataclass
class BHDMemory(BehaviourMemory):
    state: np.ndarray
    turn_left: np.ndarray  # steps of turning (AVOID, TURN) or reversing (BACKUP) still to do
    turn_dir: np.ndarray  # +1 left, -1 right
    deposits: int = 0  # switch trips so far
    reached_at: float = -1.0


class BHD(BaseBehaviour):
    NAME = "bhd"
    Params = BHDParams
    SENSORS = frozenset({"ir", "scoop"})
    METRICS = (*PUCK_METRICS, "deposits", "n_forward", "n_avoid", "n_backup", "n_turn")
    DESCRIPTION = "Beckers-Holland-Deneubourg: straight runs, IR avoidance, scoop switch backs off from 3+ pucks (000)"

    def init(self, n: int, params: BHDParams, rng: np.random.Generator) -> BHDMemory:
        return BHDMemory(state=np.full(n, FORWARD, dtype=np.int8), turn_left=np.zeros(n, dtype=np.int64),
                         turn_dir=np.ones(n))

    def _start_turn(self, mask: np.ndarray, direction: np.ndarray, mem: BHDMemory, params: BHDParams,
                    rate: float, dt: float, rng: np.random.Generator) -> None:
        k = int(mask.sum())
        angle = rng.uniform(params.min_turn, max(params.max_turn, params.min_turn), k)
        mem.turn_left[mask] = np.maximum(1, np.round(angle / (rate * dt))).astype(np.int64)
        mem.turn_dir[mask] = direction

    def step(self, obs: Observation, mem: BHDMemory, params: BHDParams, rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.scoop is not None
        m = obs.model
        n = obs.n
        v = params.speed * m.max_speed
        rate = 2.0 * v / m.wheel_base  # turning on the spot at speed v
        st = mem.state
        # transitions out of timed states
        done = (st != FORWARD) & (mem.turn_left <= 0)
        to_turn = done & (st == BACKUP)
        st[done & (st != BACKUP)] = FORWARD
        st[to_turn] = TURN
        self._start_turn(to_turn, np.where(rng.random(int(to_turn.sum())) < 0.5, -1.0, 1.0), mem, params, rate,
                         obs.dt, rng)
        # FORWARD: obstacle first, then the switch
        fwd = st == FORWARD
        angles = np.asarray(m.ir_angles)
        front = np.abs((angles + np.pi) % (2 * np.pi) - np.pi) <= params.front_angle
        obstacle = fwd & (obs.ir[:, front].max(axis=1, initial=0.0) > params.avoid_threshold)
        if obstacle.any():
            o = vector_sum(obs.ir[obstacle][:, front], angles[front])
            self._start_turn(obstacle, np.where(o[:, 1] > 0, -1.0, 1.0), mem, params, rate / 2, obs.dt, rng)
            st[obstacle] = AVOID
        tripped = fwd & ~obstacle & (obs.scoop >= params.switch_force) & obs.alive
        st[tripped] = BACKUP
        mem.turn_left[tripped] = params.backup_steps
        mem.deposits += int(tripped.sum())

        left = np.full(n, v)
        right = np.full(n, v)
        turning = st == TURN  # on the spot
        left[turning] = -v * mem.turn_dir[turning]
        right[turning] = v * mem.turn_dir[turning]
        # avoiding: pivot backward on the inner wheel, so the scoop swings clear instead of jamming
        avoiding = st == AVOID
        left[avoiding] = np.where(mem.turn_dir[avoiding] > 0, -v, 0.0)
        right[avoiding] = np.where(mem.turn_dir[avoiding] > 0, 0.0, -v)
        back = st == BACKUP
        left[back] = -v
        right[back] = -v
        mem.turn_left[st != FORWARD] -= 1
        return Command(left=left, right=right, led=led_by_state(st, STATE_LEDS))

    def metrics(self, sim: Simulation, mem: BHDMemory, params: BHDParams) -> dict[str, float]:
        st = mem.state[sim.swarm.alive]
        return {**puck_metrics(sim, mem, params), "deposits": float(mem.deposits),
                "n_forward": float((st == FORWARD).sum()), "n_avoid": float((st == AVOID).sum()),
                "n_backup": float((st == BACKUP).sum()), "n_turn": float((st == TURN).sum())}


register(BHD)
