"""Energy trophallaxis (001, Sec. 12.5.8-12.5.9, configuration 3: the
chapter's proposal, a thought experiment with no data; digest Sec. 14).
Built on the information trophallaxis of Sec. 12.5 (``trophallaxis.py``),
with the virtual nectar x replaced by a real energy budget E per robot:

- every alive robot consumes ``consumption`` (energy units per second)
  every step, a fixed amount ("subtracting c_i"), never more than it holds;
  a robot working on a zone of kind ``work`` (the working site: any robot
  there that is not seeking energy; seekers only pass through, as the
  chapter's workers "leave the working area" below theta_recharge) spends
  ``work_power`` more: that is the work done, the energy the site consumes;
- energy is gained only on a charging station (a zone of kind ``dock``):
  ``charge_power`` per second, up to the capacity ``E_max`` (the a_i term);
- neighbours within ``transfer_range`` pass energy from the richer to the
  poorer (the real counterpart of D_i (x_k - x_j)): in every unordered pair
  the richer robot gives w (E_rich - E_poor), w = min(D, 1 / (1 + the larger
  degree)) as in ``trophallaxis.exchange`` (so no robot overshoots its
  neighbours and energy never goes negative). Each transfer adds to one robot
  what it takes from the other: the swarm's energy changes by exactly
  (charged - consumed) per step (``conservation_error`` reports the largest
  float residue of any step);
- the order within a step: transfer, then consumption, then charging (on the
  positions after the physics step).

The signal (honest): each robot's LED blinks at f(E) = ``blink_max`` E /
E_max (Hz): an empty robot's LED is dark, a full one blinks at ``blink_max``
(keep it at most 1 / (2 dt) for the blinking to show in the viewer: 5 Hz at
0.1 s steps). The LED is on in the first half of each blink cycle (a per-robot
phase advanced by f dt each step), in the colour of the robot's state: blue
charging, yellow working, red seeking energy, green rich.
Receivers read their neighbours' blink frequencies within ``comm_range``
(line of sight, as trophallaxis senses neighbours: one sparse pair read,
vectorised). With ``signal`` "honest" the LED is driven by the battery, so
what a robot shows is its real energy by construction. "claimed" is the
counterfactual the chapter argues against: the LED shows a software value,
and a liar (``liar_id`` / ``liar_fraction``, as in trophallaxis) shows
``liar_energy`` whatever it holds. A liar configured under the honest signal
has no way to make its claim: the setting changes nothing
(``liar_claim_error``: the largest |shown - real| energy of any liar, 0).

Navigation (Sec. 12.5.8): a robot that falls below theta_recharge (the
digest's OCR fix of the printed ">=") seeks energy until it holds
theta_recharge + ``recharge_margin`` (0: the chapter's rule, no hysteresis;
the margin is this lab's addition, see the README for what it changes).
Every ``tau`` steps (a per-robot phase) a seeking robot turns toward the
neighbour blinking fastest, any other toward the one blinking slowest; with
``follow`` "relative" only if that neighbour blinks faster (slower) than the
robot's own battery would make it blink (uphill, downhill), with "absolute"
only if it blinks faster (slower) than f(theta_recharge) (the "high" and
"low" frequencies of the text read as fixed levels). A robot with no such
neighbour walks at random (a new heading with probability ``p_turn`` per step);
``mode`` "random" walks at random always (the no-signal baseline: energy is
still charged, spent and passed on). "The less energy a robot has, the slower
it will move": speed x (min_speed + (1 - min_speed) E / E_max), and an empty
robot stands still until a neighbour gives it energy. The escape turn of
collision avoidance fires when the largest IR reading exceeds
``theta_turn_away``. A robot on a station stays there while charging (below
``charge_until`` E_max); with ``work_hold`` a robot working on the working
site stays there. Both are docked: they do not escape.

Measurement. Every robot's energy carries a tracer: the part that came from
a station (``q``, charged energy; transfers carry it in proportion, and
consumption takes it in proportion, a well-mixed battery). Per robot the
behaviour keeps whether it ever stood on a station (``visited``), so
``work_from_station_never_charged`` is station energy spent on the working
site by robots that had never visited a station: energy that reached the
work through other robots. ``work_flow`` is the rate of station energy spent
on the working site (units/s, an exponential average with time constant
``flow_window``). Trails: ``trail_density`` (field) is the cumulative
occupancy of robots off stations and working sites; ``trail_contrast`` is
its mean per cell on the corridor from the first station to the first
working site (``corridor_width`` wide) over its mean per cell off the
corridor, both at 20-80% of the station-to-work distance from the station:
1 where no direction is preferred (a crowd around the station is not a
trail), above 1 where robots use the corridor. ``axis_position`` is the
robots' median position on the line from the station (0) to the working
site (1): its swings show a swarm that commutes as one crowd. ``rich_density`` /
``hungry_density`` are the cumulative occupancies of robots not seeking /
seeking energy (the counterpart of Fig. 12.12's loaded / unloaded).

The chapter gives no numbers for any of this; the defaults are chosen for the
Jasmine-sized presets (those of trophallaxis-cleaning) and documented in the
README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from app.behaviours import register
from app.behaviours.base import BLUE, GREEN, OFF, RED, YELLOW, BaseBehaviour, BehaviourParams, steer
from app.behaviours.trophallaxis import best_neighbour, exchange_pairs
from app.sim.fields import DensityGrid
from app.sim.geometry import in_any_zone, zone_contains, zones_of_kind
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import Pairs, vector_sum, wrap

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

CORRIDOR_SPAN = (0.2, 0.8)  # the middle of the station-work centre line (fractions), clear of queues at the zones


class EnergyTrophallaxisParams(BehaviourParams):
    mode: Annotated[Literal["blink", "random"], Field(description=(
        "Navigation: 'blink' (hungry robots toward fast blinkers, rich toward slow, Sec. 12.5.8) or 'random' "
        "(random walk only, the no-signal baseline)"))] = "blink"
    follow: Annotated[Literal["relative", "absolute"], Field(description=(
        "Which neighbours count: 'relative' (any neighbour blinking faster / slower than the robot's own battery "
        "would) or 'absolute' (a hungry robot follows only neighbours blinking faster than f(theta_recharge), a "
        "rich one only slower)"))] = "relative"
    signal: Annotated[Literal["honest", "claimed"], Field(description=(
        "What the LED shows: 'honest' (driven by the battery: the real energy) or 'claimed' (a software value: "
        "liars show liar_energy; the counterfactual)"))] = "honest"
    E_max: Annotated[float, Field(gt=0, le=1e6, description="Battery capacity (energy units)")] = 100.0
    E0: Annotated[float, Field(ge=0, le=1e6, description=(
        "Energy of every robot at the start and of robots added later (energy units, <= E_max)"))] = 60.0
    theta_recharge: Annotated[float, Field(ge=0, le=1e6, description=(
        "Theta^recharge (energy units, <= E_max): below it a robot seeks fast blinkers, at or above it slow ones"))] \
        = 30.0
    consumption: Annotated[float, Field(ge=0, le=1e6, description=(
        "Energy every alive robot consumes (energy units per second)"))] = 0.2
    work_power: Annotated[float, Field(ge=0, le=1e6, description=(
        "Extra energy a robot working on the working site spends (energy units per second)"))] = 5.0
    charge_power: Annotated[float, Field(ge=0, le=1e6, description=(
        "Energy a robot on a charging station gains (energy units per second, up to E_max)"))] = 40.0
    charge_until: Annotated[float, Field(gt=0, le=1, description=(
        "A robot on a station stays (docked, charging) until its energy reaches this fraction of E_max"))] = 0.95
    recharge_margin: Annotated[float, Field(ge=0, le=1e6, description=(
        "Hysteresis (energy units): a robot that fell below theta_recharge seeks energy until it holds "
        "theta_recharge + recharge_margin (at most E_max); 0: the chapter's rule"))] = 10.0
    D: Annotated[float, Field(ge=0, le=0.5, description=(
        "D: fraction of the energy difference the richer robot of a pair gives per step (capped at "
        "1 / (1 + the larger degree))"))] = 0.2
    transfer_range: Annotated[float, Field(gt=0, le=10, description=(
        "Range of an energy transfer (m, centre to centre; 0.045 = 1.5 Jasmine diameters)"))] = 0.045
    comm_range: Annotated[float, Field(gt=0, le=10, description=(
        "Range at which a robot sees a neighbour's LED (m, centre to centre, line of sight)"))] = 0.09
    blink_max: Annotated[float, Field(gt=0, le=100, description=(
        "Blink frequency of a full robot (Hz); f(E) = blink_max E / E_max"))] = 2.0
    tau: Annotated[int, Field(ge=1, le=10000, description=(
        "tau (steps): a robot turns toward the chosen blinker every tau steps"))] = 5
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed of a full robot (fraction of top speed)")] \
        = 1.0
    min_speed: Annotated[float, Field(ge=0, le=1, description=(
        "Speed of an almost empty robot as a fraction of a full one's (an empty robot stands still)"))] = 0.3
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "Random walk: probability per step of a new random heading"))] = 0.05
    motion_noise: Annotated[float, Field(ge=0, le=3.2, description=(
        "Standard deviation (rad) of the heading goal's drift per step (imprecise motion)"))] = 0.05
    theta_turn_away: Annotated[float, Field(ge=0, le=1, description=(
        "IR reading (fraction of the range) above which a robot escapes"))] = 0.6
    work_hold: Annotated[bool, Field(description=(
        "A robot working on the working site (not seeking energy) stays there"))] = True
    liar_id: Annotated[int, Field(ge=-1, le=10**9, description=(
        "Robot id configured to claim liar_energy whatever it holds; -1 none"))] = -1
    liar_fraction: Annotated[float, Field(ge=0, le=1, description=(
        "Fraction of the robots (lowest ids) configured to lie"))] = 0.0
    liar_energy: Annotated[float, Field(ge=0, le=1e6, description=(
        "Energy a liar claims (energy units, <= E_max); shown only with signal 'claimed'"))] = 100.0
    corridor_width: Annotated[float, Field(gt=0, le=100, description=(
        "Width (m) of the station-to-work corridor of trail_contrast"))] = 0.15
    flow_window: Annotated[float, Field(gt=0, le=1e6, description=(
        "Time constant (s) of the work_flow average"))] = 20.0

    @model_validator(mode="after")
    def _within_capacity(self) -> EnergyTrophallaxisParams:
        for name in ("E0", "theta_recharge", "liar_energy"):
            if getattr(self, name) > self.E_max:
                raise ValueError(f"{name} ({getattr(self, name)}) exceeds E_max ({self.E_max})")
        return self

    @property
    def theta_full(self) -> float:
        """The energy a seeking robot seeks until it holds."""
        return min(self.theta_recharge + self.recharge_margin, self.E_max)


@dataclass
class EnergyTrophallaxisMemory(BehaviourMemory):
    energy: np.ndarray  # (N,) energy E (units)
    q: np.ndarray  # (N,) the part of E that came from a station (tracer)
    shown: np.ndarray  # (N,) the energy the LED shows (its blink frequency)
    visited: np.ndarray  # (N,) bool: ever stood on a station
    seeking: np.ndarray  # (N,) bool: fell below theta_recharge and holds less than theta_full (hungry)
    goal: np.ndarray  # (N,) heading goal (rad, world)
    phase: np.ndarray  # (N,) offset of the tau schedule
    blink: np.ndarray  # (N,) blink phase (cycles)
    on_station: np.ndarray  # (N,) bool, after the last physics step
    on_work: np.ndarray  # (N,) bool, after the last physics step
    world: dict[str, Any] = field(default_factory=dict)  # accumulators and grids (not per-robot)


def blink_frequency(energy: np.ndarray, params: EnergyTrophallaxisParams) -> np.ndarray:
    """The LED's blink frequency (Hz) for an energy: rises linearly from 0 (empty) to blink_max (full)."""
    return params.blink_max * np.clip(energy, 0.0, None) / params.E_max


