"""Every limit and default of the live lab, read from environment variables
(``SWARMLAB_<NAME>``), in one object. The README's Limits table lists them."""

from __future__ import annotations

from typing import Annotated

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
