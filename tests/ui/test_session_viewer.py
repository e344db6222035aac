"""A session's viewer without a browser: scene, frames, clicks, the hub."""

from __future__ import annotations

import httpx
import pytest

from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.viewer import SessionViewer, ViewerHub
from tests.ui.viser_client import ViserClient


@pytest.fixture
def lab():
    settings = Settings(max_sessions=3)
    manager = SessionManager(settings)
    session = manager.create("lab-two-rooms", running=False)
    viewer = SessionViewer(session, manager, settings, stream=False)
    yield session, viewer
    for c in getattr(viewer, "_test_clients", []):
        c.close()
    viewer.close()
    manager.close()


@pytest.fixture
def viewer_of():
    """A viewer (no stream) of a fresh session of any preset, closed after the test."""
    opened = []

    def make(preset_id):
        settings = Settings()
        manager = SessionManager(settings)
        session = manager.create(preset_id, running=False)
        viewer = SessionViewer(session, manager, settings, stream=False)
        opened.append((viewer, manager))
        return session, viewer
    yield make
    for viewer, manager in opened:
        for c in getattr(viewer, "_test_clients", []):
            c.close()
        viewer.close()
        manager.close()


def _controls(viewer, session):
    """Connect a controlling client (a real viser client with the session's token); its control set."""
    client = ViserClient(f"ws://127.0.0.1:{viewer.port}/?token={session.token}")
    viewer._test_clients = [*getattr(viewer, "_test_clients", []), client]
    assert client.wait_for(lambda: len(viewer.clients.controls) == len(viewer._test_clients))
    return max(viewer.clients.controls.items())


def _down_at(viewer, x, y, client_id):
    class Click:
        ray_origin = (x, y, 2.0)
        ray_direction = (0.0, 0.0, -1.0)
        client = None
    Click.client_id = client_id
    return Click()


def test_viewer_serves_its_page_on_loopback(lab):
    _, viewer = lab
    r = httpx.get(f"http://127.0.0.1:{viewer.port}/", timeout=10)
    assert r.status_code == 200 and "<html" in r.text.lower()


def test_scene_has_the_robots_and_the_barrier_and_follows_the_run(lab):
    session, viewer = lab
    assert viewer.frame() == 30.0
    assert viewer.scene.robot_count == 30 and viewer.scene.robot_mode == "mesh"
    assert list(viewer.scene.barriers) == ["door"]
    session.remove_barrier("door")
    viewer.frame()
    assert viewer.scene.barriers == {}
    session.add_robots(2, [], [])
    viewer.frame()
    assert viewer.scene.robot_count == 32


def test_a_reset_rebuilds_the_scene(lab):
    session, viewer = lab
    session.remove_barrier("door")
    viewer.frame()
    session.reset()
    viewer.frame()
    assert viewer._generation == session.generation == 1 and list(viewer.scene.barriers) == ["door"]


def test_clicking_a_robot_kills_or_removes_it_by_the_controllers_mode(lab):
    session, viewer = lab
    cid, controls = _controls(viewer, session)
    snap = session.snapshot()
    x, y = snap.pos[0]
    controls.click_mode = "inspect"
    viewer._on_click(_down_at(viewer, x, y, cid))
    assert session.sim.swarm.n_alive == 30
    controls.click_mode = "kill"
    viewer._on_click(_down_at(viewer, x, y, 999))  # not a controller: nothing happens
    assert session.sim.swarm.n_alive == 30
    viewer._on_click(_down_at(viewer, x, y, cid))
    assert not session.sim.swarm.alive[0] and session.sim.swarm.n == 30
    x, y = snap.pos[1]
    controls.click_mode = "remove"
    viewer._on_click(_down_at(viewer, x, y, cid))
    assert int(snap.ids[1]) not in session.sim.swarm.ids.tolist() and session.sim.swarm.n == 29
    viewer._on_click(_down_at(viewer, 5.0, 5.0, cid))  # outside the arena: nothing happens
    assert session.sim.swarm.n == 29


def test_the_hub_opens_and_closes_a_viewer_with_each_session():
    settings = Settings(max_sessions=2)
    manager = SessionManager(settings)
    hub = ViewerHub(manager, settings)
    try:
        s = manager.create("aggregation-strategy-1", running=False)
        port = hub.port(s.id)
        assert port is not None and httpx.get(f"http://127.0.0.1:{port}/", timeout=10).status_code == 200
        manager.delete(s.id)
        assert hub.port(s.id) is None
    finally:
        hub.close()
        manager.close()


def test_clicking_the_floor_sets_a_flocking_goal(viewer_of):
    session, viewer = viewer_of("flocking-thesis")
    cid, controls = _controls(viewer, session)
    controls.click_mode = "set goal"
    viewer._on_click(_down_at(viewer, 0.7, -0.4, cid))
    p = session.sim.params
    assert p.goal_enabled and (p.goal_x, p.goal_y) == pytest.approx((0.7, -0.4))


def test_the_scene_draws_every_puck_of_the_puck_sets(viewer_of):
    session, viewer = viewer_of("cachecons-types-2")
    viewer.frame()
    assert viewer.scene.pucks is not None and len(viewer.scene._puck_rows) == session.sim.pucks.count == 60


def test_the_scene_marks_each_charging_slot_of_a_dock(viewer_of):
    session, viewer = viewer_of("homeostasis-best-10")
    viewer.frame()
    (dock,) = [z for z in session.sim.world.zones if z.kind == "dock"]
    assert len(viewer.scene.dock_slots) == dock.slots == 5
    _, viewer = viewer_of("energy-trophallaxis")  # docks without slots: nothing marked
    viewer.frame()
    assert len(viewer.scene.dock_slots) == 0
