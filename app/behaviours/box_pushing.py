"""Multi-robot box pushing with perceptual cues (004: Kube & Zhang, "The Use
of Perceptual Cues in Multi-Robot Box-Pushing").

The task is a linear series of four subtasks, each a finite state machine
whose states are primitive actuation (PA) behaviours:

1. FIND-BOX      RANDOM-WALK, AVOID, CONTACT
2. MOVE-TO-BOX   SEEK-BOX, AVOID, CONTACT
3. PUSH          one state: raise the motor speed until motion is sensed
4. PUSH-TO-GOAL  push while the goal lies ahead, steer toward it when it lies
                 to a side (SEEK-GOAL), back away when it lies behind

followed by STOP. Stimulus cues are thresholded sensor bits (``app/sim/light.py``):

- ?box          L_box or R_box: a box photocell above 4 x ambient
- ?box-contact  (L_high or R_high) and push: a photocell above the high
                threshold while the push switch is closed (only at a box side)
- ?motion       the idle wheel turns (|ground speed| > ``motion_threshold``)
- ?goal         one of the 4 upward photocells above ``goal_threshold``

Transition cues concatenate them (eqs. 1-3, overbars restored, digest B3):
FL_i = FL_{i-1} and SC_i (forward), RL_i = FL_{i-1} and not SC_i (repeat),
BL_i = not FL_{i-1} (backward), FL_0 = true, SC = (box, box-contact, motion,
goal). One link is taken per control step of 100 ms. ``last_subtask`` ends
the chain early (the paper tested steps 1-2 and 1-3): FL_last leads to STOP,
which falls back as any step does.

PA behaviours (Table 1), L/R = the left/right stimulus bits:

    L R   AVOID       CONTACT       SEEK-BOX     SEEK-GOAL
    0 0   idle        idle          idle         idle
    0 1   left-turn   left-rotate   right-turn   right-turn
    1 0   right-turn  right-rotate  left-turn    left-turn
    1 1   right-turn  right-rotate  forward      forward

AVOID and CONTACT read the same two forward IR sensors with a far and a near
threshold. Fixed-priority arbitration: each behaviour writes the actuator
variables in turn and the last write wins (RANDOM-WALK or SEEK-*, then
AVOID, then CONTACT); "idle" writes nothing. Pushing controllers ignore the
obstacle sensors. Turn = forward arc (inner wheel at ``turn_ratio``),
rotate = spin in place. CONTACT keeps the rotation it chose (Table 1) until
neither near bit is on: read command by command, a robot pressed between a
wall and other robots alternated left- and right-rotate for ever (five of
six robots of one 20 x 18 ft run sat in the start corner for two minutes).

Readings (ours, the paper leaves them open): SEEK-GOAL's L/R come from pairs
of the square of upward cells compared against each other: L when the left
pair is brighter than the right by ``goal_margin``, R the mirror, both when
the front pair is brighter than the rear and neither side dominates. "Pushes
the box towards a goal destination if in the forward direction": with the
goal not ahead, a PUSH-TO-GOAL robot releases the box (backs off, turns at
random, resumes FIND-BOX). ``push_timeout`` adds the same release after a
stalled push at full speed (0 = never, the paper's literal PUSH); without
it, robots pressing on opposite sides can hold the box still for ever.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, RED, YELLOW, BaseBehaviour, BehaviourParams, random_turns
from app.sim.interface import BehaviourMemory, Command, Observation

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

FIND_BOX, MOVE_TO_BOX, PUSH, PUSH_TO_GOAL, STOP = 0, 1, 2, 3, 4
SUBTASKS = ("find_box", "move_to_box", "push", "push_to_goal", "stop")
WHITE = (255, 255, 255)
MAGENTA = (200, 0, 200)
SUBTASK_LEDS = np.asarray((GREEN, YELLOW, RED, BLUE, WHITE), dtype=np.uint8)
IDLE, RIGHT_TURN, LEFT_TURN, RIGHT_ROTATE, LEFT_ROTATE, BACKWARD, STOP_CMD, FORWARD = range(-1, 7)


class BoxPushingParams(BehaviourParams):
    speed: Annotated[float, Field(gt=0, le=1, description=(
        "Wheel speed while searching and seeking, fraction of the model's top speed"))] = 1.0
    turn_ratio: Annotated[float, Field(ge=0, le=1, description=(
        "Inner wheel speed in a turn, fraction of the outer (rotate = spin in place)"))] = 0.2
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "RANDOM-WALK: probability per step of starting a random rotation"))] = 0.01
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description=(
        "RANDOM-WALK: longest random rotation (steps)"))] = 12
    box_threshold: Annotated[float, Field(ge=1, le=1000, description=(
        "?box: box photocell threshold, multiple of the ambient light (paper: 4)"))] = 4.0
    box_high_threshold: Annotated[float, Field(ge=1, le=10000, description=(
        "?box-contact: the high photocell threshold, multiple of ambient (about 0.45 m from the box centre)"))] = 150.0
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "AVOID: IR reading above which a side is on (fraction of the IR range; 0.3 = 10 cm gap on the kube)"))] = 0.3
    contact_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "CONTACT: near IR threshold (fraction of the IR range; 0.8 = 3 cm gap on the kube)"))] = 0.8
    motion_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "?motion: idle-wheel ground speed above which the robot is moving (m/s)"))] = 0.01
    push_speed_start: Annotated[float, Field(gt=0, le=1, description=(
        "PUSH: starting wheel speed, fraction of the top speed"))] = 0.3
    push_speed_step: Annotated[float, Field(ge=0, le=1, description=(
        "PUSH: speed added per step without motion, fraction of the top speed"))] = 0.05
    push_timeout: Annotated[float, Field(ge=0, le=3600, description=(
        "Release the box after pushing at full speed this long without motion (s); 0 = never"))] = 15.0
    goal_threshold: Annotated[float, Field(ge=1, le=1000, description=(
        "?goal: upward photocell threshold, multiple of ambient (3.4 = within about 1 m of the spot)"))] = 3.4
    goal_margin: Annotated[float, Field(ge=0, le=10, description=(
        "SEEK-GOAL: a pair of upward cells is on when brighter than its opposite by this fraction"))] = 0.05
    release_steps: Annotated[int, Field(ge=0, le=1000, description=(
        "Release: steps backing away from the box before turning"))] = 10
    last_subtask: Annotated[int, Field(ge=1, le=4, description=(
        "Highest subtask the chain runs before STOP (1 FIND-BOX ... 4 PUSH-TO-GOAL)"))] = 4


@dataclass
class BoxPushingMemory(BehaviourMemory):
    subtask: np.ndarray  # int8 FIND_BOX .. STOP
    turn_left: np.ndarray  # RANDOM-WALK rotation steps still to do
    turn_dir: np.ndarray  # +1 left, -1 right
    push_speed: np.ndarray  # PUSH: current fraction of the top speed
    stalled: np.ndarray  # PUSH: steps at full speed without motion
    release: np.ndarray  # release steps still to do (> 0: backing away, then turning)
    release_turn: np.ndarray  # steps of the random turn after backing away
    found: np.ndarray  # bool: has seen the box at least once
    contact_dir: np.ndarray  # CONTACT's latched rotation: +1 left, -1 right, 0 not in contact
    contact: np.ndarray  # bool: ?box-contact this step
    releases: int = 0
    first_found_s: float = -1.0
    all_found_s: float = -1.0
    at_goal_s: float = -1.0
    box_start: tuple[float, float] | None = None


def _table(l_on: np.ndarray, r_on: np.ndarray, kind: str) -> np.ndarray:
    """Table 1: the motion command code of a PA behaviour for bits L, R (-1 idle)."""
    codes = {  # (01, 10, 11)
        "avoid": (LEFT_TURN, RIGHT_TURN, RIGHT_TURN),
        "contact": (LEFT_ROTATE, RIGHT_ROTATE, RIGHT_ROTATE),
        "seek": (RIGHT_TURN, LEFT_TURN, FORWARD),
    }[kind]
    out = np.full(len(l_on), IDLE, dtype=np.int8)
    out[~l_on & r_on] = codes[0]
    out[l_on & ~r_on] = codes[1]
    out[l_on & r_on] = codes[2]
    return out



def _write(cmd: np.ndarray, new: np.ndarray, mask: np.ndarray | None = None) -> None:
    """Fixed-priority arbitration: a later behaviour overwrites, idle writes nothing."""
    w = new != IDLE
    if mask is not None:
        w &= mask
    cmd[w] = new[w]


def _wheels(cmd: np.ndarray, v: np.ndarray, turn_ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Wheel speeds (left, right) of the motion commands at speeds ``v``."""
    left = np.zeros(len(cmd))
    right = np.zeros(len(cmd))
    for code, (lf, rf) in {FORWARD: (1.0, 1.0), BACKWARD: (-1.0, -1.0), LEFT_TURN: (turn_ratio, 1.0),
                           RIGHT_TURN: (1.0, turn_ratio), LEFT_ROTATE: (-1.0, 1.0), RIGHT_ROTATE: (1.0, -1.0),
                           STOP_CMD: (0.0, 0.0)}.items():
        m = cmd == code
        left[m] = lf * v[m]
        right[m] = rf * v[m]
    return left, right


