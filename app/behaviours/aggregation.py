"""Probabilistic aggregation (002: "A Systematic Study of Probabilistic
Aggregation Strategies in Swarm Robotic Systems", Ch. 4 and 5).

Subsumption: an approach / repel / wait FSM driven by the summed sound
vector sits above IR obstacle avoidance.

    APPROACH: avoid if |O| > avoid_threshold, else go up the sound gradient
              (if |S| > noise_threshold), else straight on.
              robot close -> WAIT
    REPEL:    avoid, else go down the sound gradient, else straight on.
              U(0,1) < p_return -> APPROACH
    WAIT:     motors stopped, no obstacle avoidance (so robots can wait
              close to each other).  U(0,1) < p_leave -> REPEL

S is the sum of the 4 microphones' direction vectors scaled by their
readings; O the same sum over the IR sensors (Algorithm 1 thresholds |O|;
the prose thresholds single readings). Summed over 15 sensors, the 5% white
noise alone takes |O| over 10% in about 6% of steps: robots jitter a little
in open floor, and strategy 4's moving clusters stay loose, as the thesis
describes them (Sec. 5.4: sparser than strategy 1's, caught at 13 cm).

Transitions drawn this step take effect on the next, and are taken in the
FSM's order within one step (APPROACH -> WAIT -> REPEL -> APPROACH), each
with its own draw. With p_leave = p_return = 1 a robot therefore "never
remains in states other than approach" and strategy 4 is "equivalent to a
fully reactive control with only approach and obstacle avoidance" (Sec.
5.3.4); taking one transition per step instead would make it stand still,
stepping through WAIT and REPEL in place, next to its neighbours.

"Robot close" comes from the robots-only IR channel (modulated IR): a
reading at or above that of a robot whose centre is ``robot_close_range``
away. Heading error >= pi/3: turn in place.

Strategies of Sec. 5: 1 (p_leave 1e-4, p_return 1e-3), 2 (p_leave 0,
frozen), 3 (p_return 0, segregation), 4 (both 1, drifting clusters).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, RED, BaseBehaviour, BehaviourParams, led_by_state, steer
from app.sim.cluster_metrics import expected_cluster_size, largest_cluster_fraction, total_pairwise_distance
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import norm, response, vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

APPROACH, REPEL, WAIT = 0, 1, 2
STATE_LEDS = (GREEN, RED, BLUE)


class AggregationParams(BehaviourParams):
    p_leave: Annotated[float, Field(ge=0, le=1, description="Probability per step of leaving WAIT for REPEL")] = 1e-4
    p_return: Annotated[float, Field(ge=0, le=1, description=(
        "Probability per step of leaving REPEL for APPROACH"))] = 1e-3
    noise_threshold: Annotated[float, Field(ge=0, le=20, description=(
        "Sound-vector magnitude below which sound is ignored (1 = a robot at distance 0; "
        "0.1 = one robot 90 cm away)"))] = 0.1
    avoid_threshold: Annotated[float, Field(ge=0, le=15, description=(
        "Obstacle-vector magnitude above which the robot avoids (fraction of the IR range)"))] = 0.1
    robot_close_range: Annotated[float, Field(gt=0, le=0.5, description=(
        "Centre distance (m) at which another robot counts as close (T_RobotClose)"))] = 0.10
    turn_in_place: Annotated[float, Field(gt=0, le=math.pi, description=(
        "Heading error (rad) at or above which the robot turns in place"))] = math.pi / 3
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed as a fraction of the model's top speed")] = 1.0


@dataclass
class AggregationMemory(BehaviourMemory):
    state: np.ndarray
    wait_exits: int = 0  # WAIT -> REPEL transitions so far


class Aggregation(BaseBehaviour):
    NAME = "aggregation"
    Params = AggregationParams
    SENSORS = frozenset({"ir", "ir_robot", "sound"})
    METRICS = ("ecs_10cm", "ecs_13cm", "td_m", "largest_cluster_fraction", "distance_travelled_m",
               "n_approach", "n_repel", "n_wait", "wait_exits")
    DESCRIPTION = "Approach / repel / wait on sound with p_leave and p_return (002)"

    def init(self, n: int, params: AggregationParams, rng: np.random.Generator) -> AggregationMemory:
        return AggregationMemory(state=np.full(n, APPROACH, dtype=np.int8))

    def step(self, obs: Observation, mem: AggregationMemory, params: AggregationParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.ir_robot is not None and obs.sound is not None
        m = obs.model
        state = mem.state
        s_vec = vector_sum(obs.sound, np.asarray(m.mic_angles))
        o_vec = vector_sum(obs.ir, np.asarray(m.ir_angles))
        avoid = norm(o_vec) > params.avoid_threshold
        heard = norm(s_vec) > params.noise_threshold

        target = np.tile([1.0, 0.0], (obs.n, 1))  # straight on
        up = heard & (state == APPROACH)
        down = heard & (state == REPEL)
        target[up] = s_vec[up]
        target[down] = -s_vec[down]
        target[avoid] = -o_vec[avoid]
        v = params.speed * m.max_speed
        left, right = steer(target, v, params.turn_in_place)
        waiting = state == WAIT
        left[waiting] = 0.0
        right[waiting] = 0.0

        # Transitions, effective next step, taken in the FSM's order so that
        # one step can chain them (APPROACH -> WAIT -> REPEL -> APPROACH).
        close_level = response(np.array(params.robot_close_range - 2 * m.radius), m)
        robot_close = obs.ir_robot.max(axis=1, initial=0.0) >= close_level
        u_leave, u_return = rng.random((2, obs.n))
        state[(state == APPROACH) & robot_close & obs.alive] = WAIT
        to_repel = (state == WAIT) & (u_leave < params.p_leave) & obs.alive
        state[to_repel] = REPEL
        state[(state == REPEL) & (u_return < params.p_return)] = APPROACH
        mem.wait_exits += int(to_repel.sum())
        return Command(left=left, right=right, led=led_by_state(state, STATE_LEDS))

    def metrics(self, sim: Simulation, mem: AggregationMemory, params: AggregationParams) -> dict[str, float]:
        pos = sim.swarm.pos[sim.swarm.alive]
        st = mem.state[sim.swarm.alive]
        return {
            "ecs_10cm": expected_cluster_size(pos, 0.10),
            "ecs_13cm": expected_cluster_size(pos, 0.13),
            "td_m": -total_pairwise_distance(pos),
            "largest_cluster_fraction": largest_cluster_fraction(pos, 0.10),
            "distance_travelled_m": float(sim.swarm.travelled.sum()),
            "n_approach": float((st == APPROACH).sum()),
            "n_repel": float((st == REPEL).sum()),
            "n_wait": float((st == WAIT).sum()),
            "wait_exits": float(mem.wait_exits),
        }


register(Aggregation)
