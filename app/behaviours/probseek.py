"""ProbSeek (Vardy, Vorobyev & Banzhaf 2014): sorting with a forward camera
and no long-term memory (000, "New Algorithm: ProbSeek"; digest A3).

Each robot clusters the pucks in its view into a local map (same-type
pucks closer than ``cluster_distance``, transitively). Carrying a puck, it
considers depositing at the largest cluster of that type in view; empty,
it considers picking from the smallest cluster in view. "Consider" is a
probabilistic rule on the cluster's size s [O: the authors' code, digest
A3]: accept a pick-up target with p_pick = (K1 / (K1 + s))^2, a deposit
target with p_dep = (s / (K2 + s))^2. How often is not given [R]: a
candidate is considered when it becomes the candidate, and again every
``reconsider_steps`` while it stays one (default: never, i.e. once per
sighting; a draw every step would accept even a lone puck within a few
seconds and void the rule). Measured over 3 seeds at 3000 steps,
reconsidering every 10 steps gave more deposits but lower completion
(1 type: 16.7% against 28.3%).

FSM (state names from the authors' simulator [O]; arcs from the notes):

    start -> PU_SCAN (wander)
    PU_SCAN   -> PU_TARGET  Target_acquired        -> DE_SCAN  Puck_carried_(unexpected)
    PU_TARGET -> DE_SCAN    Puck_carried           -> PU_SCAN  Lost_target | Timeout
    DE_SCAN   -> DE_TARGET  Target_acquired        -> PU_SCAN  Puck_lost_(unexpected)
    DE_TARGET -> DEPOSIT    Cluster_contacted      -> DE_SCAN  Lost_target | Timeout
                                                   -> PU_SCAN  Puck_lost_(unexpected)
    DEPOSIT (push in, drop, back up, random turn)  -> PU_SCAN  Timeout

"Unexpected" carrying: a puck that enters the gripper while scanning is
taken. A carried puck is never lost in this model (the gripper holds it),
so the Puck_lost arcs fire only if something else takes it.

Avoidance of walls and robots (IR) and of pucks not in the target cluster
(camera, closer than ``avoid_distance``): a vector-field-histogram style
avoider (VFH+ in the source) picks, among ``VFH_SECTORS`` headings, the
free one closest to the desired heading.

Timeouts and counts are in steps of ``dt``; the authors' values (pick-up
20, placement 40, push-in 1, backup 5 steps of their simulator) are scaled
here to 0.1 s steps and a 15 cm/s robot (their step length is not given).
"""

from __future__ import annotations

import math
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
    random_turns,
    steer,
)
from app.sim.camera import CameraView, LocalMap, local_map, pick_per_robot
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.models import RobotModel

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

PU_SCAN, PU_TARGET, DE_SCAN, DE_TARGET, DEPOSIT, HOMING, EXILE = 0, 1, 2, 3, 4, 5, 6
STATE_LEDS = (GREEN, YELLOW, BLUE, (0, 200, 255), RED, (255, 0, 255), (255, 255, 255))
VFH_SECTORS = 24
AVOID_PUCK_RADIUS = 0.02  # puck size the avoider assumes (the spec default; the camera reports no sizes)
_CAND = -math.pi + 2 * math.pi * (np.arange(VFH_SECTORS) + 0.5) / VFH_SECTORS


class ProbSeekParams(PuckMetricParams):
    K1: Annotated[float, Field(gt=0, le=100, description="Pick-up constant of p_pick = (K1 / (K1 + s))^2")] = 1.0
    K2: Annotated[float, Field(gt=0, le=100, description="Deposit constant of p_dep = (s / (K2 + s))^2")] = 8.0
    pickup_timeout: Annotated[int, Field(ge=1, le=100000, description=(
        "Steps in PU_TARGET before giving up the target (Timeout)"))] = 60
    placement_timeout: Annotated[int, Field(ge=1, le=100000, description=(
        "Steps in DE_TARGET before giving up the target (Timeout)"))] = 80
    push_in_steps: Annotated[int, Field(ge=0, le=1000, description=(
        "Steps driving into the cluster before dropping (DEPOSIT)"))] = 3
    backup_steps: Annotated[int, Field(ge=0, le=1000, description="Steps reversing after the drop (DEPOSIT)")] = 8
    max_turn: Annotated[float, Field(ge=0, le=6.3, description="Largest random turn after a deposit (rad)")] = 3.14
    reconsider_steps: Annotated[int, Field(ge=1, le=100000, description=(
        "A rejected candidate cluster is considered again after this many steps while it stays the candidate "
        "(the default: once per sighting)"))] = 100000
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed as a fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "Probability per step of a random turn while scanning"))] = 0.03
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="Longest random turn while scanning (steps)")] = 10
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which a sector is blocked by a wall or robot (fraction of the IR range)"))] = 0.2
    avoid_distance: Annotated[float, Field(ge=0, le=2, description=(
        "Pucks not in the target cluster closer than this (m, centre to centre) block headings"))] = 0.15


