"""Who may control a session in the viewer: real viser clients (tests/ui/viser_client.py)
against a SessionViewer, and the relay's token handling (cookie, upstream query, public_read)."""

from __future__ import annotations

import time

import msgspec
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.api.viewer_relay import TOKEN_COOKIE, viewer_router
from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.clients import link_token
from app.ui.viewer import SessionViewer, ViewerHub
from tests.ui.viser_client import ViserClient
from tests.waiting import wait_for

ADMIN = "admin-token-of-this-test-0123"
# every control that changes the session (lab-two-rooms: random walk, a barrier "door")
CONTROLS = {"Pause", "Resume", "Step", "Steps", "Reset", "Speed (x real time)", "Add robots", "How many",
            "Click does", "Remove barrier door", "p_turn", "Floor heatmap", "Plot", "Preset", "Load preset here",
            "New session from preset"}


@pytest.fixture
def lab():
    settings = Settings(max_sessions=3, admin_token=ADMIN)
    manager = SessionManager(settings)
    session = manager.create("lab-two-rooms", running=False)
    viewer = SessionViewer(session, manager, settings, stream=False)
    clients: list[ViserClient] = []

    def connect(token: str | None = None) -> ViserClient:
        before = set(viewer.server.get_clients())
        c = ViserClient(f"ws://127.0.0.1:{viewer.port}" + ("" if token is None else f"/?token={token}"))
        clients.append(c)
        assert c.wait_for(lambda: set(viewer.server.get_clients()) - before)  # counted after its camera message
        c.id = (set(viewer.server.get_clients()) - before).pop()
        assert c.wait_for(lambda: "Download metrics CSV" in c.labels() and ("Unlock" in c.labels() or "Reset" in
                                                                          c.labels()))
        return c
    yield session, viewer, connect
    for c in clients:
        c.close()
    viewer.close()
    manager.close()


def test_link_token_reads_the_token_of_the_clients_websocket_request(lab):
    """The one read of a viser internal (WebsockServer._live_connections): fails here if viser moves it."""
    _, viewer, connect = lab
    plain, linked = connect(), connect("a%20b-c")
    assert link_token(viewer.server, plain.id) is None
    assert link_token(viewer.server, linked.id) == "a b-c"


def test_a_watcher_has_no_controls_and_its_forged_updates_and_clicks_change_nothing(lab):
    session, viewer, connect = lab
    controller, watcher = connect(session.token), connect()
    assert CONTROLS & watcher.labels() == set()
    assert {"Control", "Token", "Unlock", "Views", "Download metrics CSV"} <= watcher.labels()
    assert CONTROLS - {"Pause"} <= controller.labels()
    assert all(session.token not in m for m in watcher.received) and watcher.received
    assert any(session.token in m for m in controller.received)  # its control link
    # the controller sets its click to kill; the watcher forges every control it has seen the uuid of
    controller.update(controller.uuid_of("Click does"), "kill")
    assert controller.wait_for(lambda: viewer.clients.controls[controller.id].click_mode == "kill")
    x, y = session.snapshot().pos[0]
    p_turn = session.sim.params.p_turn
    for label in ("Resume", "Reset", "Add robots", "Remove barrier door", "New session from preset"):
        watcher.update(controller.uuid_of(label), True)
    watcher.update(controller.uuid_of("p_turn"), 0.5)
    watcher.update(controller.uuid_of("Click does"), "remove")
    watcher.click_scene(x, y)
    time.sleep(1.0)
    assert not session.running and session.sim.params.p_turn == p_turn and list(session.sim.barriers) == ["door"]
    assert session.sim.swarm.n == 30 and bool(session.sim.swarm.alive[0]) and len(viewer.manager.list()) == 1
    assert viewer.clients.controls[controller.id].click_mode == "kill" and watcher.id not in viewer.clients.controls
    controller.click_scene(x, y)  # the same click from the controller does act
    assert controller.wait_for(lambda: not session.sim.swarm.alive[0])


