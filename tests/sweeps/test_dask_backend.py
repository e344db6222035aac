"""The Dask backend on a real cluster (``dask scheduler`` and two ``dask worker``
processes on loopback): a run gives the same metrics in a live session, the
local pool and Dask; sweeps over REST and the CLI; a killed Dask worker."""

from __future__ import annotations

import csv
import io
import signal
import warnings

import psutil
import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from app.api.app import create_app
from app.cli import main
from app.live.session import RunSpec, Session
from app.presets import load_preset
from app.settings import Settings
from app.sweeps.backends import DaskBackend, LocalBackend
from app.sweeps.inline import run_inline
from app.sweeps.spec import SweepRequest, resolve
from app.sweeps.task import run_task
from tests.sweeps.helpers import DaskCluster, wait_for

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweeps")]


@pytest.fixture(scope="module")
def cluster():
    c = DaskCluster(workers=2)
    yield c
    c.close()


def test_a_run_gives_the_same_metrics_in_a_live_session_the_local_pool_and_dask(cluster):
    spec = resolve(SweepRequest(preset="aggregation-strategy-1", grid={"p_leave": [0.0001, 1.0], "robots": [12]},
                                seeds=[3, 4], steps=400), Settings())
    local = run_inline(spec, LocalBackend(2))
    dask = run_inline(spec, DaskBackend(cluster.address))
    assert all(r["state"] == "done" for r in local + dask)
    assert [r["final"] for r in local] == [r["final"] for r in dask]
    assert [r["series"] for r in local] == [r["series"] for r in dask]
    assert local[0]["final"] != local[2]["final"]  # the grid value matters
    assert {r["worker"] for r in dask}.isdisjoint({r["worker"] for r in local})
    preset = load_preset("aggregation-strategy-1")
    for r in (local[0], local[3]):
        session = Session("t", RunSpec(preset=preset, seed=r["seed"], params={"p_leave": r["values"]["p_leave"]},
                                       robots=12), speed=None, max_robots=100, running=False)
        try:
            session.step(400)
            assert session.sim.metrics() == r["final"]
        finally:
            session.close()


def test_a_sweep_over_rest_runs_on_the_dask_cluster(cluster, tmp_path):
    settings = Settings(viewer=False, data_dir=tmp_path, dask_scheduler=cluster.address)  # the address chooses Dask
    with TestClient(create_app(settings)) as c:
        r = c.post("/api/v1/sweeps", json={"preset": "random-walk", "grid": {"robots": [8, 16]}, "seeds": 2,
                                           "steps": 300})
        assert r.status_code == 202, r.text
        sid = r.json()["id"]
        assert wait_for(lambda: c.get(f"/api/v1/sweeps/{sid}").json()["state"] != "running", 60)
        info = c.get(f"/api/v1/sweeps/{sid}").json()
        assert info["state"] == "done" and info["backend"] == "dask" and info["runs_done"] == 4
        table = list(csv.DictReader(io.StringIO(c.get(f"/api/v1/sweeps/{sid}/results.csv").text)))
        assert [float(t["robots_alive"]) for t in table] == [8, 8, 16, 16]


def test_the_cli_gives_the_same_csv_locally_and_on_dask(cluster, tmp_path, capsys):
    args = ["sweep", "random-walk", "--grid", "p_turn=0.01,0.1", "--seeds", "2", "--steps", "200", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "local.csv"), "--workers", "2"]) == 0
    assert main([*args, "--out", str(tmp_path / "dask.csv"), "--backend", "dask",
                 "--scheduler", cluster.address]) == 0
    assert "4 runs done, 0 failed" in capsys.readouterr().out
    drop = ("wall_s", "worker")
    local, dask = ([{k: v for k, v in r.items() if k not in drop}
                    for r in csv.DictReader((tmp_path / f"{name}.csv").read_text().splitlines())]
                   for name in ("local", "dask"))
    assert local == dask and len(local) == 4


def _worker_process(nanny_pid: int) -> psutil.Process:
    """The Worker process a `dask worker` nanny spawned (not its resource tracker)."""
    return next(p for p in psutil.Process(nanny_pid).children() if "spawn_main" in " ".join(p.cmdline()))


class _KillOnFirstRun:
    """A progress bar that SIGKILLs a Dask worker process when the first run finishes (mid-sweep)."""

    def __init__(self, victim: psutil.Process) -> None:
        self.victim = victim
        self.finished = 0

    def update(self, n: int = 1) -> None:
        self.finished += n
        if self.finished == 1:
            self.victim.send_signal(signal.SIGKILL)


def test_a_killed_dask_worker_is_rescheduled_and_every_run_finishes(cluster):
    spec = resolve(SweepRequest(preset="random-walk", grid={"robots": [10]}, seeds=6, steps=1500), Settings())
    victim = _worker_process(cluster.workers[0].pid)
    runs = run_inline(spec, DaskBackend(cluster.address), _KillOnFirstRun(victim))
    assert not victim.is_running() or victim.status() == psutil.STATUS_ZOMBIE
    assert [r["state"] for r in runs] == ["done"] * 6, [r["error"] for r in runs]
    tasks = spec.tasks("cli")
    for i in (1, 5):  # the same metrics as a run here, kill or no kill
        assert runs[i]["final"] == run_task(tasks[i])["final"]
