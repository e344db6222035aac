"""Trophallaxis-inspired gradients for collective cleaning (001, Sec. 12.5:
Schmickl and Crailsheim; the digest's Sec. 9-13 with its eq. 12.4 fixes).

Every robot carries two virtual nectars, x1 (uphill to the dirt) and x2
(uphill to the dump), updated each step by eq. 12.4 as a discrete,
synchronous update over the robots it can hear (within ``comm_range``, line
of sight: walls, obstacles and barriers block it, sticky patches do not):

    x_i,j^{t+1} = (1 - c_i) x_i,j^t + a_i + sum_k w_jk (x_i,k^t - x_i,j^t)

a_1 while the robot's ground sensor reads dirt (a dirt zone that still holds
particles), a_2 while it stands on a dump; otherwise 0. In each pair the
richer robot donates the fraction w_jk of the difference to the other
(printed D_i; the printed sign is flipped, see the digest). The exchange is
pairwise: each unordered pair moves w (x_k - x_j) from one robot to the
other, summed with ``np.bincount`` over the sparse pairs, so it conserves
nectar exactly (up to float rounding; the ``exchange_error`` metric reports
it). [inferred] Stability needs sum_k w_jk < 1, which a crowd on the dump
breaks at any fixed D: w_jk = min(D_i, 1 / (1 + max(deg_j, deg_k))), a
symmetric weight, so the exchange stays conserving and never overshoots.

Navigation (Fig. 12.13a): every tau_1 steps an unloaded robot turns toward
the neighbour reporting the highest x1, every tau_2 steps (tau_2 << tau_1)
a loaded robot toward the highest x2 (only when that neighbour reports more
than the robot holds: uphill); each robot has its own random phase, and a
robot that just picked or dropped asks at once. Below theta_aggregation (its
own x of the gradient it follows) it walks at random (a new random heading
with probability ``p_turn`` per step). The escape turn of collision
avoidance fires when the largest IR reading exceeds theta_turn_away, higher
for loaded robots than for empty ones (loaded robots tolerate closer
neighbours and keep to their trail). Motion is imprecise: the heading goal
drifts by ``motion_noise`` each step.

Dirt is not a body: a dirt zone holds ``dirt_particles`` particles (a count
per zone, kept in the memory's ``world`` dict). An unloaded robot whose
centre is on a dirt zone with particles left picks one up (a per-robot
``loaded`` flag; when more robots than particles arrive, the lowest rows
win), and a loaded robot on a dump drops it there (a count per dump).
A robot that picks or drops turns back (its heading goal is reversed: not in
the chapter, which gives no turn rule; without it just-unloaded robots clog
the dump). LEDs: red unloaded, blue loaded (Fig. 12.11).

Collective perception (Sec. 12.5.3): with ``pickup`` off robots never load;
they follow x1 and aggregate on the dirt spots, which never run out;
``share_at_spot_0`` / ``_1`` count the robots in circles of ``count_radius``
concentric with the first two dirt zones (the chapter's counting zones,
slightly larger than the largest spot). A robot on a spot stays there (its
motors stop unless it escapes a collision): the chapter's robots "just
aggregated in high densities in the target areas"; with the ascent rule
alone a robot at the peak hears no one higher and drives off.

Gates (Sec. 12.5.4): ``trail_crossings`` counts loaded robots crossing the
perpendicular bisector of the first dirt and dump centres toward the dump,
``trail_left_share`` the share of them that crossed left of the dirt-to-dump
axis (0.5 when none yet): with a wall with two gates on the bisector, the
share of trail traffic through the left gate.

Sticky patches (Sec. 12.5.6): zones of kind "sticky" slow robots, kept in
the behaviour: a robot whose centre is on one has its commanded wheel speeds
scaled by ``sticky_speed`` (the robot's zone is taken after each physics
step, so the first step of a run is not slowed). Adaptive consumption
(eqs. 12.5-12.6): c_2^t = c_2 (1 + k (v_max - v^t) / v_max) with v^t the
robot's measured speed in that step; v_max is by default the forward
speed the robot commanded in that step (``speed_reference``: a robot
turning on the spot is not slowed by the floor; the literal reading, the
top speed, makes every turn and every jam look like a sticky patch); the
prose has unloaded robots adapt (``adapt`` "unloaded"), the Fig. 12.19
caption loaded ones ("all" takes both). Keep c_2 (1 + k) < 1.

``mode``: ``trophallaxis`` (above), ``hop_count`` (the baseline: a robot on
the target has hop count 0, any other the smallest count it hears + 1,
``hop_max`` when it hears none; it turns toward the neighbour with the
lowest count, and walks at random at ``hop_max``), ``random`` (no gradient
following at all: the random-walk baseline). Nectars are updated in every
mode, so maps and metrics compare.

Faulty robots (settable live; one robot id each and/or the fraction of the
robots with the lowest ids): a false-positive robot's dirt sensor reads
dirt all the time (it adds a_1 everywhere, hop count 0 to the dirt, but
cannot pick anything up); a liar reports ``liar_value`` for both nectars
(hop count 0 for both targets) whatever it holds.

Fields: ``x1_map`` / ``x2_map`` (hop mode: ``hop1_map`` / ``hop2_map``, the
lowest count heard), built as the chapter builds its gradient maps (Figs.
12.16, 12.23): for each cell of a grid over the arena, the highest value a
robot placed at its centre would hear from the robots in range with line of
sight (0 where it hears none; hop maps: ``hop_max``), recomputed every
``map_interval`` steps;
``loaded_density`` / ``unloaded_density``, cumulative occupancy of loaded
and of unloaded robots (Fig. 12.12).

The chapter does not give c_i, a_i, D_i, tau, theta, speeds, the arena or the
swarm size (they were evolved in LaRoSim): the defaults here are chosen for
the Jasmine-sized presets and documented in the README.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import Field
from scipy.spatial import cKDTree

from app.behaviours import register
from app.behaviours.base import BLUE, RED, BaseBehaviour, BehaviourParams, steer
from app.sim.fields import DensityGrid
from app.sim.geometry import in_any_zone, segments_cross, zone_contains, zones_of_kind
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.sensors import Pairs, norm, vector_sum, wrap

if TYPE_CHECKING:
    from app.sim.simulation import Simulation

MAP_MAX_CELLS = 64


class TrophallaxisParams(BehaviourParams):
    mode: Annotated[Literal["trophallaxis", "hop_count", "random"], Field(description=(
        "Navigation: 'trophallaxis' (climb x1 / x2, eq. 12.4), 'hop_count' (descend hop counts, the "
        "chapter's baseline) or 'random' (random walk only, the no-information baseline)"))] = "trophallaxis"
    comm_range: Annotated[float, Field(gt=0, le=10, description=(
        "Communication range (m, centre to centre); the chapter's 2-3 robot diameters "
        "(0.09 m = 3 Jasmine diameters)"))] = 0.09
    c1: Annotated[float, Field(ge=0, lt=1, description="c_1: fraction of x1 consumed per step")] = 0.01
    c2: Annotated[float, Field(ge=0, lt=1, description=(
        "c_2 (c_2^min with adaptation): fraction of x2 consumed per step"))] = 0.01
    a1: Annotated[float, Field(ge=0, le=1000, description="a_1: x1 added per step on dirt (nectar units)")] = 1.0
    a2: Annotated[float, Field(ge=0, le=1000, description="a_2: x2 added per step on the dump (nectar units)")] = 1.0
    D1: Annotated[float, Field(ge=0, le=0.5, description=(
        "D_1: fraction of the x1 difference the richer robot of a pair donates per step"))] = 0.2
    D2: Annotated[float, Field(ge=0, le=0.5, description=(
        "D_2: fraction of the x2 difference the richer robot of a pair donates per step"))] = 0.2
    tau1: Annotated[int, Field(ge=1, le=10000, description=(
        "tau_1 (steps): an unloaded robot turns toward the highest x1 heard every tau_1 steps"))] = 30
    tau2: Annotated[int, Field(ge=1, le=10000, description=(
        "tau_2 (steps): a loaded robot turns toward the highest x2 heard every tau_2 steps (tau_2 << tau_1)"))] = 3
    theta_aggregation: Annotated[float, Field(ge=0, le=1e6, description=(
        "Theta^aggregation (nectar units): below it (own x of the gradient followed) the robot walks randomly"))] = 0.05
    theta_turn_away_empty: Annotated[float, Field(ge=0, le=1, description=(
        "Theta_empty^turn_away: IR reading (fraction of the range) above which an unloaded robot escapes"))] = 0.5
    theta_turn_away_loaded: Annotated[float, Field(ge=0, le=1, description=(
        "Theta_loaded^turn_away: IR reading above which a loaded robot escapes (> the empty one)"))] = 0.8
    speed: Annotated[float, Field(gt=0, le=1, description="Wheel speed as a fraction of the model's top speed")] = 1.0
    p_turn: Annotated[float, Field(ge=0, le=1, description=(
        "Random walk: probability per step of a new random heading"))] = 0.05
    motion_noise: Annotated[float, Field(ge=0, le=3.2, description=(
        "Standard deviation (rad) of the heading goal's drift per step (imprecise motion)"))] = 0.05
    dirt_particles: Annotated[int, Field(ge=0, le=100000, description=(
        "Dirt particles per dirt zone at the start (read once, when the run starts)"))] = 40
    pickup: Annotated[bool, Field(description=(
        "Pick up dirt and carry it to the dump; off: collective perception (Sec. 12.5.3), robots only "
        "aggregate on the dirt spots, which never run out"))] = True
    count_radius: Annotated[float, Field(gt=0, le=100, description=(
        "Radius (m) of the counting zones, concentric with the first two dirt zones (share_at_spot_0/1)"))] = 0.1
    sticky_speed: Annotated[float, Field(gt=0, le=1, description=(
        "Speed factor on sticky zones (1 = not sticky; 0.2 = a fifth of the commanded speed)"))] = 0.25
    k: Annotated[float, Field(ge=0, le=1000, description=(
        "k of eq. 12.6: scaling of the adaptive consumption of x2 with slowness (0 off; 10, 35 in the chapter)"))] = 0.0
    adapt: Annotated[Literal["unloaded", "all"], Field(description=(
        "Who adapts c_2 by eq. 12.6: 'unloaded' robots (the prose) or 'all' (the Fig. 12.19 caption adds loaded)"))] \
        = "unloaded"
    speed_reference: Annotated[Literal["commanded", "top"], Field(description=(
        "v^max of eq. 12.6: 'commanded' (the forward speed the robot asked for this step, so turning on the "
        "spot is not slowness; robots asking for less than a fifth of top speed do not adapt) or 'top' "
        "(the model's top speed times speed, literally)"))] = "commanded"
    hop_max: Annotated[int, Field(ge=1, le=100000, description=(
        "hop_count: count of a robot that hears no count (no information: random walk)"))] = 1000
    false_positive_id: Annotated[int, Field(ge=-1, le=10**9, description=(
        "Robot id whose dirt sensor always reads dirt (long-lasting false positive); -1 none"))] = -1
    false_positive_fraction: Annotated[float, Field(ge=0, le=1, description=(
        "Fraction of the robots (lowest ids) with the false-positive dirt sensor"))] = 0.0
    liar_id: Annotated[int, Field(ge=-1, le=10**9, description=(
        "Robot id that reports liar_value for x1 and x2 (hop count 0); -1 none"))] = -1
    liar_fraction: Annotated[float, Field(ge=0, le=1, description=(
        "Fraction of the robots (lowest ids after the false positives) that lie"))] = 0.0
    liar_value: Annotated[float, Field(ge=0, le=1e9, description="x a liar reports (nectar units)")] = 1000.0
    map_interval: Annotated[int, Field(ge=1, le=100000, description=(
        "Steps between recomputations of the gradient maps (x1_map, x2_map)"))] = 50


@dataclass
class TrophallaxisMemory(BehaviourMemory):
    x: np.ndarray  # (N, 2) nectars x1, x2
    hops: np.ndarray  # (N, 2) hop counts to dirt, to dump
    loaded: np.ndarray  # (N,) bool
    goal: np.ndarray  # (N,) heading goal (rad, world)
    phase: np.ndarray  # (N,) offset of the tau schedule
    ask: np.ndarray  # (N,) bool: ask the neighbours this step (just picked or dropped)
    on_sticky: np.ndarray  # (N,) bool, after the last physics step
    forward: np.ndarray  # (N,) forward speed commanded this step (m/s, before the sticky slow-down)
    on_target: np.ndarray  # (N,) bool: on a dirt spot after the last physics step (pickup off: stay)
    world: dict[str, Any] = field(default_factory=dict)  # per-zone counts, accumulators, grids (not per-robot)


def exchange_pairs(pairs: Pairs, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The unordered pairs (a, b), a < b, of directed ``pairs`` and their stability cap
    1 / (1 + max(deg_a, deg_b)): a pair's weight is min(D, cap) (also used by energy_trophallaxis)."""
    one = pairs.i < pairs.j
    a, b = pairs.i[one], pairs.j[one]
    deg = np.bincount(pairs.i, minlength=n)
    return a, b, 1.0 / (1.0 + np.maximum(deg[a], deg[b]))


