"""viser keeps a persistent broadcast buffer (what a browser that connects
later is replayed). Repeated frames, plot and status refreshes and live
changes must replace their earlier messages there, not pile up: the soak
(bench/soak.py) relies on this for a bounded server over hours."""

from __future__ import annotations

import pytest

import app.ui.viewer as viewer_module
from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.viewer import SessionViewer


@pytest.fixture
def viewed(monkeypatch):
    monkeypatch.setattr(viewer_module, "SLOW_EVERY", 0.0)  # every frame also refreshes status, plot, heatmap
    settings = Settings()
    manager = SessionManager(settings)
    session = manager.create("aggregation-strategy-4", robots=50, running=False)
    viewer = SessionViewer(session, manager, settings, stream=False)
    yield session, viewer, viewer.server._websock_server._broadcast_buffer
    viewer.close()
    manager.close()


def test_frames_and_live_changes_do_not_grow_the_broadcast_buffer(viewed):
    session, viewer, buffer = viewed
    sizes = []
    for k in range(300):
        session.step(5)
        if k % 20 == 0:
            session.set_params({"p_leave": 0.9 if k % 40 else 1.0})
        viewer.frame()
        sizes.append(len(buffer.message_from_id))
    assert buffer.message_counter > 10 * max(sizes), "frames went through the buffer"
    assert max(sizes[150:]) <= max(sizes[:150]), f"the buffer grew: {sizes[:3]} ... {sizes[-3:]}"


@pytest.mark.xfail(strict=True, reason=(
    "each reset or preset load rebuilds the panel and leaves ~30 GuiRemoveMessage tombstones in viser's "
    "broadcast buffer (measured 54 messages -> 204 after 5 resets); viser purges them only when a client "
    "connects (ViserServer._run_garbage_collector). Fix: call it at the end of SessionViewer._rebuild "
    "(app/ui/viewer.py, the viewer's file, not changed on this branch)"))
def test_resets_do_not_grow_the_broadcast_buffer(viewed):
    session, viewer, buffer = viewed
    viewer.frame()
    first = len(buffer.message_from_id)
    for _ in range(5):
        session.reset()
        viewer.frame()
    assert len(buffer.message_from_id) <= first + 5
