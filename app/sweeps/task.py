"""One run of a sweep as data (picklable: it crosses to pool and Dask workers),
and the function that runs it there."""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class RunTask:
    sweep_id: str
    index: int  # unique within the sweep: (sweep_id, index) is the store's key
    preset: str
    seed: int
    steps: int
    metrics_every: int
    params: dict[str, Any] = field(default_factory=dict)  # behaviour Params overrides
    world: dict[str, Any] = field(default_factory=dict)  # robots, arena_size, arena_width, arena_height
    values: dict[str, Any] = field(default_factory=dict)  # the grid point, as the CSV shows it
    attempts: int = 0  # worker deaths so far (kept across restarts)
    preset_data: dict[str, Any] | None = None  # a custom preset's tables (None: the built-in ``preset``)


def run_task(task: RunTask) -> dict[str, Any]:
    """Build the run exactly as a live session would (same preset, seed, overrides) and run it."""
    from app.presets import build_simulation, load_preset, parse_preset
    from app.sweeps.spec import world_with

    t0 = time.perf_counter()
    preset = parse_preset(task.preset_data) if task.preset_data is not None else load_preset(task.preset)
    preset = preset.model_copy(update={"world": world_with(preset.world, task.world),
                                       "metrics_every": task.metrics_every})
    sim = build_simulation(preset, seed=task.seed, overrides=task.params)
    final = sim.run(task.steps)
    return {"final": final, "series": sim.recorder.series(), "wall_s": time.perf_counter() - t0,
            "worker": f"{socket.gethostname()}:{os.getpid()}"}