@dataclass
class ProbSeekMemory(BehaviourMemory):
    state: np.ndarray
    target: np.ndarray  # puck index of the target (nearest member of the target cluster), -1 none
    timer: np.ndarray  # steps in the current state
    considered: np.ndarray  # puck index of the last candidate considered, -1 none
    since: np.ndarray  # steps since that candidate was considered
    turn_left: np.ndarray
    turn_dir: np.ndarray
    deposits: int = 0
    pickups: int = 0
    reached_at: float = -1.0


def init_memory(cls: type[ProbSeekMemory], n: int) -> ProbSeekMemory:
    return cls(state=np.full(n, PU_SCAN, dtype=np.int8), target=np.full(n, -1, dtype=np.int64),
               timer=np.zeros(n, dtype=np.int64), considered=np.full(n, -1, dtype=np.int64),
               since=np.zeros(n, dtype=np.int64),
               turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n))


def entry_of(view: CameraView, n: int, n_pucks: int, puck: np.ndarray) -> np.ndarray:
    """(N,) the view entry in which robot i sees puck ``puck[i]``, -1 if not seen (or puck -1)."""
    ent = np.full((n, n_pucks + 1), -1, dtype=np.int64)  # column n_pucks: "no puck"
    ent[view.i, view.j] = np.arange(view.count)
    return ent[np.arange(n), np.where(puck >= 0, puck, n_pucks)]


def vfh(desired: np.ndarray, obs: Observation, view: CameraView, lm: LocalMap, free_label: np.ndarray,
        puck_radius: float, params: ProbSeekParams) -> np.ndarray:
    """Heading (N,) in the robot frame: among VFH_SECTORS candidates (and
    ``desired`` itself), the free one closest to ``desired``. A candidate is
    blocked by an IR sector reading above ``avoid_threshold`` (within the
    sector's half-aperture plus half a candidate sector), or by a seen puck
    closer than ``avoid_distance`` that is not in cluster ``free_label``
    (within its angular radius grown by the robot's). All blocked: turn round."""
    assert obs.ir is not None
    m: RobotModel = obs.model
    n = obs.n
    ir_ang = np.asarray(m.ir_angles)
    reach = m.ir_aperture / 2 + math.pi / VFH_SECTORS

    ir = obs.ir

    def blocked(angles: np.ndarray) -> np.ndarray:  # angles (N, K) -> (N, K) bool
        hit = ir > params.avoid_threshold  # (N, S)
        off = np.abs((angles[:, :, None] - ir_ang[None, None, :] + np.pi) % (2 * np.pi) - np.pi)
        out = ((off <= reach) & hit[:, None, :]).any(axis=2)
        close = (view.d < params.avoid_distance) & (lm.label != free_label[view.i])
        if close.any():
            e = np.flatnonzero(close)
            half = np.arcsin(np.minimum(1.0, (puck_radius + m.radius + 0.01) / np.maximum(view.d[e], 1e-6)))
            off_c = np.abs((angles[view.i[e]] - view.bearing[e][:, None] + np.pi) % (2 * np.pi) - np.pi)
            hits = off_c <= half[:, None]  # (Ec, K)
            flat = (view.i[e][:, None] * angles.shape[1] + np.arange(angles.shape[1])[None, :])[hits]
            out.reshape(-1)[flat] = True
        return out

    cand = np.broadcast_to(_CAND, (n, VFH_SECTORS))
    b = blocked(np.concatenate([desired[:, None], cand], axis=1))
    cost = np.abs((cand - desired[:, None] + np.pi) % (2 * np.pi) - np.pi)
    cost[b[:, 1:]] = np.inf
    best = np.argmin(cost, axis=1)
    out = np.where(b[:, 0], _CAND[best], desired)
    out[np.isinf(cost[np.arange(n), best]) & b[:, 0]] = math.pi
    return out


def wander(mem: ProbSeekMemory, mask: np.ndarray, params: ProbSeekParams, rng: np.random.Generator) -> np.ndarray:
    """Desired heading (N,) of scanning robots: straight on, with random turns."""
    turning = random_turns(mem.turn_left, mem.turn_dir, params.p_turn, params.max_turn_steps, rng, mask=mask)
    return np.where(turning, mem.turn_dir * math.pi / 2, 0.0)


