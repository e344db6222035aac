"""What a sweep is: a preset, a grid of values (behaviour Params fields and world
fields), seeds, steps and the metrics interval; validated against the
behaviour's Params and the limits, and expanded into one RunTask per
(grid point, seed).

Ready sweeps are TOML files in ``sweeps/`` (e.g. the aggregation thesis'
systematic study); a request names one with ``sweep`` and may override any
of its fields.
"""

from __future__ import annotations

import itertools
import math
import os
import tomllib
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from app.behaviours import get_behaviour
from app.live.custom_presets import custom_dir
from app.live.errors import Invalid, NotFound, validate_params
from app.live.manager import find_preset
from app.presets import SLUG, Preset, builtin_ids, is_slug, preset_tables
from app.settings import Settings
from app.sim.models import MODELS
from app.sim.recorder import MAX_SAMPLES
from app.sim.spec import WorldSpec
from app.sweeps.task import RunTask

SWEEPS_DIR = Path(os.environ.get("SWARMLAB_SWEEPS_DIR", Path(__file__).resolve().parents[2] / "sweeps"))

WORLD_FIELDS = {
    "robots": "robot count",
    "arena_size": "side of a square arena (m); replaces the preset's width/height or coverage",
    "arena_width": "arena width (m)",
    "arena_height": "arena height (m)",
}
"""Grid names that change the world rather than the behaviour's Params."""

MAX_SAMPLES_PER_RUN = MAX_SAMPLES
"""Metric samples one run may keep (steps / metrics_every): every run's series is stored. The
recorder's own cap, so a sweep run's series is never thinned."""

Seed = Annotated[int, Field(ge=0, lt=2**63)]
GridValue = bool | int | float | str


class SweepRequest(BaseModel):
    """A sweep as asked for (REST body, CLI flags or a ready-sweep file)."""

    model_config = ConfigDict(extra="forbid")

    sweep: str | None = Field(None, pattern=SLUG, description="a ready sweep in sweeps/ (e.g. aggregation-systematic); "
                                                              "the other fields override the file's")
    preset: str | None = Field(None, pattern=SLUG, description="the preset every run starts from (built-in or custom)")
    grid: dict[str, list[GridValue]] | None = Field(
        None, description="values per name: any Params field of the preset's behaviour, or robots, arena_size, "
                          "arena_width, arena_height; runs are the product of all lists, times the seeds")
    seeds: Annotated[int, Field(ge=1)] | list[Seed] | None = Field(
        None, description="a count N (seeds 0..N-1, the same placements in every grid point) or a list")
    steps: Annotated[int, Field(ge=1)] | None = Field(None, description="steps of every run (default: the preset's)")
    metrics_every: Annotated[int, Field(ge=1)] | None = Field(
        None, description="metric sampling interval in steps (default: the preset's)")


