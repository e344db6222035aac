"""A pool worker that dies mid-sweep (SIGKILL) breaks the process pool: the pool
is rebuilt, the run that was on it re-runs (bounded), and the sweep completes
with every run present."""

from __future__ import annotations

import os
import signal

import psutil
import pytest

from app.settings import Settings
from app.sweeps.manager import SweepManager
from app.sweeps.spec import SweepRequest
from app.sweeps.task import run_task
from tests.sweeps.helpers import kills_its_worker_on_run_1, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweeps")]


def _pool_workers() -> list[psutil.Process]:
    """The pool's worker processes: children of the fork server, our own child."""
    servers = [p for p in psutil.Process(os.getpid()).children()
               if "multiprocessing.forkserver" in " ".join(p.cmdline())]
    return [w for s in servers for w in s.children()]


def test_a_killed_worker_is_replaced_and_every_run_finishes(tmp_path):
    manager = SweepManager(Settings(data_dir=tmp_path, sweep_workers=2, sweep_retries=2))
    try:
        sid = manager.create(SweepRequest(preset="random-walk", grid={"robots": [10]}, seeds=6, steps=2500))
        assert wait_for(lambda: len(_pool_workers()) >= 2 and manager.info(sid)["runs_done"] >= 1, 60, 0.02)
        victim = _pool_workers()[0]
        victim.send_signal(signal.SIGKILL)
        assert wait_for(lambda: manager.info(sid)["state"] != "running", 90)
        info = manager.info(sid)
        assert info["state"] == "done" and info["runs_done"] == 6 and info["runs_failed"] == 0, info
        runs = manager.runs(sid)
        assert [r["index"] for r in runs] == list(range(6))
        assert sum(r["attempts"] for r in runs) <= 1  # only the run on the killed worker is charged
        assert len({r["worker"] for r in runs}) >= 3, "the rebuilt pool has new workers"
        retried = max(runs, key=lambda r: r["dispatches"])
        assert retried["dispatches"] >= 2
        task = manager.spec(sid).tasks(sid)[retried["index"]]
        assert run_task(task)["final"] == retried["final"]  # a re-run gives the same metrics
    finally:
        manager.close()


def test_a_run_that_kills_its_worker_every_time_ends_failed_and_the_sweep_completes(tmp_path):
    manager = SweepManager(Settings(data_dir=tmp_path, sweep_workers=2, sweep_retries=1),
                           fn=kills_its_worker_on_run_1)
    try:
        sid = manager.create(SweepRequest(preset="random-walk", grid={"robots": [10]}, seeds=4, steps=300))
        assert wait_for(lambda: manager.info(sid)["state"] != "running", 90)
        info = manager.info(sid)
        assert info["state"] == "done" and info["runs_done"] == 3 and info["runs_failed"] == 1, info
        bad = manager.runs(sid)[1]
        assert bad["state"] == "failed" and bad["attempts"] == 2 and bad["dispatches"] == 2
        assert "worker process died" in bad["error"] and "-9" in bad["error"]
        assert all(r["state"] == "done" and r["attempts"] == 0 for i, r in enumerate(manager.runs(sid)) if i != 1)
    finally:
        manager.close()


class _Ended:
    def __init__(self, exitcode):
        self.exitcode = exitcode

    def join(self, timeout=None):
        pass


def test_the_run_on_the_killed_worker_is_charged_not_one_whose_end_the_fork_server_could_not_read():
    from app.sweeps.backends import LocalBackend
    from app.sweeps.task import RunTask

    backend = LocalBackend(workers=2)
    tasks = [RunTask(sweep_id="s", index=i, preset="random-walk", seed=i, steps=10, metrics_every=10) for i in (0, 1)]
    backend._procs = {11: _Ended(-signal.SIGKILL), 12: _Ended(255)}  # 255: popen_forkserver could not read it
    backend._running = {11: 1, 12: 0}
    culprits, why = backend._culprits(tasks)
    assert culprits == {1} and "-9" in why and "255" not in why
    backend._procs = {12: _Ended(255)}  # nothing better known: the unreadable end is the death
    assert backend._culprits(tasks)[0] == {0}
