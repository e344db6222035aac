"""Flocking on e-pucks (003: "Biologically Inspired Flocking Behaviour in
Swarm Robotics", Ch. 4, Listings 4.1-4.10), and Reynolds' three rules beside it.

Sensing (both modes): every robot broadcasts its compass heading on one
360-degree emitter on top of its centre (Listing 4.10); a receiver gets each
message's signal strength 1/r^2 and emitter direction, and counts the robots
it hears (``app.sim.range_bearing``). Messages are infra-red, blocked by
walls, obstacles and barriers; ``radio`` lets them pass (future work, item 4).
The emitter range grows linearly with the robots heard plus one, the
"gravity" of a group (Listing 4.9): range = emitter_range * (heard + 1),
set only when at least one robot is heard (otherwise the last range stays),
capped at ``max_range`` (Webots' Emitter.maxRange).

``thesis`` mode, every 32 ms step:

    heard   <- robots heard; nearest <- strongest signal, second <- next strongest
    target  <- second  if heard > align_threshold          (Listing 4.5)
               nearest if heard == 1
               none (straight on) otherwise
    right   <- ps0 | ps1 | ps2 > ps_threshold ; left <- ps5 | ps6 | ps7 > ps_threshold  (4.4)
    if heard >= align_threshold and not left and not right
       and strength(nearest) < far_strength:                (4.6: the nearest is far)
         LEDs off; adjust(angle of target)                  (4.7, sector law)
    else LEDs on;  objectDetection(1.0)                     (4.8)
    if heard >= 1: range <- emitter_range * (heard + 1)     (4.9)

adjust(theta), theta in degrees, 0 ahead, clockwise (Listing 4.7), WS the
wheel speed and AE ``align_error``:

    (360-AE, 360) u (0, AE)  left WS                         right WS
    (270, 360-AE)            left (1 + (AE+theta-360)/(90-AE)) WS   right WS
    [180, 270)               left ((theta-270)/90) WS        right WS
    [90, 180)                left WS                         right ((90-theta)/90) WS
    [AE, 90)                 left WS                         right (1 - (theta-AE)/(90-AE)) WS

(the code's form of sectors 2 and 5; the printed formulas misplace "1 +").
theta = 0, 270 and 360-AE exactly fall through to (WS, WS); speeds are
clipped above only, at the top speed (the thesis' 1000). objectDetection(s):
start from s WS on both wheels; an obstacle on the right only turns left on
the spot about the left wheel (0, 2 s WS), on the left only the mirror, on
both sides reverse (-s WS, -s WS), none: straight on.

Readings of this reconstruction (the thesis does not give them):
``align_threshold`` 1 (the only value at which Listings 4.5 and 4.6 agree
and the ``robots == 1`` branch can run), ``align_error`` 8 degrees (the 352
cut-off of Listing 4.2), WS 600 of 1000 (0.6 of top speed), RANGE 0.3 m
(close to the 0.316 m at which 1/r^2 = 10). The robots heard are distinct
senders (one message each per step; the thesis' (queue + 1) / 2 would
halve it, and its Exp. 4 count of 6 needs distinct senders). The "second
nearest" is the second-strongest sender (the thesis indexes the next packet
in the queue). ``ps_threshold`` is 0.06 of the IR range (5.3 cm from the
body): the thesis' PS_THRESHOLD is unknown, the Webots tutorial's 80 is
about 6.5 cm, and it must sit above the 5% IR noise.

``reynolds`` mode: over the robots heard, separation (away from those
closer than ``separation_distance``, weighted by closeness), alignment
(toward the mean of their broadcast headings) and cohesion (toward the
centroid of their positions, from direction and distance), summed with
their weights and steered with the same sector law; IR obstacle avoidance
(LEDs on) wins. This gives the flock the common heading the thesis names
as its main limitation (Sec. 6.2).

Goal (future work, item 2): with ``goal_enabled`` the robots also sense
the bearing of the point (``goal_x``, ``goal_y``), like a beacon, and add
``goal_weight`` times its unit vector to their target; a robot that would
drive straight on steers to it instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import RED, BaseBehaviour, BehaviourParams
from app.sim.cluster_metrics import graph_components, group_cohesion, polarisation
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.range_bearing import Emitters, Messages
from app.sim.sensors import norm

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

class FlockingParams(BehaviourParams):
    mode: Annotated[Literal["thesis", "reynolds"], Field(description=(
        "Controller: 'thesis' (003, Listings 4.1-4.10) or 'reynolds' (separation, alignment, cohesion)"))] = "thesis"
    wheel_speed: Annotated[float, Field(gt=0, le=1, description=(
        "WHEELSPEED, as a fraction of the model's top speed (0.6 = 600 of the e-puck's 1000 steps/s)"))] = 0.6
    align_threshold: Annotated[int, Field(ge=0, le=1000, description=(
        "ALIGN_THRESHOLD (robots): above it steer to the second nearest; at or above it the "
        "robot may steer at all"))] = 1
    align_error: Annotated[float, Field(ge=0, lt=90, description=(
        "ALIGN_ERROR (degrees): dead band around straight ahead of the sector law"))] = 8.0
    ps_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "PS_THRESHOLD: IR reading (fraction of the IR range) above which a side has an obstacle; "
        "0.06 is 5.3 cm from an e-puck's body"))] = 0.06
    far_strength: Annotated[float, Field(gt=0, le=1e6, description=(
        "Signal strength 1/r^2 (m^-2) below which the nearest neighbour is 'far' "
        "(10 m^-2 = 0.316 m)"))] = 10.0
    emitter_range: Annotated[float, Field(gt=0, le=1000, description=(
        "RANGE (m): the emitter range is RANGE * (robots heard + 1)"))] = 0.3
    max_range: Annotated[float, Field(gt=0, le=1000, description=(
        "Largest emitter range (m), Webots' maxRange; 5 m never binds in the 3 x 3 m arena"))] = 5.0
    radio: Annotated[bool, Field(description=(
        "Messages by radio, passing through walls and obstacles (future work, item 4); "
        "off: infra-red, blocked by them"))] = False
    separation_weight: Annotated[float, Field(ge=0, le=100, description=(
        "reynolds: weight of separation (away from robots closer than separation_distance)"))] = 2.0
    alignment_weight: Annotated[float, Field(ge=0, le=100, description=(
        "reynolds: weight of alignment (toward the mean broadcast heading)"))] = 1.0
    cohesion_weight: Annotated[float, Field(ge=0, le=100, description=(
        "reynolds: weight of cohesion (toward the centroid of the robots heard)"))] = 0.5
    separation_distance: Annotated[float, Field(gt=0, le=10, description=(
        "reynolds: centre distance (m) under which a neighbour repels"))] = 0.2
    goal_enabled: Annotated[bool, Field(description="Draw the flock to the goal point (goal_x, goal_y)")] = False
    goal_x: Annotated[float, Field(ge=-500, le=500, description="Goal point x (m, world frame)")] = 0.0
    goal_y: Annotated[float, Field(ge=-500, le=500, description="Goal point y (m, world frame)")] = 0.0
    goal_weight: Annotated[float, Field(ge=0, le=100, description=(
        "Weight of the unit vector to the goal, added to the target"))] = 1.0


@dataclass
class FlockingMemory(BehaviourMemory):
    range: np.ndarray  # (N,) emitter range (m), before the max_range cap
    heard: np.ndarray  # (N,) robots heard this step
    steering: np.ndarray  # (N,) bool: steering toward the target (LEDs off)
    links: tuple[np.ndarray, ...] = ()  # (receiver, sender) rows of this step's messages, the ids of the rows
    flock_step: int = -1  # first step at which all alive robots formed one group, -1 before
    all_heard_step: int = -1  # first step at which every alive robot heard every other, -1 before


def sector_speeds(theta: np.ndarray, align_error: float, ws: float) -> tuple[np.ndarray, np.ndarray]:
    """Listing 4.7: wheel speeds (left, right) for target angles ``theta`` in
    degrees, clockwise from ahead, in [0, 360). Not clipped."""
    ae = align_error
    left = np.full(theta.shape, ws)
    right = np.full(theta.shape, ws)
    s2 = (theta > 270) & (theta < 360 - ae)
    s3 = (theta >= 180) & (theta < 270)
    s4 = (theta >= 90) & (theta < 180)
    s5 = (theta >= ae) & (theta < 90)
    s1 = ((theta > 360 - ae) & (theta < 360)) | ((theta > 0) & (theta < ae))
    s2 &= ~s1
    s3 &= ~s1 & ~s2
    s4 &= ~s1 & ~s2 & ~s3
    s5 &= ~s1 & ~s2 & ~s3 & ~s4
    left[s2] = (1 + (ae + theta[s2] - 360) / (90 - ae)) * ws
    left[s3] = ((theta[s3] - 270) / 90) * ws
    right[s4] = ((90 - theta[s4]) / 90) * ws
    right[s5] = (1 - (theta[s5] - ae) / (90 - ae)) * ws
    return left, right


def object_detection(left_obstacle: np.ndarray, right_obstacle: np.ndarray, ws: float,
                     speed_adjust: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Listing 4.8: wheel speeds (left, right), not clipped."""
    s = speed_adjust * ws
    left = np.full(left_obstacle.shape, s)
    right = np.full(left_obstacle.shape, s)
    only_right = right_obstacle & ~left_obstacle
    only_left = left_obstacle & ~right_obstacle
    both = left_obstacle & right_obstacle
    left[only_right] -= s
    right[only_right] += s
    left[only_left] += s
    right[only_left] -= s
    left[both] = -s
    right[both] = -s
    return left, right


