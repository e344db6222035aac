"""Energy homeostasis with docking stations: Kernbach's kinetic model of
energy foraging (001 Sec. 12.6; digest 001 Sec. 15).

Every robot has an energy E in the Jasmine robot's ADC units, from
``th_dead`` (120, dead) to ``th_recharged`` (181, full). It spends
``drain_rate`` per second working (R0) and searching for a dock (R1),
``wait_drain`` times that while waiting in the buffer (R2: it crawls; the m
of eq. 12.12, which the chapter sets to 0 or 1), and gains ``charge_rate``
per second docked (R3); for Jasmine charging and discharging take the same
time, so the two rates are equal by default. A robot at ``th_dead`` dies:
its LEDs go black and it stays where it is as an obstacle
(``Swarm.alive`` false, the loop stops its wheels, IR still sees it).

Roles (integer array), Fig. 12.29:

    R0 WORK (random walk in the work area, clear of the docks)
       E <= th_crit                                   -> R1 (critical: drop the task)
       E < th_hungry and prioSearchTask > prioWorkTask -> R1 (hungry)
    R1 SEARCH (navigate to a dock, or search at random)
       the dock's direct signal from a free slot      -> approach it, dock -> R3
       a charging robot's "station busy" signal        -> R2
    R2 WAIT (slow down, turn slightly: local search round the busy robots)
       a free slot's direct signal                     -> R1 approach -> R3
    R3 CHARGE  E >= th_recharged (th_satisfied with the collective instinct),
       then prioWorkTask (rising by ``inertness`` per s) > prioRechargeTask -> R0

Priorities: while working above th_hungry, prioWorkTask rises by
``prio_work_rate`` per second up to ``prio_work_max``; below th_hungry,
prioSearchTask rises by ``inertness`` per second from 0, and the robot goes
when it exceeds prioWorkTask (the chapter's example: task 60%, hunger 70%).

Two-line docking: a slot's direct signal reaches ``dock_signal_range``; a
charging robot broadcasts "station busy" over the larger ``busy_range``.
Signals are a vectorised distance check (radio through walls; the listeners
are the few robots looking for a dock), not ``range_bearing.Messages``.
A slot claimed by an approaching robot sends no direct signal; egoistic
robots that hear the same free slot compete for it (one of them at random
gets it, a critical one first). A slot with a dead robot on it or in front
of it is blocked; a robot that has not docked ``approach_timeout`` after
claiming a slot gives it up and waits again.

Knowledge strategies (the global information is reduced step by step):

* ``best``: exact dock positions and everyone's energy. A free slot is given
  to the hungriest robot that wants one (hungry and decided, or critical,
  or already waiting), and it drives straight there: the others keep working
  until critical ("social").
* ``average``: the same coordination, but each trip aims at the dock with a
  localisation error of std ``localisation_error``; past the estimate without
  the slot's direct signal, the robot searches at random.
* ``worst``: exact dock positions, no knowledge of the others' energy: a robot
  goes as soon as it is hungry and takes whatever slot it finds free
  ("egoistic").
* ``not_knowing``: egoistic, and no knowledge of where the docks are: random
  search until a signal is heard (or a landmark robot's beacon, which it follows).

Landmarks: the first ``landmarks`` robots of the run drive next to the
docks and stay there, broadcasting a beacon over ``landmark_range``; they
neither spend energy nor count in the metrics.

Metrics: per-robot efficiency Phi^j = t_R0 / (t_R0 + t_R1 + t_R2 + t_R3)
(eq. 12.7); swarm efficiency Phi^s, the mean over every robot that has run
(the dead ones with their times frozen, since eq. 12.8 divides by N), and
collective energy E^s (eq. 12.8) of the robots alive (``_all`` counts the
dead at th_dead); robots per role; deaths; coverage of the arena by the
sensing discs of radius ``sensing_radius`` (Sec. 12.6.2, compare eq. 12.17 in
``app.sim.coverage``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, YELLOW, BaseBehaviour, BehaviourParams, random_turns, steer
from app.sim.coverage import CoverageGrid
from app.sim.docks import Slots, dock_slots, nearest_on_segments, second_line
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

WORK, SEARCH, WAIT, CHARGE, LANDMARK = range(5)
ROLES = ("working", "searching", "waiting", "recharging")
ROLE_LEDS = np.asarray((GREEN, YELLOW, (255, 110, 0), BLUE, (255, 255, 255)), dtype=np.uint8)
SOCIAL = ("best", "average")
APPROACH_CORRIDOR = 0.015  # m: a robot this close to the line through its slot's front drives straight in
LINE2_EXTEND = 0.1  # m: the waiting line reaches this far past the dock's end slots


class EnergyHomeostasisParams(BehaviourParams):
    strategy: Annotated[Literal["best", "average", "worst", "not_knowing"], Field(description=(
        "Knowledge: best (dock positions and everyone's energy), average (the same with a localisation error), "
        "worst (dock positions only: egoistic), not_knowing (random search for a dock)"))] = "best"
    # thresholds (ADC units of the Jasmine's Li-Po voltage)
    th_dead: Annotated[float, Field(ge=0, le=1000, description="Energy at which a robot dies (units)")] = 120.0
    th_crit: Annotated[float, Field(ge=0, le=1000, description=(
        "Critical energy: the robot drops its task and seeks a dock (units)"))] = 140.0
    th_hungry: Annotated[float, Field(ge=0, le=1000, description=(
        "Hungry threshold: below it the hunger priority rises (units)"))] = 171.0
    th_satisfied: Annotated[float, Field(ge=0, le=1000, description=(
        "Satisfied level S_s: with the collective instinct a robot leaves the slot here (units)"))] = 176.0
    th_recharged: Annotated[float, Field(ge=0, le=1000, description="Full energy S_f (units)")] = 181.0
    collective_instinct: Annotated[bool, Field(description=(
        "Recharge only to th_satisfied, freeing the slot sooner (otherwise to th_recharged)"))] = False
    E_init_low: Annotated[float, Field(ge=0, le=1000, description=(
        "Initial energy, drawn uniformly from [E_init_low, E_init_high] (units; the chapter: above "
        "th_hungry)"))] = 172.0
    E_init_high: Annotated[float, Field(ge=0, le=1000, description="Initial energy, upper end (units)")] = 181.0
    # rates
    drain_rate: Annotated[float, Field(ge=0, le=100, description=(
        "Energy spent per second working or searching (units/s)"))] = 0.5
    wait_drain: Annotated[float, Field(ge=0, le=1, description=(
        "Energy spent waiting, as a fraction of drain_rate (the m of eq. 12.12: the waiting robots crawl)"))] = 0.2
    charge_rate: Annotated[float, Field(ge=0, le=100, description=(
        "Energy gained per second docked (units/s; Jasmine: equal to drain_rate)"))] = 0.5
    # priorities
    prio_work_rate: Annotated[float, Field(ge=0, le=100, description=(
        "prioWorkTask rise per second while working above th_hungry (1/s)"))] = 0.05
    prio_work_max: Annotated[float, Field(ge=0, le=1, description="Highest prioWorkTask (the task priority)")] = 0.6
    inertness: Annotated[float, Field(gt=0, le=100, description=(
        "Inertness coefficient: rise per second of prioSearchTask below th_hungry, and of prioWorkTask "
        "against prioRechargeTask once charged (1/s)"))] = 0.2
    prio_recharge: Annotated[float, Field(ge=0, le=1, description=(
        "prioRechargeTask: a charged robot leaves once prioWorkTask exceeds it"))] = 0.2
    # docking
    dock_signal_range: Annotated[float, Field(gt=0, le=10, description=(
        "Reach of a free slot's direct signal (m)"))] = 0.2
    busy_range: Annotated[float, Field(gt=0, le=10, description=(
        "Reach of a charging robot's 'station busy' broadcast (m, larger than the direct signal)"))] = 0.5
    approach_timeout: Annotated[float, Field(gt=0, le=1e5, description=(
        "A robot that has not docked this long after claiming a slot gives it up and waits (s)"))] = 30.0
    capture: Annotated[float, Field(gt=0, le=1, description=(
        "A robot this close to its slot's centre docks (m)"))] = 0.012
    work_clearance: Annotated[float, Field(ge=0, le=10, description=(
        "Working robots keep this far from every slot (m): the work area is the rest of the arena"))] = 0.25
    localisation_error: Annotated[float, Field(ge=0, le=10, description=(
        "average: std of the error of each trip's dock position estimate (m, per axis)"))] = 0.15
    landmarks: Annotated[int, Field(ge=0, le=100, description=(
        "Robots (the run's first) that mark the docks and broadcast a beacon instead of working"))] = 0
    landmark_range: Annotated[float, Field(gt=0, le=10, description=(
        "Reach of a landmark robot's beacon (m)"))] = 0.6
    # motion
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed, fraction of the model's top speed")] = 1.0
    wait_speed: Annotated[float, Field(gt=0, le=1, description=(
        "R2: speed while waiting, fraction of the model's top speed"))] = 0.3
    wait_offset: Annotated[float, Field(gt=0, le=10, description=(
        "R2: the waiting line runs this far from the slots, toward the arena centre (m); the robots on "
        "their way to a slot drive along the lane between it and the slots"))] = 0.15
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "Random walk: probability per step of starting a random turn"))] = 0.05
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="Random walk: longest random turn (steps)")] = 10
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which a moving robot avoids (fraction of the IR range)"))] = 0.1
    # measurement
    sensing_radius: Annotated[float, Field(gt=0, le=10, description=(
        "Coverage: sensing radius R_s of the disc each robot covers (m)"))] = 0.15
    coverage_cell: Annotated[float, Field(ge=0.002, le=1, description="Coverage: grid cell side (m)")] = 0.02

    @model_validator(mode="after")
    def _order(self) -> EnergyHomeostasisParams:
        for chain in (("th_dead", "th_crit", "th_hungry", "th_satisfied", "th_recharged"),
                      ("th_dead", "E_init_low", "E_init_high", "th_recharged")):
            for lo, hi in itertools.pairwise(chain):
                a, b = getattr(self, lo), getattr(self, hi)
                if a > b or (lo == "th_dead" and a == b):
                    rel = "above" if lo == "th_dead" else "at least"
                    raise ValueError(f"{hi} ({b}) must be {rel} {lo} ({a}): need {' <= '.join(chain)}")
        if self.busy_range <= self.dock_signal_range:
            raise ValueError("busy_range must exceed dock_signal_range (the two-line docking)")
        return self


@dataclass
class EnergyHomeostasisMemory(BehaviourMemory):
    role: np.ndarray  # (N,) WORK, SEARCH, WAIT, CHARGE, LANDMARK
    energy: np.ndarray  # (N,) units
    t_role: np.ndarray  # (N, 4) s spent in R0..R3 while alive
    prio_work: np.ndarray  # (N,) prioWorkTask
    prio_search: np.ndarray  # (N,) prioSearchTask
    slot: np.ndarray  # (N,) slot claimed (approaching or charging), -1 none
    claim_time: np.ndarray  # (N,) s since the slot was claimed, while approaching
    goal: np.ndarray  # (N, 2) where a searching robot drives (world frame)
    has_goal: np.ndarray  # (N,) bool: it knows where to drive
    dead: np.ndarray  # (N,) bool: died of exhaustion
    turn_left: np.ndarray  # (N,) steps of random turn still to do
    turn_dir: np.ndarray  # (N,) +1 left, -1 right
    avoiding: np.ndarray  # (N,) bool
    # not per-robot (see ARCHITECTURE): slots, landmark spots, the coverage grid
    world: dict[str, Any] = field(default_factory=dict)


def _bearing(obs: Observation, target: np.ndarray, rows: np.ndarray) -> np.ndarray:
    rel = target - obs.pos[rows]
    return (np.arctan2(rel[:, 1], rel[:, 0]) - obs.heading[rows] + math.pi) % (2 * math.pi) - math.pi


def _nearest(points: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of, and distance to, each point's nearest target (inf with no target)."""
    if len(targets) == 0 or len(points) == 0:
        return np.zeros(len(points), dtype=np.intp), np.full(len(points), np.inf)
    d = np.sqrt(((points[:, None, :] - targets[None, :, :]) ** 2).sum(axis=2))
    k = d.argmin(axis=1)
    return k, d[np.arange(len(points)), k]


