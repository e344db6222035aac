"""A long run keeps bounded metrics and a bounded command log; runs under the caps are untouched."""

from __future__ import annotations

import itertools

import pytest

from app.live.session import METRIC_SAMPLES
from app.presets import build_simulation, load_preset
from app.sim import simulation as simulation_module
from app.sim.commands import SetParams
from app.sim.recorder import MAX_SAMPLES, Recorder
from app.sweeps.spec import MAX_SAMPLES_PER_RUN


def _fill(rec: Recorder, last_step: int, every: int) -> None:
    for step in range(0, last_step + 1, every):
        if rec.due(step):
            rec.record(step, step * 0.1, {"x": float(step)})


def test_at_the_cap_the_recorder_halves_its_resolution_and_still_covers_the_run():
    rec = Recorder(("x",), every=10, cap=100)
    _fill(rec, 100_000, 10)  # 10,001 samples asked for
    steps = [r[0] for r in rec.rows]
    assert len(steps) <= 100 + 2
    assert steps[0] == 0 and steps[-1] > 100_000 - rec.every, "the whole run stays covered"
    assert rec.every > 10 and rec.thinned >= 1
    gaps = {b - a for a, b in itertools.pairwise(steps)}
    assert gaps == {rec.every}, "one interval after thinning, not a ragged series"
    assert [r[2][0] for r in rec.rows] == [float(s) for s in steps], "values stay with their steps"


def test_a_series_under_the_cap_is_untouched():
    a, b = Recorder(("x",), every=10, cap=100), Recorder(("x",), every=10, cap=10**9)
    for rec in (a, b):
        _fill(rec, 1000, 10)  # 101 rows = cap + step 0
        rec.record(1005, 100.5, {"x": 1.0})  # a final off-grid sample, as Simulation.run adds
    assert a.rows == b.rows and a.every == 10 and a.thinned == 0


def test_sweep_runs_at_their_sample_limit_are_never_thinned():
    # the sweep limit is steps // metrics_every <= MAX_SAMPLES_PER_RUN; with step 0 and a final
    # off-grid sample that is MAX_SAMPLES_PER_RUN + 2 rows, which the default cap keeps whole
    assert MAX_SAMPLES_PER_RUN == MAX_SAMPLES
    cap = 50
    rec = Recorder(("x",), every=3, cap=cap)
    steps = cap * 3 + 2  # steps // every == cap, and steps % every != 0
    _fill(rec, steps, 1)
    rec.record(steps, steps * 0.1, {"x": 0.0})
    assert rec.thinned == 0 and len(rec.rows) == cap + 2


def test_a_live_session_caps_its_metrics():
    from app.live.manager import SessionManager
    from app.settings import Settings

    manager = SessionManager(Settings())
    try:
        s = manager.create("random-walk", robots=10, running=False)
        assert s.sim.recorder.cap == METRIC_SAMPLES
        s.reset()
        assert s.sim.recorder.cap == METRIC_SAMPLES, "a rebuilt run keeps the cap"
    finally:
        manager.close()


def test_a_long_simulation_keeps_o_cap_rows_over_the_whole_run():
    sim = build_simulation(load_preset("random-walk"), seed=2, robots=10, overrides={})
    sim.recorder.cap = 20
    every = sim.recorder.every
    sim.run(every * 100 + 7)
    steps = [r[0] for r in sim.recorder.rows]
    assert len(steps) <= 22 and steps[0] == 0 and steps[-1] == every * 100 + 7


def test_the_command_log_is_bounded_and_counts_what_it_dropped(monkeypatch):
    monkeypatch.setattr(simulation_module, "MAX_COMMAND_LOG", 10)
    sim = build_simulation(load_preset("random-walk"), seed=2, robots=5, overrides={})
    for k in range(25):
        sim.apply_now(SetParams(values={"speed": 0.5 + 0.01 * k}))
    assert len(sim.command_log) <= 10
    meta = sim.metadata()
    assert meta["command_log_dropped"] + len(meta["command_log"]) == 25
    assert meta["command_log"][-1]["values"] == {"speed": pytest.approx(0.74)}, "the latest change is kept"


def test_a_short_run_has_no_dropped_count_in_its_metadata():
    sim = build_simulation(load_preset("random-walk"), seed=2, robots=5, overrides={})
    sim.apply_now(SetParams(values={"speed": 0.5}))
    assert "command_log_dropped" not in sim.metadata()