def clockwise_degrees(vec: np.ndarray) -> np.ndarray:
    """Angle of robot-frame vectors (N, 2) in degrees, clockwise from ahead, in
    [0, 360) (computeVectorAngle); a zero vector gives 0."""
    return np.mod(-np.degrees(np.arctan2(vec[:, 1], vec[:, 0])), 360.0)


def side_sensors(model_angles: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the right (ps0-ps2) and left (ps5-ps7) IR groups: the
    sensors between ahead and abeam on each side."""
    a = np.asarray(model_angles)
    a = (a + np.pi) % (2 * np.pi) - np.pi
    eps = 1e-6
    right = np.flatnonzero((a < 0) & (a >= -np.pi / 2 - eps))
    left = np.flatnonzero((a > 0) & (a <= np.pi / 2 + eps))
    return right, left


def _unit(v: np.ndarray) -> np.ndarray:
    length = norm(v)
    out = np.zeros_like(v)
    ok = length > 1e-12
    out[ok] = v[ok] / length[ok, None]
    return out


def communication_groups(n: int, links: tuple[np.ndarray, ...], alive: np.ndarray) -> np.ndarray:
    """Group label (n,) of each alive robot, -1 for dead ones: connected
    components of the communication graph, whose edges are two-way links
    (each robot of the pair hears the other)."""
    if len(links) < 2 or len(links[0]) == 0:
        return graph_components(n, np.zeros(0, np.intp), np.zeros(0, np.intp), members=alive)
    i, j = links[0], links[1]
    mutual = np.isin(i * n + j, j * n + i)
    return graph_components(n, i[mutual], j[mutual], members=alive)


def current_links(links: tuple[np.ndarray, ...], ids: np.ndarray) -> tuple[np.ndarray, ...]:
    """The (receiver, sender) rows of ``links`` in today's rows: robots added
    or removed between steps (live changes) move rows, so links stamped with
    the ids of their rows are mapped by id, and links to removed robots dropped."""
    if len(links) < 3 or np.array_equal(links[2], ids):
        return links[:2]
    i_id, j_id = links[2][links[0]], links[2][links[1]]
    ri, rj = np.searchsorted(ids, i_id), np.searchsorted(ids, j_id)  # ids increase with rows
    ri, rj = np.minimum(ri, len(ids) - 1), np.minimum(rj, len(ids) - 1)
    ok = (ids[ri] == i_id) & (ids[rj] == j_id) if len(ids) else np.zeros(len(i_id), bool)
    return ri[ok], rj[ok]


def _per_robot_sum(msgs: Messages, n: int, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.stack([np.bincount(msgs.i, weights=x, minlength=n),
                     np.bincount(msgs.i, weights=y, minlength=n)], axis=1)


class Flocking(BaseBehaviour):
    NAME = "flocking"
    Params = FlockingParams
    SENSORS = frozenset({"ir", "messages"})
    METRICS = ("mean_robots_heard", "max_robots_heard", "hears_whole_group_fraction", "groups",
               "largest_group_fraction", "polarisation", "cohesion_m", "time_to_flock_s", "time_to_all_heard_s",
               "steering_fraction", "mean_emitter_range_m")
    DESCRIPTION = "Broadcast headings, steer to the second nearest, emitter range grows with the group (003)"

    def init(self, n: int, params: FlockingParams, rng: np.random.Generator) -> FlockingMemory:
        return FlockingMemory(range=np.full(n, params.emitter_range), heard=np.zeros(n, dtype=np.int64),
                              steering=np.zeros(n, dtype=bool))

    def emitters(self, mem: FlockingMemory, params: FlockingParams) -> Emitters:
        return Emitters(range=np.minimum(mem.range, params.max_range), through_walls=params.radio)

    def step(self, obs: Observation, mem: FlockingMemory, params: FlockingParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.messages is not None
        msgs, n, m = obs.messages, obs.n, obs.model
        ws = params.wheel_speed * m.max_speed
        heard = msgs.per_robot(n)
        nearest, second = msgs.ranked(n, 2)
        has_near = nearest >= 0
        strength = np.zeros(n)
        strength[has_near] = msgs.strength[nearest[has_near]]
        r_idx, l_idx = side_sensors(m.ir_angles)
        right_obs = obs.ir[:, r_idx].max(axis=1, initial=0.0) > params.ps_threshold
        left_obs = obs.ir[:, l_idx].max(axis=1, initial=0.0) > params.ps_threshold
        clear = ~left_obs & ~right_obs
        u = np.stack([np.cos(msgs.direction), np.sin(msgs.direction)], axis=1)  # per message, robot frame

        if params.mode == "thesis":
            sel = np.where(heard > params.align_threshold, second, np.where(heard == 1, nearest, -1))
            target = np.zeros((n, 2))
            ok = sel >= 0
            target[ok] = u[sel[ok]]
            steer = (heard >= params.align_threshold) & clear & (strength < params.far_strength)
        else:
            target = self._reynolds(msgs, n, u, obs.heading, heard, params)
            steer = clear & (heard > 0)
        if params.goal_enabled:
            g = np.array([params.goal_x, params.goal_y]) - obs.pos
            c, s = np.cos(obs.heading), np.sin(obs.heading)
            g_local = _unit(np.stack([g[:, 0] * c + g[:, 1] * s, g[:, 1] * c - g[:, 0] * s], axis=1))
            straight_on = ~steer & clear
            target[straight_on] = 0.0
            target = target + params.goal_weight * g_local
            steer = steer | straight_on

        left, right = object_detection(left_obs, right_obs, ws)
        sl, sr = sector_speeds(clockwise_degrees(target[steer]), params.align_error, ws)
        left[steer], right[steer] = sl, sr
        np.minimum(left, m.max_speed, out=left)
        np.minimum(right, m.max_speed, out=right)

        grow = heard >= 1
        mem.range[grow] = params.emitter_range * (heard[grow] + 1)
        mem.heard = heard
        mem.steering = steer
        mem.links = (msgs.i, msgs.j)
        led = np.where(steer[:, None], np.zeros(3, np.uint8), np.asarray(RED, np.uint8))
        return Command(left=left, right=right, led=led.astype(np.uint8))

    @staticmethod
    def _reynolds(msgs: Messages, n: int, u: np.ndarray, heading: np.ndarray, heard: np.ndarray,
                  params: FlockingParams) -> np.ndarray:
        """Target vector (N, 2), robot frame: separation + alignment + cohesion over the robots heard."""
        d = msgs.distance
        cohesion = _unit(_per_robot_sum(msgs, n, d * u[:, 0], d * u[:, 1]))
        rel = msgs.heading - heading[msgs.i]
        alignment = _unit(_per_robot_sum(msgs, n, np.cos(rel), np.sin(rel)))
        push = np.clip(1.0 - d / params.separation_distance, 0.0, None)
        separation = -_per_robot_sum(msgs, n, push * u[:, 0], push * u[:, 1])
        return (params.separation_weight * separation + params.alignment_weight * alignment
                + params.cohesion_weight * cohesion)

    # -- world bookkeeping and metrics ------------------------------------
    def post_step(self, sim: Simulation, obs: Observation, mem: FlockingMemory, params: FlockingParams,
                  rng: np.random.Generator) -> None:
        alive = obs.alive
        if mem.flock_step < 0 and alive.any() and communication_groups(obs.n, mem.links, alive).max() == 0:
            mem.flock_step = obs.step
        if mem.all_heard_step < 0 and alive.any() and np.all(mem.heard[alive] == alive.sum() - 1):
            mem.all_heard_step = obs.step
        mem.links = (*mem.links[:2], sim.swarm.ids.copy())

    def metrics(self, sim: Simulation, mem: FlockingMemory, params: FlockingParams) -> dict[str, float]:
        alive = sim.swarm.alive
        n_alive = int(alive.sum())
        if n_alive == 0:
            return {k: 0.0 for k in self.METRICS} | {"time_to_flock_s": -1.0, "time_to_all_heard_s": -1.0}
        labels = communication_groups(sim.swarm.n, current_links(mem.links, sim.swarm.ids), alive)
        sizes = np.bincount(labels[labels >= 0])
        whole = mem.heard[alive] == sizes[labels[alive]] - 1
        return {
            "mean_robots_heard": float(mem.heard[alive].mean()),
            "max_robots_heard": float(mem.heard[alive].max()),
            "hears_whole_group_fraction": float(whole.mean()),
            "groups": float(len(sizes)),
            "largest_group_fraction": float(sizes.max() / n_alive),
            "polarisation": polarisation(sim.swarm.heading[alive]),
            "cohesion_m": group_cohesion(sim.swarm.pos, labels),
            "time_to_flock_s": mem.flock_step * sim.dt if mem.flock_step >= 0 else -1.0,
            "time_to_all_heard_s": mem.all_heard_step * sim.dt if mem.all_heard_step >= 0 else -1.0,
            "steering_fraction": float(mem.steering[alive].mean()),
            "mean_emitter_range_m": float(np.minimum(mem.range, params.max_range)[alive].mean()),
        }


register(Flocking)
