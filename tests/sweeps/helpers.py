"""Shared by the sweep tests: run functions that misbehave on purpose (they must
be importable by name: pool workers come from a fork server), small sweeps,
and a Dask cluster on loopback."""

from __future__ import annotations

import csv
import io
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import httpx

from app.sweeps.task import RunTask, run_task
from tests import waiting

DASK = str(Path(sys.executable).with_name("dask"))


def kills_its_worker_on_run_1(task: RunTask) -> dict[str, Any]:
    """Run 1 takes its worker process down every time (like a crash in native code)."""
    if task.index == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return run_task(task)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(predicate, timeout: float = 30.0, every: float = 0.1) -> bool:
    """tests.waiting.wait_for with the sweeps' longer default (runs take seconds)."""
    return waiting.wait_for(predicate, timeout, every)


def serve(data_dir, port: int, viewer_port: int | None = None) -> subprocess.Popen:
    """``swarmlab serve`` on ``data_dir`` (API only, or with the viewer on ``viewer_port``), up and answering."""
    env = {**os.environ, "SWARMLAB_DATA_DIR": str(data_dir), "SWARMLAB_SWEEP_WORKERS": "2"}
    flags = ["--no-viewer"] if viewer_port is None else ["--viewer-port", str(viewer_port)]
    proc = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", *flags, "--api-port", str(port)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # its own process group: a kill can take the pool too

    def up() -> bool:
        assert proc.poll() is None, "swarmlab serve exited early"
        try:
            return httpx.get(f"http://127.0.0.1:{port}/api/v1/healthz", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    assert wait_for(up, 60, 0.2), "swarmlab serve did not answer /healthz within 60 s"
    return proc


def results(api: str, sid: str) -> tuple[list[str], list[dict[str, str]]]:
    """The header and the rows of a sweep's results.csv, as the server serves it."""
    r = httpx.get(f"{api}/sweeps/{sid}/results.csv", timeout=10)
    assert r.status_code == 200, r.text
    table = csv.DictReader(io.StringIO(r.text), strict=True)
    rows = list(table)
    return list(table.fieldnames or []), rows


def done_rows(api: str, sid: str) -> dict[str, dict[str, str]]:
    return {r["run"]: r for r in results(api, sid)[1] if r["state"] == "done"}


class DaskCluster:
    """A real ``dask scheduler`` and ``dask worker`` processes on loopback."""

    def __init__(self, workers: int = 2) -> None:
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.scheduler = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                           "--dashboard-address", ":0"], **quiet)
        self.workers = [subprocess.Popen([DASK, "worker", self.address, "--nworkers", "1", "--nthreads", "1",
                                          "--host", "127.0.0.1", "--dashboard-address", ":0",
                                          "--name", f"w{i}"], **quiet)
                        for i in range(workers)]
        from distributed import Client

        with Client(self.address, timeout=60, set_as_default=False) as c:
            c.wait_for_workers(workers, timeout=60)

    def close(self) -> None:
        for p in [*self.workers, self.scheduler]:
            p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