def cues(obs: Observation, p: BoxPushingParams) -> dict[str, np.ndarray]:
    """The stimulus cues and the Table 1 stimulus bits, all (N,) bool."""
    assert obs.box_light is not None and obs.goal_light is not None
    assert obs.touch is not None and obs.idle_wheel is not None and obs.ir is not None
    bl = obs.box_light
    l_box, r_box = bl[:, 0] > p.box_threshold, bl[:, 1] > p.box_threshold
    high = (bl > p.box_high_threshold).any(axis=1)
    g = obs.goal_light  # FL, RL, RR, FR
    front, rear = g[:, 0] + g[:, 3], g[:, 1] + g[:, 2]
    left, right = g[:, 0] + g[:, 1], g[:, 2] + g[:, 3]
    k = 1.0 + p.goal_margin
    lefty, righty, ahead = left > k * right, right > k * left, front > k * rear
    return {
        "box": l_box | r_box, "l_box": l_box, "r_box": r_box,
        "contact": high & obs.touch,
        "motion": np.abs(obs.idle_wheel) > p.motion_threshold,
        "goal": (g > p.goal_threshold).any(axis=1),
        "l_goal": lefty | (ahead & ~righty), "r_goal": righty | (ahead & ~lefty), "goal_ahead": ahead,
        "l_avoid": obs.ir[:, 0] > p.avoid_threshold, "r_avoid": obs.ir[:, 1] > p.avoid_threshold,
        "l_contact": obs.ir[:, 0] > p.contact_threshold, "r_contact": obs.ir[:, 1] > p.contact_threshold,
    }


