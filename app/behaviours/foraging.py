"""Collective foraging for energy with self-organised division of labour
(001, Sec. 12.2-12.4; digest sections 1, 4-8).

World (Fig. 12.7): a nest of radius ``R_h`` at the arena's centre; food
items (pucks of type 0, the puck object model of ``app.sim.pucks``, picked
with the one-puck ``carry`` gripper) kept at a set ``density`` in the
annulus ``R_inner`` .. ``R_outer``: an item delivered to the nest is taken
out and regrows at a random free place in the annulus; when the density
falls (a scheduled ``set_params``), surplus floor items are taken out.
With ``regrow_time`` > 0 a missing item grows back after a random
delay (probability dt/regrow_time per step), so many foragers deplete the
food below its set density. Items out of play wait in a store far outside
the arena (robots never see them). The density is
items per ``density_area`` m² of annulus (the chapter gives no unit; the
target count is ``round(density * area / density_area)``). Robots see food
in an arc of vision (the forward camera, ``world.camera``: ``fov`` and
``range``); two robots grabbing one item: the core's gripper gives it to
one, the other loses sight of it and goes back to searching (grab failed).

Energy account (eqs. 12.1-12.3): every robot out of the nest (leaving,
searching, grabbing, homing, depositing) spends ``A`` per second, a resting
robot ``B`` (A > B), each delivered item brings ``C``. E_c and E_r
accumulate per step; ``energy_net`` is E = E_r - E_c cumulative and
``energy_rate`` its instantaneous rate (per second, exponential average
over ``energy_window`` s). The nest's energy is ``E0 + energy_net``.

FSM (Fig. 12.2 inside Fig. 12.6), integer states:

    RESTING --leave home--> LEAVING (drive out of the nest) --> SEARCHING
    SEARCHING (random walk) --food in the arc of vision--> GRABBING
    GRABBING --grabbed--> HOMING --in the nest--> DEPOSITING --dropped--> RESTING  (success)
    GRABBING --item lost to a competitor / out of sight--> SEARCHING    (grab failed)
    SEARCHING | GRABBING --search time >= T_s--> RETURNING --in the nest--> RESTING  (failure)
    avoiding: any moving state turns away from IR obstacles, then resumes

``strategy`` decides "leave home":

* ``none``: Fig. 12.2's endless foraging: no resting, no search limit.
* ``liu`` (Liu et al. 2007, Table 12.1): leave when the rest time reaches
  T_r; give up after T_s. ``cues``: S1 none (fixed T_s, T_r), S2 internal
  (own success: T_r -= dT_r_internal; own failure: T_r += dT_r_internal),
  S3 internal + social (a robot coming home tells the robots resting in the
  nest: success -> they T_s += dT_s_social, T_r -= dT_r_social; failure ->
  T_s -= dT_s_social, T_r += dT_r_social), S4 + environment (a collision
  with a robot while searching: T_s -= dT_s_env, T_r += dT_r_env). Step
  sizes and bounds are not in the chapter: fixed additive steps, clamped to
  [T_s_min, T_s_max] and [T_r_min, T_r_max].
* ``labella`` (Labella et al. 2006): a resting robot leaves with
  probability P_l per second; success: P_l = min(P_max, P_l + delta * n_succ),
  failure (T_s up): P_l = max(P_min, P_l - delta * n_fail), n_succ and
  n_fail the consecutive counts (one resets the other).
* ``threshold`` (Krieger & Billeter 2000): each robot draws a fixed
  activation threshold uniformly in [theta_min, theta_max]; a robot in the
  nest leaves when the nest energy (broadcast every step) is below it, and
  searches until success or T_s.

Homing uses the robot's global position (beacon at the nest centre).
Everything per step is vectorised over robots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, RED, YELLOW, BaseBehaviour, BehaviourParams, random_turns, steer
from app.sim.camera import pick_per_robot
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import vector_sum

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

RESTING, LEAVING, SEARCHING, GRABBING, HOMING, DEPOSITING, RETURNING, TRACKING, FOLLOWING, LOCAL = range(10)
STATES = ("resting", "leaving", "searching", "grabbing", "homing", "depositing", "returning", "tracking", "following",
          "local_search")
STATE_LEDS = np.asarray((BLUE, (0, 200, 200), GREEN, YELLOW, RED, (255, 255, 255), (200, 0, 200), (255, 105, 180),
                         (120, 80, 255), (150, 255, 150)), dtype=np.uint8)
AVOID_LED = np.asarray((255, 120, 0), dtype=np.uint8)
STORE = (1000.0, 1000.0)  # where items out of play wait (m), spaced along x
STORE_SPACING = 0.1
FOOD_TYPE = 0


class ForagingParams(BehaviourParams):
    strategy: Annotated[Literal["none", "liu", "labella", "threshold"], Field(description=(
        "Division of labour: none (endless foraging, Fig. 12.2), liu (T_s/T_r cues, Table 12.1), "
        "labella (adaptive P_l), threshold (Krieger-Billeter nest-energy thresholds)"))] = "none"
    cues: Annotated[Literal["S1", "S2", "S3", "S4"], Field(description=(
        "liu: S1 no cues, S2 internal, S3 internal + social, S4 internal + social + environment (Table 12.1)"))] = "S1"
    # world
    R_h: Annotated[float, Field(gt=0, le=10, description="Nest radius at the arena centre (m)")] = 0.25
    R_inner: Annotated[float, Field(ge=0, le=20, description="Inner radius of the food annulus (m)")] = 0.45
    R_outer: Annotated[float, Field(gt=0, le=20, description="Outer radius of the food annulus (m)")] = 0.95
    density: Annotated[float, Field(ge=0, le=1, description=(
        "Food density kept in the annulus: items per density_area m² "
        "(Liu: 0.015 poor, 0.03 medium, 0.045 rich)"))] = 0.03
    regrow_time: Annotated[float, Field(ge=0, le=1e5, description=(
        "Mean time (s) for a missing item to grow back in the annulus (each with probability dt/regrow_time "
        "per step); 0: at once"))] = 0.0
    # ge 1e-4, not gt 0: the food target divides by it, and 5e-324 made it inf (round() raised)
    density_area: Annotated[float, Field(ge=1e-4, le=100, description=(
        "Area (m²) the density counts items in: target items = round(density * annulus area / density_area)"))] = 0.01
    # energy (eqs. 12.1-12.3)
    A: Annotated[float, Field(ge=0, le=1000, description="Energy per second spent out of the nest (units/s)")] = 1.0
    B: Annotated[float, Field(ge=0, le=1000, description="Energy per second spent resting in the nest (units/s)")] = 0.1
    C: Annotated[float, Field(ge=0, le=1e6, description="Energy per food item delivered (units)")] = 60.0
    E0: Annotated[float, Field(ge=-1e6, le=1e6, description="Nest energy at t = 0 (units)")] = 0.0
    energy_window: Annotated[float, Field(gt=0, le=1e5, description=(
        "Time constant (s) of the instantaneous net energy rate's exponential average"))] = 100.0
    # thresholds (liu)
    T_s: Annotated[float, Field(gt=0, le=1e5, description="Initial maximum search time T_s (s)")] = 30.0
    T_r: Annotated[float, Field(ge=0, le=1e5, description="Initial rest time T_r (s)")] = 1.0
    T_s_min: Annotated[float, Field(gt=0, le=1e5, description="Lower bound of T_s (s)")] = 5.0
    T_s_max: Annotated[float, Field(gt=0, le=1e5, description="Upper bound of T_s (s)")] = 100.0
    T_r_min: Annotated[float, Field(ge=0, le=1e5, description="Lower bound of T_r (s)")] = 0.0
    T_r_max: Annotated[float, Field(ge=0, le=1e5, description="Upper bound of T_r (s)")] = 300.0
    dT_r_internal: Annotated[float, Field(ge=0, le=1e4, description=(
        "Internal cue: own success lowers, own failure raises T_r by this (s)"))] = 10.0
    dT_s_social: Annotated[float, Field(ge=0, le=1e4, description=(
        "Social cue: a teammate's success raises, failure lowers the resting robots' T_s by this (s)"))] = 1.0
    dT_r_social: Annotated[float, Field(ge=0, le=1e4, description=(
        "Social cue: a teammate's success lowers, failure raises the resting robots' T_r by this (s)"))] = 5.0
    dT_s_env: Annotated[float, Field(ge=0, le=1e4, description=(
        "Environment cue: a collision while searching lowers T_s by this (s)"))] = 1.0
    dT_r_env: Annotated[float, Field(ge=0, le=1e4, description=(
        "Environment cue: a collision while searching raises T_r by this (s)"))] = 2.0
    # labella
    P_l: Annotated[float, Field(ge=0, le=1, description="labella: initial leaving probability (per second)")] = 0.05
    P_min: Annotated[float, Field(ge=0, le=1, description="labella: lowest P_l (per second)")] = 0.002
    P_max: Annotated[float, Field(ge=0, le=1, description="labella: highest P_l (per second)")] = 0.2
    delta: Annotated[float, Field(ge=0, le=1, description=(
        "labella: P_l step per consecutive success or failure (per second)"))] = 0.005
    # threshold (Krieger-Billeter)
    theta_min: Annotated[float, Field(ge=-1e6, le=1e6, description=(
        "threshold: lowest activation threshold on nest energy (units)"))] = -100.0
    theta_max: Annotated[float, Field(ge=-1e6, le=1e6, description=(
        "threshold: highest activation threshold on nest energy (units)"))] = 100.0
    # motion
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed, fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "SEARCHING: probability per step of starting a random turn"))] = 0.05
    max_turn_steps: Annotated[int, Field(ge=1, le=1000, description="SEARCHING: longest random turn (steps)")] = 10
    avoid_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading above which a moving robot avoids (fraction of the IR range)"))] = 0.1
    collision_threshold: Annotated[float, Field(ge=0, le=1, description=(
        "Robot-only IR reading whose rising edge while searching counts as a collision (environment cue)"))] = 0.3
    # recruitment (Mataric & Marjanovic, Fig. 12.3) and clustered food
    recruitment: Annotated[bool, Field(description=(
        "Recruitment: a robot that grabs food broadcasts; wandering robots that hear it track the source, "
        "then search locally; tracking robots broadcast and wandering robots that hear them follow"))] = False
    recruit_range: Annotated[float, Field(gt=0, le=20, description=(
        "Radio range of the recruitment broadcasts (m)"))] = 0.5
    broadcast_time: Annotated[float, Field(gt=0, le=1e4, description=(
        "How long a robot broadcasts 'food found' after grabbing (s)"))] = 10.0
    source_radius: Annotated[float, Field(gt=0, le=5, description=(
        "TRACKING: within this distance (m) of the reported source the robot searches locally"))] = 0.1
    local_search_time: Annotated[float, Field(gt=0, le=1e4, description=(
        "LOCAL SEARCH: time-out (s) back to wandering without food"))] = 20.0
    patches: Annotated[int, Field(ge=0, le=20, description=(
        "Food clustered in this many patches of patch_radius on the annulus' mid-circle (0: uniform)"))] = 0
    patch_radius: Annotated[float, Field(gt=0, le=5, description="Radius of a food patch (m)")] = 0.15
    grab_timeout: Annotated[float, Field(gt=0, le=1e4, description=(
        "GRABBING: give up an item not reached within this time (s)"))] = 10.0

    @model_validator(mode="after")
    def _bounds(self) -> ForagingParams:
        if not self.R_h <= self.R_inner < self.R_outer:
            raise ValueError("need R_h <= R_inner < R_outer")
        if self.T_s_min > self.T_s_max or self.T_r_min > self.T_r_max:
            raise ValueError("need T_s_min <= T_s_max and T_r_min <= T_r_max")
        if self.P_min > self.P_max or self.theta_min > self.theta_max:
            raise ValueError("need P_min <= P_max and theta_min <= theta_max")
        return self


@dataclass
class ForagingMemory(BehaviourMemory):
    state: np.ndarray  # (N,) FSM state
    timer: np.ndarray  # (N,) s in the current rest, or since leaving home (search time)
    grab_timer: np.ndarray  # (N,) s in GRABBING
    target: np.ndarray  # (N,) puck index being grabbed, -1 none
    T_s: np.ndarray  # (N,) s
    T_r: np.ndarray  # (N,) s
    P_l: np.ndarray  # (N,) per second
    n_succ: np.ndarray  # (N,) consecutive successes
    n_fail: np.ndarray  # (N,) consecutive failures
    theta: np.ndarray  # (N,) activation threshold on nest energy
    turn_left: np.ndarray  # (N,) steps of random turn still to do
    turn_dir: np.ndarray  # (N,) +1 left, -1 right
    avoiding: np.ndarray  # (N,) bool
    touching: np.ndarray  # (N,) bool: a robot close last step (collision edges)
    source: np.ndarray  # (N, 2) recruitment: where the food was found / reported (world frame)
    leader: np.ndarray  # (N,) FOLLOWING: the tracker's row, -1 none
    bcast: np.ndarray  # (N,) s of 'food found' broadcast left
    local_timer: np.ndarray  # (N,) s in LOCAL SEARCH
    # swarm-level counters and the world's state: not per-robot arrays (see ARCHITECTURE)
    count: dict[str, float] = field(default_factory=dict)
    world: dict[str, Any] = field(default_factory=dict)


COUNTERS = ("successes", "failures", "grab_failures", "collisions_searching", "items_delivered",
            "energy_retrieved", "energy_consumed", "energy_rate")


def annulus_area(p: ForagingParams) -> float:
    return math.pi * (p.R_outer**2 - p.R_inner**2)


def food_target(p: ForagingParams) -> int:
    return round(p.density * annulus_area(p) / p.density_area)


def net_energy(A: float, B: float, C: float, n: int, x: float, retrieval_time: float) -> float:
    """Eq. 12.3: E = (C / f(x, rho) - (A - B)) x - B N, per second."""
    return (C / retrieval_time - (A - B)) * x - B * n


class Foraging(BaseBehaviour):
    NAME = "foraging"
    Params = ForagingParams
    SENSORS = frozenset({"ir", "ir_robot", "camera", "puck_contact", "carrying"})
    METRICS = ("active_foragers", "resting", *(f"n_{s}" for s in STATES[1:]), "avoiding", "items_delivered",
               "delivery_rate_per_robot", "successes", "failures", "grab_failures", "collisions_searching",
               "food_items", "food_target", "energy_net", "energy_rate", "energy_retrieved", "energy_consumed",
               "nest_energy", "T_s_mean", "T_s_std", "T_r_mean", "T_r_std", "P_l_mean", "P_l_std")
    DESCRIPTION = ("Collective foraging for energy (001 Sec. 12.2-12.4): search, grab, home, deposit, rest; "
                   "division of labour by Liu's cues S1-S4, Labella's P_l or Krieger-Billeter thresholds")

    def init(self, n: int, params: ForagingParams, rng: np.random.Generator) -> ForagingMemory:
        return ForagingMemory(
            state=np.full(n, RESTING if params.strategy != "none" else LEAVING, dtype=np.int64),
            timer=np.zeros(n), grab_timer=np.zeros(n), target=np.full(n, -1, dtype=np.int64),
            T_s=np.full(n, params.T_s), T_r=np.full(n, params.T_r), P_l=np.full(n, params.P_l),
            n_succ=np.zeros(n, dtype=np.int64), n_fail=np.zeros(n, dtype=np.int64),
            theta=rng.uniform(params.theta_min, params.theta_max, n),
            turn_left=np.zeros(n, dtype=np.int64), turn_dir=np.ones(n),
            avoiding=np.zeros(n, dtype=bool), touching=np.zeros(n, dtype=bool),
            source=np.zeros((n, 2)), leader=np.full(n, -1, dtype=np.int64), bcast=np.zeros(n), local_timer=np.zeros(n),
            count=dict.fromkeys(COUNTERS, 0.0))

    # -- the robots -------------------------------------------------------
    def step(self, obs: Observation, mem: ForagingMemory, params: ForagingParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.ir_robot is not None and obs.carrying is not None
        assert obs.puck_contact is not None and obs.camera is not None
        p = params
        n, dt, m = obs.n, obs.dt, obs.model
        v = p.speed * m.max_speed
        st = mem.state
        prev = st.copy()
        carrying = obs.carrying >= 0
        r = np.sqrt((obs.pos**2).sum(axis=1))
        in_nest = r < p.R_h
        adaptive = p.strategy != "none"
        mem.timer += dt

        # food in the arc of vision (items out in the store are never in range)
        view = obs.camera
        food = view.type == FOOD_TYPE
        nearest = pick_per_robot(n, view.i, food, view.d)
        sees = nearest >= 0
        target_seen = np.zeros(n, dtype=bool)
        if view.count:
            hit = food & (view.j == mem.target[view.i])
            target_seen[view.i[hit]] = True

        # collisions with robots while searching (rising edges: the environment cue)
        touch = obs.ir_robot.max(axis=1, initial=0.0) > p.collision_threshold
        collided = touch & ~mem.touching & (st == SEARCHING)
        mem.touching = touch
        mem.count["collisions_searching"] += float(collided.sum())

        # transitions
        grabbed = ((st == GRABBING) | (st == SEARCHING)) & carrying
        st[grabbed] = HOMING
        lost = (st == GRABBING) & ~carrying & (~target_seen | (mem.grab_timer >= p.grab_timeout))
        st[lost] = SEARCHING
        mem.count["grab_failures"] += float(lost.sum())
        mem.target[lost] = -1
        found = ((st == SEARCHING) | (st == LOCAL)) & (st == prev) & sees
        st[found] = GRABBING
        mem.target[found] = view.j[nearest[found]]
        mem.grab_timer[found] = 0.0
        looking = (st == SEARCHING) | (st == GRABBING) | (st == TRACKING) | (st == FOLLOWING) | (st == LOCAL)
        timed_out = looking & (mem.timer >= mem.T_s) & adaptive
        st[timed_out] = RETURNING
        mem.target[timed_out] = -1
        st[(st == LEAVING) & ~in_nest] = SEARCHING
        st[(st == HOMING) & in_nest & carrying] = DEPOSITING
        st[(st == HOMING) & ~carrying] = SEARCHING  # item lost on the way (not expected)
        success = (st == DEPOSITING) & ~carrying & (prev == DEPOSITING)
        failure = (st == RETURNING) & in_nest
        back = success | failure
        st[back] = RESTING if adaptive else LEAVING
        mem.timer[back] = 0.0
        mem.target[back] = -1
        mem.count["successes"] += float(success.sum())
        mem.count["failures"] += float(failure.sum())
        self._adapt(mem, p, success, failure, collided, prev)
        if p.recruitment:
            self._recruit(obs, mem, p, grabbed)

        # leave home
        resting = st == RESTING
        if p.strategy == "liu":
            leave = resting & (mem.timer >= mem.T_r)
        elif p.strategy == "labella":
            leave = resting & (rng.random(n) < 1.0 - (1.0 - mem.P_l) ** dt)
        elif p.strategy == "threshold":
            leave = resting & (self._nest_energy(mem, p) < mem.theta)
        else:
            leave = resting
        st[leave] = LEAVING
        mem.timer[leave] = 0.0
        mem.grab_timer[st == GRABBING] += dt

        # driving
        wander = (st == SEARCHING) | (st == LOCAL)
        turning = random_turns(mem.turn_left, mem.turn_dir, p.p_turn, p.max_turn_steps, rng, mask=wander)
        left = np.where(turning, -v * mem.turn_dir, v)
        right = np.where(turning, v * mem.turn_dir, v)
        desired = np.full(n, np.nan)  # bearing to steer to (robot frame)
        to_nest = (np.arctan2(-obs.pos[:, 1], -obs.pos[:, 0]) - obs.heading + math.pi) % (2 * math.pi) - math.pi
        home = (st == HOMING) | (st == RETURNING) | (st == DEPOSITING)
        desired[home] = to_nest[home]
        out = st == LEAVING
        desired[out] = (to_nest[out] + 2 * math.pi) % (2 * math.pi) - math.pi
        grab = (st == GRABBING) & (nearest >= 0)
        if view.count:
            tgt = np.full(n, -1, dtype=np.int64)
            hit = np.flatnonzero(food & (view.j == mem.target[view.i]))
            tgt[view.i[hit]] = hit
            g = grab & (tgt >= 0)
            desired[g] = view.bearing[tgt[g]]
        trk = st == TRACKING
        if trk.any():
            rel = mem.source[trk] - obs.pos[trk]
            desired[trk] = (np.arctan2(rel[:, 1], rel[:, 0]) - obs.heading[trk] + math.pi) % (2 * math.pi) - math.pi
        fol = (st == FOLLOWING) & (mem.leader >= 0)
        if fol.any():
            rel = obs.pos[mem.leader[fol]] - obs.pos[fol]
            desired[fol] = (np.arctan2(rel[:, 1], rel[:, 0]) - obs.heading[fol] + math.pi) % (2 * math.pi) - math.pi
        settle = resting & (r > 0.5 * p.R_h)  # resting robots gather toward the nest centre
        desired[settle] = to_nest[settle]
        aim = ~np.isnan(desired)
        if aim.any():
            a = desired[aim]
            al, ar = steer(np.stack([np.cos(a), np.sin(a)], axis=1), v)
            left[aim], right[aim] = al, ar
        moving = st != RESTING
        avoid = obs.ir.max(axis=1, initial=0.0) > p.avoid_threshold
        # a grabbing robot close to its item, and a resting robot, do not avoid
        avoid &= (moving | settle) & ~((st == GRABBING) & (obs.puck_contact >= 0))
        mem.avoiding = avoid & moving
        if avoid.any():
            al, ar = steer(-vector_sum(obs.ir[avoid], np.asarray(m.ir_angles)), v)
            left[avoid], right[avoid] = al, ar
        still = resting & ~settle
        stop_settle = settle & avoid  # do not push into the resting crowd
        left[still | stop_settle] = 0.0
        right[still | stop_settle] = 0.0
        led = STATE_LEDS[st].copy()
        led[mem.avoiding] = AVOID_LED
        pick = (st == GRABBING) & (obs.puck_contact >= 0) & obs.alive
        drop = (st == DEPOSITING) & carrying
        return Command(left=left, right=right, led=led, pick=pick, drop=drop)

    @staticmethod
    def _recruit(obs: Observation, mem: ForagingMemory, p: ForagingParams, grabbed: np.ndarray) -> None:
        """Fig. 12.3: 'food found' broadcasts from robots that just grabbed, tracking signals from trackers;
        wandering robots in range track the nearest finder's source, else follow the nearest tracker.
        Radio: ranges only, through walls (a distance test from the few broadcasters)."""
        st, dt = mem.state, obs.dt
        mem.source[grabbed] = obs.pos[grabbed]
        mem.bcast[grabbed] = p.broadcast_time
        np.maximum(mem.bcast - dt, 0.0, out=mem.bcast)
        # trackers at the source search locally, and so do their followers
        trk = st == TRACKING
        d = np.sqrt(((obs.pos - mem.source) ** 2).sum(axis=1))
        arrived = trk & (d < p.source_radius)
        st[arrived] = LOCAL
        fol = st == FOLLOWING
        lead_gone = fol & ((mem.leader < 0) | (st[np.maximum(mem.leader, 0)] != TRACKING))
        st[lead_gone] = LOCAL
        mem.leader[lead_gone] = -1
        loc = st == LOCAL
        mem.local_timer[arrived | lead_gone] = 0.0
        mem.local_timer[loc] += dt
        st[loc & (mem.local_timer >= p.local_search_time)] = SEARCHING
        # who hears whom
        listen = np.flatnonzero((st == SEARCHING) & obs.alive)
        if len(listen) == 0:
            return
        for kind, senders in ((TRACKING, np.flatnonzero((mem.bcast > 0) & obs.alive)),
                              (FOLLOWING, np.flatnonzero((st == TRACKING) & obs.alive))):
            if len(senders) == 0 or len(listen) == 0:
                continue
            dd = np.sqrt(((obs.pos[listen, None, :] - obs.pos[None, senders, :]) ** 2).sum(axis=2))
            dd[listen[:, None] == senders[None, :]] = np.inf
            k = dd.argmin(axis=1)
            hear = dd[np.arange(len(listen)), k] <= p.recruit_range
            rows, src = listen[hear], senders[k[hear]]
            st[rows] = kind
            if kind == TRACKING:
                mem.source[rows] = mem.source[src]
            else:
                mem.leader[rows] = src
            listen = listen[~hear]

    def _adapt(self, mem: ForagingMemory, p: ForagingParams, success: np.ndarray, failure: np.ndarray,
               collided: np.ndarray, prev: np.ndarray) -> None:
        if p.strategy == "liu" and p.cues != "S1":
            mem.T_r[success] -= p.dT_r_internal
            mem.T_r[failure] += p.dT_r_internal
            if p.cues in ("S3", "S4"):
                # robots that were resting in the nest hear each robot that came home this step
                told = (prev == RESTING) & ~success & ~failure
                net = float(success.sum()) - float(failure.sum())
                if net:
                    mem.T_s[told] += net * p.dT_s_social
                    mem.T_r[told] -= net * p.dT_r_social
            if p.cues == "S4":
                mem.T_s[collided] -= p.dT_s_env
                mem.T_r[collided] += p.dT_r_env
            np.clip(mem.T_s, p.T_s_min, p.T_s_max, out=mem.T_s)
            np.clip(mem.T_r, p.T_r_min, p.T_r_max, out=mem.T_r)
        elif p.strategy == "labella":
            mem.n_succ[success] += 1
            mem.n_fail[success] = 0
            mem.n_fail[failure] += 1
            mem.n_succ[failure] = 0
            mem.P_l[success] = np.minimum(p.P_max, mem.P_l[success] + p.delta * mem.n_succ[success])
            mem.P_l[failure] = np.maximum(p.P_min, mem.P_l[failure] - p.delta * mem.n_fail[failure])
        if p.strategy in ("labella", "threshold") or (p.strategy == "liu" and p.cues == "S1"):
            mem.T_s[:] = p.T_s

    @staticmethod
    def _nest_energy(mem: ForagingMemory, p: ForagingParams) -> float:
        return p.E0 + mem.count["energy_retrieved"] - mem.count["energy_consumed"]

    # -- the world --------------------------------------------------------
    def post_step(self, sim: Simulation, obs: Observation, mem: ForagingMemory, params: ForagingParams,
                  rng: np.random.Generator) -> None:
        pk = sim.pucks
        p = params
        w = mem.world
        if "in_play" not in w:
            w["in_play"] = np.ones(pk.count, dtype=bool)  # on the floor in the arena or carried
            if p.patches:  # clustered food: patch centres on the annulus' mid-circle
                ang = rng.uniform(-math.pi, math.pi, p.patches)
                mid = (p.R_inner + p.R_outer) / 2.0
                w["patches"] = np.stack([mid * np.cos(ang), mid * np.sin(ang)], axis=1)
        in_play = w["in_play"]
        pos = pk.positions()
        floor = pk.on_floor & in_play
        r = np.sqrt((pos**2).sum(axis=1)) if pk.count else np.zeros(0)
        delivered = np.flatnonzero(floor & (r < p.R_h))
        if not w.get("started"):  # the first step: every floor item starts in the store
            w["started"] = True
            delivered = np.zeros(0, dtype=np.intp)
            self._to_store(sim, np.flatnonzero(floor), in_play)
        elif len(delivered):
            self._to_store(sim, delivered, in_play)
        k = len(delivered)
        dt = sim.dt
        alive = sim.swarm.alive
        x = float(((mem.state != RESTING) & alive).sum())
        rest = float(((mem.state == RESTING) & alive).sum())
        c = mem.count
        c["items_delivered"] += k
        gained, spent = p.C * k, (p.A * x + p.B * rest) * dt
        c["energy_retrieved"] += gained
        c["energy_consumed"] += spent
        a = min(1.0, dt / p.energy_window)
        c["energy_rate"] += a * ((gained - spent) / dt - c["energy_rate"])
        # regrowth: keep the target count of items on the floor of the annulus
        floor = pk.on_floor & in_play
        want = min(food_target(p), pk.count)
        have = int(floor.sum())
        if have > want:  # poorer food: surplus floor items leave
            gone = rng.choice(np.flatnonzero(floor), have - want, replace=False)
            self._to_store(sim, np.sort(gone), in_play)
        elif have < want:
            grow = want - have
            if p.regrow_time > 0:
                grow = int(rng.binomial(grow, min(1.0, dt / p.regrow_time)))
            idle = np.flatnonzero(~in_play)[:grow]
            spots = self._free_spots(sim, len(idle), p, rng, in_play)
            idle = idle[: len(spots)]
            if len(idle):
                sim.physics.place_objects(pk.rows[idle], spots)
                in_play[idle] = True

    @staticmethod
    def _to_store(sim: Simulation, idx: np.ndarray, in_play: np.ndarray) -> None:
        if len(idx) == 0:
            return
        store = np.stack([STORE[0] + STORE_SPACING * idx.astype(float), np.full(len(idx), STORE[1])], axis=1)
        sim.physics.place_objects(sim.pucks.rows[idx], store)
        in_play[idx] = False

    @staticmethod
    def _free_spots(sim: Simulation, k: int, p: ForagingParams, rng: np.random.Generator,
                    in_play: np.ndarray) -> np.ndarray:
        """Up to ``k`` random places in the annulus clear of robots and floor items."""
        if k == 0:
            return np.zeros((0, 2))
        pk = sim.pucks
        rad = float(pk.radii.max())
        hw, hh = sim.half_size
        occupied = [sim.swarm.pos, pk.positions()[pk.on_floor & in_play]]
        clear = [sim.model.radius + rad, 2 * rad]
        out: list[np.ndarray] = []
        for _ in range(20):
            m = 4 * k
            patches = sim.mem.world.get("patches") if p.patches else None
            if patches is not None and len(patches):
                c = patches[rng.integers(0, len(patches), m)]
                rr = p.patch_radius * np.sqrt(rng.uniform(0.0, 1.0, m))
                a = rng.uniform(-math.pi, math.pi, m)
                cand = c + np.stack([rr * np.cos(a), rr * np.sin(a)], axis=1)
            else:
                rr = np.sqrt(rng.uniform(p.R_inner**2, p.R_outer**2, m))
                a = rng.uniform(-math.pi, math.pi, m)
                cand = np.stack([rr * np.cos(a), rr * np.sin(a)], axis=1)
            ok = (np.abs(cand[:, 0]) < hw - rad) & (np.abs(cand[:, 1]) < hh - rad)
            ok &= np.sqrt((cand**2).sum(axis=1)) < min(hw, hh) - rad - 0.01  # round arenas
            for occ, gap in zip([*occupied, np.asarray(out).reshape(-1, 2)], [*clear, 2 * rad], strict=True):
                if len(occ):
                    d = np.sqrt(((cand[:, None, :] - occ[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
                    ok &= d > gap
            good = cand[ok]
            # candidates must also clear each other: keep greedily
            for q in good:
                if len(out) >= k:
                    break
                if all(float(np.hypot(*(q - o))) > 2 * rad for o in out):
                    out.append(q)
            if len(out) >= k:
                break
        return np.asarray(out, dtype=float).reshape(-1, 2)

    # -- metrics ------------------------------------------------------------
    def metrics(self, sim: Simulation, mem: ForagingMemory, params: ForagingParams) -> dict[str, float]:
        alive = sim.swarm.alive
        st = mem.state[alive]
        c = mem.count
        n = max(int(alive.sum()), 1)
        in_play = mem.world.get("in_play")
        food = int((sim.pucks.on_floor & in_play).sum()) if in_play is not None else 0

        def ms(a: np.ndarray) -> tuple[float, float]:
            a = a[alive]
            return (float(a.mean()), float(a.std())) if len(a) else (0.0, 0.0)

        ts, tr, pl = ms(mem.T_s), ms(mem.T_r), ms(mem.P_l)
        return {
            "active_foragers": float((st != RESTING).sum()), "resting": float((st == RESTING).sum()),
            **{f"n_{s}": float((st == k).sum()) for k, s in enumerate(STATES) if k},
            "avoiding": float(mem.avoiding[alive].sum()),
            "items_delivered": c["items_delivered"],
            "delivery_rate_per_robot": c["items_delivered"] / max(sim.time, sim.dt) / n,
            "successes": c["successes"], "failures": c["failures"], "grab_failures": c["grab_failures"],
            "collisions_searching": c["collisions_searching"],
            "food_items": float(food), "food_target": float(food_target(params)),
            "energy_net": c["energy_retrieved"] - c["energy_consumed"], "energy_rate": c["energy_rate"],
            "energy_retrieved": c["energy_retrieved"], "energy_consumed": c["energy_consumed"],
            "nest_energy": self._nest_energy(mem, params),
            "T_s_mean": ts[0], "T_s_std": ts[1], "T_r_mean": tr[0], "T_r_std": tr[1],
            "P_l_mean": pl[0], "P_l_std": pl[1],
        }


register(Foraging)
