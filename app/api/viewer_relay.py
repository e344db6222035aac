"""The viewer on the API's port: ``/viewer/{session_id}/`` serves viser's
client page and ``/viewer/{session_id}`` relays its websocket to that
session's viser server on loopback, so a classroom needs one URL.

viser's client opens its websocket at the page URL with http turned into ws
and the trailing slash removed; the subprotocol names viser's version, which
is why viser is pinned exactly.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
from typing import Protocol

import httpx
import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from app.live.manager import SessionManager


class Hub(Protocol):
    def port(self, session_id: str) -> int | None: ...


def _lobby(manager: SessionManager) -> str:
    rows = "".join(
        f'<li><a href="/viewer/{s.id}/">{s.id}</a> · {html.escape(s.spec.preset.id)} · {s.status}</li>'
        for s in manager.list())
    body = f"<ul>{rows}</ul>" if rows else "<p>No session is running. Create one with POST /api/v1/sessions.</p>"
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>Swarm Lab</title></head>"
            f"<body style='font-family:sans-serif'><h1>Swarm Lab</h1><h2>Sessions</h2>{body}"
            f"<p><a href='/docs'>API documentation</a></p></body></html>")


def viewer_router(hub: Hub, manager: SessionManager) -> APIRouter:
    router = APIRouter(include_in_schema=False)
    client = httpx.AsyncClient(timeout=10.0)

    @router.get("/viewer/")
    async def lobby() -> Response:
        sessions = manager.list()
        if len(sessions) == 1:
            return RedirectResponse(f"/viewer/{sessions[0].id}/")
        return HTMLResponse(_lobby(manager))

    @router.get("/viewer")
    async def lobby_no_slash() -> Response:
        return RedirectResponse("/viewer/")

    @router.get("/viewer/{session_id}/{path:path}")
    async def page(session_id: str, path: str) -> Response:
        port = hub.port(session_id)
        if port is None:
            return HTMLResponse(f"<p>No session {html.escape(session_id)}.</p>" + _lobby(manager), status_code=404)
        r = await client.get(f"http://127.0.0.1:{port}/{path}")
        keep = {k: v for k, v in r.headers.items() if k.lower() in ("content-type", "cache-control", "etag")}
        return Response(r.content, status_code=r.status_code, headers=keep)

    @router.websocket("/viewer/{session_id}")
    async def relay(ws: WebSocket, session_id: str) -> None:
        port = hub.port(session_id)
        if port is None:
            await ws.close(code=4404)
            return
        protocols = [p.strip() for p in ws.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
        try:
            upstream = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=protocols or None,  # type: ignore[arg-type]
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
