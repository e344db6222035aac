"""A live session's runner: speed factor, finishing, closing."""

from __future__ import annotations

import time

from app.live.session import RunSpec, Session
from app.presets import load_preset
from tests.api.conftest import wait_for


def _session(steps: int | None = None, speed: float | None = None, running: bool = True) -> Session:
    preset = load_preset("aggregation-strategy-1")
    if steps is not None:
        preset = preset.model_copy(update={"steps": steps})
    return Session("t", RunSpec(preset=preset, seed=1), speed=speed, max_robots=100, running=running)


def test_a_session_never_runs_ahead_of_real_time_times_its_speed():
    s = _session(speed=5.0)
    try:
        start = time.perf_counter()
        assert wait_for(lambda: s.sim.step_count > 10)
        time.sleep(0.5)
        with s.lock:
            sim_time, wall = s.sim.time, time.perf_counter() - start
        assert 0 < sim_time <= 5.0 * wall + s.sim.dt
    finally:
        s.close()


def test_a_session_stops_at_its_presets_steps_and_resume_continues_it():
    s = _session(steps=40)
    try:
        assert wait_for(lambda: s.status == "finished")
        assert s.sim.step_count == 40 and not s.running
        s.resume()
        assert wait_for(lambda: s.sim.step_count > 40)
    finally:
        s.close()


def test_close_stops_the_runner_thread():
    s = _session()
    s.close()
    assert not s._thread.is_alive()
    step = s.sim.step_count
    time.sleep(0.1)
    assert s.sim.step_count == step