def test_a_link_token_gives_control(lab):
    session, _viewer, connect = lab
    c = connect(session.token)
    assert {"Reset", "Resume", "p_turn"} <= c.labels() and "Unlock" not in c.labels()
    c.press("Resume")
    assert c.wait_for(lambda: session.running)
    c.update(c.uuid_of("p_turn"), 0.25)
    assert c.wait_for(lambda: session.sim.params.p_turn == 0.25)
    c.press("Remove barrier door")
    assert c.wait_for(lambda: list(session.sim.barriers) == [])


def test_the_admin_token_in_the_link_gives_control_and_shows_the_sessions_own_link(lab):
    session, viewer, connect = lab
    c = connect(ADMIN)
    assert "Reset" in c.labels() and c.id in viewer.clients.controls
    c.press("Resume")
    assert c.wait_for(lambda: session.running)


def test_a_wrong_link_token_watches_and_is_told(lab):
    _session, _viewer, connect = lab
    c = connect("not-the-token")
    assert CONTROLS & c.labels() == set() and "Unlock" in c.labels()
    assert c.wait_for(lambda: any("not the token" in n["body"] for n in c.notifications))


def test_the_panel_token_unlocks_and_a_wrong_one_does_not(lab):
    session, viewer, connect = lab
    c = connect()
    c.update(c.uuid_of("Token"), "wrong-token")
    c.press("Unlock")
    assert c.wait_for(lambda: any("not the token" in n["body"] for n in c.notifications))
    assert CONTROLS & c.labels() == set() and c.id not in viewer.clients.controls
    c.update(c.uuid_of("Token"), session.token)
    c.press("Unlock")
    assert c.wait_for(lambda: "Reset" in c.labels() and "Unlock" not in c.labels())
    c.press("Reset")
    c.press("Resume")
    assert c.wait_for(lambda: session.running)


def test_controls_follow_changes_made_elsewhere_are_rebuilt_on_reset_and_dropped_on_disconnect(lab):
    session, viewer, connect = lab
    a, b = connect(session.token), connect(ADMIN)
    session.set_params({"p_turn": 0.125})  # as the API would
    viewer.frame()
    for c in (a, b):
        assert viewer.clients.controls[c.id]._param_handles["p_turn"].value == 0.125
    first = viewer.clients.controls[a.id]
    session.remove_barrier("door")
    session.reset()
    viewer.frame()
    assert viewer.clients.controls[a.id] is not first
    assert a.wait_for(lambda: a.count("Remove barrier door") == 1 and a.count("Reset") == 1)
    assert a.count("Floor heatmap") == 1 and a.count("Download metrics CSV") == 1
    b.close()
    assert a.wait_for(lambda: b.id not in viewer.clients.controls)
    viewer.frame()  # syncing the one left still works
    assert set(viewer.clients.controls) == {a.id}


def test_a_controller_sets_the_shared_views_every_watcher_sees(lab):
    session, viewer, connect = lab
    c = connect(session.token)
    c.update(c.uuid_of("Floor heatmap"), "robot_density")
    c.update(c.uuid_of("Plot"), "robots_alive")
    assert c.wait_for(lambda: viewer.panel.field_choice == "robot_density")
    assert c.wait_for(lambda: viewer.panel.metric_choice == "robots_alive")
    assert "robot_density" in viewer.panel.view_line.content


def test_a_session_made_from_the_panel_gives_its_creator_the_control_link(lab):
    session, viewer, connect = lab
    c = connect(session.token)
    c.press("New session from preset")
    assert c.wait_for(lambda: len(viewer.manager.list()) == 2)
    new = next(s for s in viewer.manager.list() if s.id != session.id)
    link = f"/viewer/{new.id}/?token={new.token}"
    assert c.wait_for(lambda: any(link in n["body"] for n in c.notifications))
    assert link in viewer.clients.controls[c.id]._created_md.content


