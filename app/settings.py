"""Every limit and default of the live lab and of batch sweeps, read from environment variables
(``SWARMLAB_<NAME>``), in one object. The README's Limits table lists them."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from app.sim.spec import MAX_ROBOTS


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="SWARMLAB_", extra="ignore")

    host: str = "127.0.0.1"
    api_port: Annotated[int, Field(ge=0, le=65535)] = 8000
    viewer_port: Annotated[int, Field(ge=0, le=65535)] = 8080

    max_sessions: Annotated[int, Field(ge=1, le=256, description="live sessions held at once")] = 8
    max_robots_per_session: Annotated[int, Field(ge=1, le=MAX_ROBOTS, description="robots in one session")] = 2000
    max_steps_per_call: Annotated[int, Field(ge=1, description="steps one POST /step may ask for")] = 10_000
    max_speed: Annotated[float, Field(gt=0, description="largest speed factor (x real time)")] = 1000.0
    default_speed: Annotated[float, Field(gt=0)] = 1.0

    viewer: Annotated[bool, Field(description="start the viser viewer beside the API")] = True
    frame_rate: Annotated[float, Field(gt=0, le=60, description="viewer updates per second, at most")] = 30.0
    stream_budget: Annotated[int, Field(ge=10_000, description="bytes per second per browser, at most")] = 1_000_000
    default_preset: Annotated[str | None, Field(description="a session created at start-up")] = None

    # access and request bounds (app/live/access.py has the token rule)
    admin_token: Annotated[str | None, Field(
        repr=False, min_length=16, description="a token that controls every session and sweep (unset: none)")] = None
    public_read: Annotated[bool, Field(
        description="viewing and reading sessions need no token (false: reading needs one too)")] = True
    cors_origins: Annotated[list[str], Field(
        description="origins allowed cross-origin requests (empty: none, CORS closed)")] = []
    max_body_bytes: Annotated[int, Field(ge=1024, description="largest request body, in bytes")] = 1_000_000
    max_preset_bytes: Annotated[int, Field(ge=256, description="largest custom preset, in bytes of JSON")] = 64_000
    max_custom_presets: Annotated[int, Field(ge=0, le=10_000, description="custom presets stored at once")] = 100

    # batch sweeps (app/sweeps): where their store lives, where runs go, and their limits
    data_dir: Annotated[Path, Field(description="directory of the sweep store (sweeps.sqlite)")] = Path("data")
    sweep_backend: Annotated[Literal["local", "dask"] | None, Field(
        description="where sweep runs go (default: dask when dask_scheduler is set, else local)")] = None
    dask_scheduler: Annotated[str | None, Field(description="Dask scheduler address for the dask backend")] = None
    sweep_workers: Annotated[int, Field(ge=0, le=1024, description="local pool processes (0: one per core)")] = 0
    max_runs_per_sweep: Annotated[int, Field(ge=1, description="runs (grid points x seeds) in one sweep")] = 5000
    max_steps_per_run: Annotated[int, Field(ge=1, description="steps of one sweep run")] = 1_000_000
    max_sweeps_running: Annotated[int, Field(ge=1, le=64, description="sweeps queued or running at once")] = 2
    sweep_retries: Annotated[int, Field(ge=0, le=20, description="re-runs of a run whose worker died")] = 2

    @property
    def backend(self) -> Literal["local", "dask"]:
        """The sweep backend in force: a scheduler address alone chooses Dask."""
        if self.sweep_backend is not None:
            return self.sweep_backend
        return "dask" if self.dask_scheduler else "local"
