"""Collaborative stick pulling (001 Sec. 12.3.2, after Ijspeert et al. 2001
and Martinoli et al. 2004, Khepera robots with grippers).

"The hole containing the stick is too deep for one robot to be able to pull
the stick out alone; one robot must pull the stick half-way then wait for
another robot to grab the stick and lift it clear of the hole ... If one
robot finds a stick it will lift it and wait. If another finds the same
stick it will also lift it, on sensing the force on the stick from the
second robot the first robot will let go, hence allowing the second to
complete the operation." No communication.

FSM per robot (LEDs in brackets):

    SEARCH [green]  random walk with IR avoidance of walls and robots;
                    gripper at a free stick -> WAIT (lifts it half way)
    WAIT   [yellow] motors stopped, holding the stick half out; after
                    ``grip_time`` without help it lets go -> LEAVE
    PULL   [red]    a second robot gripped the stick the first holds: the
                    first lets go (-> LEAVE), the second pulls it clear for
                    ``pull_time`` -> LEAVE; the stick counts as pulled
    LEAVE  [blue]   turns away from the stick, then SEARCH; sticks are
                    ignored for ``ignore_time``

Sticks are zones of kind "stick" (the hole's centre). The stick goes back
into its hole when the pull is done (the experimenter's job in the original
runs), so the rate is a steady state. The chapter gives no waiting time
("give-up time-out ... make it a parameter", digest): ``grip_time`` is the
gripping time of Ijspeert et al., the parameter the collaboration rate
depends on. Gripping is the world rule in ``post_step``: the gripper sits
``gripper_reach`` ahead of the body and closes on a stick within
``detect_radius`` of it (the IR sensors do not see the thin sticks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, RED, YELLOW, BaseBehaviour, BehaviourParams, random_turns, steer
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

SEARCH, WAIT, PULL, LEAVE = 0, 1, 2, 3
STATES = ("search", "wait", "pull", "leave")
STATE_LEDS = np.asarray((GREEN, YELLOW, RED, BLUE), dtype=np.uint8)


class StickPullingParams(BehaviourParams):
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed, fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "SEARCH: probability per step of starting a random rotation"))] = 0.02
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="SEARCH: longest random rotation (steps)")] = 15
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which the robot avoids walls and robots (fraction of the IR range)"))] = 0.1
    grip_time: Annotated[float, Field(ge=0, le=1e6, description=(
        "Gripping time: how long a robot holds a stick half out waiting for help (s)"))] = 20.0
    pull_time: Annotated[float, Field(ge=0, le=600, description=(
        "Time the second robot takes to pull the stick clear (s)"))] = 2.0
    ignore_time: Annotated[float, Field(ge=0, le=600, description=(
        "After letting go, sticks are ignored this long while turning away (s)"))] = 3.0
    gripper_reach: Annotated[float, Field(ge=0, le=0.2, description=(
        "Distance (m) of the gripper ahead of the body surface"))] = 0.03
    detect_radius: Annotated[float, Field(gt=0, le=0.2, description=(
        "The gripper closes on a stick within this distance (m)"))] = 0.025


@dataclass
class Sticks:
    """State of the sticks (not per robot, so kept out of the row arrays)."""

    pos: np.ndarray  # (S, 2)
    taken: np.ndarray  # (S,) bool: held half out, or being pulled clear


@dataclass
class StickPullingMemory(BehaviourMemory):
    state: np.ndarray  # int8
    timer: np.ndarray  # steps left in WAIT, PULL or LEAVE
    ignore: np.ndarray  # steps left ignoring sticks
    turn_left: np.ndarray
    turn_dir: np.ndarray
    holding: np.ndarray  # stick index held (WAIT) or being pulled (PULL), -1 none
    sticks: Sticks | None = None
    pulled: int = 0
    collaborations: int = 0  # pulls by two distinct robots
    timeouts: int = 0


class StickPulling(BaseBehaviour):
    NAME = "stick_pulling"
    Params = StickPullingParams
    SENSORS = frozenset({"ir"})
    METRICS = ("sticks_pulled", "pulled_per_minute", "collaborations", "timeouts", *(f"n_{s}" for s in STATES))
    DESCRIPTION = "Ijspeert et al. stick pulling: lift half way, wait up to the gripping time for a second robot (001)"

    def init(self, n: int, params: StickPullingParams, rng: np.random.Generator) -> StickPullingMemory:
        return StickPullingMemory(state=np.full(n, SEARCH, dtype=np.int8), timer=np.zeros(n, dtype=np.int64),
                                  ignore=np.zeros(n, dtype=np.int64), turn_left=np.zeros(n, dtype=np.int64),
                                  turn_dir=np.ones(n), holding=np.full(n, -1, dtype=np.int64))

    def step(self, obs: Observation, mem: StickPullingMemory, p: StickPullingParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None
        m = obs.model
        v = p.speed * m.max_speed
        st = mem.state
        # timers: PULL and LEAVE end, WAIT times out (the stick drops back)
        timed = (st != SEARCH) & (mem.timer > 0)
        mem.timer[timed] -= 1
        done = (st != SEARCH) & (mem.timer == 0)
        to_leave = done & ((st == WAIT) | (st == PULL))
        mem.timeouts += int((done & (st == WAIT)).sum())
        mem.holding[to_leave] = -1  # the stick drops back, or goes back into its hole after the pull
        self._leave(mem, to_leave, p, obs.dt, rng)
        st[done & (st == LEAVE) & ~to_leave] = SEARCH
        mem.ignore[mem.ignore > 0] -= 1

        turning = random_turns(mem.turn_left, mem.turn_dir, p.p_turn, p.max_turn_steps, rng)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)
        moving = (st == SEARCH) | (st == LEAVE)
        avoid = moving & (obs.ir.max(axis=1, initial=0.0) > p.avoid_threshold)
        if avoid.any():
            left[avoid], right[avoid] = steer(-vector_sum(obs.ir[avoid], np.asarray(m.ir_angles)), v)
        leaving = st == LEAVE
        left[leaving & ~avoid] = -v * mem.turn_dir[leaving & ~avoid]  # turn away on the spot
        right[leaving & ~avoid] = v * mem.turn_dir[leaving & ~avoid]
        held = (st == WAIT) | (st == PULL)
        left[held] = 0.0
        right[held] = 0.0
        return Command(left=left, right=right, led=STATE_LEDS[st].copy())

    def _leave(self, mem: StickPullingMemory, rows: np.ndarray, p: StickPullingParams, dt: float,
               rng: np.random.Generator) -> None:
        """Let go and turn away: LEAVE for about half a turn, sticks ignored for ``ignore_time``."""
        k = int(rows.sum())
        if k == 0:
            return
        mem.state[rows] = LEAVE
        mem.timer[rows] = rng.integers(8, 16, k)
        mem.turn_dir[rows] = np.where(rng.random(k) < 0.5, -1.0, 1.0)
        mem.ignore[rows] = max(1, round(p.ignore_time / dt))

    def post_step(self, sim: Simulation, obs: Observation, mem: StickPullingMemory, params: StickPullingParams,
                  rng: np.random.Generator) -> None:
        p, sw = params, sim.swarm
        if mem.sticks is None:
            pos = np.array([z.center for z in sim.world.zones if z.kind == "stick"], dtype=float).reshape(-1, 2)
            mem.sticks = Sticks(pos=pos, taken=np.zeros(len(pos), dtype=bool))
        sticks = mem.sticks
        if len(sticks.pos) == 0:
            return
        sticks.taken = np.isin(np.arange(len(sticks.pos)), mem.holding)  # held half out or being pulled
        reach = sim.model.radius + p.gripper_reach
        grip = sw.pos + reach * np.stack([np.cos(sw.heading), np.sin(sw.heading)], axis=1)
        d = np.sqrt(((grip[:, None, :] - sticks.pos[None, :, :]) ** 2).sum(-1))  # (N, S)
        free_robot = sw.alive & (mem.state == SEARCH) & (mem.ignore == 0)
        d[~free_robot] = np.inf
        nearest = d.argmin(axis=1)
        at = np.isfinite(d[np.arange(sw.n), nearest]) & (d[np.arange(sw.n), nearest] <= p.detect_radius)
        for r, k in zip(np.flatnonzero(at).tolist(), nearest[at].tolist(), strict=True):
            waiting = np.flatnonzero((mem.holding == k) & (mem.state == WAIT))
            if not sticks.taken[k]:  # a free stick: lift it half way and wait
                sticks.taken[k] = True
                mem.holding[r] = k
                mem.state[r] = WAIT
                mem.timer[r] = max(1, round(p.grip_time / sim.dt))
            elif len(waiting):  # held half out by another: grip too; the first lets go, this one pulls it clear
                mem.holding[waiting] = -1
                self._leave(mem, np.isin(np.arange(sw.n), waiting), p, sim.dt, rng)
                mem.holding[r] = k
                mem.state[r] = PULL
                mem.timer[r] = max(1, round(p.pull_time / sim.dt))
                mem.pulled += 1
                mem.collaborations += int(len(waiting) == 1)

    def metrics(self, sim: Simulation, mem: StickPullingMemory, params: StickPullingParams) -> dict[str, float]:
        st = mem.state[sim.swarm.alive]
        minutes = sim.time / 60.0
        return {"sticks_pulled": float(mem.pulled),
                "pulled_per_minute": mem.pulled / minutes if minutes > 0 else 0.0,
                "collaborations": float(mem.collaborations), "timeouts": float(mem.timeouts),
                **{f"n_{name}": float((st == k).sum()) for k, name in enumerate(STATES)}}


register(StickPulling)