def transitions(subtask: np.ndarray, sc: np.ndarray, last: int) -> np.ndarray:
    """One link of eqs. 1-3 for every robot: ``sc`` (N, 4) the stimulus cues
    (box, box-contact, motion, goal); returns the next subtask (STOP = ``last``)."""
    n = len(subtask)
    fl = np.ones((n, 5), dtype=bool)  # fl[:, i] = FL_i, FL_0 = true
    fl[:, 1:] = np.logical_and.accumulate(sc, axis=1)
    pos = np.where(subtask == STOP, last, subtask).astype(np.intp)  # STOP sits after the last subtask run
    rows = np.arange(n)
    back = (pos > 0) & ~fl[rows, pos]  # BL_i: the previous step's forward cue no longer holds
    fwd = ~back & (pos < last) & fl[rows, np.minimum(pos + 1, 4)]  # FL_i = FL_{i-1} and SC_i
    out = pos - back + fwd  # otherwise RL_i: repeat
    out[out == last] = STOP
    return out.astype(np.int8)


class BoxPushing(BaseBehaviour):
    NAME = "box_pushing"
    Params = BoxPushingParams
    SENSORS = frozenset({"ir", "box_light", "goal_light", "touch", "idle_wheel"})
    METRICS = ("time_to_find_box_s", "time_all_found_box_s", "robots_in_contact", "box_sides_occupied",
               "box_displacement_to_goal_m", "box_distance_to_goal_m", "box_moved_m", "time_to_goal_s",
               "n_find_box", "n_move_to_box", "n_push", "n_push_to_goal", "n_stop", "n_releasing", "releases")
    DESCRIPTION = "Kube & Zhang box pushing: four subtask FSMs switched by perceptual cues (004)"

    def init(self, n: int, params: BoxPushingParams, rng: np.random.Generator) -> BoxPushingMemory:
        return BoxPushingMemory(
            subtask=np.full(n, FIND_BOX, dtype=np.int8), turn_left=np.zeros(n, dtype=np.int64),
            turn_dir=np.ones(n), push_speed=np.full(n, params.push_speed_start), stalled=np.zeros(n, dtype=np.int64),
            release=np.zeros(n, dtype=np.int64), release_turn=np.zeros(n, dtype=np.int64),
            found=np.zeros(n, dtype=bool), contact=np.zeros(n, dtype=bool), contact_dir=np.zeros(n, dtype=np.int8))

    def step(self, obs: Observation, mem: BoxPushingMemory, p: BoxPushingParams,
             rng: np.random.Generator) -> Command:
        n, m = obs.n, obs.model
        c = cues(obs, p)
        mem.contact = c["contact"] & obs.alive
        mem.found |= c["box"] & obs.alive
        if mem.first_found_s < 0 and mem.found.any():
            mem.first_found_s = obs.time
        if mem.all_found_s < 0 and n and mem.found[obs.alive].all():
            mem.all_found_s = obs.time

        # Transition cues pick the subtask controller (robots releasing a box are ballistic).
        releasing = (mem.release > 0) | (mem.release_turn > 0)
        sc = np.stack([c["box"], c["contact"], c["motion"], c["goal"]], axis=1)
        before = mem.subtask.copy()
        mem.subtask = np.where(releasing, FIND_BOX, transitions(mem.subtask, sc, p.last_subtask)).astype(np.int8)
        entered_push = (mem.subtask == PUSH) & (before != PUSH)
        mem.push_speed[entered_push] = p.push_speed_start
        mem.stalled[mem.subtask != PUSH] = 0
        st = mem.subtask

        cmd = np.full(n, FORWARD, dtype=np.int8)
        v = np.full(n, p.speed * m.max_speed)

        # FIND-BOX: RANDOM-WALK (straight runs, random rotations)
        turning = random_turns(mem.turn_left, mem.turn_dir, p.p_turn, p.max_turn_steps, rng)
        find = st == FIND_BOX
        cmd[find & turning] = np.where(mem.turn_dir[find & turning] > 0, LEFT_ROTATE, RIGHT_ROTATE)
        # MOVE-TO-BOX: SEEK-BOX
        _write(cmd, _table(c["l_box"], c["r_box"], "seek"), st == MOVE_TO_BOX)
        # AVOID, then CONTACT, in the two searching subtasks
        searching = (st == FIND_BOX) | (st == MOVE_TO_BOX)
        _write(cmd, _table(c["l_avoid"], c["r_avoid"], "avoid"), searching)
        near = _table(c["l_contact"], c["r_contact"], "contact")
        fresh = (near != IDLE) & (mem.contact_dir == 0)
        mem.contact_dir[fresh] = np.where(near[fresh] == LEFT_ROTATE, 1, -1)
        mem.contact_dir[near == IDLE] = 0
        near[near != IDLE] = np.where(mem.contact_dir[near != IDLE] > 0, LEFT_ROTATE, RIGHT_ROTATE)
        _write(cmd, near, searching)

        # PUSH: forward, raising the speed until motion is sensed (obstacle sensors ignored)
        push = st == PUSH
        still = push & ~c["motion"] & ~entered_push
        mem.push_speed[still] = np.minimum(1.0, mem.push_speed[still] + p.push_speed_step)
        v[push] = mem.push_speed[push] * m.max_speed
        cmd[push] = FORWARD
        full = still & (mem.push_speed >= 1.0)
        mem.stalled[full] += 1
        mem.stalled[push & ~full] = 0
        # PUSH-TO-GOAL: push while the goal is ahead, SEEK-GOAL steers toward it
        ptg = st == PUSH_TO_GOAL
        v[ptg] = m.max_speed
        cmd[ptg] = FORWARD
        _write(cmd, _table(c["l_goal"], c["r_goal"], "seek"), ptg)
        cmd[st == STOP] = STOP_CMD

        # Release: the goal is not ahead, or a push stalled past the timeout.
        timeout = round(p.push_timeout / obs.dt) if p.push_timeout > 0 else 0
        let_go = (ptg & ~c["goal_ahead"]) | ((mem.stalled > timeout) if timeout else np.zeros(n, bool))
        let_go &= ~releasing & obs.alive
        if let_go.any():
            k = int(let_go.sum())
            mem.releases += k
            mem.release[let_go] = max(p.release_steps, 1)
            mem.release_turn[let_go] = rng.integers(1, p.max_turn_steps + 1, k) + p.max_turn_steps
            mem.turn_dir[let_go] = np.where(rng.random(k) < 0.5, -1.0, 1.0)
            mem.subtask[let_go] = FIND_BOX
            mem.stalled[let_go] = 0
            releasing = releasing | let_go
        backing = releasing & (mem.release > 0)
        spinning = releasing & ~backing & (mem.release_turn > 0)
        cmd[backing] = BACKWARD
        v[releasing] = m.max_speed
        cmd[spinning] = np.where(mem.turn_dir[spinning] > 0, LEFT_ROTATE, RIGHT_ROTATE)
        mem.release[backing] -= 1
        mem.release_turn[spinning] -= 1

        left, right = _wheels(cmd, v, p.turn_ratio)
        led = SUBTASK_LEDS[mem.subtask].copy()
        led[releasing] = MAGENTA
        return Command(left=left, right=right, led=led)

    def post_step(self, sim: Simulation, obs: Observation, mem: BoxPushingMemory, params: BoxPushingParams,
                  rng: np.random.Generator) -> None:
        if mem.at_goal_s < 0:
            box, goal = _box_and_goal(sim)
            if box is not None and goal is not None and math.dist(box, goal[0]) <= goal[1]:
                mem.at_goal_s = sim.time

    def metrics(self, sim: Simulation, mem: BoxPushingMemory, params: BoxPushingParams) -> dict[str, float]:
        alive = sim.swarm.alive
        st = mem.subtask[alive]
        releasing = ((mem.release > 0) | (mem.release_turn > 0))[alive]
        box, goal = _box_and_goal(sim)
        out = {
            "time_to_find_box_s": mem.first_found_s, "time_all_found_box_s": mem.all_found_s,
            "robots_in_contact": float(mem.contact[alive].sum()),
            "box_sides_occupied": 0.0, "box_displacement_to_goal_m": 0.0, "box_distance_to_goal_m": -1.0,
            "box_moved_m": 0.0, "time_to_goal_s": mem.at_goal_s,
            **{f"n_{name}": float((st == k).sum()) for k, name in enumerate(SUBTASKS)},
            "n_releasing": float(releasing.sum()), "releases": float(mem.releases),
        }
        if box is None:
            return out
        if mem.box_start is None:
            mem.box_start = box
        start = np.asarray(mem.box_start)
        moved = np.asarray(box) - start
        out["box_moved_m"] = float(np.hypot(*moved))
        out["box_sides_occupied"] = float(len(sides_in_contact(sim, mem.contact)))
        if goal is not None:
            to_goal = np.asarray(goal[0]) - start
            dist0 = float(np.hypot(*to_goal))
            if dist0 > 0:
                out["box_displacement_to_goal_m"] = float(moved @ to_goal / dist0)
            out["box_distance_to_goal_m"] = math.dist(box, goal[0])
        return out


