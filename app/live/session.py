"""One live session: a Simulation the server holds and runs in a background
thread at a speed factor (x real time, or as fast as it can).

Every change (params, kill, add, barrier, preset) is applied under the
session's lock, so it lands between two steps and is logged by the
simulation with its step. The runner steps in short chunks and releases the
lock between them, so a request never waits longer than one chunk.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

import numpy as np

from app.behaviours import get_behaviour
from app.live.access import new_token
from app.live.errors import Conflict, Invalid, NotFound, validate_params
from app.presets import Preset, PresetError, build_simulation
from app.sim.commands import AddRobots, KillRobots, RemoveBarrier, RemoveRobots, SetParams
from app.sim.simulation import Simulation

log = logging.getLogger(__name__)

CHUNK_SECONDS = 0.02  # longest the runner holds the lock at a time
MAX_LAG_SECONDS = 0.5  # a session that falls further behind real time x speed drops the lag
METRIC_SAMPLES = 20_000  # sampling intervals a session keeps before halving its resolution (app/sim/recorder.py)


@dataclass(frozen=True)
class Snapshot:
    """A copy of what the viewer and ``GET /snapshot`` show, taken between steps."""

    session_id: str
    generation: int  # changes on reset and preset load: static scene must be rebuilt
    step: int
    time: float
    ids: np.ndarray
    pos: np.ndarray
    heading: np.ndarray
    alive: np.ndarray
    led: np.ndarray
    state: np.ndarray | None
    object_pos: np.ndarray
    object_angle: np.ndarray
    object_kinds: tuple[str, ...]  # per object row: "puck" or "box" (puck sets' pucks follow world.objects)
    object_colours: np.ndarray  # per object row: a puck's type / colour
    object_on_floor: np.ndarray  # per object row: False while a robot carries it
    half_size: tuple[float, float]
    barriers: tuple[str, ...]
    status: str


@dataclass
class RunSpec:
    """What a session (re)builds its simulation from."""

    preset: Preset
    seed: int
    params: dict[str, Any] = field(default_factory=dict)
    robots: int | None = None


class Session:
    def __init__(self, session_id: str, spec: RunSpec, *, speed: float | None, max_robots: int,
                 running: bool = True, token: str | None = None) -> None:
        self.id = session_id
        self.token = token or new_token()  # controls this session (app/live/access.py)
        self.created = datetime.now(UTC)
        self.max_robots = max_robots
        self.lock = threading.RLock()
        self._wake = threading.Event()
        self._closed = False
        self.speed = speed  # None: as fast as it can
        self.error: str | None = None
        self.generation = 0
        self.steps_per_second = 0.0
        self.spec = spec
        self.sim = self._build(spec)
        self._objects = self._object_meta(self.sim)
        self.stop_at: int | None = spec.preset.steps
        self.running = running
        self._anchor()
        self._thread = threading.Thread(target=self._loop, name=f"session-{session_id}", daemon=True)
        self._thread.start()

    # -- building -------------------------------------------------------
    def _build(self, spec: RunSpec) -> Simulation:
        robots = spec.robots if spec.robots is not None else spec.preset.world.robots
        if robots > self.max_robots:
            raise Invalid(f"robots: {robots} is above the limit max_robots_per_session={self.max_robots}",
                          ("body", "robots"))
        # checked here first so that a bad override is a 422 naming the field
        validate_params(get_behaviour(spec.preset.behaviour).Params, spec.params, spec.preset.params)
        try:
            sim = build_simulation(spec.preset, seed=spec.seed, robots=spec.robots, overrides=spec.params)
        except (PresetError, ValueError) as e:
            raise Invalid(str(e), ("body",)) from None
        sim.recorder.cap = METRIC_SAMPLES  # a live run may be open-ended: its series stays O(cap)
        return sim

    @staticmethod
    def _object_meta(sim: Simulation) -> tuple[tuple[str, ...], np.ndarray]:
        """Kind and colour of every physics object row; they do not change during a run. The
        pucks of random puck sets come after ``world.objects``, and their colour is their type."""
        n = len(sim.physics.object_radii)
        objs = sim.world.objects
        kinds = tuple(o.kind for o in objs) + ("puck",) * (n - len(objs))
        colours = np.zeros(n, dtype=np.int64)
        colours[: len(objs)] = [o.colour for o in objs]
        if sim.pucks.count:
            colours[sim.pucks.rows] = sim.pucks.types
        return kinds, colours

    def _anchor(self) -> None:
        self._anchor_wall = self._rate_wall = time.perf_counter()
        self._anchor_step = self._rate_step = self.sim.step_count

    # -- the runner -----------------------------------------------------
    @property
    def changes(self) -> tuple[int, int, int]:
        """Changes when anything a viewer draws may have: a step, a live change, a reset or preset load.
        Read without the lock (three ints); a torn read only costs one extra frame."""
        sim = self.sim
        return self.generation, sim.step_count, len(sim.command_log) + sim.command_log_dropped

    @property
    def status(self) -> str:
        if self.error is not None:
            return "failed"
        if self.running:
            return "running"
        if self.stop_at is not None and self.sim.step_count >= self.stop_at:
            return "finished"
        return "paused"

    def _loop(self) -> None:
        while not self._closed:
            if not self.running:
                self._wake.wait(0.25)
                self._wake.clear()
                continue
            with self.lock:
                done = self._run_chunk() if self.running else 0
            # let requests in; when ahead of real time x speed, sleep until the next step is due
            time.sleep(0.001 if done or self.speed is None else min(0.05, self.sim.dt / self.speed))

    def _run_chunk(self) -> int:
        sim = self.sim
        start = time.perf_counter()
        if self.speed is None:
            due = 1 << 30
        else:
            due = self._anchor_step + int((start - self._anchor_wall) * self.speed / sim.dt) - sim.step_count
            if due * sim.dt / self.speed > MAX_LAG_SECONDS:  # cannot keep up: run flat out, do not bank lag
                self._anchor()
                due = max(1, int(MAX_LAG_SECONDS * self.speed / sim.dt))
        done = 0
        try:
            while done < due and time.perf_counter() - start < CHUNK_SECONDS:
                if self.stop_at is not None and sim.step_count >= self.stop_at:
                    self.running = False
                    break
                sim.step()
                done += 1
        except Exception as e:  # a behaviour's bug fails its session, never the server
            log.exception("session %s failed at step %d", self.id, sim.step_count)
            self.error = f"{type(e).__name__}: {e}"
            self.running = False
        now = time.perf_counter()
        if now - self._rate_wall >= 0.5:  # the rate actually achieved, sleeps included
            self.steps_per_second = (sim.step_count - self._rate_step) / (now - self._rate_wall)
            self._rate_wall, self._rate_step = now, sim.step_count
        return done

    # -- control --------------------------------------------------------
    def pause(self) -> None:
        with self.lock:
            self.running = False

    def resume(self) -> None:
        with self.lock:
            if self.error is not None:
                raise Conflict(f"session {self.id} failed ({self.error}); reset it first")
            if self.stop_at is not None and self.sim.step_count >= self.stop_at:
                self.stop_at = None  # resuming a finished run continues it open-ended
            self.running = True
            self._anchor()
        self._wake.set()

    def set_speed(self, speed: float | None) -> None:
        with self.lock:
            self.speed = speed
            self._anchor()

    def step(self, n: int) -> None:
        """Run ``n`` steps now (the caller waits); works paused or running."""
        with self.lock:
            if self.error is not None:
                raise Conflict(f"session {self.id} failed ({self.error}); reset it first")
            try:
                for _ in range(n):
                    self.sim.step()
            except Exception as e:
                self.error = f"{type(e).__name__}: {e}"
                self.running = False
                raise Conflict(f"session {self.id} failed at step {self.sim.step_count}: {self.error}") from None
            self._anchor()

    def reset(self) -> None:
        """Back to step 0 of the same preset, seed and creation overrides (live changes are dropped)."""
        self.load(self.spec)

    def load(self, spec: RunSpec) -> None:
        sim = self._build(spec)  # outside the lock: a bad preset leaves the session as it was
        with self.lock:
            self.spec = spec
            self.sim = sim
            self._objects = self._object_meta(sim)
            self.stop_at = spec.preset.steps
            self.error = None
            self.generation += 1
            self._anchor()

    def set_params(self, values: dict[str, Any]) -> dict[str, Any]:
        with self.lock:
            cls = type(self.sim.params)
            validate_params(cls, values, self.sim.params.model_dump())
            self.sim.apply_now(SetParams(values=dict(values)))
            return self.sim.params.model_dump()

    def add_robots(self, count: int, positions: list[tuple[float, float]], headings: list[float]) -> list[int]:
        with self.lock:
            if self.sim.swarm.n + count > self.max_robots:
                raise Invalid(f"count: {self.sim.swarm.n} + {count} robots is above the limit "
                              f"max_robots_per_session={self.max_robots}", ("body", "count"))
            try:
                entry = self.sim.apply_now(AddRobots(count=count, positions=list(positions), headings=list(headings)))
            except ValueError as e:
                loc = "positions" if str(e).startswith("positions") else "count"
                raise Invalid(str(e), ("body", loc)) from None
            return list(entry["robot_ids"])

    def kill_robot(self, robot_id: int, remove: bool) -> None:
        with self.lock:
            try:
                self.sim.swarm.rows_of([robot_id])
            except KeyError:
                raise NotFound(f"robot {robot_id} not found in session {self.id}") from None
            self.sim.apply_now(RemoveRobots([robot_id]) if remove else KillRobots([robot_id]))

    def remove_barrier(self, barrier_id: str) -> None:
        with self.lock:
            known = {b.id for b in self.sim.world.barriers}
            if barrier_id not in known:
                raise NotFound(f"barrier {barrier_id!r} not found in session {self.id}")
            if barrier_id not in self.sim.barriers:
                raise Conflict(f"barrier {barrier_id!r} was already removed")
            self.sim.apply_now(RemoveBarrier(barrier_id))

    def close(self) -> None:
        self._closed = True
        self.running = False
        self._wake.set()
        self._thread.join(timeout=2.0)

    # -- reading --------------------------------------------------------
    def info(self) -> dict[str, Any]:
        with self.lock:
            sim = self.sim
            return {
                "id": self.id,
                "preset": self.spec.preset.id,
                "behaviour": sim.behaviour.NAME,
                "seed": self.spec.seed,
                "status": self.status,
                "running": self.running,
                "error": self.error,
                "step": sim.step_count,
                "sim_time": sim.time,
                "speed": self.speed,
                "steps_per_second": round(self.steps_per_second, 1) if self.running else 0.0,
                "robots_alive": sim.swarm.n_alive,
                "robots_dead": sim.swarm.n - sim.swarm.n_alive,
                "params": sim.params.model_dump(),
                "barriers": list(sim.barriers),
                "barriers_removed": [b.id for b in sim.world.barriers if b.id not in sim.barriers],
                "created": self.created.isoformat(),
                "generation": self.generation,
            }

    def snapshot(self) -> Snapshot:
        with self.lock:
            sim, sw = self.sim, self.sim.swarm
            obj_pos, obj_angle = sim.physics.object_state()
            kinds, colours = self._objects
            on_floor = np.ones(len(kinds), dtype=bool)
            if sim.pucks.count:
                on_floor[sim.pucks.rows] = sim.pucks.on_floor
            state = getattr(sim.mem, "state", None)
            return Snapshot(
                session_id=self.id, generation=self.generation, step=sim.step_count, time=sim.time,
                ids=sw.ids.copy(), pos=sw.pos.copy(), heading=sw.heading.copy(), alive=sw.alive.copy(),
                led=sw.led.copy(), state=None if state is None else np.asarray(state).copy(),
                object_pos=obj_pos, object_angle=obj_angle, object_kinds=kinds, object_colours=colours,
                object_on_floor=on_floor,
                half_size=sim.half_size, barriers=tuple(sim.barriers), status=self.status,
            )

    def metrics_series(self) -> dict[str, list[float]]:
        with self.lock:
            return self.sim.recorder.series()

    def metrics_csv(self) -> tuple[str, str]:
        """The CSV text and a file name naming the preset, seed and time."""
        with self.lock:
            stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
            name = f"{self.spec.preset.id}_seed{self.spec.seed}_step{self.sim.step_count}_{stamp}.csv"
            return self.sim.recorder.to_csv(), name

    def field_names(self) -> list[str]:
        with self.lock:
            return sorted(self.sim.fields())

    def field(self, name: str) -> tuple[np.ndarray, tuple[float, float]]:
        """The grid of field ``name`` and the arena's half size it spans."""
        with self.lock:
            fields = self.sim.fields()
            half_size = self.sim.half_size
        if name not in fields:
            raise NotFound(f"field {name!r} not found (this session has: {', '.join(sorted(fields))})")
        return fields[name], half_size
