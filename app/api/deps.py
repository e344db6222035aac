"""Typed dependencies shared by the routers: the manager, the settings, the
caller's token, and sessions resolved by id then checked by the token rule
(app/live/access.py): 404 for an unknown id first, then 401 / 403."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from app.api.schemas import ErrorPublic
from app.live.errors import Forbidden, Unauthorised
from app.live.manager import SessionManager
from app.live.session import Session
from app.settings import Settings

SCHEME = "ControlToken"

bearer = HTTPBearer(auto_error=False, scheme_name=SCHEME, description=(
    "The control token returned when a session, sweep or custom preset is created (or the admin token): "
    "`Authorization: Bearer <token>`. Needed by every request that changes one; reading needs it only when "
    "the server's public_read setting is false."))

OPTIONAL_AUTH: dict[str, Any] = {"security": [{}, {SCHEME: []}]}
"""openapi_extra of a read route: the token may be sent (public_read false needs it), none is fine."""


def get_manager(request: Request) -> SessionManager:
    manager: SessionManager = request.app.state.manager
    return manager


def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


Manager = Annotated[SessionManager, Depends(get_manager)]
SettingsDep = Annotated[Settings, Depends(get_settings)]


def control_token(credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)]) -> str | None:
    """The bearer token of a request that changes something (declared in the OpenAPI document)."""
    return credentials.credentials if credentials else None


def read_token(request: Request) -> str | None:
    """The bearer token of a read, parsed by hand: the route stays open in the document (OPTIONAL_AUTH)."""
    scheme, _, value = request.headers.get("authorization", "").partition(" ")
    return (value.strip() or None) if scheme.lower() == "bearer" else None


ControlTokenDep = Annotated[str | None, Depends(control_token)]
ReadTokenDep = Annotated[str | None, Depends(read_token)]


def require_read(settings: Settings, may: bool, token: str | None, what: str = "session") -> None:
    """Reading is open unless public_read is false; then it needs the token (or the admin's)."""
    if settings.public_read:
        return
    if not token:
        raise Unauthorised(f"reading needs a token on this server (public_read is false): send the {what}'s "
                           "control token as 'Authorization: Bearer <token>'")
    if not may:
        raise Forbidden(f"the token given does not control this {what}")


def get_session(session_id: str, manager: Manager, settings: SettingsDep, token: ReadTokenDep) -> Session:
    session = manager.get(session_id)
    require_read(settings, manager.may_control(session, token), token)
    return session


def controlled_session(session_id: str, manager: Manager, token: ControlTokenDep) -> Session:
    session = manager.get(session_id)
    manager.require_control(session, token)
    return session


SessionDep = Annotated[Session, Depends(get_session)]
"""A session to read: open, or (public_read false) its token or the admin's."""

ControlledSession = Annotated[Session, Depends(controlled_session)]
"""A session to change: its control token or the admin's, else 401 / 403 and nothing changes."""

CONTROL_ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorPublic, "description": "no control token (header WWW-Authenticate: Bearer)"},
    403: {"model": ErrorPublic, "description": "the token does not control it"}}
"""The answers of the token rule, for the ``responses`` of every route that changes something."""

READ_ERRORS: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorPublic, "description": "public_read is false and no token was sent"},
    403: {"model": ErrorPublic, "description": "public_read is false and the token does not control it"}}
