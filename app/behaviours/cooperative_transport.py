"""Cooperative transport with LED recruitment (001 Sec. 12.3.2, after Gross
et al. 2006, s-bots of the swarm-bot project).

"s-bots are attracted to the (large) object to be collected by its ring of
red LEDs. The s-bot's LEDs are blue, but when an s-bot finds and grabs the
attractor object it switches its LEDs to red. This increases the red light
intensity to attract further s-bots which may grab either the object, or
arbitrarily a robot already holding the object. The s-bots are then able to
align and collectively move the object."

FSM (integer states, LEDs in brackets):

    SEARCH   [blue]  random walk with IR avoidance; red seen -> APPROACH
    APPROACH [blue]  steer to the nearest red light (the object's ring or a
                     red robot), avoiding obstacles until it is close;
                     touching it -> grip (world rule) -> ALIGN; red lost -> SEARCH
    ALIGN    [red]   gripping: turn the chassis (the s-bot's turret) toward
                     the nest while driving along its direction (v cos of
                     the bearing, backward when the nest is behind) -> PULL
                     within ``align_tolerance``
    PULL     [red]   gripping: drive toward the nest; misaligned -> ALIGN

Driving along the nest direction while aligning is ours: a gripper held at
zero speed brakes the group through its motor, and one pressed among others
cannot turn on the spot (contact friction), so grippers that only turned
first stalled transports in our first runs.

The grip is a pymunk joint pinning the robot's centre to the object or to
the robot it grips (``PhysicsWorld.attach``), made and released by the world
rule in ``post_step``. When the object's centre enters the nest it counts as
transported: every robot gripping it (directly or through a chain) lets go
and the object reappears where it started, for the next transport.

Readings (the chapter gives none): the nest is marked by a light overhead
(a "light" zone) that the four upward photocells of ``app/sim/light.py``
point to, the "goal direction known to all robots" of the digest; the object
is a round movable object (kind "puck"), weighed so that one robot cannot
move it (``robots_to_move`` drive forces of floor friction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import BLUE, RED, BaseBehaviour, BehaviourParams, random_turns, steer
from app.sim.geometry import zone_contains
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.light import GOAL_CELL_AZIMUTHS
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

SEARCH, APPROACH, ALIGN, PULL = 0, 1, 2, 3
STATES = ("search", "approach", "align", "pull")
STATE_LEDS = np.asarray((BLUE, BLUE, RED, RED), dtype=np.uint8)
_CELLS = np.stack([np.cos(GOAL_CELL_AZIMUTHS), np.sin(GOAL_CELL_AZIMUTHS)], axis=1)


class CooperativeTransportParams(BehaviourParams):
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed, fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "SEARCH: probability per step of starting a random rotation"))] = 0.02
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="SEARCH: longest random rotation (steps)")] = 15
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which the robot avoids (fraction of the IR range)"))] = 0.2
    close_range: Annotated[float, Field(ge=0, le=1, description=(
        "APPROACH: distance to the red light (m) within which obstacle avoidance is off, to reach and grip it"))] = 0.12
    grip_range: Annotated[float, Field(ge=0, le=0.1, description=(
        "Gap (m) between gripper and red body at which the gripper closes"))] = 0.01
    grip_angle: Annotated[float, Field(gt=0, le=math.pi, description=(
        "Largest bearing (rad) of the red body off the heading for a grip"))] = math.radians(35.0)
    align_tolerance: Annotated[float, Field(gt=0, le=math.pi, description=(
        "ALIGN -> PULL when the nest lies within this angle (rad) of the heading"))] = math.radians(20.0)
    realign: Annotated[float, Field(gt=0, le=math.pi, description=(
        "PULL -> ALIGN when the nest lies more than this angle (rad) off the heading"))] = math.radians(45.0)


@dataclass
class CooperativeTransportMemory(BehaviourMemory):
    state: np.ndarray  # int8
    turn_left: np.ndarray
    turn_dir: np.ndarray
    grip_object: np.ndarray  # object index reached through the grip (-1 none)
    joint: np.ndarray  # object array: the grip joint or None
    transported: int = 0
    first_delivery_s: float = -1.0
    grips: int = 0


def nest_bearing(goal_light: np.ndarray) -> np.ndarray:
    """Bearing (N,) of the overhead nest light in the robot frame, from the four upward cells."""
    v = (goal_light - 1.0) @ _CELLS
    return np.asarray(np.arctan2(v[:, 1], v[:, 0]))


class CooperativeTransport(BaseBehaviour):
    NAME = "cooperative_transport"
    Params = CooperativeTransportParams
    SENSORS = frozenset({"ir", "red_camera", "goal_light"})
    METRICS = ("objects_transported", "time_to_nest_s", "object_distance_to_nest_m", "object_moved_m",
               "n_gripping", "grips", *(f"n_{s}" for s in STATES))
    DESCRIPTION = "s-bots drawn to red, gripping turns their LEDs red, grippers align and pull to the nest (001)"

    def init(self, n: int, params: CooperativeTransportParams, rng: np.random.Generator) -> CooperativeTransportMemory:
        return CooperativeTransportMemory(
            state=np.full(n, SEARCH, dtype=np.int8), turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n),
            grip_object=np.full(n, -1, dtype=np.int64), joint=np.full(n, None, dtype=object))

    def step(self, obs: Observation, mem: CooperativeTransportMemory, p: CooperativeTransportParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.red_camera is not None and obs.goal_light is not None
        m = obs.model
        v = p.speed * m.max_speed
        st = mem.state
        gripping = (st == ALIGN) | (st == PULL)
        seen = np.isfinite(obs.red_camera[:, 1])
        st[~gripping & seen] = APPROACH
        st[~gripping & ~seen] = SEARCH
        nest = nest_bearing(obs.goal_light)
        st[(st == ALIGN) & (np.abs(nest) <= p.align_tolerance)] = PULL
        st[(st == PULL) & (np.abs(nest) > p.realign)] = ALIGN

        # SEARCH: straight runs and random rotations
        turning = random_turns(mem.turn_left, mem.turn_dir, p.p_turn, p.max_turn_steps, rng)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)
        # APPROACH: steer to the red light
        app = st == APPROACH
        if app.any():
            b = obs.red_camera[app, 0]
            left[app], right[app] = steer(np.stack([np.cos(b), np.sin(b)], axis=1), v)
        # obstacle avoidance, except close to the red light
        ir_vec = vector_sum(obs.ir, np.asarray(m.ir_angles))
        far = ~app | (obs.red_camera[:, 1] > p.close_range)
        avoid = ~gripping & far & (obs.ir.max(axis=1, initial=0.0) > p.avoid_threshold)
        if avoid.any():
            left[avoid], right[avoid] = steer(-ir_vec[avoid], v)
        # gripping: turn toward the nest while driving along its direction, then pull straight
        g = gripping_now = (st == ALIGN) | (st == PULL)
        if gripping_now.any():
            b = nest[g]
            turn = np.clip(b / (math.pi / 4), -1.0, 1.0) * v
            fwd = np.where(st[g] == PULL, v, v * np.cos(b))
            left[g], right[g] = np.clip(fwd - turn, -v, v), np.clip(fwd + turn, -v, v)
        return Command(left=left, right=right, led=STATE_LEDS[st].copy())

    def post_step(self, sim: Simulation, obs: Observation, mem: CooperativeTransportMemory,
                  params: CooperativeTransportParams, rng: np.random.Generator) -> None:
        self._grip(sim, mem, params)
        self._deliver(sim, mem)

    def _grip(self, sim: Simulation, mem: CooperativeTransportMemory, p: CooperativeTransportParams) -> None:
        sw, r = sim.swarm, sim.model.radius
        cand = np.flatnonzero(sw.alive & (mem.state == APPROACH))
        if len(cand) == 0:
            return
        objs = [k for k, o in enumerate(sim.world.objects) if o.kind == "puck"]
        opos = sim.physics.object_state()[0]
        grippers = np.flatnonzero(mem.grip_object >= 0)
        # every red body: objects (target -1 - k) and gripping robots (target row)
        bodies = np.vstack([opos[objs].reshape(-1, 2), sw.pos[grippers]])
        radii = np.concatenate([[sim.world.objects[k].puck_radius for k in objs], np.full(len(grippers), r)])
        target = np.concatenate([[-1 - k for k in objs], grippers]).astype(np.int64)
        if len(bodies) == 0:
            return
        delta = bodies[None, :, :] - sw.pos[cand, None, :]  # (C, B, 2)
        gap = np.sqrt((delta**2).sum(-1)) - radii[None, :] - r
        off = np.abs((np.arctan2(delta[..., 1], delta[..., 0]) - sw.heading[cand, None] + np.pi) % (2 * np.pi) - np.pi)
        ok = (gap <= p.grip_range) & (off <= p.grip_angle)
        gap = np.where(ok, gap, np.inf)
        best = gap.argmin(axis=1)
        for i, (c, b) in enumerate(zip(cand.tolist(), best.tolist(), strict=True)):
            if not np.isfinite(gap[i, b]):
                continue
            t = int(target[b])
            if t < 0:
                mem.joint[c] = sim.physics.attach(c, to_object=-1 - t)
                mem.grip_object[c] = -1 - t
            else:
                mem.joint[c] = sim.physics.attach(c, to_robot=t)
                mem.grip_object[c] = mem.grip_object[t]
            mem.state[c] = ALIGN
            mem.grips += 1

    def _deliver(self, sim: Simulation, mem: CooperativeTransportMemory) -> None:
        nests = [z for z in sim.world.zones if z.kind == "nest"]
        if not nests:
            return
        opos = sim.physics.object_state()[0]
        for k, obj in enumerate(sim.world.objects):
            if obj.kind != "puck" or not any(zone_contains(z, opos[k : k + 1])[0] for z in nests):
                continue
            mem.transported += 1
            if mem.first_delivery_s < 0:
                mem.first_delivery_s = sim.time
            for row in np.flatnonzero(mem.grip_object == k).tolist():
                sim.physics.detach(mem.joint[row])
                mem.joint[row] = None
                mem.grip_object[row] = -1
                mem.state[row] = SEARCH
            sim.physics.place_object(k, obj.center)

    def metrics(self, sim: Simulation, mem: CooperativeTransportMemory,
                params: CooperativeTransportParams) -> dict[str, float]:
        alive = sim.swarm.alive
        st = mem.state[alive]
        out = {"objects_transported": float(mem.transported), "time_to_nest_s": mem.first_delivery_s,
               "object_distance_to_nest_m": -1.0, "object_moved_m": 0.0,
               "n_gripping": float((mem.grip_object[alive] >= 0).sum()), "grips": float(mem.grips),
               **{f"n_{name}": float((st == k).sum()) for k, name in enumerate(STATES)}}
        objs = [k for k, o in enumerate(sim.world.objects) if o.kind == "puck"]
        nests = [z for z in sim.world.zones if z.kind == "nest"]
        if objs:
            p = sim.physics.object_state()[0][objs[0]]
            out["object_moved_m"] = math.dist(p, sim.world.objects[objs[0]].center)
            if nests:
                out["object_distance_to_nest_m"] = math.dist(p, nests[0].center)
        return out


register(CooperativeTransport)
