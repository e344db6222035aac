"""Request and response models of the API, one family per resource. They are
the OpenAPI contract; limits that come from Settings are checked in the
session layer and answered with 422 naming the field and the limit."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.presets import SLUG

Speed = Annotated[float, Field(gt=0, allow_inf_nan=False)] | Literal["max"]
Seed = Annotated[int, Field(ge=0, lt=2**63)]
PresetId = Annotated[str, Field(pattern=SLUG, description="preset id (GET /presets): a-z, 0-9 and '-', at most 64")]


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ErrorPublic(BaseModel):
    detail: str


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    sessions: int


class BehaviourSummary(BaseModel):
    name: str
    description: str
    sensors: list[str]
    metrics: list[str]


class BehaviourDetail(BehaviourSummary):
    params_schema: dict[str, Any] = Field(description="JSON schema of the behaviour's Params")
    defaults: dict[str, Any]


class PresetSummary(BaseModel):
    id: str
    custom: bool = Field(False, description="posted over the API (POST /presets), not a file in presets/")
    version: int
    behaviour: str
    description: str
    reference: str
    robot_model: str
    robots: int
    steps: int
    dt: float


class PresetDetail(PresetSummary):
    seed: int
    substeps: int
    metrics_every: int
    world: dict[str, Any]
    params: dict[str, Any] = Field(description="the preset's params, defaults resolved")
    events: list[dict[str, Any]]
    expect: dict[str, Any] | None


class CustomPresetCreate(_Request):
    id: PresetId
    preset: dict[str, Any] = Field(description="the same keys as a preset TOML file (id may be left out); "
                                               "extends may name a built-in preset",
                                   examples=[{"extends": "random-walk", "version": 1, "description": "mine",
                                              "params": {"p_turn": 0.1}}])


class CustomPresetCreated(PresetDetail):
    token: str = Field(description="may delete this preset: 'Authorization: Bearer <token>'")


class SessionCreate(_Request):
    preset: PresetId
    seed: Seed | None = Field(None, description="defaults to the preset's seed")
    params: dict[str, Any] = Field(default_factory=dict, description="overrides of the behaviour's params")
    robots: Annotated[int, Field(ge=0)] | None = Field(None, description="robot count instead of the preset's")
    speed: Speed | None = Field(None, description='x real time, or "max"; defaults to the setting default_speed')
    running: bool = Field(True, description="start running at once (false: created paused)")


class PresetLoad(_Request):
    preset: PresetId
    seed: Seed | None = None
    params: dict[str, Any] = Field(default_factory=dict)
    robots: Annotated[int, Field(ge=0)] | None = None


class SessionPublic(BaseModel):
    id: str
    preset: str
    behaviour: str
    seed: int
    status: Literal["running", "paused", "finished", "failed"]
    running: bool
    error: str | None
    step: int
    sim_time: float = Field(description="simulated seconds")
    speed: float | Literal["max"]
    steps_per_second: float
    robots_alive: int
    robots_dead: int
    params: dict[str, Any]
    barriers: list[str] = Field(description="barriers still standing")
    barriers_removed: list[str]
    created: str
    generation: int = Field(description="changes on reset and preset load")
    viewer_url: str = Field(description="the session's viewer page on this server")


class SessionCreated(SessionPublic):
    """The answer to POST /sessions: the only place the control token is shown."""

    token: str = Field(description="the session's control token: send it as 'Authorization: Bearer <token>'")
    control_url: str = Field(description="the viewer link that gives a browser control: /viewer/<id>/?token=<token>")


class StepRequest(_Request):
    n: Annotated[int, Field(ge=1, description="steps to run now (limit: max_steps_per_call)")] = 1


class SpeedRequest(_Request):
    speed: Speed


class RobotsAdd(_Request):
    count: Annotated[int, Field(ge=1)] = 1
    positions: list[tuple[float, float]] = Field(
        default_factory=list, description="one (x, y) in metres per robot; empty: random free places")
    headings: list[float] = Field(default_factory=list, description="radians; empty: random")


class RobotsAdded(BaseModel):
    ids: list[int]


class RobotKilled(BaseModel):
    robot_id: int
    removed: bool


class MetricsSeries(BaseModel):
    names: list[str]
    series: dict[str, list[float]] = Field(description="step, time_s and each metric, one list per column")


class ObjectPublic(BaseModel):
    kind: str
    x: float
    y: float
    angle: float
    colour: int = Field(description="a puck's type")
    on_floor: bool = Field(description="false while a robot carries it")


class SnapshotPublic(BaseModel):
    step: int
    time: float
    generation: int
    status: str
    ids: list[int]
    x: list[float]
    y: list[float]
    heading: list[float]
    alive: list[bool]
    led: list[tuple[int, int, int]]
    state: list[int] | None
    objects: list[ObjectPublic]
    barriers: list[str]


class FieldPublic(BaseModel):
    name: str
    nx: int
    ny: int
    extent: tuple[float, float, float, float] = Field(description="xmin, xmax, ymin, ymax (m)")
    values: list[list[float]] = Field(description="values[iy][ix], row 0 at ymin")


class SweepPublic(BaseModel):
    id: str
    state: Literal["running", "done", "cancelled", "error"]
    error: str | None
    backend: str
    preset: str
    sweep: str | None = Field(description="the ready sweep it came from, if any")
    grid: dict[str, list[Any]]
    seeds: list[int]
    steps: int
    metrics_every: int
    runs_total: int
    runs_done: int
    runs_failed: int = Field(description="runs that raised, or whose worker died more than sweep_retries times")
    runs_pending: int
    created: float = Field(description="Unix time")
    elapsed_s: float
    eta_s: float | None = Field(description="estimated seconds left, from this server's rate so far")


class SweepCreated(SweepPublic):
    """The answer to POST /sweeps: the only place the sweep's token is shown."""

    token: str = Field(description="may cancel this sweep: 'Authorization: Bearer <token>'")