class SweepSpec(BaseModel):
    """A validated sweep: everything needed to (re)build its runs."""

    model_config = ConfigDict(frozen=True)

    preset: str
    grid: dict[str, list[GridValue]]
    seeds: list[int]
    steps: int
    metrics_every: int
    sweep: str | None = None
    plot: dict[str, str] = {}  # a ready sweep's default plot: metric, param, group
    preset_data: dict[str, Any] | None = None  # a custom preset's tables, kept: workers and restarts need no file

    @property
    def points(self) -> list[dict[str, GridValue]]:
        names = list(self.grid)
        return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*self.grid.values())]

    @property
    def total(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * len(self.seeds)

    def tasks(self, sweep_id: str) -> list[RunTask]:
        """Run index = grid point x seeds, seeds fastest: stable, so a resumed sweep finds its runs."""
        out = []
        for p, values in enumerate(self.points):
            params = {k: v for k, v in values.items() if k not in WORLD_FIELDS}
            world = {k: v for k, v in values.items() if k in WORLD_FIELDS}
            for s, seed in enumerate(self.seeds):
                out.append(RunTask(sweep_id=sweep_id, index=p * len(self.seeds) + s, preset=self.preset,
                                   seed=seed, steps=self.steps, metrics_every=self.metrics_every,
                                   params=params, world=world, values=values, preset_data=self.preset_data))
        return out


def ready_sweeps() -> list[str]:
    return sorted(p.stem for p in SWEEPS_DIR.glob("*.toml") if is_slug(p.stem))


def load_ready_sweep(name: str) -> dict[str, Any]:
    if not is_slug(name):
        raise Invalid(f"sweep: {name[:80]!r} is not a ready sweep's name (a preset-style id)", ("body", "sweep"))
    path = SWEEPS_DIR / f"{name}.toml"
    if name not in ready_sweeps():
        raise NotFound(f"sweep file {name!r} not found (known: {', '.join(ready_sweeps())})", ("body", "sweep"))
    data = tomllib.loads(path.read_text())
    for key in ("id", "description", "reference"):
        data.pop(key, None)
    return data


def world_with(world: WorldSpec, changes: dict[str, Any]) -> WorldSpec:
    """``world`` with the sweep's world fields applied, validated (a ValueError names the field)."""
    if not changes:
        return world
    data = world.model_dump()
    if "robots" in changes:
        data["robots"] = changes["robots"]
    if {"arena_size", "arena_width", "arena_height"} & set(changes):
        w, h = world.arena.size(int(data["robots"]), MODELS[world.robot_model].radius)
        side = changes.get("arena_size")
        data["arena"] = {**data["arena"], "coverage": None,
                         "width": changes.get("arena_width", side if side is not None else w),
                         "height": changes.get("arena_height", side if side is not None else h)}
    return WorldSpec.model_validate(data)


def _check_world_value(name: str, value: Any, settings: Settings) -> None:
    loc = ("body", "grid", name)
    if name == "robots":
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= settings.max_robots_per_session:
            raise Invalid(f"robots: {value!r} must be a whole number in [1, {settings.max_robots_per_session}] "
                          f"(the limit max_robots_per_session)", loc)
    elif isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 1000:
        raise Invalid(f"{name}: {value!r} must be a length in metres in (0, 1000]", loc)


def _preset(name: str, settings: Settings) -> tuple[Preset, dict[str, Any] | None]:
    """The preset, and for a custom one its merged tables (what the runs are built from)."""
    preset = find_preset(name, custom_dir(settings))
    if name in builtin_ids():
        return preset, None
    return preset, preset_tables(name, custom_dir(settings))


def resolve(request: SweepRequest, settings: Settings) -> SweepSpec:
    """Validate a request (ready-sweep file merged under it) into a SweepSpec; Invalid names the field."""
    given = request.model_dump(exclude_none=True)
    plot: dict[str, str] = {}
    if request.sweep is not None:
        base = load_ready_sweep(request.sweep)
        plot = {str(k): str(v) for k, v in base.pop("plot", {}).items()}
        try:
            merged = SweepRequest.model_validate({**base, **given})
        except ValidationError as e:
            err = e.errors()[0]
            raise Invalid(f"sweeps/{request.sweep}.toml: {err['msg']}", ("body", *map(str, err["loc"]))) from None
    else:
        merged = request
    if merged.preset is None:
        raise Invalid("preset: a sweep needs a preset (or a ready sweep that names one)", ("body", "preset"))
    preset, preset_data = _preset(merged.preset, settings)
    params_cls = get_behaviour(preset.behaviour).Params
    grid = dict(merged.grid or {})

    for name, values in grid.items():
        loc = ("body", "grid", name)
        if not values:
            raise Invalid(f"grid.{name}: give at least one value", loc)
        if len(set(map(repr, values))) != len(values):
            raise Invalid(f"grid.{name}: values must be distinct", loc)
        for v in values:
            if name in WORLD_FIELDS:
                _check_world_value(name, v, settings)
            elif name in params_cls.model_fields:
                validate_params(params_cls, {name: v}, preset.params, loc=("body", "grid"))
            else:
                raise Invalid(f"unknown grid parameter {name!r} (behaviour {preset.behaviour}: "
                              f"{', '.join(params_cls.model_fields)}; world: {', '.join(WORLD_FIELDS)})", loc)

    seeds = list(range(merged.seeds)) if isinstance(merged.seeds, int) else list(merged.seeds or [preset.seed])
    if len(set(seeds)) != len(seeds):
        raise Invalid("seeds: must be distinct", ("body", "seeds"))
    steps = merged.steps or preset.steps
    if steps > settings.max_steps_per_run:
        raise Invalid(f"steps: {steps} is above the limit max_steps_per_run={settings.max_steps_per_run}",
                      ("body", "steps"))
    every = merged.metrics_every or preset.metrics_every
    if steps // every > MAX_SAMPLES_PER_RUN:
        raise Invalid(f"metrics_every: {steps} steps every {every} would keep {steps // every} samples per run, above "
                      f"{MAX_SAMPLES_PER_RUN}; sample less often", ("body", "metrics_every"))
    spec = SweepSpec(preset=preset.id, grid=grid, seeds=seeds, steps=steps, metrics_every=every,
                     sweep=request.sweep, plot=plot, preset_data=preset_data)
    if spec.total > settings.max_runs_per_sweep:
        raise Invalid(f"{spec.total} runs (grid points x seeds) is above the limit max_runs_per_sweep="
                      f"{settings.max_runs_per_sweep}", ("body", "grid" if grid else "seeds"))
    # every grid point as a whole (cross-field rules of Params, world fields together)
    for point in spec.points:
        params = {k: v for k, v in point.items() if k not in WORLD_FIELDS}
        validate_params(params_cls, params, preset.params, loc=("body", "grid"))
        world = {k: v for k, v in point.items() if k in WORLD_FIELDS}
        try:
            world_with(preset.world, world)
        except (ValidationError, ValueError) as e:
            first = next(iter(world), "robots")
            raise Invalid(f"grid point {point}: {e}", ("body", "grid", first)) from None
    return spec