def _box_and_goal(sim: Simulation) -> tuple[tuple[float, float] | None, tuple[tuple[float, float], float] | None]:
    """The first lit box's centre, and the first goal light's centre and radius."""
    rows = [k for k, o in enumerate(sim.world.objects) if o.kind == "box"]
    box = None
    if rows:
        x, y = sim.physics.object_state()[0][rows[0]]
        box = (float(x), float(y))
    lights = [z for z in sim.world.zones if z.kind == "light"]
    goal = None
    if lights:
        z = lights[0]
        radius = z.radius if z.radius is not None else min(z.size or (0.0, 0.0)) / 2
        goal = (z.center, float(radius))
    return box, goal


def sides_in_contact(sim: Simulation, contact: np.ndarray) -> set[int]:
    """Sides (0 +x, 1 +y, 2 -x, 3 -y, box frame) of the first lit box with a robot in contact."""
    rows = [k for k, o in enumerate(sim.world.objects) if o.kind == "box"]
    if not rows or not contact.any():
        return set()
    pos, ang = sim.physics.object_state()
    rel = sim.swarm.pos[contact] - pos[rows[0]]
    a = np.arctan2(rel[:, 1], rel[:, 0]) - ang[rows[0]]
    return set(np.round(((a + math.pi / 4) % (2 * math.pi)) // (math.pi / 2)).astype(int).tolist())


register(BoxPushing)
