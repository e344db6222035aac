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


def test_resets_do_not_grow_the_broadcast_buffer(viewed):
    """Each reset rebuilds the panel and leaves ~30 removal tombstones; viser purges them only on a
    client's connect, so the viewer runs its collector after a rebuild (54 -> 204 messages after 5
    resets without it)."""
    session, viewer, buffer = viewed
    viewer.frame()
    first = len(buffer.message_from_id)
    for _ in range(5):
        session.reset()
        viewer.frame()
    assert len(buffer.message_from_id) <= first + 5