def exchange(x: np.ndarray, pairs: Pairs, D: np.ndarray | float, n: int) -> np.ndarray:
    """The change of ``x`` (N,) or (N, C) by the pairwise exchange of eq. 12.4:
    in every unordered pair the richer robot gives the fraction w of the
    difference, w = min(D, 1 / (1 + max(deg_a, deg_b))). Sums to zero."""
    if pairs.count == 0 or n == 0:  # before the reshape: (0, -1) is ambiguous for an empty swarm
        return np.zeros(x.shape)
    x2d = x.reshape(n, -1)
    out = np.zeros_like(x2d, dtype=float)
    a, b, cap = exchange_pairs(pairs, n)
    d = np.broadcast_to(np.asarray(D, dtype=float), (x2d.shape[1],))
    for col in range(x2d.shape[1]):  # one per nectar, not per robot
        flow = np.minimum(d[col], cap) * (x2d[b, col] - x2d[a, col])  # from b to a
        out[:, col] = np.bincount(a, weights=flow, minlength=n) - np.bincount(b, weights=flow, minlength=n)
    return out.reshape(x.shape)


def nectar_update(x: np.ndarray, c: np.ndarray, a: np.ndarray, pairs: Pairs, D: np.ndarray | float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 12.4 (12.5 with a per-robot c): (1 - c) x + a + exchange(x). Returns (x', exchange term)."""
    dx = exchange(x, pairs, D, len(x))
    return (1.0 - c) * x + a + dx, dx


def adaptive_consumption(c_min: float, k: float, v: np.ndarray, v_max: float) -> np.ndarray:
    """Eq. 12.6: c^t = c^min (1 + k (v_max - v) / v_max), v clipped to [0, v_max]."""
    v = np.clip(v, 0.0, v_max)
    return c_min * (1.0 + k * (v_max - v) / v_max)


def hop_update(h: np.ndarray, pairs: Pairs, source: np.ndarray, hop_max: int) -> np.ndarray:
    """Hop counts (N, C): 0 on a source, else the smallest count heard + 1, capped at ``hop_max``."""
    n, cols = h.shape
    out = np.full((n, cols), float(hop_max))
    if pairs.count:
        flat = out.reshape(-1)
        for col in range(cols):
            np.minimum.at(flat, pairs.i * cols + col, np.minimum(h[pairs.j, col] + 1.0, hop_max))
    out[source] = 0.0
    return out


def best_neighbour(pairs: Pairs, value: np.ndarray, n: int) -> np.ndarray:
    """For each robot, the pair index of the neighbour with the highest
    ``value`` (one per pair), -1 for robots that hear nobody."""
    best = np.full(n, -1, dtype=np.intp)
    if pairs.count == 0:
        return best
    order = np.lexsort((-value, pairs.i))
    i_sorted = pairs.i[order]
    first = np.r_[True, i_sorted[1:] != i_sorted[:-1]]
    best[i_sorted[first]] = order[first]
    return best


def _faulty_rows(ids: np.ndarray, params: TrophallaxisParams) -> tuple[np.ndarray, np.ndarray]:
    """(false positive, liar) masks over the rows."""
    n = len(ids)
    rank = np.argsort(np.argsort(ids, kind="stable"), kind="stable")
    n_fp = round(params.false_positive_fraction * n)
    n_liar = round(params.liar_fraction * n)
    fp = (rank < n_fp) | (ids == params.false_positive_id)
    liar = ((rank >= n_fp) & (rank < n_fp + n_liar)) | (ids == params.liar_id)
    return fp, liar


def _zones(sim: Simulation, kind: str) -> list[Any]:
    return zones_of_kind(sim.world.zones, kind)


class Trophallaxis(BaseBehaviour):
    NAME = "trophallaxis"
    Params = TrophallaxisParams
    SENSORS = frozenset({"ir", "neighbours"})
    METRICS = ("dirt_remaining", "dirt_delivered", "time_to_clean_s", "loaded_fraction", "mean_x1", "mean_x2",
               "x1_dirt_corr", "x2_dump_corr", "exchange_error", "loaded_on_sticky_share",
               "delivered_dump_0", "delivered_dump_1", "share_at_spot_0", "share_at_spot_1",
               "trail_crossings", "trail_left_share")
    DESCRIPTION = "Virtual-nectar gradients to dirt and dump, collective cleaning (Schmickl & Crailsheim, 001 12.5)"

    def init(self, n: int, params: TrophallaxisParams, rng: np.random.Generator) -> TrophallaxisMemory:
        return TrophallaxisMemory(
            x=np.zeros((n, 2)), hops=np.full((n, 2), float(params.hop_max)), loaded=np.zeros(n, bool),
            goal=rng.uniform(-math.pi, math.pi, n), phase=rng.integers(0, 10000, n),
            ask=np.zeros(n, bool), on_sticky=np.zeros(n, bool), forward=np.zeros(n),
            on_target=np.zeros(n, bool))

    def neighbour_range(self, params: TrophallaxisParams) -> float:
        return params.comm_range

    # -- control ------------------------------------------------------------
    def step(self, obs: Observation, mem: TrophallaxisMemory, params: TrophallaxisParams,
             rng: np.random.Generator) -> Command:
        assert obs.ir is not None and obs.neighbours is not None
        n, m, p = obs.n, obs.model, obs.neighbours
        loaded = mem.loaded
        col = loaded.astype(np.intp)  # 0: follow x1 (to dirt), 1: follow x2 (to dump)
        goal = mem.goal

        if params.mode == "trophallaxis":
            own = mem.x[np.arange(n), col]
            informed = own >= params.theta_aggregation
            value = mem.x[p.j, col[p.i]]
        else:
            own = -mem.hops[np.arange(n), col]
            informed = own > -params.hop_max
            value = -mem.hops[p.j, col[p.i]]
        if params.mode == "random":
            informed = np.zeros(n, bool)

        tau = np.where(loaded, params.tau2, params.tau1)
        due = informed & (((obs.step + mem.phase) % tau == 0) | mem.ask)
        best = best_neighbour(p, value, n)
        has = best >= 0
        uphill = np.zeros(n, bool)
        uphill[has] = value[best[has]] > own[has]
        turn = due & uphill
        goal[turn] = p.bearing[best[turn]]
        mem.ask[:] = False

        wander = ~informed & (rng.random(n) < params.p_turn)
        goal[wander] = rng.uniform(-math.pi, math.pi, int(wander.sum()))
        goal += rng.normal(0.0, params.motion_noise, n) if params.motion_noise > 0 else 0.0

        # escape turn: loaded robots tolerate closer obstacles
        threshold = np.where(loaded, params.theta_turn_away_loaded, params.theta_turn_away_empty)
        escape = obs.ir.max(axis=1, initial=0.0) > threshold
        if escape.any():
            o = vector_sum(obs.ir[escape], np.asarray(m.ir_angles))
            goal[escape] = obs.heading[escape] + np.arctan2(-o[:, 1], -o[:, 0])
        mem.goal = wrap(goal)

        rel = mem.goal - obs.heading
        v = params.speed * m.max_speed
        left, right = steer(np.stack([np.cos(rel), np.sin(rel)], axis=1), v)
        if not params.pickup and params.mode != "random":
            stay = mem.on_target & ~escape
            left[stay] = 0.0
            right[stay] = 0.0
        mem.forward = (left + right) / 2.0
        slow = np.where(mem.on_sticky, params.sticky_speed, 1.0)
        led = np.where(loaded[:, None], np.asarray(BLUE, np.uint8), np.asarray(RED, np.uint8))
        return Command(left=left * slow, right=right * slow, led=led)

    # -- world rules: nectar, pickup and drop ---------------------------------
    def _world(self, sim: Simulation, mem: TrophallaxisMemory, params: TrophallaxisParams) -> dict[str, Any]:
        w = mem.world
        if not w:
            dirt, dumps = _zones(sim, "dirt"), _zones(sim, "dump")
            w.update(dirt=np.full(len(dirt), params.dirt_particles, dtype=np.int64),
                     delivered=np.zeros(len(dumps), dtype=np.int64), clean_at=-1.0, exchange_error=0.0,
                     loaded_steps=0, loaded_sticky_steps=0, crossings=np.zeros(2, dtype=np.int64),
                     loaded_density=DensityGrid(sim.half_size), unloaded_density=DensityGrid(sim.half_size),
                     maps={}, map_step=-1)
        return w

    def post_step(self, sim: Simulation, obs: Observation, mem: TrophallaxisMemory, params: TrophallaxisParams,
                  rng: np.random.Generator) -> None:
        assert obs.neighbours is not None
        w = self._world(sim, mem, params)
        n, pos = obs.n, obs.pos  # sensed where the robots stood when they talked
        alive = obs.alive
        dirt_zones, dump_zones = _zones(sim, "dirt"), _zones(sim, "dump")
        in_dirt = [zone_contains(z, pos) & alive for z in dirt_zones]
        real_dirt = np.zeros(n, bool)
        for z, inside in enumerate(in_dirt):
            if w["dirt"][z] > 0 or not params.pickup:
                real_dirt |= inside
        on_dump = in_any_zone(dump_zones, pos) & alive
        fp, liar = _faulty_rows(sim.swarm.ids, params)
        fp &= alive
        liar &= alive
        senses_dirt = real_dirt | fp

        # eq. 12.4 / 12.5-12.6
        v_top = params.speed * obs.model.max_speed
        v = norm(sim.swarm.pos - pos) / obs.dt
        adapting = ~mem.loaded if params.adapt == "unloaded" else np.ones(n, bool)
        if params.speed_reference == "commanded":
            asked = len(mem.forward) == n
            fwd = mem.forward if asked else np.zeros(n)
            adapting &= fwd > 0.2 * v_top
            rate = np.clip(v / np.maximum(fwd, 1e-9), 0.0, 1.0)  # fraction of the asked speed achieved
        else:
            rate = np.clip(v / v_top, 0.0, 1.0)
        c = np.empty((n, 2))
        c[:, 0] = params.c1
        c[:, 1] = np.where(adapting, adaptive_consumption(params.c2, params.k, rate, 1.0), params.c2)
        np.clip(c, 0.0, 1.0, out=c)
        a = np.stack([params.a1 * senses_dirt, params.a2 * on_dump], axis=1)
        x, dx = nectar_update(mem.x, c, a, obs.neighbours, np.array([params.D1, params.D2]))
        w["exchange_error"] = max(w["exchange_error"], float(np.abs(dx.sum(axis=0)).sum()))
        x[~alive] = 0.0
        x[liar] = params.liar_value
        mem.x = x
        h = hop_update(mem.hops, obs.neighbours, np.zeros((n, 2), bool), params.hop_max)
        h[senses_dirt, 0] = 0.0
        h[on_dump, 1] = 0.0
        h[liar] = 0.0
        h[~alive] = params.hop_max
        mem.hops = h

        # pick up on dirt (particles permitting), drop on the dump
        was_loaded = mem.loaded & alive
        if dirt_zones and dump_zones:  # trail traffic: loaded robots crossing the dirt-dump bisector
            a0, b0 = np.asarray(dirt_zones[0].center, float), np.asarray(dump_zones[0].center, float)
            u, mid = b0 - a0, (a0 + b0) / 2
            now = sim.swarm.pos
            cross = was_loaded & ((pos - mid) @ u < 0) & ((now - mid) @ u >= 0)
            left = (u[0] * (now[:, 1] - mid[1]) - u[1] * (now[:, 0] - mid[0])) > 0
            w["crossings"] += [int((cross & left).sum()), int((cross & ~left).sum())]
        empty = ~mem.loaded & alive
        for z, inside in enumerate(in_dirt if params.pickup else []):
            cand = np.flatnonzero(inside & empty)
            take = cand[: int(min(len(cand), w["dirt"][z]))]
            mem.loaded[take] = True
            mem.ask[take] = True
            mem.goal[take] = wrap(sim.swarm.heading[take] + math.pi)  # turn back, off the dirt
            w["dirt"][z] -= len(take)
            empty[take] = False
        for z, dump in enumerate(dump_zones):
            drop = np.flatnonzero(was_loaded & zone_contains(dump, pos))
            was_loaded[drop] = False
            mem.loaded[drop] = False
            mem.ask[drop] = True
            mem.goal[drop] = wrap(sim.swarm.heading[drop] + math.pi)  # turn back, off the dump
            w["delivered"][z] += len(drop)
        if w["clean_at"] < 0 and len(dirt_zones) and w["dirt"].sum() == 0 and not mem.loaded.any():
            w["clean_at"] = sim.time

        # where the robots are now: sticky zones for the next step, densities, sticky traffic
        now = sim.swarm.pos
        mem.on_sticky = in_any_zone(_zones(sim, "sticky"), now)
        mem.on_target = in_any_zone(dirt_zones, now) if not params.pickup else np.zeros(n, bool)
        ld = mem.loaded & alive
        w["loaded_steps"] += int(ld.sum())
        w["loaded_sticky_steps"] += int((ld & mem.on_sticky).sum())
        w["loaded_density"].add(now[ld])
        w["unloaded_density"].add(now[~mem.loaded & alive])

    # -- measurement -----------------------------------------------------------
    def metrics(self, sim: Simulation, mem: TrophallaxisMemory, params: TrophallaxisParams) -> dict[str, float]:
        w = self._world(sim, mem, params)
        alive = sim.swarm.alive
        pos = sim.swarm.pos[alive]
        x = mem.x[alive]
        dirt = _zones(sim, "dirt")
        delivered = w["delivered"]
        return {
            "dirt_remaining": float(w["dirt"].sum()),
            "dirt_delivered": float(delivered.sum()),
            "time_to_clean_s": float(w["clean_at"]),
            "loaded_fraction": float(mem.loaded[alive].mean()) if alive.any() else 0.0,
            "mean_x1": float(x[:, 0].mean()) if len(x) else 0.0,
            "mean_x2": float(x[:, 1].mean()) if len(x) else 0.0,
            "x1_dirt_corr": _closeness_corr(x[:, 0], pos, _zones(sim, "dirt")),
            "x2_dump_corr": _closeness_corr(x[:, 1], pos, _zones(sim, "dump")),
            "exchange_error": float(w["exchange_error"]),
            "loaded_on_sticky_share": w["loaded_sticky_steps"] / w["loaded_steps"] if w["loaded_steps"] else 0.0,
            "delivered_dump_0": float(delivered[0]) if len(delivered) > 0 else 0.0,
            "delivered_dump_1": float(delivered[1]) if len(delivered) > 1 else 0.0,
            **{f"share_at_spot_{z}": _share_within(pos, dirt, z, params.count_radius) for z in range(2)},
            "trail_crossings": float(w["crossings"].sum()),
            "trail_left_share": float(w["crossings"][0] / w["crossings"].sum()) if w["crossings"].sum() else 0.5,
        }

    def fields(self, sim: Simulation, mem: TrophallaxisMemory, params: TrophallaxisParams) -> dict[str, np.ndarray]:
        w = self._world(sim, mem, params)
        if w["map_step"] < 0 or sim.step_count - w["map_step"] >= params.map_interval:
            w["maps"] = self._maps(sim, mem, params)
            w["map_step"] = sim.step_count
        return {**w["maps"], "loaded_density": w["loaded_density"].grid(),
                "unloaded_density": w["unloaded_density"].grid()}

    def _maps(self, sim: Simulation, mem: TrophallaxisMemory, params: TrophallaxisParams) -> dict[str, np.ndarray]:
        """What a robot at each cell centre would hear: the highest x (lowest hop count)."""
        hw, hh = sim.half_size
        cell = max(params.comm_range / 2, 2 * max(hw, hh) / MAP_MAX_CELLS)
        nx, ny = max(1, round(2 * hw / cell)), max(1, round(2 * hh / cell))
        gx = -hw + (np.arange(nx) + 0.5) * 2 * hw / nx
        gy = -hh + (np.arange(ny) + 0.5) * 2 * hh / ny
        grid = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)  # row-major over (iy, ix)
        rows = np.flatnonzero(sim.swarm.alive)
        hop = params.mode == "hop_count"
        values = -mem.hops[rows] if hop else mem.x[rows]
        out = np.full((len(grid), 2), -float(params.hop_max) if hop else 0.0)
        if len(rows):
            pairs = cKDTree(grid).sparse_distance_matrix(cKDTree(sim.swarm.pos[rows]), params.comm_range,
                                                         output_type="ndarray")
            gi, rj = pairs["i"].astype(np.intp), pairs["j"].astype(np.intp)
            occ = sim.geometry.occluders
            if len(gi) and occ is not None and len(occ):
                ok = ~segments_cross(grid[gi], sim.swarm.pos[rows][rj], occ)
                gi, rj = gi[ok], rj[ok]
            flat = out.reshape(-1)
            for c in range(2):
                np.maximum.at(flat, gi * 2 + c, values[rj, c])
        out = -out if hop else out
        names = ("hop1_map", "hop2_map") if hop else ("x1_map", "x2_map")
        return {names[c]: out[:, c].reshape(ny, nx) for c in range(2)}


def _share_within(pos: np.ndarray, zones: list[Any], z: int, radius: float) -> float:
    """Fraction of the robots within ``radius`` of zone ``z``'s centre (the chapter's counting zone)."""
    if z >= len(zones) or len(pos) == 0:
        return 0.0
    return float((norm(pos - np.asarray(zones[z].center, dtype=float)) <= radius).mean())


def _closeness_corr(x: np.ndarray, pos: np.ndarray, zones: list[Any]) -> float:
    """Pearson correlation of the robots' x with their closeness to the nearest
    zone centre (-distance); 0 when undefined. Positive: x rises toward the zones."""
    if not zones or len(x) < 3:
        return 0.0
    centres = np.asarray([z.center for z in zones], dtype=float)
    d = np.sqrt(((pos[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    if x.std() == 0 or d.std() == 0:
        return 0.0
    return float(np.corrcoef(x, -d)[0, 1])


register(Trophallaxis)
