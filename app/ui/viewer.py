"""One viser server per live session, bound to loopback; the API's port (and
the viewer port) relay browsers to it. Every browser of a session shares its
scene and read-only panel, so one frame is serialised once and sent to all of
them; the controls exist only for the browsers that control the session
(``ui/clients.py``), and a scene click acts only for them.

A thread per viewer copies a snapshot of the session at up to the frame rate
(lowered for large swarms by ``stream.plan``) and sends it as one atomic
update; it sleeps while no browser is connected.
"""

from __future__ import annotations

import contextlib
import io
import logging
import socket
import threading
import time

import numpy as np
import viser

from app.live.errors import LabError
from app.live.manager import SessionManager
from app.live.session import Session
from app.settings import Settings
from app.ui.clients import Clients
from app.ui.panel import NO_FIELD, Panel
from app.ui.scene import SessionScene
from app.ui.stream import plan

log = logging.getLogger(__name__)

SLOW_EVERY = 0.5  # s between status, heatmap and plot refreshes


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class SessionViewer:
    def __init__(self, session: Session, manager: SessionManager, settings: Settings, *, stream: bool = True) -> None:
        """``stream=False`` sends no frames on its own (benchmarks call ``frame``)."""
        self.session = session
        self.manager = manager
        self.settings = settings
        # viser prints its loopback address, which is internal here: the user's URL is the relay's
        with contextlib.redirect_stdout(io.StringIO()):
            self.server = viser.ViserServer(host="127.0.0.1", port=free_port(), label=f"Swarm Lab {session.id}",
                                            verbose=False)
        self.port = self.server.get_port()  # viser silently moves on when a port is taken
        self.scene = SessionScene(self.server.scene)
        self.panel = Panel(self.server, session, manager)
        self.clients = Clients(self.server, session, manager, self.panel)
        self.frames = 0
        self._generation: int | None = None
        self._closed = False
        self._last_slow = 0.0
        self._framed: tuple[int, int, int] | None = None  # Session.changes at the last frame
        self._rebuild()
        self.server.scene.on_click()(self._on_click)
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self.clients.disconnect)
        self._thread = threading.Thread(target=self._loop, name=f"viewer-{session.id}", daemon=True)
        if stream:
            self._thread.start()

    def _rebuild(self) -> None:
        with self.clients.lock, self.session.lock:  # this order everywhere: clients, then session
            snap = self.session.snapshot()
            self.clients.drop_controls()
            self.scene.build(self.session.sim)
            self.panel.build()
            self.clients.build_controls()
        self.scene.frame_camera(self.server.initial_camera)
        for client in self.server.get_clients().values():
            self.scene.frame_camera(client.camera)
        self._generation = snap.generation
        # viser purges removal tombstones only when a client connects; without this every reset or
        # preset load would leave ~30 of them in the broadcast buffer for good (tests/ui/test_viewer_buffer_bounded)
        self.server._run_garbage_collector()

    def _on_connect(self, client: viser.ClientHandle) -> None:
        self.scene.frame_camera(client.camera)
        self.clients.connect(client)

    def _loop(self) -> None:
        while not self._closed:
            start = time.perf_counter()
            rate = self.settings.frame_rate
            try:
                # frame only when the session changed (a speed-1 session steps 10 times a second, not 30)
                # or the slow refresh is due: an unchanged frame costs the same Python time as any other
                changes = self.session.changes
                due = time.perf_counter() - self._last_slow > SLOW_EVERY
                if self.server.get_clients() and (changes != self._framed or due):
                    self._framed = changes
                    rate = self.frame()
            except Exception:  # a bad frame must not end the stream
                log.exception("viewer %s: frame failed", self.session.id)
                rate = 1.0
            time.sleep(max(0.0, 1.0 / rate - (time.perf_counter() - start)))

    def frame(self) -> float:
        """Send one frame; returns the frame rate the stream budget allows now."""
        snap = self.session.snapshot()
        if snap.generation != self._generation:
            self._rebuild()
            snap = self.session.snapshot()
        stream = plan(len(snap.ids), self.settings.frame_rate, self.settings.stream_budget)
        slow = time.perf_counter() - self._last_slow > SLOW_EVERY
        with self.server.atomic():
            self.scene.update(snap, stream)
            if slow:
                self._last_slow = time.perf_counter()
                self.clients.sync(self.panel.refresh_status())
                choice = self.panel.field_choice
                self.scene.show_field(None if choice == NO_FIELD else self._field(choice))
                self.panel.replot()
        self.frames += 1
        return stream.rate

    def _field(self, name: str) -> np.ndarray | None:
        try:
            return self.session.field(name)[0]
        except LabError:  # the field went with a preset load: no heatmap until one is chosen again
            return None

    def _on_click(self, event: viser.SceneClickEvent) -> None:
        controls = self.clients.controls_of(event.client_id)
        if controls is None:  # a watcher's click (or a forged one) changes nothing
            return
        mode = controls.click_mode
        if mode == "inspect":
            return
        point = self.scene.floor_point(event.ray_origin, event.ray_direction,
                                       z=0.0 if mode == "set goal" else self.scene.height / 2)
        if point is None:
            return
        try:
            if mode == "set goal":
                goal: dict[str, object] = {"goal_x": point[0], "goal_y": point[1]}
                if "goal_enabled" in type(self.session.sim.params).model_fields:
                    goal["goal_enabled"] = True
                self.session.set_params(goal)
                return
            snap = self.session.snapshot()
            if not len(snap.ids):
                return
            d = np.hypot(snap.pos[:, 0] - point[0], snap.pos[:, 1] - point[1])
            k = int(np.argmin(d))
            if d[k] <= 1.5 * self.scene.radius:
                self.session.kill_robot(int(snap.ids[k]), remove=mode == "remove")
        except Exception as e:
            event.client.add_notification(title="Not done", body=str(getattr(e, "message", e)), color="red",
                                          auto_close_seconds=6.0)

    def refresh_sessions(self) -> None:
        try:
            self.panel.refresh_sessions()
        except Exception:
            log.exception("viewer %s: session list", self.session.id)

    def close(self) -> None:
        self._closed = True
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()


class ViewerHub:
    """The viewers of every session of a manager, opened and closed with them."""

    def __init__(self, manager: SessionManager, settings: Settings) -> None:
        self.manager = manager
        self.settings = settings
        self._viewers: dict[str, SessionViewer] = {}
        self._lock = threading.Lock()
        for s in manager.list():
            self._open(s)
        manager.subscribe(self._on_event)

    def _open(self, session: Session) -> None:
        viewer = SessionViewer(session, self.manager, self.settings)
        with self._lock:
            self._viewers[session.id] = viewer

    def _on_event(self, event: str, session: Session) -> None:
        if event == "created":
            self._open(session)
        elif event == "deleted":
            with self._lock:
                viewer = self._viewers.pop(session.id, None)
            if viewer is not None:
                viewer.close()
        for v in list(self._viewers.values()):
            v.refresh_sessions()

    def port(self, session_id: str) -> int | None:
        viewer = self._viewers.get(session_id)
        return None if viewer is None else viewer.port

    def viewer(self, session_id: str) -> SessionViewer | None:
        return self._viewers.get(session_id)

    def close(self) -> None:
        with self._lock:
            viewers = list(self._viewers.values())
            self._viewers.clear()
        for v in viewers:
            v.close()
