"""A server that stops (gracefully) mid-sweep leaves the sweep running in the
store; the next one resumes it and runs only what was not done."""

from __future__ import annotations

import pytest

from app.settings import Settings
from app.sweeps.manager import SweepManager
from app.sweeps.spec import SweepRequest
from tests.sweeps.helpers import wait_for

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweeps")]


def test_a_stopped_manager_s_sweep_resumes_in_the_next_one(tmp_path):
    settings = Settings(data_dir=tmp_path, sweep_workers=2)
    first = SweepManager(settings)
    sid = first.create(SweepRequest(preset="random-walk", grid={"robots": [10]}, seeds=6, steps=1200))
    assert wait_for(lambda: first.info(sid)["runs_done"] >= 2, 60, 0.02)
    first.close()
    second = SweepManager(settings)
    try:
        before = {r["index"]: r for r in second.runs(sid) if r["state"] == "done"}
        assert second.info(sid)["state"] == "running" and 2 <= len(before) < 6
        assert second.start() == [sid]
        assert wait_for(lambda: second.info(sid)["state"] != "running", 60)
        info = second.info(sid)
        assert info["state"] == "done" and info["runs_done"] == 6, info
        after = {r["index"]: r for r in second.runs(sid)}
        for i, r in before.items():
            assert after[i] == r  # untouched: same metrics, worker, time, one dispatch
            assert r["dispatches"] == 1
        assert all(r["state"] == "done" for r in after.values())
    finally:
        second.close()
