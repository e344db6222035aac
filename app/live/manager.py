"""The sessions a server holds, within the limits of its Settings."""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from app.live.access import may_control, require_control
from app.live.custom_presets import CustomPresets
from app.live.errors import Invalid, NotFound, TooMany
from app.live.session import RunSpec, Session
from app.presets import Preset, PresetError, is_slug, load_preset, preset_ids
from app.settings import Settings

Listener = Callable[[str, Session], None]  # ("created" | "deleted", session)


def find_preset(preset_id: str, custom_dir: Path | None = None, loc: Sequence[str] = ("body", "preset")) -> Preset:
    """A built-in preset, or a custom one in ``custom_dir``: 422 for an id that is no slug, 404 for an unknown one."""
    if not is_slug(preset_id):
        raise Invalid(f"{loc[-1]}: {str(preset_id)[:80]!r} is not a preset id (lowercase letters, digits and '-', "
                      "at most 64)", loc)
    if preset_id not in preset_ids(custom_dir):
        raise NotFound(f"preset {preset_id!r} not found (GET /api/v1/presets lists them)")
    try:
        return load_preset(preset_id, custom_dir)
    except PresetError as e:
        raise Invalid(str(e), loc) from None


class SessionManager:
    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._sessions: dict[str, Session] = {}
        self._lock = threading.Lock()
        self._listeners: list[Listener] = []
        self.custom_presets = CustomPresets(settings)

    def find_preset(self, preset_id: str, loc: Sequence[str] = ("body", "preset")) -> Preset:
        """A built-in or custom preset of this server (the viewer's preset list should use this and preset_ids)."""
        return find_preset(preset_id, self.custom_presets.dir, loc)

    def preset_ids(self) -> list[str]:
        return preset_ids(self.custom_presets.dir)

    def subscribe(self, listener: Listener) -> None:
        """Hear of sessions created and deleted (the viewer opens a scene per session)."""
        self._listeners.append(listener)

    def _tell(self, event: str, session: Session) -> None:
        for listener in self._listeners:
            listener(event, session)

    def check_speed(self, speed: float | str) -> float | None:
        """A speed factor, or "max" (as fast as it can: None inside a Session)."""
        if speed == "max":
            return None
        if isinstance(speed, str) or not 0 < speed <= self.settings.max_speed:
            raise Invalid(f"speed: must be \"max\" or a number in (0, {self.settings.max_speed}] "
                          f"(the limit max_speed)", ("body", "speed"))
        return float(speed)

    def create(self, preset_id: str, *, seed: int | None = None, params: dict[str, Any] | None = None,
               robots: int | None = None, speed: float | str | None = None, running: bool = True) -> Session:
        """A new session; ``speed`` None takes the default, "max" runs flat out."""
        preset = self.find_preset(preset_id)
        factor = self.check_speed(self.settings.default_speed if speed is None else speed)
        with self._lock:
            if len(self._sessions) >= self.settings.max_sessions:
                raise TooMany(f"the limit max_sessions={self.settings.max_sessions} is reached; delete one first")
            sid = secrets.token_hex(4)
            while sid in self._sessions:
                sid = secrets.token_hex(4)
            self._sessions[sid] = None  # type: ignore[assignment]  # hold the slot while building
        try:
            spec = RunSpec(preset=preset, seed=preset.seed if seed is None else seed, params=dict(params or {}),
                           robots=robots)
            session = Session(sid, spec, speed=factor, max_robots=self.settings.max_robots_per_session,
                              running=running)
        except BaseException:
            with self._lock:
                self._sessions.pop(sid, None)
            raise
        with self._lock:
            self._sessions[sid] = session
        self._tell("created", session)
        return session

    def may_control(self, session: Session, token: str | None) -> bool:
        """The token rule (app/live/access.py): the session's own token or the admin token."""
        return may_control(session.token, token, self.settings.admin_token)

    def require_control(self, session: Session, token: str | None) -> None:
        """401 without a token, 403 with one that does not control ``session``."""
        require_control(session.token, token, self.settings.admin_token)

    def get(self, session_id: str) -> Session:
        session = self._sessions.get(session_id)
        if session is None:
            raise NotFound(f"session {session_id!r} not found")
        return session

    def list(self) -> list[Session]:
        with self._lock:
            return [s for s in self._sessions.values() if s is not None]

    def delete(self, session_id: str) -> None:
        with self._lock:
            session = self._sessions.get(session_id)
            if session is None:
                raise NotFound(f"session {session_id!r} not found")
            del self._sessions[session_id]
        session.close()
        self._tell("deleted", session)

    def close(self) -> None:
        for s in self.list():
            self.delete(s.id)
