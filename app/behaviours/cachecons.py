"""Cache Consensus (Vardy, Vorobyev & Banzhaf 2014): ProbSeek plus cache
points (000, "New Algorithm: CacheCons"; digest A4).

Each robot remembers one cache point per puck type j: where the largest
type-j cluster it has seen lies, and that cluster's size m_j. Whenever it
sees a type-j cluster c_j, m'_j = max(m_j, size(c_j)): a larger cluster
elsewhere moves the cache there; the cache's own cluster, seen again,
updates the point to its centroid. Caches of different types stay at least
``cache_separation`` (50 cm) apart: on a conflict the larger is kept.
There is no communication; consensus on the caches is emergent. Homing
uses the robot's global position and heading (the overhead camera of the
original experiments: ``obs.pos``, ``obs.heading``).

FSM (arcs from the notes; DE_PUSH -> DE_BACKUP -> EXILE from the authors'
code [O]):

    start -> PU_SCAN
    PU_SCAN   -> PU_TARGET Target_acquired    -> HOMING Puck_carried_(unexpected)
    PU_TARGET -> HOMING    Puck_carried       -> PU_SCAN Lost_target | Timeout
    HOMING    -> DEPOSIT   Home_cluster_contacted  -> PU_SCAN Puck_lost_(unexpected)
    DEPOSIT (push in, drop, back up: Timeout) -> EXILE (drive away from the cache: Timeout) -> PU_SCAN

HOMING with no cache for the type yet wanders until it sees a cluster of
that type (which then becomes the cache). Home_cluster_contacted: a puck
of the carried type within ``cache_radius`` of the cache point is in the
gripper, or the gripper reaches the cache point itself (an emptied cache).
Pucks of a robot's own cache clusters are never picked up [O].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field

from app.behaviours import register
from app.behaviours.base import PUCK_METRICS, BaseBehaviour, led_by_state, puck_metrics, steer
from app.behaviours.probseek import (
    AVOID_PUCK_RADIUS,
    DEPOSIT,
    EXILE,
    HOMING,
    PU_SCAN,
    PU_TARGET,
    STATE_LEDS,
    ProbSeekMemory,
    ProbSeekParams,
    consider,
    deposit_phase,
    entry_of,
    init_memory,
    start_deposit,
    vfh,
    wander,
)
from app.sim.camera import LocalMap, local_map, pick_per_robot
from app.sim.interface import Command, Observation

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

MAX_TYPES = 16  # puck colours 0-15


class CacheConsParams(ProbSeekParams):
    cache_separation: Annotated[float, Field(ge=0, le=10, description=(
        "Least distance (m) between caches of different types; on a conflict the larger is kept"))] = 0.5
    cache_radius: Annotated[float, Field(gt=0, le=2, description=(
        "A cluster whose centroid is within this distance (m) of a cache point is that cache's cluster"))] = 0.15
    arrive_distance: Annotated[float, Field(gt=0, le=1, description=(
        "Gripper this close (m) to the cache point counts as contacting the home cluster"))] = 0.05
    exile_steps: Annotated[int, Field(ge=0, le=10000, description=(
        "Steps driving away from the cache after a deposit (EXILE)"))] = 20


@dataclass
class CacheConsMemory(ProbSeekMemory):
    cache: np.ndarray | None = None  # (N, MAX_TYPES, 2) cache points (world frame)
    size: np.ndarray | None = None  # (N, MAX_TYPES) m_j, 0 = no cache


def _cache_cluster(lm: LocalMap, cache: np.ndarray, size: np.ndarray, radius: float) -> np.ndarray:
    """(L,) whether each seen cluster is its robot's cache cluster for its type."""
    if lm.count == 0:
        return np.zeros(0, dtype=bool)
    pt = cache[lm.robot, lm.type]
    d = np.sqrt(((lm.centroid - pt) ** 2).sum(axis=1))
    return (size[lm.robot, lm.type] > 0) & (d < radius)