def transfer(e: np.ndarray, q: np.ndarray, pairs: Pairs, D: float) -> tuple[np.ndarray, np.ndarray, float]:
    """One step of energy trophallaxis over ``pairs``: (dE, dq, energy moved).
    In each unordered pair the richer robot gives min(D, cap) of the difference;
    the station tracer ``q`` travels in the donor's proportion q / E."""
    n = len(e)
    if pairs.count == 0 or n == 0:
        return np.zeros(n), np.zeros(n), 0.0
    a, b, cap = exchange_pairs(pairs, n)
    flow = np.minimum(D, cap) * (e[b] - e[a])  # from b to a (negative: from a to b)
    share = np.divide(q, e, out=np.zeros(n), where=e > 0)
    carried = flow * np.where(flow > 0, share[b], share[a])
    de: np.ndarray = np.bincount(a, weights=flow, minlength=n) - np.bincount(b, weights=flow, minlength=n)
    dq: np.ndarray = np.bincount(a, weights=carried, minlength=n) - np.bincount(b, weights=carried, minlength=n)
    return de, dq, float(np.abs(flow).sum())


def _liar_rows(ids: np.ndarray, params: EnergyTrophallaxisParams) -> np.ndarray:
    rank = np.argsort(np.argsort(ids, kind="stable"), kind="stable")
    return (rank < round(params.liar_fraction * len(ids))) | (ids == params.liar_id)


