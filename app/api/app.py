"""The FastAPI application: routers under /api/v1, lab errors as HTTP answers,
and (when a viewer hub is given) the viewer pages relayed on the same port."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from typing import Any

from fastapi import APIRouter, FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse

import app as app_pkg
from app.api.deps import Manager
from app.api.limits import BodyLimit
from app.api.routers import behaviours, presets, sessions, sweeps
from app.api.schemas import Health
from app.api.viewer_relay import Hub, viewer_router
from app.live.errors import Invalid, LabError, Unauthorised
from app.live.manager import SessionManager
from app.settings import Settings
from app.sweeps.manager import SweepManager


def lab_error_response(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, LabError)
    body: dict[str, Any]
    if isinstance(exc, Invalid):  # the shape FastAPI gives its own 422s: the field is in loc
        body = {"detail": [{"loc": list(exc.loc), "msg": exc.message, "type": "value_error"}]}
    else:
        body = {"detail": exc.message}
    headers = {"WWW-Authenticate": "Bearer"} if isinstance(exc, Unauthorised) else None
    return JSONResponse(body, status_code=exc.status, headers=headers)


def create_app(settings: Settings | None = None, manager: SessionManager | None = None,
               viewer_hub: Hub | None = None, sweep_manager: SweepManager | None = None) -> FastAPI:
    settings = settings or Settings()
    manager = manager or SessionManager(settings)
    sweep_manager = sweep_manager or SweepManager(settings)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        sweep_manager.start()  # resume sweeps a stopped server left unfinished
        yield
        sweep_manager.close()
        manager.close()

    api = FastAPI(title="Swarm Lab", version=app_pkg.__version__, lifespan=lifespan,
                  description="Live swarm-robotics simulations: sessions, presets, behaviours, metrics; batch sweeps.")
    api.state.settings = settings
    api.state.manager = manager
    api.state.sweeps = sweep_manager
    api.add_exception_handler(LabError, lab_error_response)
    api.add_middleware(BodyLimit, max_bytes=settings.max_body_bytes)
    if settings.cors_origins:  # closed by default: no Access-Control-* header unless origins are configured
        api.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_credentials=False,
                           allow_methods=["GET", "POST", "PUT", "PATCH", "DELETE"],
                           allow_headers=["Authorization", "Content-Type"])

    v1 = APIRouter(prefix="/api/v1")

    @v1.get("/healthz", response_model=Health, tags=["health"])
    def healthz(m: Manager) -> dict[str, object]:
        return {"status": "ok", "version": app_pkg.__version__, "sessions": len(m.list())}

    v1.include_router(behaviours.router)
    v1.include_router(presets.router)
    v1.include_router(sessions.router)
    v1.include_router(sweeps.router)
    api.include_router(v1)

    @api.get("/healthz", response_model=Health, include_in_schema=False)
    def healthz_root(m: Manager) -> dict[str, object]:
        return healthz(m)

    if viewer_hub is not None:
        api.include_router(viewer_router(viewer_hub, manager))
    return api