class EnergyHomeostasis(BaseBehaviour):
    NAME = "energy_homeostasis"
    Params = EnergyHomeostasisParams
    SENSORS = frozenset({"ir"})
    METRICS = ("swarm_efficiency", "collective_energy", "collective_energy_all", *(f"n_{r}" for r in ROLES),
               "deaths", "working_fraction", "free_slots", "coverage")
    DESCRIPTION = ("Kernbach's kinetic model of energy foraging (001 Sec. 12.6): work, search, wait, recharge at "
                   "docking stations; best / average / worst / not-knowing strategies; efficiency and deaths")

    def init(self, n: int, params: EnergyHomeostasisParams, rng: np.random.Generator) -> EnergyHomeostasisMemory:
        return EnergyHomeostasisMemory(
            role=np.full(n, WORK, dtype=np.int64),
            energy=rng.uniform(params.E_init_low, params.E_init_high, n),
            t_role=np.zeros((n, 4)), prio_work=np.zeros(n), prio_search=np.zeros(n),
            slot=np.full(n, -1, dtype=np.int64), claim_time=np.zeros(n), goal=np.zeros((n, 2)),
            has_goal=np.zeros(n, dtype=bool),
            dead=np.zeros(n, dtype=bool), turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n),
            avoiding=np.zeros(n, dtype=bool))

    # -- the world: slots, landmarks, coverage (built once the sim is known) --
    def _world(self, sim: Simulation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams) -> dict[str, Any]:
        w = mem.world
        if "slots" not in w:
            slots = dock_slots(sim.world.zones)
            w["slots"] = slots
            w["landmark_spots"] = self._landmark_spots(slots, p.landmarks)
            w["line2"] = second_line(slots, p.wait_offset, LINE2_EXTEND)
            k = min(p.landmarks, sim.swarm.n, len(w["landmark_spots"]))
            mem.role[:k] = LANDMARK
        key = (p.sensing_radius, p.coverage_cell)
        if w.get("coverage_key") != key:  # changed live: coverage starts again
            w["coverage"] = CoverageGrid(sim.half_size, p.sensing_radius, p.coverage_cell)
            w["coverage_key"] = key
        return w

    @staticmethod
    def _landmark_spots(slots: Slots, k: int) -> np.ndarray:
        """Landmark places: beside the docks, on the side facing the arena centre, spread over the docks."""
        if k == 0 or slots.count == 0:
            return np.zeros((0, 2))
        spots = []
        for i in range(k):
            d = i % len(slots.centres)
            c = slots.centres[d]
            out = -c / (np.linalg.norm(c) or 1.0)
            spots.append(c + out * (0.08 + 0.05 * (i // len(slots.centres))))
        return np.asarray(spots)

    # -- one step -------------------------------------------------------------
    def step(self, obs: Observation, mem: EnergyHomeostasisMemory, params: EnergyHomeostasisParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None
        p, m, dt = params, obs.model, obs.dt
        w = mem.world
        slots: Slots | None = w.get("slots")
        role, e = mem.role, mem.energy
        live = obs.alive & ~mem.dead & (role != LANDMARK)
        if slots is not None:
            self._energy(mem, p, live, dt)
            live &= ~mem.dead
            self._decide(obs, mem, p, live, slots, rng)
        return self._drive(obs, mem, p, live, slots, rng, m.max_speed, e)

    @staticmethod
    def _energy(mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams, live: np.ndarray, dt: float) -> None:
        role, e = mem.role, mem.energy
        rows = np.flatnonzero(live)
        mem.t_role[rows, role[rows]] += dt
        rate = np.where(role == WAIT, -p.wait_drain * p.drain_rate, -p.drain_rate)
        rate[role == CHARGE] = p.charge_rate
        e[live] = np.minimum(e[live] + rate[live] * dt, p.th_recharged)
        died = live & (e <= p.th_dead)
        e[died] = p.th_dead
        mem.dead |= died
        mem.slot[died] = -1

    def _decide(self, obs: Observation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams,
                live: np.ndarray, slots: Slots, rng: np.random.Generator) -> None:
        role, e, dt = mem.role, mem.energy, obs.dt
        social = p.strategy in SOCIAL
        # R3: charged, then prioWorkTask competes with prioRechargeTask
        charging = live & (role == CHARGE)
        target = p.th_satisfied if p.collective_instinct else p.th_recharged
        full = charging & (e >= target - 1e-9)
        mem.prio_work[full] += p.inertness * dt
        leave = full & (mem.prio_work > p.prio_recharge)
        role[leave] = WORK
        mem.slot[leave] = -1
        mem.prio_search[leave] = 0.0
        # R0: priorities
        work = live & (role == WORK)
        hungry = work & (e < p.th_hungry)
        fed = work & ~hungry
        mem.prio_search[hungry] += p.inertness * dt
        mem.prio_search[fed] = 0.0
        mem.prio_work[fed] = np.minimum(p.prio_work_max, mem.prio_work[fed] + p.prio_work_rate * dt)
        wants = hungry & (mem.prio_search > mem.prio_work)
        critical = work & (e <= p.th_crit)
        # slots: charging or claimed by a robot on its way, or blocked by a dead robot in front
        blocked = self._blocked(obs, mem, p, slots)
        mem.claim_time[mem.slot < 0] = 0.0
        approaching = live & (role == SEARCH) & (mem.slot >= 0)
        mem.claim_time[approaching] += dt
        give_up = approaching & (mem.claim_time > p.approach_timeout)
        if slots.count:
            give_up |= approaching & blocked[np.maximum(mem.slot, 0)]
        role[give_up], mem.slot[give_up], mem.claim_time[give_up] = WAIT, -1, 0.0
        taken = blocked.copy()
        holders = live & (mem.slot >= 0)
        taken[mem.slot[holders]] = True
        looking = live & ((role == SEARCH) | (role == WAIT)) & (mem.slot < 0)
        if social:
            self._assign(obs, mem, p, slots, taken, wants | critical | looking, rng)
            go = critical & (role == WORK)  # critical without a slot: to the dock, to wait
        else:
            go = wants | critical
        role[go] = SEARCH
        mem.prio_search[go] = 0.0
        self._set_goal(obs, mem, p, slots, go & (mem.slot < 0), rng)
        # signals, heard by the robots looking for a dock without a slot
        looking = live & ((role == SEARCH) | (role == WAIT)) & (mem.slot < 0)
        rows = np.flatnonzero(looking)
        busy_src = obs.pos[live & (role == CHARGE)]
        _, d_busy = _nearest(obs.pos[rows], busy_src)
        if not social and len(rows):
            free = np.flatnonzero(~taken)
            k, d_free = _nearest(obs.pos[rows], slots.pos[free])
            hear = np.flatnonzero(d_free <= p.dock_signal_range)
            # each free slot goes to one of the robots that hear it, at random: they compete for it
            # (the nearest winning every time starves a robot jammed second in line)
            order = rng.permutation(hear)
            crit = e[rows[order]] <= p.th_crit  # a critical robot presses hardest: it goes first
            order = order[np.argsort(~crit, kind="stable")]
            _, first = np.unique(k[order], return_index=True)
            win = order[first]
            r, s = rows[win], free[k[win]]
            mem.slot[r] = s
            role[r] = SEARCH
            mem.goal[r] = slots.pos[s]
            mem.has_goal[r] = True
            got = mem.slot[rows] >= 0
            rows, d_busy = rows[~got], d_busy[~got]
            lm = np.flatnonzero(obs.alive & (role == LANDMARK))
            if p.strategy == "not_knowing" and len(lm):  # follow a landmark's beacon
                j, d_lm = _nearest(obs.pos[rows], obs.pos[lm])
                beacon = (d_lm <= p.landmark_range) & (role[rows] == SEARCH)
                mem.goal[rows[beacon]] = obs.pos[lm[j[beacon]]]
                mem.has_goal[rows[beacon]] = True
        hears = d_busy <= p.busy_range
        rs = role[rows]
        role[rows[(rs == SEARCH) & hears]] = WAIT
        lost = (rs == WAIT) & (d_busy > 1.2 * p.busy_range)  # drifted out of the buffer
        role[rows[lost]] = SEARCH
        lost_mask = np.zeros(obs.n, dtype=bool)
        lost_mask[rows[lost]] = True
        self._set_goal(obs, mem, p, slots, lost_mask, rng)
        # the slot's direct signal guides the last stretch, from in front of the slot (the robots
        # come from the arena side, never round the back of the dock); docking
        ar = np.flatnonzero(live & (role == SEARCH) & (mem.slot >= 0))
        if len(ar):
            s = mem.slot[ar]
            rel = obs.pos[ar] - slots.pos[s]
            d = np.sqrt((rel**2).sum(axis=1))
            depth = (rel * slots.inward[s]).sum(axis=1)
            lateral = np.abs(rel[:, 0] * slots.inward[s, 1] - rel[:, 1] * slots.inward[s, 0])
            # near the dock: along the lane, then straight in; "average" knows the slot only by its signal
            sig = d <= (p.dock_signal_range if p.strategy == "average" else p.busy_range)
            ahead = (lateral < APPROACH_CORRIDOR) & (depth > -p.capture)
            mem.goal[ar[sig]] = np.where(ahead[sig, None], slots.pos[s[sig]],
                                         slots.pos[s[sig]] + 0.5 * p.wait_offset * slots.inward[s[sig]])
            mem.has_goal[ar[sig]] = True
            docked = ar[d <= p.capture]
            role[docked] = CHARGE
            mem.prio_work[docked] = 0.0

    @staticmethod
    def _blocked(obs: Observation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams,
                 slots: Slots) -> np.ndarray:
        """Slots with a dead (or powered-down) robot on them or on the straight stretch in front of them:
        nobody can dock."""
        out = np.zeros(slots.count, dtype=bool)
        dead = obs.pos[~obs.alive | mem.dead]
        if len(dead) == 0 or slots.count == 0:
            return out
        a = slots.pos
        ab = 0.5 * p.wait_offset * slots.inward
        t = np.clip(((dead[:, None, :] - a[None]) * ab[None]).sum(axis=2) / (ab**2).sum(axis=1)[None], 0.0, 1.0)
        gap = ((dead[:, None, :] - (a[None] + t[..., None] * ab[None])) ** 2).sum(axis=2)
        return (gap < (2 * obs.model.radius) ** 2).any(axis=0)

    @staticmethod
    def _assign(obs: Observation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams, slots: Slots,
                taken: np.ndarray, need: np.ndarray, rng: np.random.Generator) -> None:
        """Global coordination (best, average): free slots to the hungriest robots that need one,
        each to its nearest free slot."""
        free = list(np.flatnonzero(~taken))
        if not free or not need.any():
            return
        rows = np.flatnonzero(need)
        rows = rows[np.argsort(mem.energy[rows], kind="stable")][: len(free)]
        for r in rows:
            f = np.asarray(free)
            k = int(np.argmin(((slots.pos[f] - obs.pos[r]) ** 2).sum(axis=1)))
            s = int(f[k])
            free.pop(k)
            mem.slot[r] = s
            mem.role[r] = SEARCH
            mem.prio_search[r] = 0.0
            goal = slots.pos[s].copy()
            if p.strategy == "average":
                goal += rng.normal(0.0, p.localisation_error, 2)
            mem.goal[r] = goal
            mem.has_goal[r] = True

    @staticmethod
    def _set_goal(obs: Observation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams, slots: Slots,
                  rows: np.ndarray, rng: np.random.Generator) -> None:
        """A robot setting out without a slot drives to the middle of the nearest dock's waiting line
        (if it knows where docks are)."""
        idx = np.flatnonzero(rows)
        if len(idx) == 0:
            return
        if p.strategy == "not_knowing" or len(slots.centres) == 0:
            mem.has_goal[idx] = False
            return
        a, b = mem.world["line2"]
        k, _ = _nearest(obs.pos[idx], (a + b) / 2)
        goal = ((a + b) / 2)[k]
        if p.strategy == "average":
            goal += rng.normal(0.0, p.localisation_error, goal.shape)
        mem.goal[idx] = goal
        mem.has_goal[idx] = True

    def _drive(self, obs: Observation, mem: EnergyHomeostasisMemory, p: EnergyHomeostasisParams,
               live: np.ndarray, slots: Slots | None, rng: np.random.Generator, top: float,
               e: np.ndarray) -> Command:
        assert obs.ir is not None
        m, n = obs.model, obs.n
        role = mem.role
        v = p.speed * top
        wander = live & ((role == WORK) | ((role == SEARCH) & ~mem.has_goal))
        turning = random_turns(mem.turn_left, mem.turn_dir, p.p_turn, p.max_turn_steps, rng, mask=wander)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)
        desired = np.full(n, np.nan)
        speed = np.full(n, v)
        final = np.zeros(n, dtype=bool)
        if slots is not None and slots.count:
            # working robots keep clear of the docks
            wk = np.flatnonzero(live & (role == WORK))
            _, d = _nearest(obs.pos[wk], slots.pos)
            near = wk[d < p.work_clearance]
            desired[near] = _bearing(obs, np.zeros((len(near), 2)), near)
            # searching robots with a goal; the last stretch follows the slot's direct signal
            go = np.flatnonzero(live & (role == SEARCH) & mem.has_goal)
            tgt = mem.goal[go].copy()
            has_slot = mem.slot[go] >= 0
            d_slot = np.full(len(go), np.inf)
            if has_slot.any():
                sp = slots.pos[mem.slot[go[has_slot]]]
                d_slot[has_slot] = np.sqrt(((obs.pos[go[has_slot]] - sp) ** 2).sum(axis=1))
                signal = has_slot.copy()
                signal[has_slot] = d_slot[has_slot] <= p.busy_range  # no avoiding: push through the buffer
                final[go[signal]] = True  # the goal is the slot or the point in front of it (_decide)
            # at a goal (a wrong estimate, or a dock centre) without the signal: search at random
            reached = (np.sqrt(((obs.pos[go] - tgt) ** 2).sum(axis=1)) < 0.03) & ~final[go]
            mem.has_goal[go[reached]] = False
            at_line = go[reached & ~has_slot]  # at the waiting line with no slot: wait there
            role[at_line] = WAIT
            desired[go[~reached]] = _bearing(obs, tgt[~reached], go[~reached])
            slow = final[go] & (d_slot < 0.05)
            speed[go[slow]] = np.maximum(v * d_slot[slow] / 0.05, 0.2 * v)
            # waiting: slowly to the dock's second line, then along it to and fro (local search)
            wt = np.flatnonzero(live & (role == WAIT))
            if len(wt):
                a, b = mem.world["line2"]
                k, q, t = nearest_on_segments(obs.pos[wt], a, b)
                off = q - obs.pos[wt]
                on_line = (off**2).sum(axis=1) < 0.02**2
                flip = ((t >= 1.0) & (mem.turn_dir[wt] > 0)) | ((t <= 0.0) & (mem.turn_dir[wt] < 0))
                mem.turn_dir[wt[flip]] *= -1.0
                u = (b - a)[k] * mem.turn_dir[wt, None]
                aim_at = np.where(on_line[:, None], obs.pos[wt] + u, q)
                desired[wt] = _bearing(obs, aim_at, wt)
                speed[wt] = p.wait_speed * top
        # landmarks drive to their spot and stay
        lm = np.flatnonzero(obs.alive & (role == LANDMARK))
        still = np.zeros(n, dtype=bool)
        if len(lm):
            spots = mem.world["landmark_spots"]
            k = np.minimum(lm, len(spots) - 1)
            dd = np.sqrt(((obs.pos[lm] - spots[k]) ** 2).sum(axis=1))
            there = dd < 0.01
            still[lm[there]] = True
            desired[lm[~there]] = _bearing(obs, spots[k[~there]], lm[~there])
        aim = ~np.isnan(desired)
        if aim.any():
            a = desired[aim]
            al, ar = steer(np.stack([np.cos(a), np.sin(a)], axis=1), 1.0)
            left[aim], right[aim] = al * speed[aim], ar * speed[aim]
        moving = live & (role != CHARGE) & ~final
        avoid = moving & (obs.ir.max(axis=1, initial=0.0) > p.avoid_threshold)
        mem.avoiding = avoid
        if avoid.any():
            al, ar = steer(-vector_sum(obs.ir[avoid], np.asarray(m.ir_angles)), 1.0)
            left[avoid], right[avoid] = al * speed[avoid], ar * speed[avoid]
        stop = (role == CHARGE) | still | ~live & (role != LANDMARK)
        left[stop] = 0.0
        right[stop] = 0.0
        led = ROLE_LEDS[role].copy()
        return Command(left=left, right=right, led=led)

    # -- world rules and measurement --------------------------------------------
    def post_step(self, sim: Simulation, obs: Observation, mem: EnergyHomeostasisMemory,
                  params: EnergyHomeostasisParams, rng: np.random.Generator) -> None:
        w = self._world(sim, mem, params)
        sw = sim.swarm
        dead = mem.dead & sw.alive
        if dead.any():  # exhausted: powered down, left as an obstacle
            sw.alive[dead] = False
            sw.led[dead] = 0
        sw.energy = mem.energy.copy()
        w["coverage"].add(sw.pos[sw.alive & (mem.role != LANDMARK)])

    def metrics(self, sim: Simulation, mem: EnergyHomeostasisMemory,
                params: EnergyHomeostasisParams) -> dict[str, float]:
        w = self._world(sim, mem, params)
        counted = mem.role != LANDMARK
        live = sim.swarm.alive & ~mem.dead & counted
        t = mem.t_role[counted]
        total = t.sum(axis=1)
        ran = total > 0
        phi = t[ran, 0] / total[ran]
        role = mem.role[live]
        slots: Slots = w["slots"]
        taken = np.zeros(slots.count, dtype=bool)
        taken[mem.slot[live & (mem.slot >= 0)]] = True
        n_counted = max(int(counted.sum()), 1)
        return {
            "swarm_efficiency": 100.0 * float(phi.mean()) if len(phi) else 0.0,
            "collective_energy": float(mem.energy[live].mean()) if live.any() else 0.0,
            "collective_energy_all": float(mem.energy[counted].mean()) if counted.any() else 0.0,
            **{f"n_{r}": float((role == k).sum()) for k, r in enumerate(ROLES)},
            "deaths": float(mem.dead.sum()),
            "working_fraction": float((role == WORK).sum()) / n_counted,
            "free_slots": float((~taken).sum()),
            "coverage": w["coverage"].fraction,
        }

    def fields(self, sim: Simulation, mem: EnergyHomeostasisMemory,
               params: EnergyHomeostasisParams) -> dict[str, np.ndarray]:
        return {"coverage": self._world(sim, mem, params)["coverage"].grid()}


register(EnergyHomeostasis)
