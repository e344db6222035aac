"""``swarmlab serve``: the REST API and the viewer in one process.

Two uvicorn servers share one event loop: the API's port serves /api/v1, the
docs and the viewer pages (relayed); the viewer port serves the viewer pages
alone, for a deployment that wants them apart. Each session's viser server
listens on loopback only.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import signal
import socket
from collections.abc import Iterator
from typing import Any

import uvicorn
from fastapi import FastAPI
from fastapi.responses import RedirectResponse, Response

from app.api.app import create_app
from app.api.viewer_relay import viewer_router
from app.live.access import control_link
from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.viewer import ViewerHub

log = logging.getLogger("swarmlab")


def create_viewer_app(manager: SessionManager, hub: ViewerHub) -> FastAPI:
    app = FastAPI(title="Swarm Lab viewer", openapi_url=None, docs_url=None, redoc_url=None)

    @app.get("/")
    async def root() -> Response:
        return RedirectResponse("/viewer/")

    app.include_router(viewer_router(hub, manager))
    return app


class _Server(uvicorn.Server):
    """A uvicorn server that leaves signals to ``serve``: uvicorn's own handler re-raises SIGTERM
    after its shutdown, and with two servers the second re-raise hit the default action and
    killed the process (exit -15) before the finally below could close sweeps and sessions."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield


class PortInUse(Exception):
    pass


def _check_free(host: str, port: int, flag: str) -> None:
    """Fail before starting anything, with the flag to change, rather than in uvicorn's traceback."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as e:
            raise PortInUse(f"cannot listen on {host}:{port} ({e.strerror}); choose another with {flag}") from None


def serve(settings: Settings, preset: str | None, speed: float | str | None = None) -> int:
    _check_free(settings.host, settings.api_port, "--api-port")
    if settings.viewer and settings.viewer_port != settings.api_port:
        _check_free(settings.host, settings.viewer_port, "--viewer-port")
    manager = SessionManager(settings)
    hub = ViewerHub(manager, settings) if settings.viewer else None
    first = manager.create(preset, speed=speed) if preset else None
    api = create_app(settings, manager, hub)

    @api.get("/", include_in_schema=False)
    async def root() -> Response:
        return RedirectResponse("/viewer/" if hub is not None else "/docs")

    configs: list[Any] = [uvicorn.Config(api, host=settings.host, port=settings.api_port, log_level="warning")]
    if hub is not None and settings.viewer_port != settings.api_port:
        configs.append(uvicorn.Config(create_viewer_app(manager, hub), host=settings.host,
                                      port=settings.viewer_port, log_level="warning"))
    servers = [_Server(c) for c in configs]
    shown = "localhost" if settings.host in ("0.0.0.0", "127.0.0.1") else settings.host
    base = f"http://{shown}:{settings.api_port}"
    print(f"Swarm Lab API:    {base}/api/v1   (docs: {base}/docs)", flush=True)
    if hub is not None:
        also = f"   (also on http://{shown}:{settings.viewer_port})" if len(servers) > 1 else ""
        if first is None:
            print(f"Swarm Lab viewer: {base}/viewer/{also}", flush=True)
        else:  # the person who started it controls the first session; the class watches
            print(f"Swarm Lab viewer: {base}/viewer/{first.id}/   (watch link, for the class){also}", flush=True)
            print(f"  control link:   {base}{control_link(first.id, first.token)}   (yours: it can change the "
                  f"session)", flush=True)

    async def run_all() -> None:
        def stop() -> None:  # SIGTERM or Ctrl-C: both servers shut down; a second Ctrl-C forces it
            for s in servers:
                s.force_exit = s.should_exit
                s.should_exit = True
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop)
        await asyncio.gather(*(s.serve() for s in servers))

    try:
        asyncio.run(run_all())
    except KeyboardInterrupt:
        pass
    finally:
        if hub is not None:
            hub.close()
        manager.close()
    return 0
