"""The viewer's frame loop sends a frame only when the session changed (or the slow refresh is due),
and the live plot is sent again only when its series changed, at most PLOT_POINTS points of it."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.live.manager import SessionManager
from app.settings import Settings
from app.ui.panel import PLOT_POINTS
from app.ui.viewer import SLOW_EVERY, SessionViewer
from tests.ui.viser_client import ViserClient


@pytest.fixture
def watched():
    settings = Settings(max_sessions=2, frame_rate=30)
    manager = SessionManager(settings)
    session = manager.create("lab-two-rooms", running=False)
    viewer = SessionViewer(session, manager, settings)  # its own frame thread
    client = ViserClient(f"ws://127.0.0.1:{viewer.port}")
    assert client.wait_for(lambda: viewer.server.get_clients())
    yield session, viewer
    client.close()
    viewer.close()
    manager.close()


def _frames_in(viewer: SessionViewer, seconds: float) -> int:
    start = viewer.frames
    time.sleep(seconds)
    return viewer.frames - start


def test_a_paused_session_is_framed_only_at_the_slow_refresh_and_a_change_is_framed_at_once(watched):
    session, viewer = watched
    time.sleep(0.3)
    idle = _frames_in(viewer, 2.0)
    assert idle <= 2.0 / SLOW_EVERY + 1, f"{idle} frames in 2 s of a paused session (30 Hz would be 60)"
    before = viewer.frames
    session.kill_robot(int(session.snapshot().ids[0]), remove=False)  # a live change without a step
    deadline = time.monotonic() + 0.2
    while viewer.frames == before and time.monotonic() < deadline:
        time.sleep(0.005)
    assert viewer.frames > before, "a kill while paused was not framed within 0.2 s"


def test_a_running_session_is_framed_at_the_frame_rate(watched):
    session, viewer = watched
    session.set_speed(None)  # as fast as it can: a change every tick
    session.resume()
    time.sleep(0.3)
    assert _frames_in(viewer, 2.0) >= 30  # 60 asked in 2 s; a loaded machine may lose some


def test_the_plot_is_resent_only_when_it_changed_and_is_bounded_in_points(watched):
    session, viewer = watched
    panel = viewer.panel
    session.step(1)
    panel.replot()
    sent = panel.plot.data
    panel.replot()  # nothing changed: the same arrays stay (no new message)
    assert panel.plot.data is sent
    with session.lock:  # a long session: more samples than the plot shows
        rec = session.sim.recorder
        rec.rows = [(i * rec.every, float(i), tuple(float(i) for _ in rec.names)) for i in range(3 * PLOT_POINTS + 7)]
    panel.replot()
    x, y = panel.plot.data
    assert len(x) <= PLOT_POINTS + 1 and x[0] == 0.0 and x[-1] == 3 * PLOT_POINTS + 6
    assert np.all(np.diff(x) > 0) and len(y) == len(x)
