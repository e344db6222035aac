"""The run loop: one world, one behaviour, one seed.

Each step: apply due commands (live changes and scheduled events), sense,
let the behaviour decide, clamp and drive the motors through physics, apply
the behaviour's world rules, record metrics every k steps.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydantic import BaseModel

import app
from app.sim import camera, light, sensors
from app.sim.commands import AddRobots, Command, KillRobots, RemoveBarrier, RemoveRobots, SetParams, describe
from app.sim.fields import DensityGrid
from app.sim.geometry import build_static_geometry
from app.sim.interface import PUCK_SENSORS, Behaviour, Observation
from app.sim.models import get_model
from app.sim.pair_index import PairIndex
from app.sim.physics import PhysicsWorld
from app.sim.placement import free_positions
from app.sim.pucks import PuckWorld
from app.sim.range_bearing import receive as receive_messages
from app.sim.recorder import Recorder
from app.sim.spec import MAX_ROBOTS, WorldSpec
from app.sim.swarm import Swarm

COMMON_METRICS = ("robots_alive",)
MAX_COMMAND_LOG = 1_000
"""Live changes a run logs at most; past that the oldest half is dropped (and counted in the
metadata), so a live session that takes changes for days keeps a bounded log."""


@dataclass
class ScheduledCommand:
    step: int
    command: Command


@dataclass
class Timings:
    """Wall time spent in each part of the step (seconds, cumulative)."""

    physics: float = 0.0
    sensing: float = 0.0
    behaviour: float = 0.0
    other: float = 0.0
    steps: int = 0

    def split(self) -> dict[str, float]:
        total = self.physics + self.sensing + self.behaviour + self.other
        return {k: (getattr(self, k) / total if total else 0.0) for k in ("physics", "sensing", "behaviour", "other")}


@dataclass
class RunInfo:
    """What identifies a run, for the metadata JSON."""

    preset_id: str = "custom"
    preset_version: int = 0
    extra: dict[str, Any] = field(default_factory=dict)


class Simulation:
    def __init__(self, world: WorldSpec, behaviour: Behaviour, params: BaseModel, *, seed: int,
                 dt: float, substeps: int = 1, metrics_every: int = 100,
                 schedule: list[ScheduledCommand] | None = None, info: RunInfo | None = None) -> None:
        self.world = world
        self.behaviour = behaviour
        self.params = params
        self.seed = seed
        self.dt = dt
        self.substeps = substeps
        self.info = info or RunInfo()
        self.model = get_model(world.robot_model)
        seq = np.random.SeedSequence(seed)
        self.rng_place, self.rng_behaviour, self.rng_sensors, self.rng_world = (
            np.random.default_rng(s) for s in seq.spawn(4)
        )
        w, h = world.arena.size(world.robots, self.model.radius)
        self.half_size = (w / 2.0, h / 2.0)
        self.geometry = build_static_geometry(world, self.half_size)
        self.physics = PhysicsWorld(world, self.half_size, self.model, dt, substeps)
        self.barriers = [b.id for b in world.barriers]
        self.swarm = Swarm()
        self.pair_index = PairIndex()
        self.density = DensityGrid(self.half_size)
        # pucks (objects of kind "puck" and random puck sets), their types and the grippers;
        # pucks are round: IR sees them like robots (boxes are left to the box-pushing issue)
        self.pucks = PuckWorld(world, self.physics, self.geometry, self.rng_place, self.model, dt)
        self._puck_rows = self.pucks.rows
        self._puck_radii = self.pucks.radii
        self.step_count = 0
        self.timings = Timings()
        self.command_log: list[dict[str, Any]] = []
        self.command_log_dropped = 0
        self._queue: deque[Command] = deque()
        self._schedule = sorted(schedule or [], key=lambda s: s.step)
        self.mem = behaviour.init(0, params, self.rng_behaviour)
        self._place_initial()
        self.recorder = Recorder(COMMON_METRICS + behaviour.METRICS, metrics_every)
        self.recorder.record(0, 0.0, self.metrics())

    # -- construction ---------------------------------------------------
    def _place_initial(self) -> None:
        p = self.world.placement
        n = self.world.robots
        if p.mode == "positions":
            pos = np.asarray(p.positions[:n], dtype=float).reshape(-1, 2)
        else:
            pos = free_positions(n, self.rng_place, self.geometry, self.model.radius, *self._occupied(),
                                 region=p.region)
        if p.headings:
            head = np.resize(np.asarray(p.headings, dtype=float), n)
        else:
            head = self.rng_place.uniform(-math.pi, math.pi, n)
        self._append_robots(pos, head)

    def _occupied(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres and radii of the bodies a new robot must not overlap: robots and movable objects."""
        obj_pos, _ = self.physics.object_state()
        obj_r = np.asarray(self.physics.object_radii, dtype=float)
        return (np.vstack([self.swarm.pos, obj_pos.reshape(-1, 2)]),
                np.concatenate([np.full(self.swarm.n, self.model.radius), obj_r]))

    def _append_robots(self, pos: np.ndarray, head: np.ndarray) -> np.ndarray:
        n_before = self.swarm.n
        ids = self.swarm.append(pos, head)
        self.physics.add_robots(pos, head)
        new_mem = self.behaviour.init(len(pos), self.params, self.rng_behaviour)
        if n_before == 0:
            self.mem = new_mem
        else:
            self.mem.extend(new_mem, n_before)
        return ids

    # -- live changes ---------------------------------------------------
    @property
    def time(self) -> float:
        return self.step_count * self.dt

    def validate_params(self, values: dict[str, Any]) -> BaseModel:
        """The current params with ``values`` applied; raises pydantic's
        ValidationError (naming the field) on unknown names or bad values."""
        merged = {**self.params.model_dump(), **values}
        unknown = sorted(set(values) - set(type(self.params).model_fields))
        if unknown:
            raise KeyError(f"unknown parameter {unknown[0]!r} for behaviour {self.behaviour.NAME}")
        return type(self.params).model_validate(merged)

    def submit(self, cmd: Command) -> None:
        """Queue a live change; it is checked now and applied before the next step."""
        self.check(cmd)
        self._queue.append(cmd)

    def apply_now(self, cmd: Command) -> dict[str, Any]:
        """Check and apply a live change at once (the caller is between steps);
        returns its command-log entry (for AddRobots, with the new ids)."""
        self.check(cmd)
        return self._apply(cmd)

    def check(self, cmd: Command) -> None:
        """Raise KeyError (unknown id or name) or ValueError / ValidationError (bad value)."""
        if isinstance(cmd, SetParams):
            self.validate_params(cmd.values)
        elif isinstance(cmd, KillRobots | RemoveRobots):
            self.swarm.rows_of(cmd.robot_ids)
        elif isinstance(cmd, AddRobots):
            if cmd.count < 1 or self.swarm.n + cmd.count > MAX_ROBOTS:
                raise ValueError(f"count must be between 1 and {MAX_ROBOTS - self.swarm.n}")
            if cmd.positions:
                p = np.asarray(cmd.positions, dtype=float).reshape(-1, 2)
                hw, hh = self.half_size
                r = self.model.radius
                if len(p) != cmd.count:
                    raise ValueError(f"positions: {len(p)} given for count {cmd.count}")
                if not np.all(np.isfinite(p)) or np.any(np.abs(p) > [hw - r, hh - r]):
                    raise ValueError(f"positions: outside the arena (|x| <= {hw - r:.3f}, |y| <= {hh - r:.3f} m)")
        elif isinstance(cmd, RemoveBarrier) and cmd.barrier_id not in self.barriers:
            raise KeyError(f"unknown barrier {cmd.barrier_id!r}")

    def _apply(self, cmd: Command) -> dict[str, Any]:
        entry = {"step": self.step_count, **describe(cmd)}
        if isinstance(cmd, SetParams):
            self.params = self.validate_params(cmd.values)
        elif isinstance(cmd, KillRobots):
            rows = self.swarm.rows_of(cmd.robot_ids)
            self.swarm.alive[rows] = False
            self.swarm.led[rows] = 0
        elif isinstance(cmd, RemoveRobots):
            # ids queued twice, or removed since, are skipped rather than failing the step
            known = set(self.swarm.ids.tolist())
            present = sorted({i for i in cmd.robot_ids if i in known})
            if present:
                n_before = self.swarm.n
                gone = self.swarm.rows_of(present)
                keep = np.setdiff1d(np.arange(n_before), gone)
                self.swarm.keep(keep)
                self.physics.remove_robots(gone)
                self.mem.keep(keep, n_before)
                self.pair_index = PairIndex(self.pair_index.skin)  # rows moved: the cache is stale
            entry["removed"] = present
        elif isinstance(cmd, AddRobots):
            k = cmd.count
            if cmd.positions:
                pos = np.asarray(cmd.positions[:k], dtype=float).reshape(-1, 2)
            else:
                pos = free_positions(k, self.rng_place, self.geometry, self.model.radius, *self._occupied())
            if cmd.headings:
                head = np.resize(np.asarray(cmd.headings, dtype=float), len(pos))
            else:
                head = self.rng_place.uniform(-math.pi, math.pi, len(pos))
            entry["robot_ids"] = self._append_robots(pos, head).tolist()
        elif isinstance(cmd, RemoveBarrier) and cmd.barrier_id in self.barriers:
            self.barriers.remove(cmd.barrier_id)
            self.geometry.remove_barrier(cmd.barrier_id)
            self.physics.remove_barrier(cmd.barrier_id)
        self.command_log.append(entry)
        if len(self.command_log) > MAX_COMMAND_LOG:
            drop = len(self.command_log) - MAX_COMMAND_LOG // 2
            del self.command_log[:drop]
            self.command_log_dropped += drop
        return entry

    # -- the loop -------------------------------------------------------
    def observe(self) -> Observation:
        sw = self.swarm
        obs = Observation(step=self.step_count, time=self.time, dt=self.dt, model=self.model,
                          pos=sw.pos, heading=sw.heading, alive=sw.alive)
        want = self.behaviour.SENSORS
        if "ir" in want or "ir_robot" in want:
            pucks = None
            if len(self._puck_rows) and self.world.ir_sees_pucks:
                floor = self.pucks.on_floor  # a carried puck is in the gripper, not an obstacle
                pucks = (self.physics.object_state()[0][self._puck_rows][floor], self._puck_radii[floor])
            obs.ir, obs.ir_robot = sensors.ir_proximity(
                sw.pos, sw.heading, sw.alive, self.model, self.geometry, self.rng_sensors, extra_circles=pucks,
                robot_channel="ir_robot" in want, index=self.pair_index)
        if "sound" in want:
            obs.sound = sensors.sound(sw.pos, sw.heading, sw.alive, self.model, index=self.pair_index)
        if "neighbours" in want:
            obs.neighbours = sensors.neighbour_pairs(sw.pos, sw.alive, self.behaviour.neighbour_range(self.params),
                                                     self.geometry.occluders, index=self.pair_index)
        if want & light.SENSORS:
            light.sense(self, obs, want)
        if "ground" in want:
            obs.ground = sensors.ground(sw.pos, self.world.zones)
        if "messages" in want:
            emit = self.behaviour.emitters(self.mem, self.params)
            obs.messages = receive_messages(sw.pos, sw.heading, sw.alive, emit, self.geometry.occluders,
                                            index=self.pair_index)
        if want & PUCK_SENSORS:
            self._observe_pucks(obs, want)
        return obs

    def _observe_pucks(self, obs: Observation, want: frozenset[str]) -> None:
        sw, pk = self.swarm, self.pucks
        if "puck_contact" in want:
            obs.puck_contact = np.where(sw.alive, pk.contact(sw.pos, sw.heading), -1)
            obs.puck_contact_type = np.where(obs.puck_contact >= 0, pk.types[np.maximum(obs.puck_contact, 0)]
                                             if pk.count else -1, -1)
        if "carrying" in want:
            obs.carrying = pk.carried_type(sw.carrying)
        if "scoop" in want:
            n = sw.n
            obs.scoop = np.resize(pk.scoop_force, n) if len(pk.scoop_force) == n else np.zeros(n)
            obs.scoop_pucks = np.resize(pk.scoop_pucks, n) if len(pk.scoop_pucks) == n else np.zeros(n, np.int64)
        if "camera" in want:
            if self.world.camera is None:
                obs.camera = camera.empty_view()
            else:
                idx, ppos, ptype = pk.floor()
                obs.camera = camera.view(sw.pos, sw.heading, sw.alive, idx, ppos, ptype, self.world.camera,
                                         self.geometry.occluders)

    def step(self) -> None:
        t0 = time.perf_counter()
        while self._schedule and self._schedule[0].step <= self.step_count:
            self._queue.append(self._schedule.pop(0).command)
        while self._queue:
            self._apply(self._queue.popleft())
        t1 = time.perf_counter()
        obs = self.observe()
        t2 = time.perf_counter()
        cmd = self.behaviour.step(obs, self.mem, self.params, self.rng_behaviour)
        t3 = time.perf_counter()
        sw, m = self.swarm, self.model
        left = np.where(sw.alive, np.clip(cmd.left, -m.max_speed, m.max_speed), 0.0)
        right = np.where(sw.alive, np.clip(cmd.right, -m.max_speed, m.max_speed), 0.0)
        self.physics.step((left + right) / 2.0, (right - left) / m.wheel_base)
        before = sw.pos
        sw.pos, sw.heading = self.physics.robot_state()
        t4 = time.perf_counter()
        sw.travelled += sensors.norm(sw.pos - before)
        self.density.add(sw.pos[sw.alive])
        if cmd.led is not None:
            sw.led = np.where(sw.alive[:, None], cmd.led, 0).astype(np.uint8)
        if self.pucks.gripper is not None:
            self.pucks.after_physics(cmd, sw)
        self.step_count += 1
        self.behaviour.post_step(self, obs, self.mem, self.params, self.rng_world)
        if self.recorder.due(self.step_count):
            self.recorder.record(self.step_count, self.time, self.metrics())
        t5 = time.perf_counter()
        tm = self.timings
        tm.physics += t4 - t3
        tm.sensing += t2 - t1
        tm.behaviour += t3 - t2
        tm.other += (t1 - t0) + (t5 - t4)
        tm.steps += 1

    def run(self, steps: int, progress: Any = None) -> dict[str, float]:
        for _ in range(steps):
            self.step()
            if progress is not None:
                progress.update(1)
        self.recorder.record(self.step_count, self.time, self.metrics())
        return self.recorder.last

    def metrics(self) -> dict[str, float]:
        return {"robots_alive": float(self.swarm.n_alive),
                **self.behaviour.metrics(self, self.mem, self.params)}

    def fields(self) -> dict[str, np.ndarray]:
        """Every field of this run: the core's robot density and the behaviour's own."""
        return {"robot_density": self.density.grid(), **self.behaviour.fields(self, self.mem, self.params)}

    def metadata(self) -> dict[str, Any]:
        return {
            "preset_id": self.info.preset_id,
            "preset_version": self.info.preset_version,
            "seed": self.seed,
            "steps": self.step_count,
            "dt": self.dt,
            "substeps": self.substeps,
            "behaviour": self.behaviour.NAME,
            "params": self.params.model_dump(),
            "world": self.world.model_dump(),
            "app_version": app.__version__,
            "command_log": self.command_log,
            **({"command_log_dropped": self.command_log_dropped} if self.command_log_dropped else {}),
            **self.info.extra,
        }
