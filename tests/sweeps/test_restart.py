"""``swarmlab serve`` killed (SIGKILL, with its pool) mid-sweep and started again
on the same data directory: the sweep is listed, resumes where it stopped, and
no finished run is lost or run twice."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess

import httpx
import pytest

from tests.sweeps.helpers import done_rows, free_port, serve, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweeps")]

RUNS = 12


def test_a_killed_server_resumes_its_sweep_without_losing_or_repeating_a_run(tmp_path):
    port = free_port()
    api = f"http://127.0.0.1:{port}/api/v1"
    first = serve(tmp_path, port)
    try:
        r = httpx.post(f"{api}/sweeps", json={"preset": "random-walk", "grid": {"robots": [10, 12]},
                                              "seeds": RUNS // 2, "steps": 1500}, timeout=10)
        assert r.status_code == 202, r.text
        sid, token = r.json()["id"], r.json()["token"]
        assert wait_for(lambda: httpx.get(f"{api}/sweeps/{sid}").json()["runs_done"] >= 3, 60, 0.05)
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=10)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    # what the store held at the kill: every run committed before it
    with sqlite3.connect(tmp_path / "sweeps.sqlite") as db:
        before = {str(i): (f, w) for i, f, w in db.execute(
            "SELECT run_index, final, worker FROM runs WHERE sweep_id = ? AND state = 'done'", (sid,))}
    assert 3 <= len(before) < RUNS, "the kill should land mid-sweep"

    second = serve(tmp_path, port)
    try:
        listed = httpx.get(f"{api}/sweeps").json()
        assert [s["id"] for s in listed] == [sid] and listed[0]["runs_done"] >= len(before)
        # its token is in the store: a stranger cannot cancel it after the restart either
        assert httpx.delete(f"{api}/sweeps/{sid}").status_code == 401
        assert httpx.delete(f"{api}/sweeps/{sid}", headers={"Authorization": "Bearer " + "z" * 24}).status_code == 403
        assert wait_for(lambda: httpx.get(f"{api}/sweeps/{sid}").json()["state"] != "running", 90, 0.2)
        info = httpx.get(f"{api}/sweeps/{sid}").json()
        assert info["state"] == "done" and info["runs_done"] == RUNS and info["runs_failed"] == 0, info
        after = done_rows(api, sid)
        assert sorted(after, key=int) == [str(i) for i in range(RUNS)]
        owner = {"Authorization": f"Bearer {token}"}
        assert httpx.delete(f"{api}/sweeps/{sid}", headers=owner).status_code == 409  # its owner's; but it is done
    finally:
        second.terminate()
        try:
            second.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(second.pid, signal.SIGKILL)
            pytest.fail("swarmlab serve did not stop within 20 s of SIGTERM")
    with sqlite3.connect(tmp_path / "sweeps.sqlite") as db:
        rows = {str(i): (f, w, d) for i, f, w, d in db.execute(
            "SELECT run_index, final, worker, dispatches FROM runs WHERE sweep_id = ?", (sid,))}
    for i, (final, worker) in before.items():
        assert rows[i][:2] == (final, worker), f"run {i} was finished before the kill and changed after it"
        assert rows[i][2] == 1, f"run {i} was finished before the kill and dispatched again"
    resumed_workers = {rows[i][1] for i in rows if i not in before}
    assert resumed_workers and not resumed_workers & {w for _, w in before.values()}, \
        "the runs left at the kill ran on the restarted server's pool"
