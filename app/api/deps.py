"""Typed dependencies shared by the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.live.manager import SessionManager
from app.live.session import Session
from app.settings import Settings


def get_manager(request: Request) -> SessionManager:
    manager: SessionManager = request.app.state.manager
    return manager


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


Manager = Annotated[SessionManager, Depends(get_manager)]


def get_session(session_id: str, manager: Manager) -> Session:
    return manager.get(session_id)


SessionDep = Annotated[Session, Depends(get_session)]