def consider(cand: np.ndarray, lm: LocalMap, mem: ProbSeekMemory, p: np.ndarray, mask: np.ndarray,
             rng: np.random.Generator, reconsider: int) -> np.ndarray:
    """Robots (mask) with a candidate cluster ``cand`` (N,) (label, -1 none)
    accept it with probability ``p`` (N,): when it becomes the candidate,
    and again every ``reconsider`` steps while it stays the candidate;
    returns the accepted mask and sets ``mem.target`` to its nearest member."""
    has = mask & (cand >= 0)
    nearest = np.where(has, lm.nearest[np.maximum(cand, 0)] if lm.count else -1, -1)
    fresh = has & ((nearest != mem.considered) | (mem.since >= reconsider))
    mem.considered[mask] = np.where(has[mask], nearest[mask], -1)
    mem.since[fresh] = 0
    mem.since[mask & ~fresh] += 1
    accept = fresh & (rng.random(len(mask)) < p)
    mem.target[accept] = nearest[accept]
    return accept


def deposit_phase(mem: ProbSeekMemory, dep: np.ndarray, params: ProbSeekParams, v: float,
                  left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DEPOSIT: push in, drop, back up, then the random turn in ``turn_left``.
    Writes the wheels of depositing robots; returns (drop now, finished)."""
    t = mem.timer
    push = dep & (t < params.push_in_steps)
    drop = dep & (t == params.push_in_steps)
    back = dep & (t > params.push_in_steps) & (t <= params.push_in_steps + params.backup_steps)
    turn = dep & (t > params.push_in_steps + params.backup_steps)
    left[push], right[push] = v, v
    left[drop], right[drop] = 0.0, 0.0
    left[back], right[back] = -v, -v
    left[turn] = -v * mem.turn_dir[turn]
    right[turn] = v * mem.turn_dir[turn]
    finished = turn & (mem.turn_left <= 0)
    mem.turn_left[turn] -= 1
    return drop, finished


def start_deposit(mem: ProbSeekMemory, mask: np.ndarray, params: ProbSeekParams, model: RobotModel, v: float,
                  dt: float, rng: np.random.Generator) -> None:
    k = int(mask.sum())
    rate = 2.0 * v / model.wheel_base
    mem.turn_left[mask] = np.round(rng.uniform(0, params.max_turn, k) / (rate * dt)).astype(np.int64)
    mem.turn_dir[mask] = np.where(rng.random(k) < 0.5, -1.0, 1.0)


class ProbSeek(BaseBehaviour):
    NAME = "probseek"
    Params = ProbSeekParams
    SENSORS = frozenset({"ir", "camera", "puck_contact", "carrying"})
    METRICS = (*PUCK_METRICS, "pickups", "deposits", "n_pu_scan", "n_pu_target", "n_de_scan", "n_de_target",
               "n_deposit")
    DESCRIPTION = "ProbSeek (Vardy et al. 2014): camera local map, probabilistic pick-up and deposit targets (000)"

    def init(self, n: int, params: ProbSeekParams, rng: np.random.Generator) -> ProbSeekMemory:
        return init_memory(ProbSeekMemory, n)

    def step(self, obs: Observation, mem: ProbSeekMemory, params: ProbSeekParams,
             rng: np.random.Generator) -> Command:
        assert obs.camera is not None and obs.carrying is not None and obs.puck_contact is not None
        m = obs.model
        n = obs.n
        v = params.speed * m.max_speed
        view = obs.camera
        n_pucks = int(max(view.j.max(initial=-1), obs.puck_contact.max(initial=-1), mem.target.max(initial=-1))) + 1
        lm = local_map(view, n, n_pucks, params.cluster_distance)
        st = mem.state
        carrying = obs.carrying >= 0
        prev = st.copy()

        # target tracking: retarget to the nearest member of the target's cluster, if still seen
        ent = entry_of(view, n, n_pucks, mem.target)
        seen = ent >= 0
        tlabel = np.where(seen, lm.label[np.maximum(ent, 0)] if view.count else -1, -1)
        mem.target[seen] = lm.nearest[tlabel[seen]]

        # transitions (each robot takes at most one per step, in this order)
        lost_puck = ((st == DE_SCAN) | (st == DE_TARGET)) & ~carrying
        st[lost_puck] = PU_SCAN
        got = ((st == PU_SCAN) | (st == PU_TARGET)) & carrying & (st == prev)
        st[got] = DE_SCAN
        mem.pickups += int(got.sum())
        pu_t = (st == PU_TARGET) & (st == prev)
        st[pu_t & (~seen | (mem.timer >= params.pickup_timeout))] = PU_SCAN
        de_t = (st == DE_TARGET) & (st == prev)
        contact_type = np.where(obs.puck_contact >= 0, obs.puck_contact_type if obs.puck_contact_type is not None
                                else -1, -1)
        contacted = de_t & seen & (contact_type == obs.carrying)
        st[contacted] = DEPOSIT
        start_deposit(mem, contacted, params, m, v, obs.dt, rng)
        st[de_t & ~contacted & (~seen | (mem.timer >= params.placement_timeout))] = DE_SCAN

        # scanning: consider the smallest cluster in view (empty) or the largest matching one (carrying)
        pu_s = (st == PU_SCAN) & (st == prev)
        small = pick_per_robot(n, lm.robot, np.ones(lm.count, bool), lm.size, lm.nearest_d)
        p_pick = np.where(small >= 0, (params.K1 / (params.K1 + lm.size[np.maximum(small, 0)])) ** 2
                          if lm.count else 0.0, 0.0)
        st[consider(small, lm, mem, p_pick, pu_s, rng, params.reconsider_steps)] = PU_TARGET
        de_s = (st == DE_SCAN) & (st == prev)
        match = lm.type == obs.carrying[lm.robot] if lm.count else np.zeros(0, bool)
        large = pick_per_robot(n, lm.robot, match, -lm.size, lm.nearest_d)
        p_dep = np.where(large >= 0, (lm.size[np.maximum(large, 0)] / (params.K2 + lm.size[np.maximum(large, 0)])) ** 2
                         if lm.count else 0.0, 0.0)
        st[consider(large, lm, mem, p_dep, de_s, rng, params.reconsider_steps)] = DE_TARGET

        changed = st != prev
        mem.timer[changed] = 0
        mem.considered[changed & ~np.isin(st, (PU_TARGET, DE_TARGET))] = -1
        mem.timer += 1
        return self._drive(obs, mem, params, view, lm, rng, v, n_pucks)

    def _drive(self, obs: Observation, mem: ProbSeekMemory, params: ProbSeekParams, view: CameraView,
               lm: LocalMap, rng: np.random.Generator, v: float, n_pucks: int) -> Command:
        assert obs.puck_contact is not None
        n = obs.n
        st = mem.state
        ent = entry_of(view, n, n_pucks, mem.target)
        targeting = ((st == PU_TARGET) | (st == DE_TARGET)) & (ent >= 0)
        desired = wander(mem, (st == PU_SCAN) | (st == DE_SCAN), params, rng)
        desired[targeting] = view.bearing[ent[targeting]]
        free = np.where(targeting, lm.label[np.maximum(ent, 0)] if view.count else -1, -1)
        heading = vfh(desired, obs, view, lm, free, AVOID_PUCK_RADIUS, params)
        left, right = steer(np.stack([np.cos(heading), np.sin(heading)], axis=1), v)
        dep = st == DEPOSIT
        drop, finished = deposit_phase(mem, dep, params, v, left, right)
        mem.deposits += int(drop.sum())
        st[finished] = PU_SCAN
        mem.timer[finished] = 0
        # pick: the target's cluster is in the gripper (PU_TARGET), or any puck enters it while scanning
        c_ent = entry_of(view, n, n_pucks, obs.puck_contact)
        in_target = (c_ent >= 0) & (free >= 0) & (np.where(c_ent >= 0, lm.label[np.maximum(c_ent, 0)]
                                                           if view.count else -1, -1) == free)
        pick = (((st == PU_TARGET) & in_target) | (st == PU_SCAN)) & (obs.puck_contact >= 0) & obs.alive
        return Command(left=left, right=right, led=led_by_state(st, STATE_LEDS), pick=pick, drop=drop)

    def metrics(self, sim: Simulation, mem: ProbSeekMemory, params: ProbSeekParams) -> dict[str, float]:
        st = mem.state[sim.swarm.alive]
        return {**puck_metrics(sim, mem, params), "pickups": float(mem.pickups), "deposits": float(mem.deposits),
                **{f"n_{name}": float((st == k).sum()) for k, name in
                   ((PU_SCAN, "pu_scan"), (PU_TARGET, "pu_target"), (DE_SCAN, "de_scan"),
                    (DE_TARGET, "de_target"), (DEPOSIT, "deposit"))}}


register(ProbSeek)