def update_caches(lm: LocalMap, cache: np.ndarray, size: np.ndarray, params: CacheConsParams) -> None:
    """m'_j = max(m_j, size(c_j)) for the largest seen cluster c_j of each
    type; a new cache conflicting with another type's (closer than
    ``cache_separation``) replaces it only if larger. Vectorised over robots;
    the loop is over the types in view."""
    if lm.count == 0:
        return
    n = len(size)
    own = _cache_cluster(lm, cache, size, params.cache_radius)
    for t in np.unique(lm.type).tolist():
        # the cache cluster of type t, seen again: track it, keep the larger size
        sel = own & (lm.type == t)
        k = pick_per_robot(n, lm.robot, sel, -lm.size)
        r = np.flatnonzero(k >= 0)
        cache[r, t] = lm.centroid[k[r]]
        size[r, t] = np.maximum(size[r, t], lm.size[k[r]])
        # the largest type-t cluster in view, if larger than the cache
        k = pick_per_robot(n, lm.robot, lm.type == t, -lm.size)
        r = np.flatnonzero((k >= 0) & (np.where(k >= 0, lm.size[np.maximum(k, 0)], 0) > size[:, t]))
        r = r[~own[k[r]]]
        if len(r) == 0:
            continue
        c, s = lm.centroid[k[r]], lm.size[k[r]]
        d = np.sqrt(((cache[r] - c[:, None, :]) ** 2).sum(axis=2))  # (R, MAX_TYPES)
        conflict = (d < params.cache_separation) & (size[r] > 0)
        conflict[:, t] = False
        win = ~(conflict & (size[r] >= s[:, None])).any(axis=1)
        r, c, s, conflict = r[win], c[win], s[win], conflict[win]
        size[r] = np.where(conflict, 0, size[r])
        cache[r, t] = c
        size[r, t] = s


