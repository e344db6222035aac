"""Presets: one TOML file per experiment in ``presets/``, validated strictly
(an unknown key or an out-of-range value is an error naming the field), and
turned into a ready-to-run Simulation.

A preset may ``extends = "<other id>"``: it starts from that preset's
tables and overrides what it gives (tables merge key by key).
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from app.behaviours import get_behaviour, registry
from app.sim.commands import AddRobots, Command, KillRobots, RemoveBarrier, SetParams
from app.sim.simulation import RunInfo, ScheduledCommand, Simulation
from app.sim.spec import MAX_ROBOTS, WorldSpec

MAX_STEPS = 10_000_000
"""Longest run one request may ask for (documented in the README)."""

PRESETS_DIR = Path(os.environ.get("SWARMLAB_PRESETS_DIR", Path(__file__).resolve().parents[1] / "presets"))

SLUG = r"^[a-z0-9][a-z0-9-]{0,63}$"
"""A preset id (and a ready sweep's name): the only strings that become file names under presets/."""
_SLUG = re.compile(r"[a-z0-9][a-z0-9-]{0,63}")  # fullmatch: Python's ``$`` would let a trailing newline through


class PresetError(ValueError):
    """A preset that cannot be loaded, with a one-line reason naming the field (``loc``, when known)."""

    def __init__(self, message: str, loc: tuple[str | int, ...] = ()) -> None:
        super().__init__(message)
        self.loc = loc


def is_slug(name: object) -> bool:
    return isinstance(name, str) and _SLUG.fullmatch(name) is not None


def check_slug(name: object, field: str = "preset") -> str:
    """``name`` if it is a well-formed id; PresetError naming ``field`` otherwise (never a path)."""
    if not is_slug(name):
        raise PresetError(f"{field}: {str(name)[:80]!r} is not a preset id (lowercase letters, digits and '-', "
                          "at most 64, starting with a letter or digit)", (field,))
    return str(name)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Event(_Strict):
    """A scheduled change, at a step or at a simulated time (s)."""

    at_step: Annotated[int, Field(ge=0)] | None = None
    at_time: Annotated[float, Field(ge=0)] | None = None
    action: Literal["set_params", "kill_robots", "add_robots", "remove_barrier"]
    params: dict[str, Any] = {}
    robots: list[int] = []
    count: Annotated[int, Field(ge=0, le=MAX_ROBOTS)] = 0
    positions: list[tuple[float, float]] = []
    barrier: str | None = None

    @model_validator(mode="after")
    def _when(self) -> Event:
        if (self.at_step is None) == (self.at_time is None):
            raise ValueError("an event needs exactly one of at_step or at_time")
        return self

    def command(self) -> Command:
        if self.action == "set_params":
            return SetParams(values=dict(self.params))
        if self.action == "kill_robots":
            return KillRobots(robot_ids=list(self.robots))
        if self.action == "add_robots":
            return AddRobots(count=self.count or len(self.positions), positions=list(self.positions))
        if self.barrier is None:
            raise ValueError("remove_barrier needs barrier")
        return RemoveBarrier(barrier_id=self.barrier)


class Expect(_Strict):
    finding: str
    figure: str | None = None


class Preset(_Strict):
    id: Annotated[str, Field(pattern=SLUG)]
    version: Annotated[int, Field(ge=1)]
    behaviour: str
    description: str
    reference: str
    seed: Annotated[int, Field(ge=0, lt=2**63)] = 0
    steps: Annotated[int, Field(ge=1, le=MAX_STEPS)]
    dt: Annotated[float, Field(gt=0, le=1)]
    substeps: Annotated[int, Field(ge=1, le=50)] = 1
    metrics_every: Annotated[int, Field(ge=1)] = 100
    world: WorldSpec
    params: dict[str, Any] = {}
    events: list[Event] = []
    expect: Expect | None = None
    extends: Annotated[str, Field(pattern=SLUG)] | None = None

    @model_validator(mode="after")
    def _behaviour_params(self) -> Preset:
        cls = get_behaviour(self.behaviour)
        cls.Params.model_validate(self.params)
        return self

    def resolved_params(self) -> BaseModel:
        return get_behaviour(self.behaviour).Params.model_validate(self.params)


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read(preset_id: str, custom_dir: Path | None) -> tuple[dict[str, Any], str]:
    """The file's tables and its name: a built-in TOML in presets/, else a custom JSON in ``custom_dir``."""
    check_slug(preset_id)  # from here on the id is safe as a file name
    path = PRESETS_DIR / f"{preset_id}.toml"
    if path.is_file():
        try:
            return tomllib.loads(path.read_text()), path.name
        except tomllib.TOMLDecodeError as e:
            raise PresetError(f"{path.name}: {e}") from None
    custom = custom_dir / f"{preset_id}.json" if custom_dir is not None else None
    if custom is not None and custom.is_file():
        try:
            data = json.loads(custom.read_text()).get("preset")
        except FileNotFoundError:  # deleted between the listing and the read
            raise PresetError(f"unknown preset {preset_id!r} (see `swarmlab presets`)") from None
        except (OSError, ValueError, AttributeError):
            data = None
        if not isinstance(data, dict):
            raise PresetError(f"{custom.name}: not a stored custom preset")
        return data, custom.name
    raise PresetError(f"unknown preset {preset_id!r} (see `swarmlab presets`)")


def _raw(preset_id: str, seen: tuple[str, ...] = (), custom_dir: Path | None = None) -> dict[str, Any]:
    if preset_id in seen:
        raise PresetError(f"preset {preset_id!r} extends itself")
    data, name = _read(preset_id, custom_dir)
    parent = data.get("extends")
    if parent:
        if not is_slug(parent):
            raise PresetError(f"{name}: extends: {str(parent)[:80]!r} is not a preset id", ("extends",))
        base = _raw(parent, (*seen, preset_id))  # built-ins only: a custom preset extends a built-in one
        base.pop("expect", None)
        data = _merge(base, data)
    return data


def preset_tables(preset_id: str, custom_dir: Path | None = None) -> dict[str, Any]:
    """A preset's tables as read, ``extends`` merged in (a sweep keeps a custom preset's this way)."""
    return _raw(preset_id, custom_dir=custom_dir)


def merged(data: dict[str, Any]) -> dict[str, Any]:
    """A preset's tables with its ``extends`` (a built-in preset) merged under them."""
    parent = data.get("extends")
    if not parent:
        return dict(data)
    if not is_slug(parent):
        raise PresetError(f"extends: {str(parent)[:80]!r} is not a preset id", ("extends",))
    if parent not in builtin_ids():
        raise PresetError(f"extends: unknown built-in preset {parent!r}", ("extends",))
    base = _raw(parent, (str(data.get("id")),))
    base.pop("expect", None)
    return _merge(base, data)


def format_validation_error(e: ValidationError, prefix: str = "") -> str:
    err = e.errors()[0]
    loc = ".".join(str(p) for p in err["loc"])
    return f"{prefix}{loc}: {err['msg']}" if loc else f"{prefix}{err['msg']}"


def parse_preset(data: dict[str, Any], name: str = "preset") -> Preset:
    """Validate a preset's (merged) tables; PresetError names the field, in its message and its ``loc``."""
    behaviour, params = data.get("behaviour"), data.get("params", {})
    if isinstance(behaviour, str) and behaviour in registry() and isinstance(params, dict):
        params_cls = get_behaviour(behaviour).Params  # checked first, so the error names the parameter
        unknown = sorted(set(params) - set(params_cls.model_fields))
        if unknown:
            raise PresetError(f"{name}: params.{unknown[0]}: unknown parameter for behaviour {behaviour} "
                              f"(known: {', '.join(params_cls.model_fields)})", ("params", unknown[0]))
        try:
            params_cls.model_validate(params)
        except ValidationError as e:
            raise PresetError(format_validation_error(e, f"{name}: params."),
                              ("params", *e.errors()[0]["loc"])) from None
    try:
        return Preset.model_validate(data)
    except ValidationError as e:
        raise PresetError(format_validation_error(e, f"{name}: "), tuple(e.errors()[0]["loc"])) from None
    except ValueError as e:
        raise PresetError(f"{name}: {e}") from None


def load_preset(preset_id: str, custom_dir: Path | None = None) -> Preset:
    """A built-in preset, or a custom one from ``custom_dir`` (``<data_dir>/presets``, see app/live/custom_presets)."""
    data = _raw(preset_id, custom_dir=custom_dir)
    name = f"{preset_id}.toml" if (PRESETS_DIR / f"{preset_id}.toml").is_file() else f"{preset_id}.json"
    if data.get("id") != preset_id:
        raise PresetError(f"{name}: id must be {preset_id!r}, got {data.get('id')!r}")
    return parse_preset(data, name)


def builtin_ids() -> list[str]:
    return sorted(p.stem for p in PRESETS_DIR.glob("*.toml") if is_slug(p.stem))


def custom_ids(custom_dir: Path | None) -> list[str]:
    if custom_dir is None or not custom_dir.is_dir():
        return []
    builtin = set(builtin_ids())
    return sorted(p.stem for p in custom_dir.glob("*.json") if is_slug(p.stem) and p.stem not in builtin)


def preset_ids(custom_dir: Path | None = None) -> list[str]:
    """Built-in ids, then the custom ones in ``custom_dir`` (if given)."""
    return builtin_ids() + custom_ids(custom_dir)


def list_presets(custom_dir: Path | None = None) -> list[Preset]:
    return [load_preset(i, custom_dir) for i in preset_ids(custom_dir)]


def build_simulation(preset: Preset, *, seed: int | None = None, robots: int | None = None,
                     overrides: dict[str, Any] | None = None) -> Simulation:
    """A Simulation of ``preset`` with optional seed, robot count and parameter overrides."""
    world = preset.world
    if robots is not None:
        if not 0 <= robots <= MAX_ROBOTS:
            raise PresetError(f"robots: must be between 0 and {MAX_ROBOTS}")
        world = WorldSpec.model_validate({**world.model_dump(), "robots": robots})
    params_cls = get_behaviour(preset.behaviour).Params
    values = {**preset.params, **(overrides or {})}
    unknown = sorted(set(values) - set(params_cls.model_fields))
    if unknown:
        raise PresetError(f"unknown parameter {unknown[0]!r} for behaviour {preset.behaviour} "
                          f"(known: {', '.join(params_cls.model_fields)})")
    try:
        params = params_cls.model_validate(values)
    except ValidationError as e:
        raise PresetError(format_validation_error(e)) from None
    behaviour = get_behaviour(preset.behaviour)()
    schedule = []
    for ev in preset.events:
        step = ev.at_step if ev.at_step is not None else round((ev.at_time or 0.0) / preset.dt)
        schedule.append(ScheduledCommand(step=step, command=ev.command()))
    return Simulation(
        world, behaviour, params, seed=preset.seed if seed is None else seed, dt=preset.dt,
        substeps=preset.substeps, metrics_every=preset.metrics_every, schedule=schedule,
        info=RunInfo(preset_id=preset.id, preset_version=preset.version,
                     extra={"reference": preset.reference}),
    )


__all__ = ["SLUG", "Preset", "PresetError", "build_simulation", "builtin_ids", "check_slug", "custom_ids", "is_slug",
           "list_presets", "load_preset", "merged", "parse_preset", "preset_ids", "preset_tables",
           "registry"]