# -- the relay ------------------------------------------------------------------------------------------------

@pytest.fixture
def relay():
    made = []

    def make(public_read: bool):
        settings = Settings(max_sessions=2, admin_token=ADMIN, public_read=public_read)
        manager = SessionManager(settings)
        hub = ViewerHub(manager, settings)
        session = manager.create("lab-two-rooms", running=False)
        app = FastAPI()
        app.include_router(viewer_router(hub, manager))
        client = TestClient(app)
        made.append((client, hub, manager))
        return session, hub, client
    yield make
    for client, hub, manager in made:
        client.close()
        hub.close()
        manager.close()


def _camera() -> bytes:
    from viser import _messages as vm
    m = vm.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 3.0), fov=1.0, near=0.01, far=100.0,
                               image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0), up_direction=(0.0, 0.0, 1.0))
    return msgspec.msgpack.encode(m.as_serializable_dict())


def test_the_link_token_reaches_the_viewer_through_the_relay_as_a_cookie(relay):
    session, hub, client = relay(public_read=True)
    viewer = hub.viewer(session.id)
    assert client.get(f"/viewer/{session.id}/").status_code == 200  # watching is open
    page = client.get(f"/viewer/{session.id}/?token={session.token}")
    assert page.status_code == 200 and "<html" in page.text.lower()
    cookie = page.headers["set-cookie"]
    assert f"{TOKEN_COOKIE}={session.token}" in cookie and f"Path=/viewer/{session.id}" in cookie
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie
    with client.websocket_connect(f"/viewer/{session.id}", subprotocols=["viser-v1.1.1"]) as ws:
        ws.send_bytes(_camera())
        assert wait_for(lambda: len(viewer.clients.controls) == 1)  # the cookie's token, forwarded upstream
    assert wait_for(lambda: not viewer.clients.controls and not viewer.clients._clients)  # it left
    forget = client.get(f"/viewer/{session.id}/?token=")
    assert forget.status_code == 200 and 'swarmlab_token=""' in forget.headers["set-cookie"]
    assert TOKEN_COOKIE not in client.cookies
    with client.websocket_connect(f"/viewer/{session.id}", subprotocols=["viser-v1.1.1"]) as ws:
        ws.send_bytes(_camera())
        assert wait_for(lambda: len(viewer.clients._clients) == 1)
        assert viewer.clients.controls == {}  # watching now


def test_public_read_false_closes_the_page_and_websocket_without_a_token(relay):
    session, _hub, client = relay(public_read=False)
    sid = session.id
    lobby = client.get("/viewer/")
    assert lobby.status_code == 200 and sid not in lobby.text  # no redirect, no list
    r = client.get(f"/viewer/{sid}/")
    assert r.status_code == 401 and "token" in r.text
    assert client.get(f"/viewer/{sid}/?token=wrong").status_code == 403
    for url, code in ((f"/viewer/{sid}", 4401), (f"/viewer/{sid}?token=wrong", 4403)):
        with pytest.raises(WebSocketDisconnect) as closed, \
                client.websocket_connect(url, subprotocols=["viser-v1.1.1"]) as ws:
            ws.receive_bytes()
        assert closed.value.code == code
    with client.websocket_connect(f"/viewer/{sid}?token={ADMIN}", subprotocols=["viser-v1.1.1"]) as ws:
        ws.send_bytes(_camera())
        assert len(ws.receive_bytes()) > 16  # the scene comes through
    ok = client.get(f"/viewer/{sid}/?token={session.token}")
    assert ok.status_code == 200
    assert client.get(f"/viewer/{sid}/").status_code == 200  # the cookie opens the page again
    with client.websocket_connect(f"/viewer/{sid}", subprotocols=["viser-v1.1.1"]) as ws:
        ws.send_bytes(_camera())
        assert len(ws.receive_bytes()) > 16