class CacheCons(BaseBehaviour):
    NAME = "cachecons"
    Params = CacheConsParams
    SENSORS = frozenset({"ir", "camera", "puck_contact", "carrying"})
    METRICS = (*PUCK_METRICS, "pickups", "deposits", "caches_per_robot", "n_pu_scan", "n_pu_target", "n_homing",
               "n_deposit", "n_exile")
    DESCRIPTION = "CacheCons (Vardy et al. 2014): ProbSeek plus remembered cache points per type, homing (000)"

    def init(self, n: int, params: CacheConsParams, rng: np.random.Generator) -> CacheConsMemory:
        mem = init_memory(CacheConsMemory, n)
        assert isinstance(mem, CacheConsMemory)
        mem.cache = np.zeros((n, MAX_TYPES, 2))
        mem.size = np.zeros((n, MAX_TYPES), dtype=np.int64)
        return mem

    def step(self, obs: Observation, mem: CacheConsMemory, params: CacheConsParams,
             rng: np.random.Generator) -> Command:
        assert obs.camera is not None and obs.carrying is not None and obs.puck_contact is not None
        assert mem.cache is not None and mem.size is not None
        m = obs.model
        n = obs.n
        v = params.speed * m.max_speed
        view = obs.camera
        n_pucks = int(max(view.j.max(initial=-1), obs.puck_contact.max(initial=-1), mem.target.max(initial=-1))) + 1
        lm = local_map(view, n, n_pucks, params.cluster_distance)
        update_caches(lm, mem.cache, mem.size, params)
        own = _cache_cluster(lm, mem.cache, mem.size, params.cache_radius)
        st = mem.state
        carrying = obs.carrying >= 0
        ctype = np.maximum(obs.carrying, 0)
        prev = st.copy()
        rows = np.arange(n)

        ent = entry_of(view, n, n_pucks, mem.target)
        seen = ent >= 0
        tlabel = np.where(seen, lm.label[np.maximum(ent, 0)] if view.count else -1, -1)
        mem.target[seen] = lm.nearest[tlabel[seen]]

        # home: the cache point of the carried type, and its cluster if seen
        home = mem.cache[rows, ctype]
        has_home = carrying & (mem.size[rows, ctype] > 0)
        home_lab = pick_per_robot(n, lm.robot, own & (lm.type == obs.carrying[lm.robot]) if lm.count
                                  else np.zeros(0, bool), lm.nearest_d)

        # transitions
        st[(st == HOMING) & ~carrying] = PU_SCAN  # Puck_lost_(unexpected)
        got = ((st == PU_SCAN) | (st == PU_TARGET)) & carrying & (st == prev)
        st[got] = HOMING
        mem.pickups += int(got.sum())
        pu_t = (st == PU_TARGET) & (st == prev)
        st[pu_t & (~seen | (mem.timer >= params.pickup_timeout))] = PU_SCAN
        homing = (st == HOMING) & (st == prev)
        c_ent = entry_of(view, n, n_pucks, obs.puck_contact)
        c_pos = view.pos[np.maximum(c_ent, 0)] if view.count else np.zeros((n, 2))
        c_home = (c_ent >= 0) & (obs.puck_contact_type == obs.carrying) & (
            np.sqrt(((c_pos - home) ** 2).sum(axis=1)) < params.cache_radius)
        front = obs.pos + (m.radius + AVOID_PUCK_RADIUS) * np.stack([np.cos(obs.heading), np.sin(obs.heading)], 1)
        at_point = np.sqrt(((front - home) ** 2).sum(axis=1)) < params.arrive_distance
        contacted = homing & has_home & (c_home | at_point)
        st[contacted] = DEPOSIT
        start_deposit(mem, contacted, params, m, v, obs.dt, rng)
        exiled = (st == EXILE) & (st == prev) & (mem.timer >= params.exile_steps)
        st[exiled] = PU_SCAN

        # scanning: the smallest cluster in view that is not one of the robot's caches
        pu_s = (st == PU_SCAN) & (st == prev)
        small = pick_per_robot(n, lm.robot, ~own, lm.size, lm.nearest_d)
        p_pick = np.where(small >= 0, (params.K1 / (params.K1 + lm.size[np.maximum(small, 0)])) ** 2
                          if lm.count else 0.0, 0.0)
        st[consider(small, lm, mem, p_pick, pu_s, rng, params.reconsider_steps)] = PU_TARGET
        changed = st != prev
        mem.timer[changed] = 0
        mem.considered[changed & (st != PU_TARGET)] = -1
        mem.timer += 1

        # driving
        ent = entry_of(view, n, n_pucks, mem.target)
        targeting = (st == PU_TARGET) & (ent >= 0)
        desired = wander(mem, (st == PU_SCAN) | ((st == HOMING) & ~has_home), params, rng)
        desired[targeting] = view.bearing[ent[targeting]]
        free = np.where(targeting, lm.label[np.maximum(ent, 0)] if view.count else -1, -1)
        to_home = (st == HOMING) & has_home
        rel = home - obs.pos
        bearing_home = (np.arctan2(rel[:, 1], rel[:, 0]) - obs.heading + math.pi) % (2 * math.pi) - math.pi
        desired[to_home] = bearing_home[to_home]
        seen_home = to_home & (home_lab >= 0)
        desired[seen_home] = lm.nearest_bearing[home_lab[seen_home]]
        free[seen_home] = home_lab[seen_home]
        ex = st == EXILE
        desired[ex] = (bearing_home[ex] + math.pi + math.pi) % (2 * math.pi) - math.pi
        heading = vfh(desired, obs, view, lm, free, AVOID_PUCK_RADIUS, params)
        left, right = steer(np.stack([np.cos(heading), np.sin(heading)], axis=1), v)
        drop, finished = deposit_phase(mem, st == DEPOSIT, params, v, left, right)
        mem.deposits += int(drop.sum())
        st[finished] = EXILE
        mem.timer[finished] = 0

        # pick: the target's cluster in the gripper (PU_TARGET), or any puck outside a cache (PU_SCAN)
        c_lab = np.where(c_ent >= 0, lm.label[np.maximum(c_ent, 0)] if view.count else -1, -1)
        in_target = (c_ent >= 0) & (free >= 0) & (c_lab == free)
        c_cache = (c_lab >= 0) & (own[np.maximum(c_lab, 0)] if lm.count else False)
        pick = (((st == PU_TARGET) & in_target) | ((st == PU_SCAN) & ~c_cache)) & (obs.puck_contact >= 0) & obs.alive
        return Command(left=left, right=right, led=led_by_state(st, STATE_LEDS), pick=pick, drop=drop)

    def metrics(self, sim: Simulation, mem: CacheConsMemory, params: CacheConsParams) -> dict[str, float]:
        alive = sim.swarm.alive
        st = mem.state[alive]
        caches = float((mem.size[alive] > 0).sum(axis=1).mean()) if mem.size is not None and alive.any() else 0.0
        return {**puck_metrics(sim, mem, params), "pickups": float(mem.pickups), "deposits": float(mem.deposits),
                "caches_per_robot": caches,
                **{f"n_{name}": float((st == k).sum()) for k, name in
                   ((PU_SCAN, "pu_scan"), (PU_TARGET, "pu_target"), (HOMING, "homing"), (DEPOSIT, "deposit"),
                    (EXILE, "exile"))}}


register(CacheCons)
