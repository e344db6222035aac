"""``swarmlab serve`` (API and viewer) stopped with SIGTERM mid-sweep, as a
service manager stops it: it exits 0 within seconds through its shutdown (the
sweep manager closes, the pool goes, the store is closed cleanly), every run
finished before the signal is in the store whole, the results CSV the
restarted server serves is complete, and the restarted server finishes the
sweep."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import time

import httpx
import psutil
import pytest

from app.sweeps.results import RUN_COLUMNS
from tests.sweeps.helpers import done_rows, free_port, results, serve, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweeps")]

RUNS = 12
STOP_WITHIN_S = 10.0


def _group_alive(pgid: int) -> list[int]:
    out = []
    for p in psutil.process_iter(["pid", "status"]):
        try:
            if os.getpgid(p.pid) == pgid and p.info["status"] != psutil.STATUS_ZOMBIE:
                out.append(p.pid)
        except (ProcessLookupError, psutil.NoSuchProcess):
            pass
    return out


def _sigterm(proc: subprocess.Popen) -> tuple[int | None, float]:
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)  # the server's pid only: its pool must go with it
    try:
        code = proc.wait(timeout=STOP_WITHIN_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        code = None
    return code, time.monotonic() - t0


def test_sigterm_mid_sweep_exits_0_with_every_finished_run_stored_and_the_sweep_resumes(tmp_path):
    port = free_port()
    api = f"http://127.0.0.1:{port}/api/v1"
    first = serve(tmp_path, port, viewer_port=free_port())
    try:
        r = httpx.post(f"{api}/sweeps", json={"preset": "random-walk", "grid": {"robots": [10, 12]},
                                              "seeds": RUNS // 2, "steps": 1500}, timeout=10)
        assert r.status_code == 202, r.text
        sid = r.json()["id"]
        assert wait_for(lambda: httpx.get(f"{api}/sweeps/{sid}").json()["runs_done"] >= 3, 60, 0.05)
        seen = done_rows(api, sid)  # finished before the signal, as the server reported them
        code, took = _sigterm(first)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert code == 0, f"swarmlab serve exited {code} on SIGTERM (None: not within {STOP_WITHIN_S} s)"
    assert took < STOP_WITHIN_S
    assert wait_for(lambda: not _group_alive(first.pid), 10, 0.2), "pool workers outlived the server"
    assert not (tmp_path / "sweeps.sqlite-wal").exists(), "the store was not closed cleanly (WAL left behind)"

    with sqlite3.connect(tmp_path / "sweeps.sqlite") as db:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        (state,), = db.execute("SELECT state FROM sweeps WHERE id = ?", (sid,))
        stored = {str(i): (json.loads(f), json.loads(s), w, wall) for i, f, s, w, wall in db.execute(
            "SELECT run_index, final, series, worker, wall_s FROM runs WHERE sweep_id = ? AND state = 'done'",
            (sid,))}
    assert state == "running", "an interrupted sweep stays running in the store, to resume"
    assert 3 <= len(stored) < RUNS, "the signal should land mid-sweep"
    assert set(seen) <= set(stored), "a run reported finished before SIGTERM is missing from the store"
    for i, (final, series, worker, wall) in stored.items():  # whole rows, no half-written one
        assert final and worker and wall is not None, f"run {i} is stored incomplete"
        assert len(series["step"]) == len(series["time_s"]) > 1 and series["step"][-1] == 1500, f"run {i} series"
    for i, row in seen.items():
        assert row["worker"] == stored[i][2], f"run {i} changed in the store after it was reported"

    second = serve(tmp_path, port, viewer_port=free_port())
    try:
        header, rows = results(api, sid)  # served right after the restart: complete for what is done
        metrics = list(stored[next(iter(stored))][0])
        assert header == ["robots", *RUN_COLUMNS, *metrics]
        assert [r["run"] for r in rows] == [str(i) for i in range(RUNS)]
        assert all(None not in r and None not in r.values() for r in rows), "a row with missing or extra cells"
        for r in rows:
            if r["run"] in stored:
                assert r["state"] == "done" and all(float(r[m]) == stored[r["run"]][0][m] for m in metrics)
        assert wait_for(lambda: httpx.get(f"{api}/sweeps/{sid}").json()["state"] != "running", 90, 0.2)
        info = httpx.get(f"{api}/sweeps/{sid}").json()
        assert info["state"] == "done" and info["runs_done"] == RUNS and info["runs_failed"] == 0, info
        after = done_rows(api, sid)
        assert sorted(after, key=int) == [str(i) for i in range(RUNS)]
        assert all(after[i]["worker"] == stored[i][2] for i in stored), "a stored run was run again"
    finally:
        code, _ = _sigterm(second)
        if second.poll() is None:
            os.killpg(second.pid, signal.SIGKILL)
    assert code == 0, "the restarted server did not stop cleanly either"
