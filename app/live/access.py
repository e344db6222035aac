"""Who may control a session: the token rule, in one place.

Creating a session returns its control token. A request that changes the
session needs that token or the server's admin token (``SWARMLAB_ADMIN_TOKEN``);
viewing and reading stay open unless ``SWARMLAB_PUBLIC_READ`` is false, when
reading needs a token too. The REST layer sends the token as
``Authorization: Bearer <token>``; the viewer takes it from the session link
(``/viewer/<id>/?token=<token>``) or from its panel.
"""

from __future__ import annotations

import hashlib
import secrets

from app.live.errors import Forbidden, Unauthorised

TOKEN_BYTES = 18  # 24 url-safe characters: not guessable, short enough to share as a link


def new_token() -> str:
    return secrets.token_urlsafe(TOKEN_BYTES)


def control_link(session_id: str, token: str) -> str:
    """The viewer link that gives a browser control: the create answer's ``control_url``, what
    ``swarmlab serve`` prints and the panel shows."""
    return f"/viewer/{session_id}/?token={token}"


def may_control(session_token: str, given: str | None, admin_token: str | None) -> bool:
    """True when ``given`` is the session's token or the admin token (compared in constant time)."""
    if not given:
        return False
    if secrets.compare_digest(given.encode(), session_token.encode()):
        return True
    return bool(admin_token) and secrets.compare_digest(given.encode(), str(admin_token).encode())


def require_control(session_token: str, given: str | None, admin_token: str | None, what: str = "session") -> None:
    """Raise 401 without a token, 403 with a token that does not control this ``what``."""
    if not given:
        raise Unauthorised(f"this request changes the {what}: send its control token as "
                           f"'Authorization: Bearer <token>' (the token is returned when the {what} is created)")
    if not may_control(session_token, given, admin_token):
        raise Forbidden(f"the token given does not control this {what}")


def token_digest(token: str) -> str:
    """What is stored on disk for a sweep's or a custom preset's token: a leaked data dir gives no control."""
    return hashlib.sha256(token.encode()).hexdigest()


def require_stored(digest: str | None, given: str | None, admin_token: str | None, what: str) -> None:
    """The token rule against a stored digest (None: only the admin token controls it)."""
    require_control(digest or "", token_digest(given) if given else None,
                    token_digest(admin_token) if admin_token else None, what)


def may_stored(digest: str | None, given: str | None, admin_token: str | None) -> bool:
    return may_control(digest or "", token_digest(given) if given else None,
                       token_digest(admin_token) if admin_token else None)
