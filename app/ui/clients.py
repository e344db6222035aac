"""Who each browser of a session is: a controller or a watcher.

The rule is the API's (``app/live/access.py``): a browser controls a session
when its session link carried the session's token or the admin token
(``/viewer/<id>/?token=<token>``; the relay forwards it upstream, see
``api/viewer_relay.py``), when it typed the token into the panel's Control
folder, or when it created the session from the panel. Everyone else
watches: the shared panel and scene, no control. Controllers get a
``ControlSet`` on their own ``client.gui``; per-client work per frame is
only theirs.
"""

from __future__ import annotations

import contextlib
import logging
import threading
from typing import Any
from urllib.parse import parse_qs, urlsplit

import viser

from app.live.access import control_link
from app.live.manager import SessionManager
from app.live.session import Session
from app.ui.controls import ControlSet
from app.ui.panel import ORDER_ACCESS, Panel

log = logging.getLogger(__name__)


def link_token(server: viser.ViserServer, client_id: int) -> str | None:
    """The ``token`` query parameter of a client's websocket request, if any.

    viser has no public handle on a client's websocket request; its
    WebsockServer keeps the live connections per client id in
    ``_live_connections`` (viser 1.1.1, pinned exactly). This is the only
    place that reads that internal, and tests/ui/test_viewer_access.py
    checks it with a real client, so a viser upgrade that moves it fails there.
    """
    connection = server._websock_server._live_connections.get(client_id)
    if connection is None or connection.request is None:
        return None
    values = parse_qs(urlsplit(connection.request.path).query).get("token")
    return values[0] if values else None


class Clients:
    def __init__(self, server: viser.ViserServer, session: Session, manager: SessionManager, panel: Panel) -> None:
        self.server = server
        self.session = session
        self.manager = manager
        self.panel = panel
        self.lock = threading.RLock()  # taken before the session's lock, never after it
        self.controls: dict[int, ControlSet] = {}
        self._clients: dict[int, viser.ClientHandle] = {}
        self._access: dict[int, list[Any]] = {}  # each client's Control folder or "you control" line
        self._created: dict[int, list[Session]] = {}  # sessions a controller made from the panel

    # -- connections ------------------------------------------------------
    def connect(self, client: viser.ClientHandle) -> None:
        try:
            token = link_token(self.server, client.client_id)
        except Exception:  # viser moved its internals: the panel's Control folder still works
            log.exception("viewer %s: cannot read the session link's token", self.session.id)
            token = None
        with self.lock:
            if client.client_id not in self.server.get_clients():  # gone before its turn (viser pops it first)
                return
            self._clients[client.client_id] = client
            if self.manager.may_control(self.session, token):
                self._grant(client)
                return
            self._offer_unlock(client)
        if token:
            client.add_notification(title="Watching only", body="The link's token is not the token of this session.",
                                    color="yellow", with_close_button=True, auto_close_seconds=8.0)

    def disconnect(self, client: viser.ClientHandle) -> None:
        with self.lock:  # its handles went with its connection: forget them
            self._clients.pop(client.client_id, None)
            self.controls.pop(client.client_id, None)
            self._access.pop(client.client_id, None)
            self._created.pop(client.client_id, None)

    def controls_of(self, client_id: int | None) -> ControlSet | None:
        return None if client_id is None else self.controls.get(client_id)

    # -- roles ------------------------------------------------------------
    def _clear_access(self, client_id: int) -> None:
        for handle in self._access.pop(client_id, []):
            if not handle._impl.removed:
                handle.remove()

    def _offer_unlock(self, client: viser.ClientHandle) -> None:
        gui = client.gui
        self._clear_access(client.client_id)
        with gui.add_folder("Control", order=ORDER_ACCESS) as folder:
            gui.add_markdown("You are watching. To control this session, enter its token:")
            box: Any = gui.add_text("Token", "", hint="the session's control token (from its creator)")
            unlock = gui.add_button("Unlock")

        def try_unlock(event: Any) -> None:
            if event.client is None:
                return
            token = box.value.strip()
            with self.lock:
                if self.manager.may_control(self.session, token) and client.client_id in self._clients:
                    self._grant(client)
                    return
            box.value = ""
            client.add_notification(title="Not unlocked", body="That is not the token of this session.",
                                    color="red", with_close_button=True, auto_close_seconds=6.0)
        unlock.on_click(try_unlock)
        self._access[client.client_id] = [folder]

    def _grant(self, client: viser.ClientHandle) -> None:
        """Give ``client`` the controls (the caller holds ``self.lock``)."""
        if client.client_id in self.controls:
            return
        self._clear_access(client.client_id)
        s = self.session
        line = client.gui.add_markdown(
            f"**You control this session.** Control link (share it only with who may change the session): "
            f"[{control_link(s.id, s.token)}]({control_link(s.id, s.token)}) · watch link for the class: "
            f"[/viewer/{s.id}/](/viewer/{s.id}/)", order=ORDER_ACCESS)
        self._access[client.client_id] = [line]
        self._build_controls(client)

    def _build_controls(self, client: viser.ClientHandle) -> None:
        cs = ControlSet(client, self.session, self.manager, self.panel, self._created_by)
        with self.session.lock:
            cs.build(self._created.get(client.client_id, []))
        self.controls[client.client_id] = cs

    def _created_by(self, client: viser.ClientHandle, new: Session) -> None:
        """A controller made a session from the panel: it is theirs (its control link)."""
        with self.lock:
            made = self._created.setdefault(client.client_id, [])
            made.append(new)
            cs = self.controls.get(client.client_id)
            if cs is not None:
                cs.show_created(made)
        link = control_link(new.id, new.token)
        client.add_notification(title=f"Session {new.id} created",
                                body=f"Open it with control: {link} (the link is in Sessions)",
                                color="green", with_close_button=True, auto_close_seconds=None)

    # -- keeping the control sets with the session ------------------------
    def drop_controls(self) -> None:
        """Before the shared panel is rebuilt (reset, preset load): the caller holds ``self.lock``."""
        for cs in self.controls.values():
            cs.remove()

    def build_controls(self) -> None:
        """After the shared panel is rebuilt: each controller's set again, for the new run."""
        for cid in list(self.controls):
            client = self._clients.get(cid)
            del self.controls[cid]
            if client is not None:
                self._build_controls(client)

    def sync(self, info: dict[str, Any]) -> None:
        with self.lock:
            for cs in list(self.controls.values()):
                with contextlib.suppress(RuntimeError):  # its client left between the lookup and the write
                    cs.sync(info, self.panel.field_choice, self.panel.metric_choice)
