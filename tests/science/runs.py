"""Runs of a preset over several seeds, in parallel, for the science checks."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from app.presets import build_simulation, load_preset


def _one(job: tuple[str, int, int | None, dict[str, Any]]) -> dict[str, Any]:
    preset_id, seed, steps, overrides = job
    preset = load_preset(preset_id)
    sim = build_simulation(preset, seed=seed, overrides=overrides)
    sim.run(preset.steps if steps is None else steps)
    return {"preset": preset_id, "seed": seed, "series": sim.recorder.series(), "final": sim.recorder.last}


def run_many(jobs: list[tuple[str, int, int | None, dict[str, Any]]]) -> list[dict[str, Any]]:
    """Results in job order; runs on as many processes as there are cores."""
    workers = max(1, min(len(jobs), os.cpu_count() or 1))
    with ProcessPoolExecutor(workers) as ex:
        return list(ex.map(_one, jobs))


def at_step(result: dict[str, Any], metric: str, step: int) -> float:
    series = result["series"]
    return float(series[metric][series["step"].index(step)])
