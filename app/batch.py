"""Headless runs of presets over seeds and overrides, on a local process pool.

The science checks and the study report use it; batch sweeps over REST and
CLI (a later issue) are meant to build on it.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from app.presets import build_simulation, load_preset


@dataclass(frozen=True)
class Job:
    preset: str
    seed: int
    steps: int | None = None  # None: the preset's
    overrides: dict[str, Any] = field(default_factory=dict)


def run_job(job: Job) -> dict[str, Any]:
    """One run; returns the job, the metric series and the final metrics."""
    preset = load_preset(job.preset)
    sim = build_simulation(preset, seed=job.seed, overrides=job.overrides)
    sim.run(preset.steps if job.steps is None else job.steps)
    return {"preset": job.preset, "seed": job.seed, "overrides": job.overrides,
            "series": sim.recorder.series(), "final": sim.recorder.last}


def run_many(jobs: list[Job], workers: int | None = None) -> list[dict[str, Any]]:
    """Results in job order, on ``workers`` processes (default: one per core)."""
    n = max(1, min(len(jobs), workers or os.cpu_count() or 1))
    if n == 1:
        return [run_job(j) for j in jobs]
    with ProcessPoolExecutor(n) as ex:
        return list(ex.map(run_job, jobs))


def at_step(result: dict[str, Any], metric: str, step: int) -> float:
    series = result["series"]
    return float(series[metric][series["step"].index(step)])