def _in_kind(sim: Simulation, kind: str, pos: np.ndarray) -> np.ndarray:
    return in_any_zone(zones_of_kind(sim.world.zones, kind), pos)


class EnergyTrophallaxis(BaseBehaviour):
    NAME = "energy_trophallaxis"
    Params = EnergyTrophallaxisParams
    SENSORS = frozenset({"ir", "neighbours"})
    METRICS = ("mean_energy", "energy_std", "energy_total", "hungry_fraction", "charging_fraction",
               "working_fraction", "depleted_fraction", "visited_fraction", "charged_total", "consumed_total",
               "transferred_total", "work_energy", "work_from_station", "work_from_station_never_charged",
               "never_charged_work_share", "work_flow", "conservation_error", "trail_contrast", "axis_position",
               "liar_claim_error")
    DESCRIPTION = ("Real energy budgets passed to poorer neighbours, honest LED blinking by energy, trails between "
                   "charging stations and a working site (Schmickl & Crailsheim's proposal, 001 12.5.8)")

    def init(self, n: int, params: EnergyTrophallaxisParams, rng: np.random.Generator) -> EnergyTrophallaxisMemory:
        return EnergyTrophallaxisMemory(
            energy=np.full(n, params.E0), q=np.zeros(n), shown=np.full(n, params.E0), visited=np.zeros(n, bool),
            seeking=np.full(n, params.theta_recharge > params.E0),
            goal=rng.uniform(-math.pi, math.pi, n), phase=rng.integers(0, 10000, n), blink=rng.random(n),
            on_station=np.zeros(n, bool), on_work=np.zeros(n, bool))

    def neighbour_range(self, params: EnergyTrophallaxisParams) -> float:
        return max(params.comm_range, params.transfer_range)

    # -- control ------------------------------------------------------------
    def step(self, obs: Observation, mem: EnergyTrophallaxisMemory, params: EnergyTrophallaxisParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.neighbours is not None
        n, m = obs.n, obs.model
        e = mem.energy
        hungry = mem.seeking
        goal = mem.goal
        seen = obs.neighbours.within(params.comm_range)
        if params.mode == "blink":
            # hungry robots climb the blink frequency, rich ones descend it: one sign flip
            sign = np.where(hungry, 1.0, -1.0)
            value = sign[seen.i] * blink_frequency(mem.shown, params)[seen.j]  # the LEDs they see
            own = sign * blink_frequency(e, params)  # what its own battery would show
            if params.follow == "absolute":  # only 'high' (hungry) or 'low' (rich) blinkers count
                cut = sign[seen.i] * blink_frequency(np.asarray(params.theta_recharge), params)
                value = np.where(value > cut, value, -np.inf)
            best = best_neighbour(seen, value, n)
            has = best >= 0
            better = np.zeros(n, bool)
            better[has] = value[best[has]] > own[has]
            turn = better & ((obs.step + mem.phase) % params.tau == 0)
            goal[turn] = seen.bearing[best[turn]]
            wander = ~better
        else:
            wander = np.ones(n, bool)
        wander &= rng.random(n) < params.p_turn
        goal[wander] = rng.uniform(-math.pi, math.pi, int(wander.sum()))
        if params.motion_noise > 0:
            goal += rng.normal(0.0, params.motion_noise, n)

        escape = obs.ir.max(axis=1, initial=0.0) > params.theta_turn_away
        if escape.any():
            o = vector_sum(obs.ir[escape], np.asarray(m.ir_angles))
            goal[escape] = obs.heading[escape] + np.arctan2(-o[:, 1], -o[:, 0])
        mem.goal = wrap(goal)

        rel = mem.goal - obs.heading
        left, right = steer(np.stack([np.cos(rel), np.sin(rel)], axis=1), 1.0)
        level = np.clip(e / params.E_max, 0.0, 1.0)
        v = params.speed * m.max_speed * (params.min_speed + (1.0 - params.min_speed) * level)
        v[e <= 0] = 0.0
        charging = mem.on_station & (e < params.charge_until * params.E_max)
        working = mem.on_work & ~hungry & params.work_hold
        v[charging | working] = 0.0  # docked: charging or working

        # the LED blinks at the frequency of the energy it shows, in the colour of the state
        mem.blink = (mem.blink + blink_frequency(mem.shown, params) * obs.dt) % 1.0
        state = np.where(charging, 0, np.where(working, 1, np.where(hungry, 2, 3)))
        led = np.asarray((BLUE, YELLOW, RED, GREEN), np.uint8)[state]
        led[(mem.blink >= 0.5) | (mem.shown <= 0)] = OFF
        return Command(left=left * v, right=right * v, led=led)

    # -- world rules: transfer, consumption, charging ---------------------------
    def _world(self, sim: Simulation, mem: EnergyTrophallaxisMemory,
               params: EnergyTrophallaxisParams) -> dict[str, Any]:
        w = mem.world
        if not w:
            w.update(charged=0.0, consumed=0.0, transferred=0.0, work=0.0, work_station=0.0, work_never=0.0,
                     flow=0.0, error=0.0, claim_error=0.0, trail=DensityGrid(sim.half_size),
                     rich=DensityGrid(sim.half_size), hungry=DensityGrid(sim.half_size))
        return w

    def post_step(self, sim: Simulation, obs: Observation, mem: EnergyTrophallaxisMemory,
                  params: EnergyTrophallaxisParams, rng: np.random.Generator) -> None:
        assert obs.neighbours is not None
        w = self._world(sim, mem, params)
        alive, dt = obs.alive, obs.dt
        e, q = mem.energy.copy(), mem.q.copy()
        total_before = float(e.sum())

        # trophallaxis: richer to poorer, among the robots that stood in range when they sensed
        de, dq, moved = transfer(e, q, obs.neighbours.within(params.transfer_range), params.D)
        e += de
        q += dq
        np.clip(q, 0.0, e, out=q)  # the tracer is a label: float residue never leaves e

        # consumption: a fixed amount, more on the working site, never more than held
        now = sim.swarm.pos
        on_station = _in_kind(sim, "dock", now) & alive
        on_work = _in_kind(sim, "work", now) & alive
        base = params.consumption * dt * alive
        extra = params.work_power * dt * (on_work & ~mem.seeking)  # seekers only pass through
        want = base + extra
        used = np.minimum(want, np.maximum(e, 0.0))
        work = np.divide(used * extra, want, out=np.zeros_like(used), where=want > 0)
        share = np.divide(q, e, out=np.zeros_like(e), where=e > 0)
        station_work = work * share
        e -= used
        q -= used * share
        np.clip(q, 0.0, np.maximum(e, 0.0), out=q)

        # charging on a station, up to the capacity
        gain = np.where(on_station, np.clip(np.minimum(params.charge_power * dt, params.E_max - e), 0.0, None), 0.0)
        e += gain
        q += gain

        charged, consumed = float(gain.sum()), float(used.sum())
        w["error"] = max(w["error"], abs(float(e.sum()) - total_before - (charged - consumed)))
        w["charged"] += charged
        w["consumed"] += consumed
        w["transferred"] += moved
        w["work"] += float(work.sum())
        w["work_station"] += float(station_work.sum())
        w["work_never"] += float(station_work[~mem.visited].sum())
        w["flow"] += (float(station_work.sum()) / dt - w["flow"]) * min(1.0, dt / params.flow_window)

        mem.energy, mem.q = e, q
        mem.visited |= on_station
        mem.seeking = (e < params.theta_recharge) | (mem.seeking & (e < params.theta_full))
        mem.on_station, mem.on_work = on_station, on_work
        shown = e.copy()
        liar = _liar_rows(sim.swarm.ids, params) & alive
        if params.signal == "claimed":  # a software LED: a liar shows what it likes
            shown[liar] = params.liar_energy
        mem.shown = shown
        if liar.any():
            w["claim_error"] = max(w["claim_error"], float(np.abs(shown[liar] - e[liar]).max()))
        sim.swarm.energy = e.copy()  # the core's per-robot energy column, for snapshots

        off_zones = alive & ~on_station & ~on_work
        w["trail"].add(now[off_zones])
        rich = alive & ~mem.seeking
        w["rich"].add(now[rich])
        w["hungry"].add(now[alive & ~rich])

    # -- measurement -----------------------------------------------------------
    def metrics(self, sim: Simulation, mem: EnergyTrophallaxisMemory,
                params: EnergyTrophallaxisParams) -> dict[str, float]:
        w = self._world(sim, mem, params)
        alive = sim.swarm.alive
        e = mem.energy[alive]
        k = max(len(e), 1)
        return {
            "mean_energy": float(e.mean()) if len(e) else 0.0,
            "energy_std": float(e.std()) if len(e) else 0.0,
            "energy_total": float(mem.energy.sum()),
            "hungry_fraction": float(mem.seeking[alive].sum() / k),
            "charging_fraction": float(mem.on_station[alive].sum() / k),
            "working_fraction": float(mem.on_work[alive].sum() / k),
            "depleted_fraction": float((e <= 0).sum() / k),
            "visited_fraction": float(mem.visited[alive].sum() / k),
            "charged_total": w["charged"],
            "consumed_total": w["consumed"],
            "transferred_total": w["transferred"],
            "work_energy": w["work"],
            "work_from_station": w["work_station"],
            "work_from_station_never_charged": w["work_never"],
            "never_charged_work_share": w["work_never"] / w["work_station"] if w["work_station"] > 0 else 0.0,
            "work_flow": w["flow"],
            "conservation_error": w["error"],
            "trail_contrast": trail_contrast(sim, w["trail"], params.corridor_width),
            "axis_position": axis_position(sim, sim.swarm.pos[alive]),
            "liar_claim_error": w["claim_error"],
        }

    def fields(self, sim: Simulation, mem: EnergyTrophallaxisMemory,
               params: EnergyTrophallaxisParams) -> dict[str, np.ndarray]:
        w = self._world(sim, mem, params)
        return {"trail_density": w["trail"].grid(), "rich_density": w["rich"].grid(),
                "hungry_density": w["hungry"].grid()}


def axis_position(sim: Simulation, pos: np.ndarray) -> float:
    """Median position of the robots along the line from the first station's centre
    (0) to the first working site's (1); 0 without both or without robots."""
    docks, works = zones_of_kind(sim.world.zones, "dock"), zones_of_kind(sim.world.zones, "work")
    if not docks or not works or len(pos) == 0:
        return 0.0
    a, b = np.asarray(docks[0].center, float), np.asarray(works[0].center, float)
    u = b - a
    return float(np.median((pos - a) @ u / float(u @ u)))


def trail_contrast(sim: Simulation, grid: DensityGrid, width: float) -> float:
    """Occupancy per cell on the corridor from the first station to the first working
    site over occupancy per cell off it, both at the same distances from the station
    (the middle ``CORRIDOR_SPAN`` of the centre distance) and off the zones, so that a
    crowd around the station alone does not count as a trail. 1: no preferred
    direction; 0 before any count or without a station and a working site."""
    docks, works = zones_of_kind(sim.world.zones, "dock"), zones_of_kind(sim.world.zones, "work")
    counts = grid.counts
    if not docks or not works or counts.sum() == 0:
        return 0.0
    hw, hh = sim.half_size
    gx = -hw + (np.arange(grid.nx) + 0.5) * 2 * hw / grid.nx
    gy = -hh + (np.arange(grid.ny) + 0.5) * 2 * hh / grid.ny
    cells = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)  # row-major over (iy, ix), as counts
    free = np.ones(len(cells), bool)
    for z in docks + works:
        free &= ~zone_contains(z, cells)
    a, b = np.asarray(docks[0].center, float), np.asarray(works[0].center, float)
    u = b - a
    length = float(np.sqrt(u @ u))
    r = np.sqrt(((cells - a) ** 2).sum(axis=1)) / length
    off = np.abs((cells - a) @ np.array([-u[1], u[0]])) / length
    band = free & (r >= CORRIDOR_SPAN[0]) & (r <= CORRIDOR_SPAN[1])
    on = band & (off <= width / 2) & ((cells - a) @ u > 0)
    rest = band & ~on
    if not on.any() or not rest.any():
        return 0.0
    mean_rest = counts[rest].mean()
    return float(counts[on].mean() / mean_rest) if mean_rest > 0 else 0.0


register(EnergyTrophallaxis)
