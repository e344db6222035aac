"""The viewer on the API's port: ``/viewer/{session_id}/`` serves viser's
client page and ``/viewer/{session_id}`` relays its websocket to that
session's viser server on loopback, so a classroom needs one URL.

viser's client opens its websocket at the page URL with http turned into ws
and the trailing slash removed; the subprotocol names viser's version, which
is why viser is pinned exactly.

The token of a control link (``/viewer/{id}/?token=<token>``): viser's client
drops the page's query string from its websocket URL
(``getDefaultServerFromUrl`` in viser/client/src/App.tsx splits at "?"), so
the page answer keeps the token in a cookie for that session's path only
(HttpOnly, SameSite=Strict: no other site's page can make the browser send
it). The websocket relay takes the token from its own query (scripts, the
soak bench) or that cookie and opens the upstream connection with
``?token=``; the viewer judges it per client (``ui/clients.py``). A link with
``?token=`` and nothing after it forgets the cookie.

With ``public_read`` false, a page or websocket without a token that controls
the session is refused: 401 / 403 pages, websocket close codes 4401 / 4403,
and the lobby lists no session.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
from typing import Protocol
from urllib.parse import quote

import httpx
import websockets
from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.live.errors import NotFound
from app.live.manager import SessionManager

TOKEN_COOKIE = "swarmlab_token"


class Hub(Protocol):
    def port(self, session_id: str) -> int | None: ...


def _page(body: str) -> str:
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>Swarm Lab</title></head>"
            f"<body style='font-family:sans-serif'><h1>Swarm Lab</h1>{body}"
            f"<p><a href='/docs'>API documentation</a></p></body></html>")


def _lobby(manager: SessionManager) -> str:
    if not manager.settings.public_read:
        return _page("<p>Viewing a session needs its link with the token (<code>/viewer/&lt;id&gt;/?token=...</code>); "
                     "ask whoever created it.</p>")
    rows = "".join(
        f'<li><a href="/viewer/{s.id}/">{s.id}</a> · {html.escape(s.spec.preset.id)} · {s.status}</li>'
        for s in manager.list())
    body = f"<ul>{rows}</ul>" if rows else "<p>No session is running. Create one with POST /api/v1/sessions.</p>"
    return _page(f"<h2>Sessions</h2>{body}")


def _refusal(manager: SessionManager, session_id: str, token: str | None) -> int | None:
    """401 / 403 when reading is closed and ``token`` does not control the session; None when it may watch."""
    if manager.settings.public_read:
        return None
    try:
        session = manager.get(session_id)
    except NotFound:
        return None  # the 404 path answers it
    if not token:
        return 401
    return None if manager.may_control(session, token) else 403


REFUSED = {401: "This session's viewer needs its link with the token (<code>?token=...</code>).",
           403: "The token in this link does not open this session."}


def viewer_router(hub: Hub, manager: SessionManager) -> APIRouter:
    router = APIRouter(include_in_schema=False)

    @router.get("/viewer/")
    async def lobby() -> Response:
        sessions = manager.list()
        if len(sessions) == 1 and manager.settings.public_read:
            return RedirectResponse(f"/viewer/{sessions[0].id}/")
        return HTMLResponse(_lobby(manager))

    @router.get("/viewer")
    async def lobby_no_slash() -> Response:
        return RedirectResponse("/viewer/")

    @router.get("/viewer/{session_id}/{path:path}")
    async def page(session_id: str, path: str, request: Request) -> Response:
        port = hub.port(session_id)
        if port is None:
            return HTMLResponse(f"<p>No session {html.escape(session_id)}.</p>" + _lobby(manager), status_code=404)
        linked = request.query_params.get("token")  # None: no token in the link; "": forget the cookie
        token = linked if linked is not None else request.cookies.get(TOKEN_COOKIE)
        refused = _refusal(manager, session_id, token)
        if refused is not None:
            return HTMLResponse(_page(f"<p>{REFUSED[refused]}</p>"), status_code=refused)
        # a client per page request: a pooled one keeps connections bound to the event loop that opened
        # them, and a second loop (the viewer port's server, a test client) would reuse a dead one
        async with httpx.AsyncClient(timeout=10.0) as client:
            r = await client.get(f"http://127.0.0.1:{port}/{path}")
        keep = {k: v for k, v in r.headers.items() if k.lower() in ("content-type", "cache-control", "etag")}
        answer = Response(r.content, status_code=r.status_code, headers=keep)
        if linked:
            answer.set_cookie(TOKEN_COOKIE, linked, path=f"/viewer/{session_id}", httponly=True, samesite="strict")
        elif linked == "":
            answer.delete_cookie(TOKEN_COOKIE, path=f"/viewer/{session_id}", httponly=True, samesite="strict")
        if linked is not None:
            answer.headers["cache-control"] = "no-store"  # a page answer that set a token is not for a cache
        return answer

    @router.websocket("/viewer/{session_id}")
    async def relay(ws: WebSocket, session_id: str) -> None:
        port = hub.port(session_id)
        if port is None:
            await ws.close(code=4404)
            return
        protocols = [p.strip() for p in ws.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
        token = ws.query_params.get("token") or ws.cookies.get(TOKEN_COOKIE)
        refused = _refusal(manager, session_id, token)
        if refused is not None:  # accept first, so the browser sees the close code (a refused handshake is 1006)
            await ws.accept(subprotocol=protocols[0] if protocols else None)
            await ws.close(code=4000 + refused, reason=REFUSED[refused].split("(")[0].strip())
            return
        query = f"/?token={quote(token, safe='')}" if token else ""
        try:
            upstream = await websockets.connect(f"ws://127.0.0.1:{port}{query}", subprotocols=protocols or None,  # type: ignore[arg-type]
                                                max_size=None, compression=None, open_timeout=5)
        except (OSError, websockets.InvalidHandshake, TimeoutError):
            await ws.close(code=1011)
            return
        await ws.accept(subprotocol=upstream.subprotocol)

        async def down() -> None:  # viser -> browser
            async for message in upstream:
                if isinstance(message, bytes):
                    await ws.send_bytes(message)
                else:
                    await ws.send_text(message)

        async def up() -> None:  # browser -> viser
            while True:
                message = await ws.receive()
                if message["type"] == "websocket.disconnect":
                    return
                data = message.get("bytes")
                await upstream.send(data if data is not None else message.get("text", ""))

        tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
        try:
            await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            await upstream.close()
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await ws.close()

    return router
